"""Shared helpers of the benchmarks: repeated trials, best and median rate, one table per phantom and batch; the
command-line options they share, and the JSON records they write."""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path

from rus_coach.analysis.paths import portable
from rus_coach.run_logger import write_json
from rus_coach.runtime.provenance import machine as run_machine
from rus_coach.sim.phantoms import PHANTOMS

RESULTS = Path(__file__).parent / "results"
"""Where a benchmark's records go by default (``--out``)."""


def parse_args(
    parser: argparse.ArgumentParser, argv: list[str] | None = None, *, out: str | None = None, json: bool = False
) -> argparse.Namespace:
    """``argv`` (None: this process's arguments) parsed by ``parser`` with the options benchmarks share added last:
    with ``out`` (what the folder gets), ``--out FOLDER`` (default ``RESULTS``) for :func:`finish`; with ``json``,
    ``--json FILE`` (:func:`check_paths` checks its folder)."""
    if out is not None:
        parser.add_argument("--out", default=str(RESULTS), help=f"folder for {out}")
    if json:
        parser.add_argument("--json", type=Path, help="also write the results to this JSON file")
    return parser.parse_args(argv)


def check_paths(parser: argparse.ArgumentParser, json_file: Path | None, **files: Path | None) -> None:
    """``parser.error`` unless each of ``files`` given is a file (named as its option: ``quality_checkpoint`` for
    ``--quality-checkpoint``) and the folder of ``json_file`` (``--json``), where given, exists."""
    for name, path in files.items():
        if path is not None and not path.is_file():
            parser.error(f"--{name.replace('_', '-')} {str(path)!r} is not a file")
    if json_file is not None and not json_file.parent.is_dir():
        parser.error(f"--json directory {str(json_file.parent)!r} does not exist")


def run_record(script: str, argv: list[str] | None, args: argparse.Namespace, names: Iterable[str], **fields) -> dict:
    """The record of a benchmark run: the command that ran ``script`` (the benchmark's ``__file__``) with ``argv``
    (None: this process's arguments), its paths made portable; this machine; the values of ``args`` that ``names``
    names, then ``fields``."""
    arguments = sys.argv[1:] if argv is None else argv
    command = " ".join([f"python benchmarks/{Path(script).name}", *(portable(a) for a in arguments)])
    return {"command": command, "machine": platform.platform(), **{n: getattr(args, n) for n in names}, **fields}


def write_results(path: str | Path | None, **fields) -> None:
    """Write ``{"machine": this machine, **fields}`` as JSON to ``path`` (``--json``), unless that is None."""
    if path:
        Path(path).write_text(json.dumps({"machine": platform.platform(), **fields}, indent=2))


def machine(threads: bool = False) -> dict:
    """This machine, as a timing record names it: platform, CPU, cores, the torch and numba versions (and, with
    ``threads``, this process's thread counts)."""
    import numba
    import torch

    counts = {"torch_threads": torch.get_num_threads(), "numba_threads": numba.get_num_threads()} if threads else {}
    kind = run_machine()  # the kind of CPU, as a run's config.yaml records it
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_model": kind["cpu"],
        "cpu_capability": kind["torch_kernels"],
        "cpus": os.cpu_count(),
        **counts,
        "numba": numba.__version__,
        "torch": torch.__version__,
        "python": platform.python_version(),
    }


def record_heading(title: str, command: str, result: dict) -> list[str]:
    """The first lines of a timing record in markdown: ``title``, the ``command`` and the commit it ran at, and the
    machine (``result["machine"]``, as :func:`machine` records it)."""
    m = result["machine"]
    threads = f" ({m['torch_threads']} threads)" if "torch_threads" in m else ""
    numba = f", numba {m['numba']}" if "numba" in m else ""
    return [
        f"# {title}",
        "",
        f"Command: `{command}` at commit `{(result.get('commit') or 'unknown')[:7]}`"
        + (" (uncommitted changes)" if result.get("dirty") else "")
        + "  ",
        f"Machine: {m['processor']}, {m['cpu_model']} (torch's {m['cpu_capability']} kernels), {m['cpus']} CPUs, "
        f"torch {m['torch']}{threads}{numba}, Python {m['python']}, {m['platform']}  ",
    ]


def finish(result: dict, out: str, name: str) -> None:
    """Stamp ``result`` with the time (UTC), write it as ``out/name`` (atomically) and print it."""
    result["date"] = time.strftime("%Y-%m-%d %H:%M", time.gmtime())
    Path(out).mkdir(parents=True, exist_ok=True)
    write_json(Path(out) / name, result)
    print(json.dumps(result, indent=2))


def rate(run: Callable[[], None], units: float, trials: int = 3) -> tuple[float, float]:
    """(best, median) of ``units`` per second over ``trials`` calls of ``run`` (the machine is noisy)."""
    rates = []
    for _ in range(trials):
        start = time.perf_counter()
        run()
        rates.append(units / (time.perf_counter() - start))
    return max(rates), statistics.median(rates)


def rate_table(
    measure: Callable[[str, int], tuple[float, float]], batch_sizes: list[int], unit: str, key: str
) -> list[dict]:
    """Print a markdown table of ``measure(phantom, batch)`` (best, median) over every phantom and batch size;
    returns its rows (``key``: the best rate's name in them)."""
    results = []
    print(f"| phantom | batch | {unit} (best) | median |\n|---|---|---|---|")
    for phantom in sorted(PHANTOMS):
        for batch in batch_sizes:
            best, median = measure(phantom, batch)
            results.append({"phantom": phantom, "batch_size": batch, key: best, "median": median})
            print(f"| {phantom} | {batch} | {best:.0f} | {median:.0f} |")
    return results
