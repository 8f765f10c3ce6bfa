"""The one reader of a training-run folder (what ``python -m rus_coach.train`` and ``rus_coach.evaluate`` write).

A run folder holds ``config.yaml`` (the resolved config), ``metrics.csv`` (one row per logging window),
``coaching.csv`` (one row per coaching session, coached runs), ``status.json`` (written when the run has
finished, evaluated and reported) and evaluations ``eval_<phantom>.json`` (the paper's protocol at the end of
training) and ``eval_[<policy>_]<phantom>[_<n>trials][_seed<e>].json`` (later ones: ``rus_coach.evaluate
trials=50 out=...``, the approximate expert's ``eval_expert_p0.json``). Records hold no absolute paths.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

CONFIG = "config.yaml"
"""The resolved config of the run, written by ``rus_coach.train`` at its start (``run_logger.write_config``)."""


def _file(run: Path, name: str, what: str) -> Path:
    path = Path(run) / name
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: {what}")
    return path


def _csv(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def metrics(run: Path) -> list[dict[str, str]]:
    """The rows of ``metrics.csv`` (values as written; an empty string where a column has no value yet)."""
    return _csv(_file(run, "metrics.csv", "not a training-run folder"))


def coaching(run: Path) -> list[dict[str, str]]:
    """The rows of ``coaching.csv``, one per coaching session; empty for an uncoached run."""
    path = Path(run) / "coaching.csv"
    return _csv(path) if path.is_file() else []


def column(rows: list[dict[str, str]], name: str) -> tuple[np.ndarray, np.ndarray]:
    """(env steps, values) of the rows where column ``name`` has a value."""
    if rows and name not in rows[0]:
        raise ValueError(f"no column {name!r} in the rows; columns: {list(rows[0])}")
    kept = [r for r in rows if r.get(name, "") != ""]
    return (np.array([int(r["env_steps"]) for r in kept], dtype=int),
            np.array([float(r[name]) for r in kept], dtype=float))


def curve(run: Path, name: str = "normalized_avg_reward") -> tuple[np.ndarray, np.ndarray]:
    """(env steps, values) of one ``metrics.csv`` column of a run."""
    rows = metrics(run)
    if not rows:
        raise ValueError(f"{Path(run) / 'metrics.csv'} has no rows")
    return column(rows, name)


def status(run: Path) -> dict:
    """``status.json``: the finished run's counters and wall times."""
    return json.loads(_file(run, "status.json", "the run has not finished").read_text())


def evaluation_path(run: Path, phantom: str, *, trials: int | None = None, eval_seed: int | None = None,
                    policy: str | None = None) -> Path:
    """Where an evaluation of the run lies: ``eval_p0.json`` (the run's own), ``eval_p0_50trials.json``,
    ``eval_p0_50trials_seed4242.json``, ``eval_expert_p0.json`` ..."""
    name = "eval_" + (f"{policy}_" if policy else "") + phantom
    name += f"_{trials}trials" if trials is not None else ""
    name += f"_seed{eval_seed}" if eval_seed is not None else ""
    return Path(run) / f"{name}.json"


def evaluation(run: Path, phantom: str, **which) -> dict:
    """One evaluation JSON (``phantom``, ``trials_n``, ``trials`` per-trial lists, ``mean``, ``std``, ...);
    ``which``: :func:`evaluation_path`'s ``trials``, ``eval_seed`` and ``policy``."""
    path = evaluation_path(run, phantom, **which)
    return json.loads(_file(path.parent, path.name, "the run has not been evaluated so").read_text())


def trials(run: Path, phantom: str, key: str, **which) -> np.ndarray:
    """One per-trial column (``n_hqi_gt``, ``first_hqi_step_gt``, ``err_p`` ...) of an evaluation."""
    return np.asarray(evaluation(run, phantom, **which)["trials"][key], dtype=float)


def config(run: Path) -> dict:
    """The run's resolved config as a plain dict (from ``config.yaml``)."""
    from omegaconf import OmegaConf

    return OmegaConf.to_container(OmegaConf.load(_file(run, CONFIG, "the run keeps no resolved config")))
