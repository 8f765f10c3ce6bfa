"""One training run as an object: ``Run.from_config(cfg, run_dir)`` builds it, ``state_dict()`` is its checkpoint.

A ``Run`` holds the batched training env, the SAC actor and loss with their
optimisers and target updater, the replay buffer R, the coaching plug-in
(``NoCoaching`` or ``CoachingProgram``), the logger, the phase timer and the
counters. ``rus_coach.train`` drives it through Algorithm 1 (collect, store,
update, coach when due, log, checkpoint); benchmarks and diagnostics build the
same objects from a config instead of re-assembling them.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import TensorDictReplayBuffer

from rus_coach.storage.checkpoint import CHECKPOINT_NAME, buffer_contents, load_weights, restore_buffer
from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import CoachingProgram, NoCoaching, coaching_seeds, replay_keys, storable
from rus_coach.config import TrainConfig
from rus_coach.sim import HQI
from rus_coach.evaluate import EvaluationProtocol
from rus_coach.envs import continue_episodes, episodes_state, make_env
from rus_coach.runtime.phase_timer import PhaseTimer
from rus_coach.quality.state import reward_rating
from rus_coach.storage.replay_storage import GatherStorage
from rus_coach.run_logger import RunLogger
from rus_coach.losses.sac import gradient_step, make_optimizers, make_sac_models


def make_train_env(cfg: TrainConfig):
    """The batched training env: the paper's state and reward unless configured otherwise."""
    return make_env(cfg.env, batch_size=cfg.env.num_envs, seed=cfg.seed)


def make_coaching(cfg: TrainConfig, actor, run_dir: Path) -> CoachingProgram | NoCoaching:
    """The coaching plug-in: a coached run's program (``coaching.every`` > 0), ``NoCoaching`` without (eq. 2 only)."""
    if cfg.coaching.every == 0:
        return NoCoaching()
    with torch.random.fork_rng(devices=[]):  # built without a draw from the training stream (paired arms)
        return _coaching_program(cfg, actor, run_dir)


def _coaching_program(cfg: TrainConfig, actor, run_dir: Path) -> CoachingProgram:
    expert = make_expert_policy(actor, cfg.coaching.expert.min_scale)  # pi(a | s, theta_hat*), actor's form
    short = cfg.coaching.expert

    protocol: EvaluationProtocol | None = None  # its env built at the first session (a run may end before one)

    def judge_expert(policy) -> dict:  # the protocol in short, on the training phantom, from the expert's own seed
        nonlocal protocol
        if protocol is None:
            protocol = EvaluationProtocol(
                cfg.env.phantom, trials=short.eval_trials, eval_seed=short.eval_seed, env=cfg.env
            )
        return protocol(policy)

    return CoachingProgram(
        cfg.coaching,
        lambda: make_env(cfg.env, batch_size=1, seed=coaching_seeds(cfg.seed)["session_env"], terminate_quality=None),
        expert,
        run_dir,
        cfg.seed,
        terminate_quality=cfg.env.terminate_quality,
        judge_expert=judge_expert if short.eval_trials else None,
    )


def make_replay_buffer(cfg: TrainConfig) -> TensorDictReplayBuffer:
    """Uniform replay over the last ``replay_buffer.size`` transitions (sampling drawn from torch's seeded RNG;
    batches gathered by ``GatherStorage``)."""
    return TensorDictReplayBuffer(
        storage=GatherStorage(cfg.replay_buffer.size), batch_size=cfg.replay_buffer.batch_size
    )


def make_collector(env, policy, cfg: TrainConfig, steps_done: int) -> Collector:
    """Single-process collector over the batched env; random actions during the warm-up.

    Built on a fork of torch's generator: TorchRL runs the policy once to check its outputs, and that draw must not
    move the run's stream, so that a resumed run's collector, built after the generator is restored, goes on
    with the same draws as the run it replaces."""
    with torch.random.fork_rng(devices=[]):
        return Collector(
            env,
            policy,
            frames_per_batch=cfg.collector.frames_per_batch,
            total_frames=cfg.total_steps - steps_done,
            init_random_frames=max(cfg.collector.init_random_frames - steps_done, 0),
        )


