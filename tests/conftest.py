"""Shared fixtures: tiny training runs trained once per test session and read by several tests.

Each run is ``python -m rus_coach.train`` in a subprocess, as a user starts it,
at the tiny settings ``TINY``. Tests that read a shared run must not write into
its folder (they write next to it, in their own ``tmp_path``). Under
pytest-xdist every test that reads a shared run goes to the same worker
(``xdist_group``), so each run is trained once.

Every process of the suite uses one torch and numba thread (``OMP_NUM_THREADS``,
``NUMBA_NUM_THREADS``): ``make test`` runs two workers on a 2-core machine, and
more busy threads than cores slow everything down many times over.
"""

import os

for _variable in ("OMP_NUM_THREADS", "NUMBA_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_variable, "1")

import rus_coach.runtime.rendering  # noqa: E402,F401  (before any test module imports mujoco: the GL backend is read once)

import subprocess  # noqa: E402
import sys  # noqa: E402
from pathlib import Path  # noqa: E402

import pytest  # noqa: E402

from rus_coach.testing import TINY, TINY_SIZES  # noqa: E402,F401  (after the thread settings: it imports torch)

ROOT = Path(__file__).resolve().parents[1]
COACHED = [
    "+schedule=every_10k",
    "coaching.every=48",
    "coaching.expert.fit_steps=10",
    "coaching.coach.max_corrections=3",
    "coaching.expert.eval_trials=2",
]
"""A coaching session every 48 env steps (two in a tiny run), short expert fits, sessions and judging of pi_hat."""
UNCOACHED_RUN = ("logger.video=false", "seed=3", "resume=auto", "logger.eval_references=true", "logger.eval_every=2500")
"""Overrides of the shared uncoached run (``trained_run``): learning-speed evaluations at 0 and 96."""
COACHED_RUN = (*COACHED, "logger.video=false", "seed=5", "optim.fused_adam=false", "logger.eval_every=32")
"""Overrides of the shared coached run (``coached_run``): learning-speed evaluations at 0, 32, 64 and 96."""
SHARED_RUNS = {"trained_run", "coached_run"}


def tiny_command(run_dir, *overrides) -> list[str]:
    """The command line of ``python -m rus_coach.train`` at the tiny settings (plus ``overrides``) into ``run_dir``."""
    return [sys.executable, "-m", "rus_coach.train", *TINY, *overrides, f"hydra.run.dir={run_dir}"]


def train_tiny(run_dir, *overrides, check=True, **kwargs) -> subprocess.CompletedProcess:
    """``python -m rus_coach.train`` at the tiny settings (plus ``overrides``) into ``run_dir``."""
    args = tiny_command(run_dir, *overrides)
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600, check=check, **kwargs)


def start_human_run(run_dir, timeout_s: float) -> subprocess.Popen:
    """A tiny coached run with ``coach=human`` (``timeout_s`` for each answer) into ``run_dir``, started in the
    background, its output read as text: it prints the console's URL when a session waits (``console_url``)."""
    args = tiny_command(run_dir, *COACHED, "coach=human", f"coaching.coach.timeout_s={timeout_s}", "logger.video=false")
    return subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def console_url(process: subprocess.Popen) -> str:
    """The coaching console's URL, as the run ``process`` (``start_human_run``) prints it when a session waits."""
    for line in process.stdout:
        if "open http://" in line:
            return line.split("open ", 1)[1].strip()
    raise AssertionError(f"the run printed no console URL: {process.stderr.read()}")


@pytest.fixture(scope="session")
def trained_run(tmp_path_factory) -> Path:
    """A finished tiny uncoached run (``UNCOACHED_RUN``): checkpoint, metrics, evaluations, report."""
    run = tmp_path_factory.mktemp("shared") / "uncoached"
    train_tiny(run, *UNCOACHED_RUN)
    return run


@pytest.fixture(scope="session")
def coached_run(tmp_path_factory) -> Path:
    """A finished tiny coached run (``COACHED_RUN``): two sessions, the coach buffer in its checkpoint."""
    run = tmp_path_factory.mktemp("shared") / "coached"
    train_tiny(run, *COACHED_RUN)
    return run


def pytest_collection_modifyitems(config, items):
    """Under pytest-xdist, the tests that read a shared run share one worker, so it is trained once; so do those
    that read test_recipes.py's multirun of the recipes (``recipe_runs``)."""
    for item in items:
        fixtures = set(getattr(item, "fixturenames", ()))
        if SHARED_RUNS & fixtures and "recipe_runs" in fixtures:  # one group each: it would train one of them twice
            raise pytest.UsageError(f"{item.nodeid} reads a shared run and recipe_runs: read one of them")
        if SHARED_RUNS & fixtures:
            item.add_marker(pytest.mark.xdist_group("shared_runs"))
        elif "recipe_runs" in fixtures:
            item.add_marker(pytest.mark.xdist_group("recipe_runs"))
