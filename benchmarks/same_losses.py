"""Does a refactor change what training computes? Short seeded runs, their logged losses against a record.

    python benchmarks/same_losses.py --record benchmarks/results/same_losses   # write the record (before)
    python benchmarks/same_losses.py --check benchmarks/results/same_losses    # compare with it (after)

Each case is a 2,000-step run of ``python -m rus_coach.train`` at seed 0 on one
thread (coached in the paper's form, coached with mixed coach rows, uncoached);
``metrics.csv`` (minus the timing columns) and ``coaching.csv`` (minus the
session's wall time) are the record. ``--check`` prints every column whose
values differ and exits 1 if any does. CPU, one thread: the same seed gives the
same numbers bit for bit.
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

COMMON = ("total_steps=2000", "collector.init_random_frames=500", "seed=0", "num_threads=1", "logger.video=false",
          "logger.eval_trials=2", "logger.log_every=250", "logger.wandb.mode=disabled")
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


def run_case(name: str, workdir: Path) -> dict:
    run_dir = workdir / name
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "rus_coach.train", *COMMON, *CASES[name], f"hydra.run.dir={run_dir}"]
    subprocess.run(command, cwd=ROOT, env=env, check=True, stdout=subprocess.DEVNULL)
    return {"overrides": [*COMMON, *CASES[name]], "metrics": read_table(run_dir / "metrics.csv"),
            "coaching": read_table(run_dir / "coaching.csv"),
            "eval_p0": json.loads((run_dir / "eval_p0.json").read_text())["mean"]}


def differences(recorded: dict, measured: dict) -> list[str]:
    found = []
    for table in ("metrics", "coaching"):
        before, after = recorded[table], measured[table]
        if len(before) != len(after):
            found.append(f"{table}: {len(before)} rows recorded, {len(after)} now")
            continue
        for row, (old, new) in enumerate(zip(before, after)):
            for key in sorted(old.keys() | new.keys()):
                if old.get(key) != new.get(key):
                    found.append(f"{table} row {row} {key}: {old.get(key)} -> {new.get(key)}")
    if recorded["eval_p0"] != measured["eval_p0"]:
        found.append(f"eval_p0: {recorded['eval_p0']} -> {measured['eval_p0']}")
    return found


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", type=Path, help="folder to write one JSON record per case into")
    mode.add_argument("--check", type=Path, help="folder of records to compare new runs with")
    parser.add_argument("--cases", nargs="+", choices=sorted(CASES), default=sorted(CASES))
    args = parser.parse_args(argv)
    folder = args.record or args.check
    if args.check:
        missing = [name for name in args.cases if not (folder / f"{name}.json").is_file()]
        if missing:
            parser.error(f"--check {folder}: no record for {', '.join(missing)} (write them with --record)")
    failed = False
    with tempfile.TemporaryDirectory() as workdir:
        for name in args.cases:
            measured = run_case(name, Path(workdir))
            if args.record:
                folder.mkdir(parents=True, exist_ok=True)
                (folder / f"{name}.json").write_text(json.dumps(measured, indent=1))
                print(f"{name}: recorded {len(measured['metrics'])} metric rows, {len(measured['coaching'])} sessions")
                continue
            found = differences(json.loads((folder / f"{name}.json").read_text()), measured)
            failed |= bool(found)
            print(f"{name}: {'same losses' if not found else f'{len(found)} differences'}")
            for line in found[:20]:
                print(f"  {line}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