class EpisodeTracker:
    """Returns and lengths of the episodes that finish in each collected batch."""

    def __init__(self, num_envs: int) -> None:
        self.returns = torch.zeros(num_envs)
        self.finished: list[float] = []

    def update(self, batch: TensorDict) -> None:
        rewards, dones = batch["next", "reward"][..., 0], batch["next", "done"][..., 0]
        for t in range(rewards.shape[1]):
            self.returns += rewards[:, t]
            for i in torch.nonzero(dones[:, t]).flatten().tolist():
                self.finished.append(float(self.returns[i]))
                self.returns[i] = 0.0

    def pop(self) -> list[float]:
        finished, self.finished = self.finished, []
        return finished

    def state_dict(self) -> dict:
        """The returns of the episodes under way, for a checkpoint (the finished ones go with the metrics row)."""
        return {"returns": self.returns.clone()}

    def load_state_dict(self, state: dict) -> None:
        self.returns = state["returns"].clone()


@dataclass
class MetricsWindow:
    """What one ``metrics.csv`` row averages: the batches and updates since the previous row."""

    steps: int
    """Env steps at the window's start."""
    max_reward: float
    """Largest eq. (2) reward (1 + eta), the normaliser of ``normalized_avg_reward``."""
    start: float = field(default_factory=time.perf_counter)
    rewards: list[float] = field(default_factory=list)
    hqi: list[float] = field(default_factory=list)
    hqi_gt: list[float] = field(default_factory=list)
    losses: list[dict] = field(default_factory=list)
    coach_losses: list[dict] = field(default_factory=list)

    def collected(self, batch: TensorDict) -> None:
        """A collected batch: its mean reward and share of high-quality images (the reward's rating, ground truth)."""
        self.rewards.append(batch["next", "reward"].mean().item())
        self.hqi.append((reward_rating(batch) >= HQI).float().mean().item())
        self.hqi_gt.append((batch["next", "quality_gt"] >= HQI).float().mean().item())

    def row(self, counters: dict, finished_episodes: list[float]) -> dict[str, float]:
        """The window's ``metrics.csv`` row (rewards, HQI rates, mean losses, env-steps/s)."""
        elapsed = time.perf_counter() - self.start
        row = {
            "env_steps": counters["env_steps"],
            "updates": counters["updates"],
            "episodes": counters["episodes"],
            "episode_reward": float(np.mean(finished_episodes)) if finished_episodes else float("nan"),
            "normalized_avg_reward": float(np.mean(self.rewards)) / self.max_reward,
            "hqi_rate": float(np.mean(self.hqi)),
            "hqi_rate_gt": float(np.mean(self.hqi_gt)),
            "fps": (counters["env_steps"] - self.steps) / max(elapsed, 1e-9),
        }
        if self.losses:
            for key in self.losses[0]:
                row[key] = float(np.mean([entry[key] for entry in self.losses]))
        if self.coach_losses:  # the coaching gradient steps, on R^c batches
            for key in ("loss_coach_kl", "coach_kl", "loss_coach_bc", "coach_bc_nll", "loss_actor", "loss_qvalue"):
                if key not in self.coach_losses[0]:  # (loss_coach_bc: only with coaching.update.bc_coef > 0)
                    continue
                row[f"coach_step_{key}"] = float(np.mean([entry[key] for entry in self.coach_losses]))
        return row

    def state_dict(self) -> dict:
        """The window as a checkpoint keeps it: a resumed run's next row averages the same steps as it would have
        without the resume (its wall time so far kept, not a clock reading)."""
        return {
            "steps": self.steps,
            "elapsed_s": time.perf_counter() - self.start,
            **{name: list(getattr(self, name)) for name in WINDOW_LISTS},
        }

    @classmethod
    def from_state(cls, state: dict, max_reward: float) -> MetricsWindow:
        """The window of a checkpoint's :meth:`state_dict`, its clock going on from the wall time it held."""
        return cls(
            state["steps"],
            max_reward,
            start=time.perf_counter() - state["elapsed_s"],
            **{name: list(state[name]) for name in WINDOW_LISTS},
        )


WINDOW_LISTS = ("rewards", "hqi", "hqi_gt", "losses", "coach_losses")
"""What a :class:`MetricsWindow` collects, per batch or per update."""


