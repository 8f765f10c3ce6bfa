"""A run's life ends with its evaluations, report and status: killed at any moment, resume completes it."""

import json
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from conftest import ROOT, TINY
from rus_coach.storage.checkpoint import load_checkpoint
from rus_coach.config import TrainConfig, run_warnings

END_OF_LIFE = (
    "eval_p1.json",
    "eval_scripted_p0.json",
    "eval_scripted_p1.json",
    "eval_random_p0.json",
    "eval_random_p1.json",
    "learning_curve.png",
    "report.md",
    "status.json",
)
"""What a finished run writes after its final checkpoint and its P0 evaluation, in order."""


def _resume(run: Path, tmp_path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "rus_coach.train", f"resume={run}", f"hydra.run.dir={tmp_path / 'resume_call'}"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=600,
    )


def _killed_copy(trained_run: Path, tmp_path: Path, missing: tuple[str, ...]) -> Path:
    """The finished shared run as a kill would have left it: ``missing`` not yet written."""
    run = Path(shutil.copytree(trained_run, tmp_path / "run"))
    for name in missing:
        (run / name).unlink()
    return run


@pytest.mark.parametrize(
    "killed_during, missing",
    [
        ("the unseen phantom's evaluation", END_OF_LIFE),
        ("the reference policies' evaluation", END_OF_LIFE[3:]),
        ("the report", END_OF_LIFE[-2:]),
        ("status.json", END_OF_LIFE[-1:]),
    ],
)
def test_a_run_killed_after_training_is_completed_by_resume_without_training_again(
    trained_run, tmp_path, killed_during, missing
):
    run = _killed_copy(trained_run, tmp_path, missing)
    kept = {name: (run / name).read_bytes() for name in ("metrics.csv", "eval_p0.json", "checkpoint.pt")}
    result = _resume(run, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert all((run / name).is_file() for name in END_OF_LIFE)
    assert {name: (run / name).read_bytes() for name in kept} == kept  # no training, P0's evaluation kept
    status = json.loads((run / "status.json").read_text())
    assert status == json.loads((trained_run / "status.json").read_text()) | {
        "phase_s": status["phase_s"],
        "phase_shares": status["phase_shares"],
    }
    assert json.loads((run / "eval_p1.json").read_text()) == json.loads((trained_run / "eval_p1.json").read_text())


def test_resuming_a_finished_run_is_refused(trained_run, tmp_path):
    result = _resume(trained_run, tmp_path)
    assert result.returncode != 0 and "already finished" in result.stderr


def test_a_kill_during_a_checkpoint_write_leaves_the_previous_checkpoint_to_resume_from(trained_run, tmp_path):
    """A checkpoint is written to checkpoint.pt.tmp and renamed: a kill mid-write leaves a partial .tmp beside
    the last whole checkpoint, which resume reads."""
    run = _killed_copy(trained_run, tmp_path, END_OF_LIFE)
    (run / "checkpoint.pt.tmp").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])
    result = _resume(run, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert json.loads((run / "status.json").read_text())["finished"]


def _start(run: Path, *overrides) -> subprocess.Popen:
    args = [sys.executable, "-m", "rus_coach.train", *TINY, "logger.video=false", *overrides, f"hydra.run.dir={run}"]
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _kill_when(process: subprocess.Popen, ready, timeout: float = 300) -> None:
    deadline = time.time() + timeout
    while not ready() and time.time() < deadline and process.poll() is None:
        time.sleep(0.01)
    process.send_signal(signal.SIGKILL)
    process.wait()


def test_a_run_killed_during_its_evaluation_resumes_to_its_report(tmp_path):
    run = tmp_path / "run"
    process = _start(run, "logger.eval_references=true")
    _kill_when(process, lambda: (run / "eval_p0.json").is_file())
    assert (run / "eval_p0.json").is_file() and not (run / "status.json").exists()
    assert load_checkpoint(run)["finished"]  # trained and checkpointed, not yet evaluated and reported
    result = _resume(run, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    assert all((run / name).is_file() for name in END_OF_LIFE)


def test_a_run_killed_before_its_first_checkpoint_starts_again_from_its_config(tmp_path):
    run = tmp_path / "run"
    process = _start(run, "logger.checkpoint_every=100000", "seed=7")
    _kill_when(process, lambda: (run / "metrics.csv").is_file())
    assert (run / "config.yaml").is_file() and not (run / "checkpoint.pt").exists()
    result = _resume(run, tmp_path)
    assert result.returncode == 0, result.stderr[-2000:]
    status = json.loads((run / "status.json").read_text())
    assert status["env_steps"] == 96 and load_checkpoint(run)["config"]["seed"] == 7


def test_the_run_records_what_it_was_and_logs_to_its_own_file(trained_run):
    status = json.loads((trained_run / "status.json").read_text())
    assert status["coaching"] == "no coaching" and status["coaching_sessions"] == 0 and status["updates"] > 0
    report = (trained_run / "report.md").read_text()
    assert f"{status['updates']} gradient updates, no coaching, 0 coaching sessions" in report
    assert "err_f (N)" in report and "err_p (m)" in report and "err_o (rad)" in report
    assert "| scripted sonographer" in report and "| random actions" in report
    log = (trained_run / "train.log").read_text()
    assert "training" in log and "evaluated scripted on p1" in log and "run finished" in log


def _config(**sections) -> TrainConfig:
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(TrainConfig), sections))


def test_settings_that_cannot_train_or_coach_are_named_before_any_work():
    assert run_warnings(_config(total_steps=2000)) == [
        "total_steps=2000 <= collector.init_random_frames=2000: the whole run is random warm-up, no gradient update"
    ]
    assert any("no coaching session" in w for w in run_warnings(_config(total_steps=4000, coaching={"every": 5000})))
    assert any("collects 4016 env steps" in w for w in run_warnings(_config(total_steps=4008)))
    assert run_warnings(_config(total_steps=4000, coaching={"every": 1000})) == []
