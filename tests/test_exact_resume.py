"""A resumed run is the run it replaces: killed anywhere, resumed, its records are the uninterrupted run's.

The shared coached run (``coached_run``) is trained without a break. Here the same run is killed at one point
after another (``tests/kill_points.py``: the process ends as a kill would end it), each time resumed with
``resume=DIR``, and finished; then every record it wrote is compared with the uninterrupted run's. Only clock
readings (``fps``, the ``*_s`` timings, wall times and phase shares) may differ.
"""

import csv
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import COACHED_RUN, ROOT, TINY

KILLER = Path(__file__).with_name("kill_points.py")
KILLED = 86  # kill_points.KILLED
CHAIN = [  # the points, in the run's own order; TINY: checkpoints at 32, 64, 96, sessions at 48 and 96
    ("after the session at step 48 wrote its corrections, before the checkpoint at 64", "rus_coach.run:Run.store@7"),
    (
        "mid-collection, in the collector's rollout after step 40",
        "rus_coach.envs.ultrasound_env:UltrasoundScanEnv._step@5",
    ),
    ("mid-session, before the expert's refit", "rus_coach.coaching.program:fit_expert_policy@1"),
    ("mid-checkpoint, the new checkpoint written but not yet in place", "torch:save@1+"),
    ("mid-evaluation, P0 evaluated, P1 not", "rus_coach.train:evaluation@2"),
    ("before status.json, the report written", "rus_coach.report:write_report@1+"),
]
CLOCK_KEYS = {"fps", "train_wall_s", "coaching_wall_s", "phase_s", "phase_shares"}
"""Clock readings: the only values a resumed run may record differently."""


def _clock(key: str) -> bool:
    return key in CLOCK_KEYS or key.endswith("_s")


def _table(path: Path) -> list[dict]:
    with open(path, newline="") as f:
        return [{k: v for k, v in row.items() if not _clock(k)} for row in csv.DictReader(f)]


def _json(path: Path):
    def strip(value):
        if isinstance(value, dict):
            return {k: strip(v) for k, v in value.items() if not _clock(k)}
        if isinstance(value, list):
            return [strip(v) for v in value]
        return "nan" if isinstance(value, float) and math.isnan(value) else value

    return strip(json.loads(path.read_text()))


def _records(run: Path) -> dict:
    """Every record of a finished run, its clock readings left out."""
    records = {name: _table(run / name) for name in ("metrics.csv", "coaching.csv")}
    records["corrections.jsonl"] = [_json_line(line) for line in (run / "corrections.jsonl").read_text().splitlines()]
    for path in sorted(run.glob("eval_*.json")) + [run / "status.json"]:
        records[path.name] = _json(path)
    return records


def _json_line(line: str):
    return {k: v for k, v in json.loads(line).items() if not _clock(k)}


def test_a_coached_run_killed_at_every_point_resumes_to_the_uninterrupted_runs_records(coached_run, tmp_path):
    run = tmp_path / "killed"
    first = [*TINY, *COACHED_RUN, f"hydra.run.dir={run}"]
    for number, (point, spec) in enumerate(CHAIN):
        args = first if number == 0 else [f"resume={run}", f"hydra.run.dir={tmp_path / 'call'}"]
        result = subprocess.run(
            [sys.executable, str(KILLER), spec, *args], cwd=ROOT, capture_output=True, text=True, timeout=600
        )
        assert result.returncode == KILLED, f"{point}: {result.stderr[-3000:]}"
    result = subprocess.run(
        [sys.executable, "-m", "rus_coach.train", f"resume={run}", f"hydra.run.dir={tmp_path / 'call'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    expected, got = _records(coached_run), _records(run)
    assert got.keys() == expected.keys()
    for name in expected:
        assert got[name] == expected[name], name
    assert not list(run.glob("*.tmp"))
