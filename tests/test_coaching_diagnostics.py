"""experiments/coaching_diagnostics.py on a tiny coached run, as a user would call it."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "experiments" / "coaching_diagnostics.py"


def test_diagnostics_group_the_buffers_by_rating_and_match_the_stored_counts(coached_run, tmp_path):
    run = Path(shutil.copytree(coached_run, tmp_path / "run"))  # the script writes into the run folder
    result = subprocess.run(
        [sys.executable, str(SCRIPT), str(run), "--rows-per-rating", "50"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr
    report = json.loads((run / "coaching_diagnostics.json").read_text())
    assert report["env_steps"] == 96 and 0 < report["alpha"]
    replay = report["replay"]
    assert sum(row["in_buffer"] for row in replay) == 96
    assert all(row["rows"] == min(row["in_buffer"], 50) for row in replay)
    for row in replay + report["coach_buffer"]:
        assert 0.0 <= row["r_c"] <= 1.0 and row["td_abs"] >= 0 and 0.0 <= row["terminal"] <= 1.0
    assert report["weights"]["w_u"] == 1.0 and not (run / "diagnostics_scratch").exists()
    assert "replay (by the next image's ground-truth rating)" in result.stdout


def test_diagnostics_refuse_a_directory_without_a_checkpoint(tmp_path):
    result = subprocess.run(
        [sys.executable, str(SCRIPT), str(tmp_path)], cwd=ROOT, capture_output=True, text=True, timeout=120
    )
    assert result.returncode == 2 and "no checkpoint.pt" in result.stderr
