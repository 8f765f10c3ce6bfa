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

import sys
from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torchrl.envs.utils import ExplorationType, set_exploration_type

from rus_coach.analysis import records
from rus_coach.cli.validation import require
from rus_coach.cli.ending import freeze_at_exit
from rus_coach.run_logger import write_json
from rus_coach.storage.checkpoint import CHECKPOINT_NAME, CheckpointError, load_checkpoint, load_weights
from rus_coach.cli.help import config_help, exit_with_help
from rus_coach.config import EVAL_SEED, ConfigError, saved_config
from rus_coach.sim import HQI, PHANTOMS, get_phantom
from rus_coach.envs import make_env
from rus_coach.sim.geometry import probe_rotation
from rus_coach.losses.sac import make_sac_models


STEPS = 50
"""Steps per trial of the paper's protocol (and of every evaluation a run's records name)."""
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
        steps: int = STEPS,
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


MAX_SEED = 2**32 - 1
ALLOWED = {
    "trials": "an integer >= 1",
    "steps": "an integer >= 1",
    "eval_seed": f"null (the checkpoint's own) or an integer in 0..{MAX_SEED}",
    "overwrite": "true or false",
}
"""What each typed argument of ``python -m rus_coach.evaluate`` allows, in words."""


@dataclass
class EvaluateConfig:
    """``python -m rus_coach.evaluate`` arguments."""

    checkpoint: str = "???"
    """Checkpoint file of ``rus_coach.train`` (a run's ``checkpoint.pt``) or a run directory."""
    env: str = "p0"
    """Phantom to evaluate on: 'p0' or 'p1'."""
    trials: int = 10
    """Trials (paper: 10)."""
    steps: int = STEPS
    """Steps per trial (paper: 50)."""
    eval_seed: int | None = None
    """Initial-pose seed; None: the one stored in the checkpoint's config."""
    out: str | None = None
    """JSON output path; None: beside the checkpoint as ``eval_<env>_<trials>trials.json``
    (``..._seed<eval_seed>.json`` where eval_seed is given), never the run's own ``eval_<env>.json``."""
    overwrite: bool = False
    """Replace an existing output file (never one of the run's own records)."""

    def __post_init__(self) -> None:
        require(self.env in PHANTOMS, "env", self.env, f"one of {sorted(PHANTOMS)}")
        for name in ("trials", "steps"):
            value = getattr(self, name)
            require(isinstance(value, int) and not isinstance(value, bool) and value >= 1, name, value, ALLOWED[name])
        seed = self.eval_seed
        require(
            seed is None or (isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed <= MAX_SEED),
            "eval_seed",
            seed,
            ALLOWED["eval_seed"],
        )
        require(isinstance(self.overwrite, bool), "overwrite", self.overwrite, ALLOWED["overwrite"])
        path = Path(self.checkpoint)
        if path.is_dir():
            path = path / CHECKPOINT_NAME
        require(path.is_file(), "checkpoint", self.checkpoint, "a checkpoint file or a run folder holding one")
        self.checkpoint = str(path)
        if self.out is not None:
            out = Path(self.out)
            require(not out.is_dir(), "out", self.out, "a file path, not a folder")
            require(out.parent.is_dir(), "out", self.out, f"a file in an existing folder (no folder {out.parent})")
        if self.out is None and self.steps != STEPS:
            raise ConfigError(
                f"steps={self.steps} is not allowed without out=PATH: the name given beside the checkpoint, "
                f"eval_{self.env}_{self.trials}trials[_seed<e>].json, means {STEPS} steps"
            )


