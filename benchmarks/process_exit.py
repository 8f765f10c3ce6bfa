"""How long a command takes to end once its work is done: Python's own teardown against ``freeze_at_exit``.

    python benchmarks/process_exit.py [--rounds 3] [--out benchmarks/results]

Each round trains one tiny run (the tests' ``rus_coach.testing.TINY``: 96 env steps on 4 cells) twice, in turn, with
``python -m rus_coach.train`` as the tests start it: once as shipped (``rus_coach.cli.ending.freeze_at_exit``:
``gc.freeze()`` after the last exit handler), once with that call made a no-op (the interpreter's own teardown).
A tiny launcher notes the time at which the command's ``__main__`` returns; the teardown is the time from there
to the process's end, the run the whole process. One thread each; medians. Writes ``<out>/process_exit.json``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from rus_coach.runtime.provenance import code_version
from rus_coach.testing import TINY

from timing import finish, machine, parse_args, run_record

ROOT = Path(__file__).resolve().parents[1]
TINY_RUN = [*TINY, "logger.video=false"]
"""The tests' tiny run (``rus_coach.testing.TINY``), the run most of the test suite's processes train."""
LAUNCHER = """
import runpy, sys, time
import rus_coach.cli.ending as ending
if sys.argv[1] == "python_teardown":
    ending.freeze_at_exit = lambda: None
stamp, sys.argv = sys.argv[2], ["rus_coach.train", *sys.argv[3:]]
try:
    runpy.run_module("rus_coach.train", run_name="__main__", alter_sys=True)
finally:
    open(stamp, "w").write(repr(time.time()))
"""
"""Runs ``python -m rus_coach.train`` in this process as ``-m`` does, and notes when its ``__main__`` returns."""
ARMS = ("python_teardown", "freeze_at_exit")


def one_run(arm: str, folder: Path) -> dict:
    """Seconds of one tiny run's process in ``arm``: all of it, and from its ``__main__``'s return to its end."""
    stamp = folder / f"{arm}.stamp"
    env = {**os.environ, "OMP_NUM_THREADS": "1", "NUMBA_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    args = [sys.executable, "-c", LAUNCHER, arm, str(stamp), *TINY_RUN, f"hydra.run.dir={folder / arm}"]
    start = time.time()
    subprocess.run(args, cwd=ROOT, check=True, capture_output=True, env=env)
    end = time.time()
    return {"run_s": end - start, "teardown_s": end - float(stamp.read_text())}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=3, help="rounds of one run per arm, in turn")
    args = parse_args(parser, out="the JSON")
    if args.rounds < 1:
        parser.error(f"--rounds must be >= 1, got {args.rounds}")
    runs = {arm: [] for arm in ARMS}
    with tempfile.TemporaryDirectory() as tmp:
        one_run(ARMS[1], Path(tmp) / "warm-up")  # numba's caches written before any timed run
        for k in range(args.rounds):
            for arm in ARMS:
                folder = Path(tmp) / f"round{k}"
                folder.mkdir(exist_ok=True)
                runs[arm].append(one_run(arm, folder))
    medians = {
        arm: {key: statistics.median(r[key] for r in runs[arm]) for key in ("run_s", "teardown_s")} for arm in ARMS
    }
    code = code_version()
    result = run_record(
        __file__,
        None,
        args,
        ["rounds"],
        commit=code["commit"],
        dirty=code.get("dirty"),
        machine=machine(),
        runs=runs,
        median=medians,
        saved_per_process_s=medians["python_teardown"]["run_s"] - medians["freeze_at_exit"]["run_s"],
    )
    finish(result, args.out, "process_exit.json")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
