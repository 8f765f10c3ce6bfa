"""``make demo``, timed as a user runs it: its wall time on this machine and what its policy finds (issue 40: at
least 10 HQIs per trial on P0 within 5 minutes).

    python benchmarks/demo.py                 # writes benchmarks/results/demo.json
    python benchmarks/demo.py --overrides total_steps=96 ... --out /tmp/d   # a smoke run (figures say nothing)

Runs ``make demo DEMO_RUN=<a temporary folder>`` from the repository (its install step included: a no-op where
``.venv`` is installed), without the shell's thread settings, so the run takes the threads a user's would. Reads
the run's final evaluation on P0 and P1 and its learning-speed figures, and writes ``<out>/demo.json``.
"""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import tempfile
import time
from pathlib import Path

from timing import finish, machine, parse_args, run_record

from rus_coach.analysis import records
from rus_coach.analysis.learning_speed import learning_speed
from rus_coach.runtime.provenance import code_version

ROOT = Path(__file__).resolve().parents[1]
TARGET = {"wall_s": 300.0, "p0_n_hqi_gt": 10.0}
"""Issue 40's demo target: within 5 minutes, at least 10 HQIs per trial on P0."""
THREAD_SETTINGS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--overrides", nargs="*", default=[], help="train overrides after the demo's (DEMO_OVERRIDES)")
    args = parse_args(parser, argv, out="demo.json")
    env = {k: v for k, v in os.environ.items() if k not in THREAD_SETTINGS}
    with tempfile.TemporaryDirectory(prefix="demo-") as scratch:
        run = Path(scratch) / "run"
        command = [
            "make",
            "--no-print-directory",
            "demo",
            f"DEMO_RUN={run}",
            f"DEMO_OVERRIDES={' '.join(shlex.quote(o) for o in args.overrides)}",  # the recipe's shell splits them
        ]
        start = time.perf_counter()
        result = subprocess.run(command, cwd=ROOT, env=env, capture_output=True, text=True)
        wall_s = time.perf_counter() - start
        if result.returncode != 0:
            raise SystemExit(f"make demo failed (exit {result.returncode}):\n{result.stderr[-3000:]}")
        evaluations = {p: records.evaluation(run, p)["mean"]["n_hqi_gt"] for p in ("p0", "p1")}
        speed = learning_speed(run)
        status = records.status(run)
    figures = {
        "wall_s": wall_s,
        "train_wall_s": status["train_wall_s"],
        "env_steps": status["env_steps"],
        "p0_n_hqi_gt": evaluations["p0"],
        "p1_n_hqi_gt": evaluations["p1"],
        "steps_to_50": speed["steps_to_50"] if speed else None,
        "curve_last_n_hqi_gt": speed["final_n_hqi_gt"] if speed else None,
    }
    met = {"wall_s": wall_s <= TARGET["wall_s"], "p0_n_hqi_gt": evaluations["p0"] >= TARGET["p0_n_hqi_gt"]}
    code = code_version()  # the checkout make demo ran (the benchmark's own)
    record = run_record(
        __file__, argv, args, ["overrides"], commit=code["commit"], dirty=code["dirty"], machine=machine()
    )
    finish({**record, "figures": figures, "target": TARGET, "met": met}, args.out, "demo.json")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
