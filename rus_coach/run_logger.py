"""Training metrics: CSV tables always, Weights & Biases (offline by default), TensorBoard on request.

``metrics.csv`` holds the training curve; ``coaching.csv`` the coaching sessions
(their cost reported separately, as the coaching issue asks); ``config.yaml`` the
run's resolved config.
"""

from __future__ import annotations

import csv
import json
import logging
import os
import warnings
from pathlib import Path

from omegaconf import OmegaConf

from rus_coach.analysis import records
from rus_coach.config import LoggerSection

WALL_CLOCK_COLUMNS = (
    "fps",
    "coach_session_s",
    "coach_rollouts_s",
    "coach_fit_s",
    "coach_caches_s",
    "coach_judge_s",
    "coach_answer_s",
    "effort_answer_s",
)
"""Columns of ``metrics.csv`` and ``coaching.csv`` that measure wall-clock time: they differ between any two runs
of one config (the rest is the same for the same seed on the CPU)."""


def clock_reading(key: str) -> bool:
    """Whether a record's column or key is a wall-clock reading (``WALL_CLOCK_COLUMNS``, any ``*_s`` timing such as
    status.json's ``train_wall_s`` and ``phase_s``, and ``phase_shares``): the values two runs of one config may
    record differently, all else being the same bit for bit on CPU."""
    return key in WALL_CLOCK_COLUMNS or key.endswith("_s") or key == "phase_shares"


LOG_FILE = "train.log"
LOG_FORMAT = "[%(asctime)s][%(name)s][%(levelname)s] - %(message)s"
"""The line format of ``train.log`` (Hydra's own)."""


def log_to_file(run_dir: Path) -> Path:
    """Send the package's log lines to ``run_dir/train.log`` (appended), unless Hydra's handler already writes
    there (the run folder is Hydra's output folder). A run started before in this process stops logging to its
    own file (benchmarks train several runs in one process)."""
    path = (Path(run_dir) / LOG_FILE).resolve()
    package = logging.getLogger("rus_coach")
    package.setLevel(logging.INFO)
    for handler in [h for h in package.handlers if getattr(h, "rus_coach_run_log", False)]:
        package.removeHandler(handler)
        handler.close()
    if not any(
        isinstance(h, logging.FileHandler) and Path(h.baseFilename).resolve() == path
        for h in logging.getLogger().handlers
    ):
        handler = logging.FileHandler(path, mode="a")
        handler.setFormatter(logging.Formatter(LOG_FORMAT))
        handler.rus_coach_run_log = True
        package.addHandler(handler)
    return path


def write_json(path: Path, value) -> Path:
    """Write ``value`` as JSON atomically (temporary file, rename): a kill leaves the file whole or absent."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2))
    tmp.replace(path)
    return path


def _number(text: str) -> int | float:
    """A CSV cell as written: integers stay integers (``512``, not ``512.0``, after a resume)."""
    try:
        return int(text)
    except ValueError:
        return float(text)


def write_config(run_dir: Path, cfg, code: dict | None = None) -> Path:
    """Write ``cfg`` (a ``TrainConfig``) as the run's ``config.yaml``, with ``code``
    (``rus_coach.runtime.provenance``: the commits the run ran under) as a ``code`` block beside the config's
    fields; a resumed run's ``resume`` folder is written relative to the run folder, so that records hold no
    absolute paths."""
    resolved = OmegaConf.structured(cfg)
    if cfg.resume not in (None, "auto"):
        resolved.resume = os.path.relpath(cfg.resume, run_dir)
    path = Path(run_dir) / records.CONFIG
    path.write_text(OmegaConf.to_yaml(resolved) + (OmegaConf.to_yaml({records.CODE: code}) if code else ""))
    return path


class CsvTable:
    """Rows of scalars in a CSV file whose columns may grow; on resume, rows past the checkpoint are dropped."""

    def __init__(self, path: Path, keep: int | None = None) -> None:
        self.path = Path(path)
        self.rows: list[dict] = []
        if keep is not None and self.path.exists():
            with open(self.path, newline="") as f:
                rows = list(csv.DictReader(f))[:keep]
            self.rows = [{k: _number(v) for k, v in row.items() if v not in ("", None)} for row in rows]
            self._write()  # cut back now: the file never holds rows the checkpoint does not

    def append(self, row: dict[str, float]) -> None:
        self.rows.append(dict(row))
        self._write()

    def _write(self) -> None:
        if not self.rows:  # cut back to nothing: as before the first row, no file
            self.path.unlink(missing_ok=True)
            return
        columns = list(dict.fromkeys(k for r in self.rows for k in r))
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(self.rows)
        tmp.replace(self.path)


TABLES = ("metrics", "coaching", "eval_curve")
"""A run's CSV tables, ``<table>.csv``: the training curve, one row per coaching session, one per learning-speed
evaluation."""


class RunLogger:
    """Writes ``metrics.csv``, ``coaching.csv`` and ``eval_curve.csv`` in ``run_dir`` and mirrors rows to wandb /
    TensorBoard.

    Args:
        run_dir: the run's directory.
        config: logger settings.
        run_config: the full run config (recorded by wandb).
        resume_rows: rows per table to keep from before a resume ({"metrics": n, "coaching": m, ...}).
    """

    def __init__(
        self, run_dir: Path, config: LoggerSection, run_config: dict, resume_rows: dict[str, int] | None = None
    ) -> None:
        keep = resume_rows or {}
        resuming = resume_rows is not None
        self.tables = {
            name: CsvTable(Path(run_dir) / f"{name}.csv", keep.get(name, 0) if resuming else None) for name in TABLES
        }
        self._wandb = None
        if config.wandb.mode != "disabled":
            import wandb

            self._wandb = wandb.init(
                project=config.wandb.project,
                mode=config.wandb.mode,
                dir=str(run_dir),
                config=run_config,
                reinit="finish_previous",
                resume="allow",
                id=Path(run_dir).name.replace("/", "_"),
            )
        self._tensorboard = None
        if config.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self._tensorboard = SummaryWriter(str(Path(run_dir) / "tensorboard"))
            except ImportError:
                warnings.warn("logger.tensorboard=true but the tensorboard package is not installed; skipping it")

    @property
    def rows(self) -> list[dict]:
        """The training-curve rows (``metrics.csv``)."""
        return self.tables["metrics"].rows

    def positions(self) -> dict[str, int]:
        """Rows written per table (saved in checkpoints)."""
        return {name: len(table.rows) for name, table in self.tables.items()}

    def log(self, row: dict[str, float], table: str = "metrics") -> None:
        """Record one row in ``table`` (one of ``TABLES``)."""
        self.tables[table].append(row)
        step = int(row.get("env_steps", len(self.tables[table].rows)))
        prefix = "" if table == "metrics" else f"{table}/"
        if self._wandb is not None:
            self._wandb.log({prefix + k: v for k, v in row.items()}, step=step)
        if self._tensorboard is not None:
            for key, value in row.items():
                self._tensorboard.add_scalar(prefix + key, value, step)

    def finish(self) -> None:
        if self._wandb is not None:
            self._wandb.finish()
        if self._tensorboard is not None:
            self._tensorboard.close()