class LearningCurve:
    """The learning-speed evaluations of a run (``eval_curve.csv``): the paper's protocol on the training phantom,
    ``logger.curve_trials`` trials from ``logger.curve_seed`` (never the final evaluation's seed).

    Each row holds the actor's means and, under the same protocol, the scripted sonographer's HQIs per trial,
    the reference of the steps-to-50/80 % figures (``rus_coach.analysis.learning_speed``). Evaluating draws
    nothing from the training streams (torch's and NumPy's generators are put back), so a run logs the same
    training numbers with or without its curve. The protocol's env is built at the first evaluation.
    """

    def __init__(self, cfg: TrainConfig) -> None:
        self.cfg = cfg
        self.protocol: EvaluationProtocol | None = None
        self.scripted: float | None = None

    def row(self, actor, env_steps: int) -> dict[str, float]:
        """The ``eval_curve.csv`` row of ``actor`` at ``env_steps``."""
        from rus_coach.policies import ScriptedSonographer

        numpy_state = np.random.get_state()
        with torch.random.fork_rng(devices=[]):
            try:
                if self.protocol is None:
                    logger = self.cfg.logger
                    self.protocol = EvaluationProtocol(
                        self.cfg.env.phantom, trials=logger.curve_trials, eval_seed=logger.curve_seed, env=self.cfg.env
                    )
                if self.scripted is None:
                    self.scripted = self.protocol(ScriptedSonographer(self.cfg.env.phantom))["mean"]["n_hqi_gt"]
                mean = self.protocol(actor)["mean"]
            finally:
                np.random.set_state(numpy_state)
        return {"env_steps": env_steps, **{key: mean[key] for key in CURVE_METRICS}, "scripted_n_hqi_gt": self.scripted}


CURVE_METRICS = ("n_hqi_gt", "n_hqi_pred", "first_hqi_step_gt", "err_p", "err_o", "err_f")
"""The protocol's per-trial means an ``eval_curve.csv`` row holds (``rus_coach.evaluate.trial_metrics``)."""


