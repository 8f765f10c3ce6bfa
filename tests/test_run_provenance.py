"""Run records name their code (the git commit and a dirty flag in config.yaml), and a run shorter than
logger.log_every still logs its steps."""

import subprocess
from pathlib import Path

import pytest
import torch

from conftest import ROOT, train_tiny
from rus_coach.analysis import records
from rus_coach.checkpoint import load_checkpoint
from rus_coach.provenance import NOT_A_CHECKOUT, code_version
from rus_coach.run import MetricsWindow

SHORT_RUN = ("total_steps=300", "collector.frames_per_batch=12", "logger.log_every=500",
             "logger.checkpoint_every=96", "logger.video=false", "resume=auto")
"""300 env steps logged every 500: the run's one metrics row is its final partial window."""


def _git(directory: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(directory), "-c", "user.name=t", "-c", "user.email=t@example.org",
                           "-c", "commit.gpgsign=false", *args], check=True, capture_output=True, text=True).stdout


def _checkout_code() -> dict:
    """This checkout's commit and dirty flag, as git itself tells them."""
    return {"commit": _git(ROOT, "rev-parse", "HEAD").strip(),
            "dirty": bool(_git(ROOT, "status", "--porcelain", "--untracked-files=no").strip())}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory) -> Path:
    """A finished tiny run of 300 env steps (``SHORT_RUN``)."""
    run = tmp_path_factory.mktemp("short") / "run"
    train_tiny(run, *SHORT_RUN)
    return run


def test_the_code_version_is_the_commit_and_dirty_only_with_changes_to_tracked_files(tmp_path):
    package = tmp_path / "checkout" / "pkg"
    package.mkdir(parents=True)
    (package / "__init__.py").write_text("")
    _git(package.parent, "init", "-q")
    _git(package.parent, "add", "pkg/__init__.py")
    _git(package.parent, "commit", "-q", "-m", "first")
    commit = _git(package.parent, "rev-parse", "HEAD").strip()
    assert code_version(package) == {"commit": commit, "dirty": False}
    (package / "new_file.py").write_text("")  # untracked: a run folder, a build output
    assert code_version(package) == {"commit": commit, "dirty": False}
    (package / "__init__.py").write_text("x = 1\n")
    assert code_version(package) == {"commit": commit, "dirty": True}


def test_a_package_outside_a_checkout_or_untracked_in_one_records_commit_null(tmp_path):
    installed = tmp_path / "site-packages" / "pkg"
    installed.mkdir(parents=True)
    (installed / "__init__.py").write_text("")
    assert code_version(installed) == {"commit": None, "dirty": None, "note": NOT_A_CHECKOUT}
    _git(tmp_path, "init", "-q")  # a venv inside a checkout that does not track it
    assert code_version(installed) == {"commit": None, "dirty": None, "note": NOT_A_CHECKOUT}


def test_a_run_records_the_commit_and_dirty_flag_of_its_checkout(trained_run):
    assert records.code(trained_run) == _checkout_code()
    assert records.config(trained_run)["seed"] == 3 and "code" not in records.config(trained_run)


def test_a_run_shorter_than_log_every_logs_its_steps_as_one_row_with_a_curve(short_run):
    rows = records.metrics(short_run)
    assert len(rows) == 1 and rows[0]["env_steps"] == "300" and int(rows[0]["updates"]) > 0
    assert (short_run / "learning_curve.png").stat().st_size > 1000
    assert "![learning curve](learning_curve.png)" in (short_run / "report.md").read_text()
    window = load_checkpoint(short_run)["metrics_window"]["window"]  # nothing left open after the final row
    assert window["steps"] == 300 and window["rewards"] == []


def test_a_metrics_window_kept_in_a_checkpoint_gives_the_row_it_would_have_given(tmp_path):
    window = MetricsWindow(96, max_reward=11.0, rewards=[0.5, 1.5], hqi=[0.0, 0.25], hqi_gt=[0.5, 0.0],
                           losses=[{"loss_actor": 1.0}, {"loss_actor": 3.0}])
    torch.save(window.state_dict(), tmp_path / "window.pt")
    restored = MetricsWindow.from_state(torch.load(tmp_path / "window.pt", weights_only=True), max_reward=11.0)
    counters = {"env_steps": 192, "updates": 40, "episodes": 2}
    rows = [w.row(counters, [3.0]) for w in (window, restored)]
    assert rows[0].pop("fps") > 0 and rows[1].pop("fps") > 0 and rows[0] == rows[1]
    assert rows[0]["normalized_avg_reward"] == pytest.approx(1.0 / 11.0) and rows[0]["loss_actor"] == 2.0
