"""Which code a run ran, and where: the git commit of the package's checkout, whether its tracked files had changes
not yet committed, and the kind of CPU.

A run records it as the ``code`` block of its ``config.yaml`` (``run_logger.write_config``): ``commit`` (40 hex
digits) and ``dirty`` (staged or unstaged changes to files git tracks anywhere in the checkout; new untracked
files, such as run folders, do not count), and each later resume of the run under ``resumed``. Where the package
is not in a git checkout that tracks it (an installed package), or git cannot read the checkout, ``commit`` and
``dirty`` are null and ``note`` says why. Records hold no absolute paths, so git's own messages are not kept.
Each start and resume also records its ``machine`` (:func:`machine`): the same seed gives the same records bit for
bit only on the same kind of CPU.
"""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
"""The folder of the imported ``rus_coach`` package: its checkout is the code a run runs."""
NOT_A_CHECKOUT = "not a git checkout (an installed package): its commit is unknown"


def _git(directory: Path, *args: str) -> subprocess.CompletedProcess:
    """``git -C directory args``, about that checkout only (no GIT_* variables of the caller) and without taking
    the index lock (``GIT_OPTIONAL_LOCKS=0``: a run never writes into the checkout)."""
    env = {key: value for key, value in os.environ.items() if not key.startswith("GIT_")}
    return subprocess.run(
        ["git", "-C", str(directory), *args],
        check=False,
        capture_output=True,
        text=True,
        timeout=60,
        env=env | {"GIT_OPTIONAL_LOCKS": "0", "LC_ALL": "C"},
    )


def cpu_model() -> str:
    """The CPU's model name as the kernel reports it (/proc/cpuinfo), or platform's processor elsewhere."""
    import platform

    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine() -> dict:
    """Where a run runs, as far as its arithmetic depends on it: the CPU's model and the kernels torch picks for it
    (``torch.backends.cpu.get_cpu_capability``). On another kind of CPU the same seed rounds floats differently from
    the first update on (numba's fastmath imaging and torch's vector kernels), and training drifts apart as it would
    between two seeds: the arms of a paired seed run on one kind."""
    import torch

    return {"cpu": cpu_model(), "torch_kernels": torch.backends.cpu.get_cpu_capability()}


def unknown(note: str) -> dict:
    """The ``code`` entry of code whose commit cannot be told, ``note`` saying why."""
    return {"commit": None, "dirty": None, "note": note}


def code_version(package_dir: Path = PACKAGE_DIR) -> dict:
    """``{"commit": "<40 hex digits>", "dirty": bool}`` of the git checkout holding ``package_dir`` (its
    ``__init__.py`` tracked there), else :func:`unknown` with the reason."""
    package_dir = Path(package_dir).resolve()
    if not any((folder / ".git").exists() for folder in (package_dir, *package_dir.parents)):
        return unknown(NOT_A_CHECKOUT)
    steps = (
        ("ls-files", "--error-unmatch", "--", "__init__.py"),
        ("rev-parse", "--verify", "HEAD"),
        ("status", "--porcelain", "--untracked-files=no"),
    )
    results = []
    for args in steps:
        try:
            result = _git(package_dir, *args)
        except FileNotFoundError:
            return unknown("git is not installed: the checkout's commit is unknown")
        except subprocess.TimeoutExpired:
            return unknown(f"git {args[0]} did not answer within 60 s: the checkout's commit is unknown")
        if result.returncode != 0:
            if args[0] == "ls-files" and "did not match" in result.stderr:  # a venv or site-packages in a checkout
                return unknown(NOT_A_CHECKOUT)
            return unknown(
                f"git {args[0]} failed in the package's checkout (exit {result.returncode}; run "
                f"`git status` there to see why): its commit is unknown"
            )
        results.append(result.stdout)
    return {"commit": results[1].strip(), "dirty": bool(results[2].strip())}


def continued(previous: dict | None, now: dict) -> dict:
    """The ``code`` block of a run resumed under ``now`` whose ``config.yaml`` held ``previous`` (None: a run
    recorded before runs named their commit)."""
    start = dict(previous) if previous else unknown("recorded before runs named their commit")
    return start | {"resumed": [*start.get("resumed", []), now]}


def last_entry(code: dict | None) -> dict:
    """The ``commit``, ``dirty`` and ``machine`` a run was last started or resumed under, from its ``code`` block
    (empty: a run recorded before runs named their commit)."""
    return (code.get("resumed") or [code])[-1] if code else {}