class Run:
    """The objects of one training run and the steps the training loop takes with them.

    Build it with :meth:`from_config`; ``state_dict()`` / ``load_state_dict()`` are the whole
    checkpoint (networks, optimisers, buffers, random states, counters, coaching).
    """

    def __init__(
        self,
        cfg: TrainConfig,
        run_dir: Path,
        env,
        actor,
        loss,
        target_updater,
        optimizers: dict,
        replay: TensorDictReplayBuffer,
        coaching,
    ) -> None:
        self.cfg, self.run_dir = cfg, Path(run_dir)
        self.env, self.actor, self.loss, self.target_updater = env, actor, loss, target_updater
        self.optimizers, self.replay, self.coaching = optimizers, replay, coaching
        self.stored_keys = replay_keys(loss)  # R keeps what the update reads
        self.counters = {"env_steps": 0, "updates": 0, "episodes": 0, "wall_s": 0.0, "phase_s": {}}
        self.config = OmegaConf.to_container(OmegaConf.structured(cfg))
        self.logger: RunLogger | None = None
        self.timer = PhaseTimer()
        self.episodes = EpisodeTracker(cfg.env.num_envs)
        self.curve = LearningCurve(cfg)

    @classmethod
    def from_config(cls, cfg: TrainConfig, run_dir: Path, resume: dict | None = None) -> "Run":
        """Seed everything from ``cfg.seed``, build the run (continued from the checkpoint ``resume``) and its
        logger."""
        torch.manual_seed(cfg.seed)
        np.random.seed(cfg.seed)
        env = make_train_env(cfg)
        actor, qvalue = make_sac_models(env, cfg.agent, cfg.device)
        coaching = make_coaching(cfg, actor, run_dir)
        loss, target_updater = coaching.make_loss(actor, qvalue, cfg.agent, cfg.optim)
        replay = make_replay_buffer(cfg)
        run = cls(cfg, run_dir, env, actor, loss, target_updater, make_optimizers(loss, cfg.optim), replay, coaching)
        coaching.attach_replay(replay)  # coached: r_c of R's rows kept per row (coaching.reward.cache)
        if resume is not None:
            run.load_state_dict(resume)
        run.logger = RunLogger(run_dir, cfg.logger, run.config, resume_rows=resume["logger_rows"] if resume else None)
        return run

    # ------------------------------------------------------------------ the loop's steps
    def collector(self) -> Collector:
        """The collector for the steps still to go (its warm-up shortened by the steps already taken)."""
        return make_collector(self.env, self.actor, self.cfg, self.counters["env_steps"])

    @property
    def training_done(self) -> bool:
        return self.counters["env_steps"] >= self.cfg.total_steps

    def store(self, batch: TensorDict) -> None:
        """Collected transitions into R (without images), and coaching's note of them."""
        self.episodes.update(batch)
        transitions = storable(batch, is_coach=False, keys=self.stored_keys)
        self.coaching.stored(self.replay.extend(transitions), transitions)
        self.counters["env_steps"] += batch.numel()

    @property
    def learning(self) -> bool:
        """Whether the random warm-up (``collector.init_random_frames``) is over: from then on, gradient steps."""
        return self.counters["env_steps"] > self.cfg.collector.init_random_frames

    def updates_per(self, frames: int) -> int:
        """SAC updates for ``frames`` new env steps (``optim.utd_ratio``, at least one)."""
        return max(1, round(self.cfg.optim.utd_ratio * frames))

    def update(self, batch: TensorDict) -> dict[str, float]:
        """One gradient step on ``batch`` (all ``loss_*`` terms); returns its logged values."""
        self.counters["updates"] += 1
        return gradient_step(
            self.loss,
            self.optimizers,
            self.target_updater,
            batch.to(self.cfg.device),
            self.cfg.optim.max_grad_norm,
            joint_clip=self.cfg.optim.grad_clip == "joint",
        )

    def sac_batch(self) -> TensorDict:
        """A batch from R as the SAC update sees it (coaching's ``sac_batch``: eq. 6 once coaching has started)."""
        return self.coaching.sac_batch(self.replay.sample())

    def curve_row(self) -> dict[str, float]:
        """The learning-speed evaluation of the actor now; its ``eval_curve.csv`` row."""
        return self.curve.row(self.actor, self.counters["env_steps"])

    def curve_steps(self) -> int | None:
        """The env steps of the last ``eval_curve.csv`` row (None before the first)."""
        rows = self.logger.tables["eval_curve"].rows
        return int(rows[-1]["env_steps"]) if rows else None

    def coaching_session(self) -> dict[str, float]:
        """One coaching session now; its ``coaching.csv`` row."""
        return {
            "env_steps": self.counters["env_steps"],
            **self.coaching.session(self.actor, self.counters["env_steps"]),
        }

    # ------------------------------------------------------------------ checkpoint
    def state_dict(self, finished: bool = False) -> dict:
        """The whole checkpoint (``rus_coach.storage.checkpoint.save_checkpoint`` writes it atomically)."""
        self.counters["phase_s"] = self.timer.totals
        return {
            "config": self.config,
            "actor": self.actor.state_dict(),
            "loss": self.loss.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in self.optimizers.items()},
            "replay_buffer": buffer_contents(self.replay),
            "rng": {"torch": torch.get_rng_state(), "env": self.env.rng_state()},
            # the episodes under way (cells, generator, last scores) and their returns: a resumed run goes on
            # mid-episode, as the run it replaces did
            "episodes": {"env": episodes_state(self.env), "returns": self.episodes.state_dict()},
            "counters": self.counters,
            "logger_rows": self.logger.positions() if self.logger else {},
            "finished": finished,
            "coaching": self.coaching.state_dict(),
        }

    def load_state_dict(self, state: dict) -> None:
        """Continue from a :meth:`state_dict` of the same config; weights that do not fit the networks the config
        builds raise ``CheckpointError`` (one line naming the tensor) before anything of the run is changed."""
        path = self.run_dir / CHECKPOINT_NAME
        load_weights(self.loss, state["loss"], "loss", path)
        load_weights(self.actor, state["actor"], "actor", path)
        for name, opt in self.optimizers.items():
            opt.load_state_dict(state["optimizers"][name])
        restore_buffer(self.replay, state["replay_buffer"], self.stored_keys)
        torch.set_rng_state(state["rng"]["torch"])
        self.env.set_rng_state(state["rng"]["env"])
        if "episodes" in state:  # the collector's first reset goes on with the episodes under way
            continue_episodes(self.env, state["episodes"]["env"])
            self.episodes.load_state_dict(state["episodes"]["returns"])
        self.counters = dict(state["counters"])
        self.timer = PhaseTimer(self.counters.get("phase_s"))
        self.coaching.load_state_dict(state["coaching"])