def output_path(cfg: EvaluateConfig, run_eval_seed: int) -> Path:
    """Where the evaluation goes: ``out``, or beside the checkpoint under the name the run's records give it
    (:func:`records.evaluation_path` with its trials and, where given, its seed: ``eval_p1_10trials.json``,
    ``eval_p1_10trials_seed7.json``), which is never one the training run writes (``eval_p1.json``).

    Refused with one :class:`ConfigError` line, before any work: an existing file without ``overwrite``; in the
    checkpoint's folder, an existing file other than a later evaluation (the run's own records, even with
    ``overwrite``), and any ``eval_*.json`` name but this evaluation's (the records read an evaluation's phantom,
    trials and seed from its name, and the run's own evaluation is ``eval_<phantom>.json``)."""
    run_dir = Path(cfg.checkpoint).parent
    seed = run_eval_seed if cfg.eval_seed is None else cfg.eval_seed
    default = records.evaluation_path(run_dir, cfg.env, trials=cfg.trials, eval_seed=cfg.eval_seed)
    names = [default.name]
    if seed == run_eval_seed:  # the run's own seed, named or not
        names = [records.evaluation_path(run_dir, cfg.env, trials=cfg.trials, eval_seed=e).name for e in (None, seed)]
    out = default if cfg.out is None else Path(cfg.out)
    if out.resolve().parent == run_dir.resolve():
        if out.name.startswith("eval_") and out.name.endswith(".json"):
            if cfg.steps != STEPS:
                raise ConfigError(
                    f"out={str(out)!r} is not allowed: in the run's folder an eval_*.json file is an evaluation of "
                    f"{STEPS} steps; give this one of steps={cfg.steps} another name"
                )
            if out.name not in names:
                raise ConfigError(
                    f"out={str(out)!r} is not allowed: in the run's folder an evaluation is named for what it is "
                    f"({' or '.join(names)} for this one; eval_{cfg.env}.json is the run's own)"
                )
        elif out.exists():
            raise ConfigError(f"out={str(out)!r} is not allowed: it is one of the run's own records, never overwritten")
    if out.exists() and not cfg.overwrite:
        raise ConfigError(f"out={str(out)!r} is not allowed: the file exists (overwrite=true replaces it)")
    return out


def _one_line(error: Exception, argv: list[str] = ()) -> str:
    """An OmegaConf error on the command line ``argv`` as one line naming the key and what is allowed."""
    from omegaconf.errors import ConfigKeyError, MissingMandatoryValue

    key = getattr(error, "full_key", None)
    if isinstance(error, MissingMandatoryValue):
        return "checkpoint=PATH is required: a checkpoint file or a run folder holding one"
    if isinstance(error, ConfigKeyError) and key:
        return f"{key!r} is not an argument: one of {[f.name for f in fields(EvaluateConfig)]}"
    given = [arg.split("=", 1)[1] for arg in argv if arg.startswith(f"{key}=")] if key else []
    if given and key in ALLOWED:
        return f"{key}={given[-1]!r} is not allowed: {ALLOWED[key]}"
    first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
    return f"{key}: {first}" if key and key not in first else first


def main(argv: list[str] | None = None) -> None:
    from omegaconf import OmegaConf
    from omegaconf.errors import OmegaConfBaseException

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
    except ConfigError as error:
        raise SystemExit(f"invalid evaluation arguments: {error}") from None
    except Exception as error:  # OmegaConf's: a value of the wrong type, an unknown key
        raise SystemExit(f"invalid evaluation arguments: {_one_line(error, argv)}") from None
    try:  # every refusal before any work: the file, its config, where the result goes, then the weights
        payload = load_checkpoint(cfg.checkpoint)
        try:
            train_cfg = saved_config(payload)
        except OmegaConfBaseException as error:  # a checkpoint of another version
            raise ConfigError(f"{cfg.checkpoint}: its config does not fit this version ({_one_line(error)})") from None
        out = output_path(cfg, train_cfg.eval_seed)
        policy = policy_from_checkpoint(payload, cfg.checkpoint)
    except (CheckpointError, ConfigError, FileNotFoundError) as error:  # missing, corrupt, foreign or of an older
        raise SystemExit(f"invalid evaluation arguments: {error}") from None  # version: one line naming why
    result = evaluate_policy(
        policy,
        cfg.env,
        trials=cfg.trials,
        steps=cfg.steps,
        eval_seed=train_cfg.eval_seed if cfg.eval_seed is None else cfg.eval_seed,
        env=train_cfg.env,
    )
    write_json(out, result)  # atomically: a kill leaves the file whole or absent
    mean, std = result["mean"], result["std"]
    print(f"{cfg.env}: " + ", ".join(f"{k} {mean[k]:.3g} +- {std[k]:.2g}" for k in METRICS))
    print(f"wrote {out}")


if __name__ == "__main__":
    freeze_at_exit()
    main()
