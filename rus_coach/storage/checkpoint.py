"""Training checkpoints: everything needed to continue a run, written atomically.

A checkpoint holds the config, the actor, the SAC loss module's state (actor,
critics, target critics, temperature), the optimisers, the replay buffer, the random
states (torch, and the env's NumPy generator), the counters and the logger's
position. It is written to a temporary file and renamed, so a crash never
leaves a broken ``checkpoint.pt``; it is read with ``weights_only=True``, so
opening one never runs code from it. A corrupt or foreign file (a checkpoint here, a
quality dataset or network elsewhere: :func:`read_torch_file`) raises
:class:`CheckpointError`, one line naming the file and the reason. This module is file I/O only: the config a
checkpoint was trained with is ``rus_coach.config.saved_config``, its policy
``rus_coach.evaluate.load_policy``.
"""

from __future__ import annotations

import os
import pickle
import re
import warnings
from collections.abc import Mapping
from pathlib import Path

import torch

CHECKPOINT_NAME = "checkpoint.pt"
CHECKPOINT_KEYS = ("config", "actor", "loss")
"""What every training checkpoint holds, whatever else it does."""


class CheckpointError(ValueError):
    """A file that is not what rus_coach wrote there (a checkpoint, a dataset): one line naming it and why."""


_PYTHON_OBJECT = (  # torch's weights-only unpickler refusing a Python object; the group names it
    re.compile(r"Unsupported global: GLOBAL (\S+) was not an allowed global"),
    re.compile(r"unsupported GLOBAL (\S+) whose module \S+ is blocked"),  # os, sys, posix, nt
    re.compile(r"reduce for unrecognized function (.+?)(?: which belongs to |$)", re.MULTILINE),
    re.compile(r"Can only (?:create new object|build) .* but got <class '([^']+)'>"),
)


def _unreadable(path: Path, error: Exception) -> str:
    """Why ``torch.load(path, weights_only=True)`` failed, in a few words (never its advice to lower
    ``weights_only``: that would run code from the file)."""
    with open(path, "rb") as f:
        head = f.read(4)
    if not head:
        return "empty file"
    if isinstance(error, pickle.UnpicklingError):
        for pattern in _PYTHON_OBJECT:
            match = pattern.search(str(error))
            if match:
                return f"it holds the Python object {match.group(1)}; only tensors and plain containers are ever loaded"
    if head == b"PK\x03\x04":  # the zip archive of torch.save
        return "truncated or corrupt torch file"
    return "not a torch file"


def read_torch_file(path: Path, what: str, keys) -> dict:
    """The dict saved at ``path`` by ``torch.save``, read with ``weights_only=True`` (never runs code from it).

    Raises :class:`CheckpointError` "<path>: not a <what> (<reason>)" on a file that cannot be read, is not a
    dict, or lacks any of ``keys``."""
    try:
        with warnings.catch_warnings():  # a foreign pickle's protocol warning is not the message
            warnings.filterwarnings("ignore", message="Detected pickle protocol")
            payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:
        raise CheckpointError(f"{path}: not a {what} ({_unreadable(path, error)})") from None
    if not isinstance(payload, dict):
        raise CheckpointError(f"{path}: not a {what} (it holds a {type(payload).__name__}, not a dict)")
    missing = [key for key in keys if key not in payload]
    if missing:
        held = sorted(map(str, payload))
        raise CheckpointError(
            f"{path}: not a {what} (missing keys {missing}; it holds {held[:8]}{' ...' if len(held) > 8 else ''})"
        )
    return payload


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
    """Read a checkpoint (a file, or a run directory holding ``checkpoint.pt``) without executing code.

    A missing file raises ``FileNotFoundError``; a corrupt or foreign one :class:`CheckpointError`."""
    path = Path(path)
    if path.is_dir():
        path = path / CHECKPOINT_NAME
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {str(path)!r}")
    return read_torch_file(path, "rus_coach checkpoint", CHECKPOINT_KEYS)


def load_weights(module: torch.nn.Module, state, what: str, path) -> None:
    """``module.load_state_dict(state)`` (strict), for the part ``what`` (``actor``, ``loss`` ...) of the file at
    ``path``; weights that do not fit the module its config builds raise :class:`CheckpointError`, one line:
    "<path>: <what> does not fit the network its config builds (<key> has shape [32, 256] in the file, the
    config builds [64, 256]; 5 more tensors differ)", naming the first wrong tensor, missing or unexpected key."""
    if not isinstance(state, Mapping):
        raise CheckpointError(f"{path}: {what} is not a dict of weights (it holds a {type(state).__name__})")
    try:
        module.load_state_dict(state)
    except RuntimeError as error:
        raise CheckpointError(
            f"{path}: {what} does not fit the network its config builds ({_misfit(module, state, error)})"
        ) from None


def _misfit(module: torch.nn.Module, state: Mapping, error: RuntimeError) -> str:
    """The first way ``state`` does not fit ``module``, and how many others there are."""
    built = module.state_dict()
    found = [
        f"{key} has shape {list(value.shape)} in the file, the config builds {list(built[key].shape)}"
        for key, value in state.items()
        if key in built
        and isinstance(value, torch.Tensor)
        and isinstance(built[key], torch.Tensor)
        and value.shape != built[key].shape
    ]
    found += [f"the file lacks {key}" for key in built if key not in state]
    found += [f"the file has {key}, which the config does not build" for key in state if key not in built]
    if not found:  # a reason of load_state_dict's own: its first line after the heading
        lines = [line.strip() for line in str(error).splitlines() if line.strip()]
        return lines[1] if len(lines) > 1 else (lines[0] if lines else type(error).__name__)
    more = f"; {len(found) - 1} more tensors differ" if len(found) > 1 else ""
    return found[0] + more


def buffer_contents(buffer) -> dict:
    """The filled part of a replay buffer as a dict of tensors (a preallocated storage would be ~0.5 GB).

    Copied: a slice of the storage is a view, and ``torch.save`` of a view writes the whole
    underlying preallocated storage.
    """
    return buffer[: len(buffer)].clone().to_dict() if len(buffer) else {}


def restore_buffer(buffer, contents: dict, keys: list | None = None) -> None:
    """Refill a replay buffer from :func:`buffer_contents`; ``keys``: only those (with ``reward_u`` and
    ``is_coach``), as the buffer stores them now (a checkpoint of older code kept every key)."""
    if contents:
        from tensordict import TensorDict

        first = next(iter(contents.values()))
        while isinstance(first, dict):
            first = next(iter(first.values()))
        rows = TensorDict.from_dict(contents, batch_size=[len(first)])
        if keys is not None:
            rows = rows.select(*keys, ("next", "reward_u"), "is_coach")
        buffer.extend(rows)


def run_finished(run_dir: Path) -> bool:
    """Whether ``run_dir`` holds a complete training run (trained, evaluated, reported: ``status.json``)."""
    import json

    status = Path(run_dir) / "status.json"
    return status.is_file() and bool(json.loads(status.read_text()).get("finished"))
