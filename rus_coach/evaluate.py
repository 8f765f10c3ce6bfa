"""The paper's evaluation protocol (Table I): ``python -m rus_coach.evaluate checkpoint=PATH env=p0``.

The deterministic policy runs ``trials`` (10) trials of ``steps`` (50) steps with
no early termination, from seeded random initial poses that are the same for
every policy (``eval_seed``). Per trial:

* ``n_hqi_gt`` / ``n_hqi_pred``: steps whose image is high quality (q >= 4), by the
  ground truth and by the quality network;
* ``first_hqi_step_gt`` / ``first_hqi_step_pred``: the first such step, 1-based; a
  trial without any counts as ``steps + 1`` (51), one past the episode, so the
  mean stays defined and never flatters a policy;
* at the step with the best reward (the first one on ties), the errors to the
  phantom's ground-truth optimum: ``err_p`` (m, probe position in the xy plane),
  ``err_o`` (rad, angle of the rotation between the probe's and the optimal
  orientation), ``err_f`` (N, normal force).

Writes JSON with the per-trial values and their mean and standard deviation.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from rus_coach.storage.checkpoint import CheckpointError, load_checkpoint, load_weights
from rus_coach.cli.help import config_help, exit_with_help
from rus_coach.config import EVAL_SEED, ConfigError, saved_config
from rus_coach.sim import HQI, PHANTOMS, get_phantom
from rus_coach.envs import make_env
from rus_coach.sim.geometry import probe_rotation
from rus_coach.losses.sac import make_sac_models


METRICS = ("n_hqi_gt", "n_hqi_pred", "first_hqi_step_gt", "first_hqi_step_pred", "err_p", "err_o", "err_f")


def orientation_error(pose: np.ndarray, optimum: np.ndarray) -> np.ndarray:
    """Rotation angle (rad) between probe orientations (roll, pitch, yaw) [..., 3] and the optimum [3]."""
    rel = probe_rotation(*np.moveaxis(pose, -1, 0)) @ probe_rotation(*optimum).T
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0
    return np.arccos(np.clip(cos, -1.0, 1.0))


def trial_metrics(
    quality_gt: np.ndarray,
    quality_pred: np.ndarray,
    reward: np.ndarray,
    probe_pose: np.ndarray,
    force: np.ndarray,
    optimum: np.ndarray,
) -> dict[str, np.ndarray]:
    """Table I metrics per trial from step records [trials, steps] (probe_pose [trials, steps, 6])."""
    trials, steps = quality_gt.shape

    def first(mask: np.ndarray) -> np.ndarray:
        return np.where(mask.any(axis=1), mask.argmax(axis=1) + 1, steps + 1)

    best = reward.argmax(axis=1)  # first maximum on ties
    rows = np.arange(trials)
    pose, f = probe_pose[rows, best], force[rows, best]
    return {
        "n_hqi_gt": (quality_gt >= HQI).sum(axis=1),
        "n_hqi_pred": (quality_pred >= HQI).sum(axis=1),
        "first_hqi_step_gt": first(quality_gt >= HQI),
        "first_hqi_step_pred": first(quality_pred >= HQI),
        "err_p": np.hypot(pose[:, 0] - optimum[0], pose[:, 1] - optimum[1]),
        "err_o": orientation_error(pose[:, 3:6], optimum[2:5]),
        "err_f": np.abs(f - optimum[5]),
    }


def summarise(per_trial: dict[str, np.ndarray]) -> dict:
    """Per-trial lists plus mean and (population) standard deviation of each metric."""
    return {
        "trials": {k: np.asarray(v).tolist() for k, v in per_trial.items()},
        "mean": {k: float(np.mean(v)) for k, v in per_trial.items()},
        "std": {k: float(np.std(v)) for k, v in per_trial.items()},
    }


class EvaluationProtocol:
    """The protocol on one phantom, its env built once: each call runs a policy from the same initial poses.

    ``protocol(policy)`` gives what ``evaluate_policy(policy, ...)`` gives with the same arguments (a fresh
    env each time): the env's one random generator (the initial poses) is put back into its seeded state
    before each rollout, and the reset places every cell anew. For a policy judged again and again
    (the expert after each coaching session) it saves building the env, its imaging and its encoder.
    ``quality_checkpoint``: the quality network of the state and reward (default: the shipped one).
    ``env``: a training config's env section, whose state, reward source and eta replace the three arguments
    (a run's policies are judged under the state and reward they were trained with).
    """

    def __init__(
        self,
        phantom: str,
        *,
        trials: int = 10,
        steps: int = 50,
        eval_seed: int = EVAL_SEED,
        state: str = "quality_features",
        reward_source: str = "predicted",
        eta: float = 10.0,
        quality_checkpoint: str | None = None,
        env=None,
    ) -> None:
        if env is not None:
            state, reward_source, eta = env.state, env.reward_source, env.eta
        self.phantom, self.trials, self.steps, self.eval_seed = phantom, trials, steps, eval_seed
        self.env = make_env(
            phantom,
            batch_size=trials,
            seed=eval_seed,
            state=state,
            reward_source=reward_source,
            eta=eta,
            terminate_quality=None,
            max_episode_steps=steps,
            quality_checkpoint=quality_checkpoint,
        )
        self._seeded = self.env.rng_state()  # the generator as seeded: every call's initial poses

    def __call__(self, policy) -> dict:
        """Run the protocol for ``policy`` (a TorchRL actor); returns the JSON-ready summary."""
        self.env.set_rng_state(self._seeded)
        with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
            rollout = self.env.rollout(self.steps, policy, break_when_any_done=False)
        nxt = rollout["next"]
        quality_gt = nxt["quality_gt"][..., 0].numpy()
        quality_pred = nxt["quality"][..., 0].numpy() if "quality" in nxt.keys() else quality_gt
        per_trial = trial_metrics(
            quality_gt,
            quality_pred,
            nxt["reward"][..., 0].numpy(),
            nxt["probe_pose"].double().numpy(),
            nxt["force"][..., 0].double().numpy(),
            get_phantom(self.phantom).optimal_pose,
        )
        return {
            "phantom": self.phantom,
            "trials_n": self.trials,
            "steps": self.steps,
            "eval_seed": self.eval_seed,
            "first_hqi_when_none": self.steps + 1,
            **summarise(per_trial),
        }


def evaluate_policy(policy, phantom: str, **protocol) -> dict:
    """Run the protocol for ``policy`` (a TorchRL actor) on ``phantom``; returns the JSON-ready summary.

    ``protocol``: :class:`EvaluationProtocol`'s arguments (trials, steps, eval_seed, state, reward_source, eta,
    quality_checkpoint, env), by keyword."""
    return EvaluationProtocol(phantom, **protocol)(policy)


def policy_from_checkpoint(payload: dict, path: Path | str = "the checkpoint"):
    """The trained actor of a loaded checkpoint (read from ``path``), rebuilt from its config; weights that do
    not fit the actor the config builds raise :class:`CheckpointError`, one line naming the tensor."""
    cfg = saved_config(payload)
    actor, _ = make_sac_models(make_env(cfg.env), cfg.agent)  # the env gives the actor its specs
    load_weights(actor, payload["actor"], "actor", path)
    return actor.eval()


def load_policy(path: Path):
    """The trained actor of a checkpoint (rebuilt from its config) and that config (a plain dict)."""
    payload = load_checkpoint(path)
    return policy_from_checkpoint(payload, path), payload["config"]


@dataclass
class EvaluateConfig:
    """``python -m rus_coach.evaluate`` arguments."""

    checkpoint: str = "???"
    """Checkpoint file of ``rus_coach.train`` (a run's ``checkpoint.pt``) or a run directory."""
    env: str = "p0"
    """Phantom to evaluate on: 'p0' or 'p1'."""
    trials: int = 10
    """Trials (paper: 10)."""
    steps: int = 50
    """Steps per trial (paper: 50)."""
    eval_seed: int | None = None
    """Initial-pose seed; None: the one stored in the checkpoint's config."""
    out: str | None = None
    """JSON output path; None: ``eval_<env>.json`` beside the checkpoint."""

    def __post_init__(self) -> None:
        if self.env not in PHANTOMS:
            raise ValueError(f"env={self.env!r} is not allowed: one of {sorted(PHANTOMS)}")
        for name in ("trials", "steps"):
            if not (isinstance(getattr(self, name), int) and getattr(self, name) >= 1):
                raise ValueError(f"{name}={getattr(self, name)!r} is not allowed: an integer >= 1")
        path = Path(self.checkpoint)
        if path.is_dir():
            path = path / "checkpoint.pt"
        if not path.is_file():
            raise ValueError(f"checkpoint={self.checkpoint!r} is not allowed: no checkpoint file there")
        self.checkpoint = str(path)


def main(argv: list[str] | None = None) -> None:
    from omegaconf import OmegaConf

    argv = sys.argv[1:] if argv is None else argv
    exit_with_help(
        lambda: config_help(
            "python -m rus_coach.evaluate checkpoint=PATH [KEY=VALUE ...]",
            "The paper's evaluation protocol (Table I) of a trained policy on one "
            "phantom: per-trial metrics, their mean and standard deviation, as JSON "
            "(rus_coach/evaluate.py documents each metric).",
            EvaluateConfig,
        ),
        argv,
    )
    try:
        cfg = OmegaConf.to_object(OmegaConf.merge(OmegaConf.structured(EvaluateConfig), OmegaConf.from_dotlist(argv)))
    except Exception as error:
        raise SystemExit(f"invalid evaluation arguments: {error}") from None
    try:
        policy, train_cfg = load_policy(cfg.checkpoint)
    except (CheckpointError, ConfigError, FileNotFoundError) as error:  # missing, corrupt, foreign or of an older
        raise SystemExit(f"invalid evaluation arguments: {error}") from None  # version: one line naming why
    result = evaluate_policy(
        policy,
        cfg.env,
        trials=cfg.trials,
        steps=cfg.steps,
        eval_seed=train_cfg["eval_seed"] if cfg.eval_seed is None else cfg.eval_seed,
        state=train_cfg["env"]["state"],
        reward_source=train_cfg["env"]["reward_source"],
        eta=train_cfg["env"]["eta"],
    )
    out = Path(cfg.out) if cfg.out else Path(cfg.checkpoint).parent / f"eval_{cfg.env}.json"
    out.write_text(json.dumps(result, indent=2))
    mean, std = result["mean"], result["std"]
    print(f"{cfg.env}: " + ", ".join(f"{k} {mean[k]:.3g} +- {std[k]:.2g}" for k in METRICS))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
