"""Training checkpoints: everything needed to continue a run, written atomically.

A checkpoint holds the config, the actor, the SAC loss module's state (actor,
critics, target critics, temperature), the optimisers, the replay buffer, the random
states (torch, and the env's NumPy generator), the counters and the logger's
position. It is written to a temporary file and renamed, so a crash never
leaves a broken ``checkpoint.pt``; it is read with ``weights_only=True``, so
opening one never runs code from it.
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


FIRST_VERSION_SCHEDULE = {"coach_states": "preferred", "reward_weights": "mean_one"}
"""Schedule fields added after the first coaching version, with the values such checkpoints were trained with."""


def saved_config(payload: dict):
    """The validated :class:`~rus_coach.config.TrainConfig` a checkpoint was trained with.

    A checkpoint from before a schedule field existed gets the value it was trained with, not
    today's default, so that resuming it continues the same run.
    """
    from omegaconf import OmegaConf

    from rus_coach.config import TrainConfig

    config = dict(payload["config"])
    schedule = config.get("schedule")
    if isinstance(schedule, dict) and schedule.get("every"):
        config["schedule"] = {**FIRST_VERSION_SCHEDULE, **schedule}
    return OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(TrainConfig), config))


def policy_from_checkpoint(payload: dict):
    """The trained actor of a loaded checkpoint, rebuilt from its config."""
    from rus_coach.envs import make_env
    from rus_coach.sac import make_sac_models

    cfg = saved_config(payload)
    env = make_env(cfg.env.phantom, batch_size=1, state=cfg.env.state, reward_source=cfg.env.reward_source)
    actor, _ = make_sac_models(env, cfg.agent)
    actor.load_state_dict(payload["actor"])
    return actor.eval()


def load_policy(path: Path):
    """The trained actor of a checkpoint (rebuilt from its config) and that config (a plain dict)."""
    payload = load_checkpoint(path)
    return policy_from_checkpoint(payload), payload["config"]
