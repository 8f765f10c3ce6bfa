"""Run records name their code (the git commit and a dirty flag in config.yaml), a resume under another commit
stops unless asked to go on, and a run shorter than logger.log_every still logs its steps."""

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

from conftest import ROOT, TINY, train_tiny
from rus_coach.analysis import records
from rus_coach.storage.checkpoint import load_checkpoint
from rus_coach.runtime.provenance import NOT_A_CHECKOUT, code_version, cpu_model
from rus_coach.run import MetricsWindow
from rus_coach.train import refuse_other_commit

OTHER_COMMIT = "0123456789abcdef" * 2 + "01234567"
"""A commit no run of the suite is trained under."""
SHORT_RUN = (
    "total_steps=300",
    "collector.frames_per_batch=12",
    "logger.log_every=500",
    "logger.checkpoint_every=96",
    "logger.video=false",
    "resume=auto",
)
"""300 env steps logged every 500: the run's one metrics row is its final partial window."""


def _git(directory: Path, *args: str) -> str:
    return subprocess.run(
        [
            "git",
            "-C",
            str(directory),
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@example.org",
            "-c",
            "commit.gpgsign=false",
            *args,
        ],
        check=True,
        capture_output=True,
        text=True,
    ).stdout


def _checkout_code() -> dict:
    """This checkout's commit and dirty flag, as git itself tells them, and this machine."""
    return {
        "commit": _git(ROOT, "rev-parse", "HEAD").strip(),
        "dirty": bool(_git(ROOT, "status", "--porcelain", "--untracked-files=no").strip()),
        "machine": {"cpu": cpu_model(), "torch_kernels": torch.backends.cpu.get_cpu_capability()},
    }


def _files(run: Path) -> dict[str, bytes]:
    return {str(path.relative_to(run)): path.read_bytes() for path in sorted(run.rglob("*")) if path.is_file()}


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


def test_resume_under_another_commit_is_refused_and_changes_nothing_unless_allowed(short_run, tmp_path):
    run = Path(shutil.copytree(short_run, tmp_path / "run"))  # killed before its report
    for name in ("status.json", "report.md"):
        (run / name).unlink()
    now = _checkout_code()
    config = run / records.CONFIG
    saved = yaml.safe_load(config.read_text())
    saved["code"] |= {"commit": OTHER_COMMIT, "machine": {**now["machine"], "cpu": "Another CPU"}}  # trained elsewhere
    config.write_text(yaml.safe_dump(saved, sort_keys=False))
    before = _files(run)
    auto = [
        sys.executable,
        "-m",
        "rus_coach.train",
        *TINY,
        *SHORT_RUN,
        f"hydra.run.dir={run}",
        "hydra.output_subdir=null",
    ]  # Hydra's own copy of the command, rewritten by any start, left out
    for command, how in (
        (auto, "resume=auto: "),
        (
            [sys.executable, "-m", "rus_coach.train", f"resume={run}", f"hydra.run.dir={tmp_path / 'resume_call'}"],
            "resume: ",
        ),
    ):
        refused = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
        assert refused.returncode != 0 and f"invalid training config: {how}" in refused.stderr
        assert (
            f"was last trained under commit {OTHER_COMMIT}, this checkout is at commit {now['commit']}; "
            "continue it under this commit with resume_other_commit=true"
        ) in refused.stderr
        assert _files(run) == before
    allowed = subprocess.run([*auto, "resume_other_commit=true"], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert allowed.returncode == 0, allowed.stderr[-2000:]
    assert json.loads((run / "status.json").read_text())["finished"]
    elsewhere = {**now["machine"], "cpu": "Another CPU"}
    assert records.code(run) == {"commit": OTHER_COMMIT, "dirty": now["dirty"], "machine": elsewhere, "resumed": [now]}
    assert (run / "metrics.csv").read_bytes() == before["metrics.csv"]  # its final row kept, not logged again
    log = (run / "train.log").read_text()
    assert f"resuming a run last trained under commit {OTHER_COMMIT}" in log
    assert f"resuming a run last trained on {elsewhere} on {now['machine']}: float rounding differs" in log


def test_a_run_whose_commit_is_unknown_or_the_same_is_not_refused(tmp_path):
    now = code_version()["commit"]
    for code in (
        "",
        "code:\n  commit: null\n  dirty: null\n",
        f"code:\n  commit: {now}\n  dirty: true\n",
        f"code:\n  commit: {OTHER_COMMIT}\n  dirty: false\n  resumed:\n  - commit: {now}\n    dirty: false\n",
    ):
        (tmp_path / records.CONFIG).write_text("seed: 0\n" + code)
        refuse_other_commit(tmp_path, "resume=auto")  # older runs, installed packages, this very commit
    (tmp_path / records.CONFIG).write_text(f"seed: 0\ncode:\n  commit: {OTHER_COMMIT}\n  dirty: false\n")
    with pytest.raises(ValueError, match=f"last trained under commit {OTHER_COMMIT}.*resume_other_commit=true"):
        refuse_other_commit(tmp_path, "resume=auto")


def test_a_metrics_window_kept_in_a_checkpoint_gives_the_row_it_would_have_given(tmp_path):
    window = MetricsWindow(
        96,
        max_reward=11.0,
        rewards=[0.5, 1.5],
        hqi=[0.0, 0.25],
        hqi_gt=[0.5, 0.0],
        losses=[{"loss_actor": 1.0}, {"loss_actor": 3.0}],
    )
    torch.save(window.state_dict(), tmp_path / "window.pt")
    restored = MetricsWindow.from_state(torch.load(tmp_path / "window.pt", weights_only=True), max_reward=11.0)
    counters = {"env_steps": 192, "updates": 40, "episodes": 2}
    rows = [w.row(counters, [3.0]) for w in (window, restored)]
    assert rows[0].pop("fps") > 0 and rows[1].pop("fps") > 0 and rows[0] == rows[1]
    assert rows[0]["normalized_avg_reward"] == pytest.approx(1.0 / 11.0) and rows[0]["loss_actor"] == 2.0
