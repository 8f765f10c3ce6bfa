"""Training metrics: a CSV always, Weights & Biases (offline by default), TensorBoard on request."""

from __future__ import annotations

import csv
import warnings
from pathlib import Path

from rus_coach.config import LoggerSection

METRICS_FILE = "metrics.csv"


class RunLogger:
    """Appends rows of scalar metrics to ``run_dir/metrics.csv`` and mirrors them to wandb / TensorBoard.

    Args:
        run_dir: the run's directory.
        config: logger settings.
        run_config: the full run config (recorded by wandb).
        resume_rows: rows already in the CSV from before a resume (older rows are kept, later ones dropped).
    """

    def __init__(self, run_dir: Path, config: LoggerSection, run_config: dict, resume_rows: int | None = None) -> None:
        self.path = Path(run_dir) / METRICS_FILE
        self.rows = self._read(resume_rows)
        self._wandb = None
        if config.wandb.mode != "disabled":
            import wandb

            self._wandb = wandb.init(project=config.wandb.project, mode=config.wandb.mode, dir=str(run_dir),
                                     config=run_config, reinit="finish_previous", resume="allow",
                                     id=Path(run_dir).name.replace("/", "_"))
        self._tensorboard = None
        if config.tensorboard:
            try:
                from torch.utils.tensorboard import SummaryWriter

                self._tensorboard = SummaryWriter(str(Path(run_dir) / "tensorboard"))
            except ImportError:
                warnings.warn("logger.tensorboard=true but the tensorboard package is not installed; skipping it")

    def _read(self, keep: int | None) -> list[dict]:
        if keep is None or not self.path.exists():
            return []
        with open(self.path, newline="") as f:
            rows = list(csv.DictReader(f))[:keep]
        return [{k: float(v) for k, v in row.items() if v not in ("", None)} for row in rows]

    def log(self, row: dict[str, float]) -> None:
        """Record one row (rewrites the CSV, whose columns may grow over a run)."""
        self.rows.append(dict(row))
        columns = list(dict.fromkeys(k for r in self.rows for k in r))
        tmp = self.path.with_name(self.path.name + ".tmp")
        with open(tmp, "w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=columns)
            writer.writeheader()
            writer.writerows(self.rows)
        tmp.replace(self.path)
        step = int(row.get("env_steps", len(self.rows)))
        if self._wandb is not None:
            self._wandb.log(row, step=step)
        if self._tensorboard is not None:
            for key, value in row.items():
                self._tensorboard.add_scalar(key, value, step)

    def finish(self) -> None:
        if self._wandb is not None:
            self._wandb.finish()
        if self._tensorboard is not None:
            self._tensorboard.close()
