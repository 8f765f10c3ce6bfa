"""Run records name their code: the git commit and a dirty flag in config.yaml."""

import subprocess
from pathlib import Path

from conftest import ROOT
from rus_coach.analysis import records
from rus_coach.provenance import NOT_A_CHECKOUT, code_version


def _git(directory: Path, *args: str) -> str:
    return subprocess.run(["git", "-C", str(directory), "-c", "user.name=t", "-c", "user.email=t@example.org",
                           "-c", "commit.gpgsign=false", *args], check=True, capture_output=True, text=True).stdout


def _checkout_code() -> dict:
    """This checkout's commit and dirty flag, as git itself tells them."""
    return {"commit": _git(ROOT, "rev-parse", "HEAD").strip(),
            "dirty": bool(_git(ROOT, "status", "--porcelain", "--untracked-files=no").strip())}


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

