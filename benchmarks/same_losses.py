"""Does a refactor change what training computes? Short seeded runs, their logged losses against a record.

    python benchmarks/same_losses.py --record benchmarks/results/same_losses   # write the record (before)
    python benchmarks/same_losses.py --check benchmarks/results/same_losses    # compare with it (after)
    python benchmarks/same_losses.py --compare A B [C ...]  # records side by side: relative differences per row

Each case is a 2,000-step run of ``python -m rus_coach.train`` at seed 0 on one
thread (coached in the paper's form, coached with mixed coach rows, uncoached);
``metrics.csv`` (minus the timing columns) and ``coaching.csv`` (minus the
session's wall time) are the record. ``--check`` prints every column whose
values differ and exits 1 if any does. CPU, one thread: the same seed gives the
same numbers bit for bit. ``--rtol R`` accepts numbers within a relative
difference R (float rounding of a reordered computation) and prints each
column's largest relative difference; ``--override KEY=VALUE`` adds settings to
every case (both sides of a comparison must name the same).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from rus_coach.run_logger import WALL_CLOCK_COLUMNS

ROOT = Path(__file__).resolve().parents[1]

COMMON = (
    "total_steps=2000",
    "collector.init_random_frames=500",
    "seed=0",
    "num_threads=1",
    "logger.video=false",
    "logger.eval_trials=2",
    "logger.log_every=250",
    "logger.wandb.mode=disabled",
)
CASES = {
    "coached_sac_steps": ("+schedule=every_1k",),
    "coached_mixed_rows": ("coaching=mixed_rows", "+schedule=every_1k"),
    "uncoached": (),
}
TIMING = WALL_CLOCK_COLUMNS
"""Wall-clock columns: they differ between any two runs."""


def read_table(path: Path) -> list[dict[str, str]]:
    if not path.is_file():
        return []
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if k not in TIMING} for row in csv.DictReader(f)]


def run_case(name: str, workdir: Path, extra: tuple[str, ...] = ()) -> dict:
    run_dir = workdir / name
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "rus_coach.train", *COMMON, *CASES[name], *extra, f"hydra.run.dir={run_dir}"]
    subprocess.run(command, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    return {
        "overrides": [*COMMON, *CASES[name], *extra],
        "metrics": read_table(run_dir / "metrics.csv"),
        "coaching": read_table(run_dir / "coaching.csv"),
        "eval_p0": json.loads((run_dir / "eval_p0.json").read_text())["mean"],
    }


def relative_difference(old: str | None, new: str | None) -> float:
    """|new - old| / max(|old|, |new|) of two logged numbers (0 for equal text, inf where one is missing or text)."""
    if old == new:
        return 0.0
    try:
        a, b = float(old), float(new)
    except (TypeError, ValueError):
        return float("inf")
    if a != a and b != b:  # both nan
        return 0.0
    return abs(a - b) / max(abs(a), abs(b), 1e-30)


def differences(recorded: dict, measured: dict, rtol: float = 0.0) -> tuple[list[str], dict[str, float]]:
    """The differences beyond ``rtol``, one line each, and each column's largest relative difference."""
    found, largest = [], {}
    for table in ("metrics", "coaching"):
        before, after = recorded[table], measured[table]
        if len(before) != len(after):
            found.append(f"{table}: {len(before)} rows recorded, {len(after)} now")
            continue
        for row, (old, new) in enumerate(zip(before, after)):
            for key in sorted(old.keys() | new.keys()):
                diff = relative_difference(old.get(key), new.get(key))
                largest[f"{table}.{key}"] = max(largest.get(f"{table}.{key}", 0.0), diff)
                if diff > rtol:
                    found.append(f"{table} row {row} {key}: {old.get(key)} -> {new.get(key)}")
    for key in sorted(recorded["eval_p0"].keys() | measured["eval_p0"].keys()):
        diff = relative_difference(str(recorded["eval_p0"].get(key)), str(measured["eval_p0"].get(key)))
        largest[f"eval_p0.{key}"] = diff
        if diff > rtol:
            found.append(f"eval_p0 {key}: {recorded['eval_p0'].get(key)} -> {measured['eval_p0'].get(key)}")
    return found, largest


def loss_columns(row: dict[str, str]) -> list[str]:
    return [key for key in row if key.startswith(("loss_", "coach_step_loss_"))]


def compare(folders: list[Path], cases: list[str]) -> str:
    """A markdown table: per case and logged row, the largest relative difference of the ``loss_*`` columns of
    each record against the first (the rows are the runs' logging windows, in env steps)."""
    lines = [
        "| case | env steps | " + " | ".join(f"{f.name} vs {folders[0].name}" for f in folders[1:]) + " |",
        "|---|---|" + "---|" * (len(folders) - 1),
    ]
    for case in cases:
        records = [json.loads((folder / f"{case}.json").read_text()) for folder in folders]
        for row, first in enumerate(records[0]["metrics"]):
            cells = []
            for other in records[1:]:
                theirs = other["metrics"][row] if row < len(other["metrics"]) else {}
                largest = max(
                    (relative_difference(first.get(k), theirs.get(k)) for k in loss_columns(first)), default=0.0
                )
                cells.append(f"{largest:.1e}")
            lines.append(f"| {case} | {first['env_steps']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", type=Path, help="folder to write one JSON record per case into")
    mode.add_argument("--check", type=Path, help="folder of records to compare new runs with")
    mode.add_argument("--compare", type=Path, nargs="+", help="record folders: the first against each of the others")
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=sorted(CASES))
    parser.add_argument("--rtol", type=float, default=0.0, help="relative difference accepted (default 0: exact)")
    parser.add_argument(
        "--override",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="a training override added to every case (repeatable)",
    )
    args = parser.parse_args(argv)
    if not args.rtol >= 0:
        parser.error(f"--rtol must be >= 0, got {args.rtol}")
    if args.compare:
        missing = [
            f"{folder}/{name}.json"
            for folder in args.compare
            for name in args.cases
            if not (folder / f"{name}.json").is_file()
        ]
        if len(args.compare) < 2 or missing:
            parser.error(f"--compare needs two or more record folders with every case; missing: {', '.join(missing)}")
        print(compare(args.compare, args.cases), end="")
        return 0
    folder = args.record or args.check
    if args.check:
        missing = [name for name in args.cases if not (folder / f"{name}.json").is_file()]
        if missing:
            parser.error(f"--check {folder}: no record for {', '.join(missing)} (write them with --record)")
    failed = False
    with tempfile.TemporaryDirectory() as workdir:
        for name in args.cases:
            measured = run_case(name, Path(workdir), tuple(args.override))
            if args.record:
                folder.mkdir(parents=True, exist_ok=True)
                (folder / f"{name}.json").write_text(json.dumps(measured, indent=1))
                print(f"{name}: recorded {len(measured['metrics'])} metric rows, {len(measured['coaching'])} sessions")
                continue
            found, largest = differences(json.loads((folder / f"{name}.json").read_text()), measured, args.rtol)
            failed |= bool(found)
            print(f"{name}: {'same losses' if not found else f'{len(found)} differences'} (rtol {args.rtol:g})")
            for line in found[:20]:
                print(f"  {line}")
            moved = {key: value for key, value in largest.items() if value > 0}
            for key, value in sorted(moved.items(), key=lambda item: -item[1])[:12]:
                print(f"  largest relative difference {key}: {value:.2e}")
    return 1 if failed else 0


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    sys.exit(main())
