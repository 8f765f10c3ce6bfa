"""A start of ``python -m rus_coach.train`` writes nothing until its config is accepted.

Hydra makes a job's output folder, opens its log file and writes its ``.hydra/``
copy of the command before the task function runs, so that a refused start would
leave a folder behind (or, with ``resume=auto``, rewrite the run's ``.hydra/``).
``conf/train.yaml`` therefore turns the last two off (``hydra.output_subdir: null``;
``hydra/job_logging=train_log``: Hydra's own logging with the file opened at the first
line) and this module does the rest:

- :class:`RunFolders`, a Hydra callback, notes before Hydra makes anything which part
  of the run folder's path (``hydra.run.dir``, or ``hydra.sweep.dir`` of a sweep)
  already exists, in an environment variable that a sweep's job processes inherit;
- :func:`abandon` removes what Hydra made for a start that is refused (or for
  ``resume=RUN_DIR``, which runs in RUN_DIR): the folders it created, while they are
  empty, never one that was there before, and never a file;
- :func:`write_hydra_record` writes Hydra's three files into ``.hydra/`` once the start
  is accepted (unless the command sets ``hydra.output_subdir`` itself: ``null`` keeps
  them out, another name is written by Hydra as before, ahead of the checks);
- :func:`remove_stale_writes` removes, when a run is resumed, the partial writes a kill
  left in its folder (``checkpoint.pt.tmp``), so that a finished run keeps none.
"""

from __future__ import annotations

import json
import logging
import os
import time
from pathlib import Path

from hydra.experimental.callback import Callback
from omegaconf import OmegaConf

log = logging.getLogger(__name__)
ENV = "RUS_COACH_START"
"""The environment variable :class:`RunFolders` writes: the folder Hydra will make, its deepest part that exists
already, and when the start began."""
OUTPUT_SUBDIR = ".hydra"
"""Where :func:`write_hydra_record` writes Hydra's files (Hydra's own default name)."""


def existing_part(path: Path) -> Path:
    """The deepest of ``path`` and its parents that exists."""
    while not path.exists() and path != path.parent:
        path = path.parent
    return path


class RunFolders(Callback):
    """Notes, before Hydra makes a run's (or a sweep's) folder, what of its path exists (``conf/train.yaml``'s
    ``hydra.callbacks``)."""

    def _remember(self, folder: str) -> None:
        path = Path(os.path.abspath(folder))
        os.environ[ENV] = json.dumps({"dir": str(path), "existing": str(existing_part(path)), "time": time.time()})

    def on_run_start(self, config, **kwargs) -> None:
        self._remember(config.hydra.run.dir)

    def on_multirun_start(self, config, **kwargs) -> None:
        self._remember(config.hydra.sweep.dir)


def _detach_logs(folder: Path) -> None:
    """Close the root logger's file handlers that write into ``folder`` (Hydra's job log, not yet opened)."""
    root = logging.getLogger()
    for handler in list(root.handlers):
        if isinstance(handler, logging.FileHandler) and Path(os.path.abspath(handler.baseFilename)).is_relative_to(
            folder
        ):
            root.removeHandler(handler)
            handler.close()


def _made_by_this_start(folder: Path) -> Path | None:
    """The folder above which nothing was made by this start (the part of the path that existed before Hydra
    made ``folder``), or None where that is not known (no note, or a note about another folder)."""
    try:
        note = json.loads(os.environ[ENV])
        noted, existing, started = Path(note["dir"]), Path(note["existing"]), float(note["time"])
    except (KeyError, ValueError, TypeError):
        return None
    if not folder.is_relative_to(noted) or folder == existing or not folder.is_relative_to(existing):
        return None  # another start's note, or the folder was there already
    if folder != noted and noted == existing:
        # a sweep into a folder that exists: its job folder is this start's if it changed after the start began
        if folder.stat().st_ctime < started:
            return None
    return existing


SWEEP_RECORD = "multirun.yaml"
"""What Hydra writes into a sweep's folder before its first job starts."""
SEQUENTIAL_LAUNCHER = "hydra._internal.core_plugins.basic_launcher.BasicLauncher"
"""Hydra's default launcher: one job after the other in this process (a refused job ends the sweep)."""


def abandon(folder: Path, hydra_cfg=None) -> list[Path]:
    """Undo what Hydra made for this start in ``folder`` (its output folder): its log handler is closed and each
    empty folder this start created, from ``folder`` up, is removed: nothing that existed before the start, and no
    folder that holds anything. In a sweep into a folder that exists, a job's folder counts as this start's when
    it changed after the sweep began. ``hydra_cfg``: the job's Hydra config; where it names Hydra's sequential
    launcher, a sweep folder this start made and that holds only Hydra's ``multirun.yaml`` is removed too (its
    first job is refused: the sweep ends there). Returns the folders removed."""
    folder = Path(os.path.abspath(folder))
    _detach_logs(folder)
    boundary = _made_by_this_start(folder)
    removed: list[Path] = []
    if boundary is None:
        return removed
    sweep = Path(json.loads(os.environ[ENV])["dir"])
    sequential = hydra_cfg is not None and OmegaConf.select(hydra_cfg, "launcher._target_") == SEQUENTIAL_LAUNCHER
    path = folder
    while path != boundary and path.is_relative_to(boundary) and path.is_dir():
        left = [entry.name for entry in path.iterdir()]
        if path == sweep != folder and sequential and left == [SWEEP_RECORD]:
            (path / SWEEP_RECORD).unlink()
        elif left:
            break
        path.rmdir()
        removed.append(path)
        path = path.parent
    return removed


def output_subdir_set(hydra_cfg) -> bool:
    """Whether the command line sets ``hydra.output_subdir`` itself."""
    return any(str(item).lstrip("+~").split("=")[0] == "hydra.output_subdir" for item in hydra_cfg.overrides.hydra)


def write_hydra_record(task_cfg, hydra_cfg, folder: Path) -> Path | None:
    """Hydra's copy of the command in ``folder/.hydra/``: ``config.yaml`` (the composed config), ``hydra.yaml``
    and ``overrides.yaml``, as Hydra writes them; nothing where the command sets ``hydra.output_subdir``."""
    if output_subdir_set(hydra_cfg):
        return None
    out = Path(folder) / OUTPUT_SUBDIR
    out.mkdir(parents=True, exist_ok=True)
    for name, node in (
        ("config.yaml", task_cfg),
        ("hydra.yaml", OmegaConf.create({"hydra": hydra_cfg})),
        ("overrides.yaml", hydra_cfg.overrides.task),
    ):
        (out / name).write_text(OmegaConf.to_yaml(node), encoding="utf-8")
    return out


STALE = "*.tmp"
"""A record being written (``checkpoint.pt.tmp``, ``status.json.tmp``, ...; written whole, then renamed): one found
when a run is resumed was left by a kill mid-write."""


def remove_stale_writes(run_dir: Path) -> list[str]:
    """Remove the partial writes (:data:`STALE`) a killed run left in its folder; each is said in the log.
    Returns their names."""
    removed = []
    for path in sorted(Path(run_dir).glob(STALE)):
        if path.is_file():
            path.unlink()
            removed.append(path.name)
            log.info("removed %s, left by a kill while it was being written", path.name)
    return removed
