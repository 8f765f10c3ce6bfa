"""Training checkpoints: everything needed to continue a run, written atomically.

A checkpoint holds the config, the actor, the SAC loss module's state (actor,
critics, target critics, temperature), the optimisers, the replay buffer, the random
states (torch, and the env's NumPy generator), the counters and the logger's
position. It is written to a temporary file and renamed, so a crash never
leaves a broken ``checkpoint.pt``; it is read with ``weights_only=True``, so
opening one never runs code from it. This module is file I/O only: the config a
checkpoint was trained with is ``rus_coach.config.saved_config``, its policy
``rus_coach.evaluate.load_policy``.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

CHECKPOINT_NAME = "checkpoint.pt"


def save_checkpoint(run_dir: Path, payload: dict) -> Path:
    """Write ``payload`` to ``run_dir/checkpoint.pt`` atomically (temporary file, fsync, rename)."""
    path = Path(run_dir) / CHECKPOINT_NAME
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        torch.save(payload, f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def load_checkpoint(path: Path) -> dict:
    """Read a checkpoint (a file, or a run directory holding ``checkpoint.pt``) without executing code."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}")
    payload = torch.load(path, map_location="cpu", weights_only=True)
    if not isinstance(payload, dict) or not {"config", "actor", "loss"} <= set(payload):
        raise ValueError(f"{path} is not a rus_coach training checkpoint")
    return payload


def buffer_contents(buffer) -> dict:
    """The filled part of a replay buffer as a dict of tensors (a preallocated storage would be ~0.5 GB).

    Copied: a slice of the storage is a view, and ``torch.save`` of a view writes the whole
    underlying preallocated storage.
    """
    return buffer[: len(buffer)].clone().to_dict() if len(buffer) else {}


def restore_buffer(buffer, contents: dict) -> None:
    """Refill a replay buffer from :func:`buffer_contents`."""
    if contents:
        from tensordict import TensorDict

        first = next(iter(contents.values()))
        while isinstance(first, dict):
            first = next(iter(first.values()))
        buffer.extend(TensorDict.from_dict(contents, batch_size=[len(first)]))


def run_finished(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a complete training run (trained, evaluated, reported: ``status.json``)."""
    import json

    status = Path(run_dir) / "status.json"
    return status.is_file() and bool(json.loads(status.read_text()).get("finished"))
