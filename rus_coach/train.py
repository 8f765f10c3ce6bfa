"""SAC training on the scanning env: ``python -m rus_coach.train [+schedule=...] [key=value ...]``.

Reads top to bottom like TorchRL's sota-implementations/sac: make the env, the
SAC models, loss, optimisers, replay buffer, collector and logger, then collect
and ``update()``. At the end: a checkpoint, the paper's evaluation on P0 and P1
(``rus_coach.evaluate``), a learning-curve PNG, an evaluation video and a
markdown report in the run directory (Hydra's ``hydra.run.dir``).

    python -m rus_coach.train total_steps=20000 env=p0 seed=1
    python -m rus_coach.train resume=runs/2026-12-13/17-40-00     # continue a killed run
    python -m rus_coach.train -m seed=0,1 resume=auto hydra.sweep.dir=sweep  # rerun: skips/continues each job
"""

from __future__ import annotations

import rus_coach.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import dataclasses
import json
import sys
import time
from pathlib import Path

import hydra
import numpy as np
import torch
from hydra.core.hydra_config import HydraConfig
from omegaconf import OmegaConf
from tensordict import TensorDict
from torchrl.collectors import Collector
from torchrl.data import LazyTensorStorage, TensorDictReplayBuffer
from tqdm import tqdm

from rus_coach.checkpoint import (buffer_contents, load_checkpoint, restore_buffer, run_finished, save_checkpoint,
                                  saved_config)
from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import CoachingProgram, storable
from rus_coach.config import TrainConfig, register_configs
from rus_coach.envs import make_env
from rus_coach.evaluate import evaluate_policy
from rus_coach.losses import CoachedSACLoss
from rus_coach.phase_timer import PhaseTimer
from rus_coach.quality.state import reward_rating
from rus_coach.run_logger import RunLogger
from rus_coach.sac import gradient_step, make_loss, make_optimizers, make_sac_models

register_configs()


def make_train_env(cfg: TrainConfig):
    """The batched training env: the paper's state and reward unless configured otherwise."""
    return make_env(cfg.env.phantom, batch_size=cfg.env.num_envs, seed=cfg.seed, state=cfg.env.state,
                    reward_source=cfg.env.reward_source, eta=cfg.env.eta, max_episode_steps=cfg.env.max_episode_steps,
                    terminate_quality=cfg.env.terminate_quality)


def make_coaching(cfg: TrainConfig, actor, run_dir: Path) -> CoachingProgram | None:
    """The coaching program of a ``+schedule=...`` run (None without coaching: eq. 2 only)."""
    if cfg.schedule is None or cfg.schedule.every == 0:
        return None
    expert = make_expert_policy(actor, cfg.schedule.expert_min_scale)  # pi(a | s, theta_hat*), actor's form
    return CoachingProgram(cfg.schedule, lambda: make_env(
        cfg.env.phantom, batch_size=1, seed=cfg.seed + 1, state=cfg.env.state, reward_source=cfg.env.reward_source,
        eta=cfg.env.eta, max_episode_steps=cfg.env.max_episode_steps, terminate_quality=None),
        expert, run_dir, cfg.seed, terminate_quality=cfg.env.terminate_quality)


def make_replay_buffer(cfg: TrainConfig) -> TensorDictReplayBuffer:
    """Uniform replay over the last ``replay_buffer.size`` transitions (sampling drawn from torch's seeded RNG)."""
    return TensorDictReplayBuffer(storage=LazyTensorStorage(cfg.replay_buffer.size),
                                  batch_size=cfg.replay_buffer.batch_size)


def make_collector(env, policy, cfg: TrainConfig, steps_done: int) -> Collector:
    """Single-process collector over the batched env; random actions during the warm-up."""
    return Collector(env, policy, frames_per_batch=cfg.collector.frames_per_batch,
                     total_frames=cfg.total_steps - steps_done,
                     init_random_frames=max(cfg.collector.init_random_frames - steps_done, 0))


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


def train(cfg: TrainConfig, run_dir: Path, resume_payload: dict | None = None) -> dict:
    """Train, evaluate and report; returns the summary written to ``status.json``."""
    run_dir.mkdir(parents=True, exist_ok=True)
    if cfg.num_threads is not None:  # parallel sweep jobs on a few cores must not oversubscribe them
        import numba

        torch.set_num_threads(cfg.num_threads)
        numba.set_num_threads(min(cfg.num_threads, numba.config.NUMBA_NUM_THREADS))
    torch.manual_seed(cfg.seed)
    np.random.seed(cfg.seed)
    env = make_train_env(cfg)
    actor, qvalue = make_sac_models(env, cfg.agent, cfg.device)
    coaching = make_coaching(cfg, actor, run_dir)
    if coaching is None:
        loss, target_updater = make_loss(actor, qvalue, cfg.agent, cfg.optim)
    else:  # SAC plus the KL pull towards the approximate expert policy on coach samples (eq. 7)
        loss, target_updater = make_loss(actor, qvalue, cfg.agent, cfg.optim, loss_class=CoachedSACLoss,
                                         coach_policy=coaching.expert, kl_coef=cfg.schedule.kl_coef)
        if cfg.schedule.kl_states == "all":  # the KL mask is then "coaching has started", on every row
            loss.set_keys(is_coach="kl_rows")
    optimizers = make_optimizers(loss, cfg.optim)
    buffer = make_replay_buffer(cfg)
    if coaching is not None:
        coaching.attach_replay(buffer)  # r_c of R's rows kept per row (schedule.cache_coach_reward)
    counters = {"env_steps": 0, "updates": 0, "episodes": 0, "wall_s": 0.0, "phase_s": {}}
    logger_rows = None
    if resume_payload is not None:
        loss.load_state_dict(resume_payload["loss"])
        actor.load_state_dict(resume_payload["actor"])
        for name, opt in optimizers.items():
            opt.load_state_dict(resume_payload["optimizers"][name])
        restore_buffer(buffer, resume_payload["replay_buffer"])
        torch.set_rng_state(resume_payload["rng"]["torch"])
        env.set_rng_state(resume_payload["rng"]["env"])
        counters = dict(resume_payload["counters"])
        logger_rows = dict(resume_payload["logger_rows"])
        if coaching is not None:
            coaching.load_state_dict(resume_payload["coaching"])
    run_config = OmegaConf.to_container(OmegaConf.structured(cfg))
    logger = RunLogger(run_dir, cfg.logger, run_config, resume_rows=logger_rows)
    collector = make_collector(env, actor, cfg, counters["env_steps"])
    episodes = EpisodeTracker(cfg.env.num_envs)
    timer = PhaseTimer(counters.get("phase_s"))  # where the wall time goes (status.json, benchmarks/throughput.py)
    counters["phase_s"] = timer.totals  # the same dict: checkpointed with the counters
    max_reward = 1.0 + cfg.env.eta
    window = {"rewards": [], "hqi": [], "hqi_gt": [], "losses": [], "coach_losses": [], "start": time.perf_counter(),
              "steps": counters["env_steps"]}
    next_log = (counters["env_steps"] // cfg.logger.log_every + 1) * cfg.logger.log_every
    next_checkpoint = (counters["env_steps"] // cfg.logger.checkpoint_every + 1) * cfg.logger.checkpoint_every

    def regular_batch() -> tuple[TensorDict, TensorDict | None]:
        """A batch from R, and under ``coach_step=mixed`` (once coaching has started) the R^c rows that join it."""
        mixing = coaching is not None and coaching.mixes and coaching.started
        return buffer.sample(), coaching.coach_batch() if mixing else None

    def update(sample: TensorDict, coach_rows: TensorDict | None = None,
               coaching_step: bool = False) -> dict[str, float]:
        """One SAC gradient step: Q regression, actor and temperature losses (+ the KL on coach rows).

        ``coach_rows`` (R^c rows, ``coach_step=mixed``) are appended to the batch from R. A coaching step (a
        batch from R^c) with ``schedule.coach_step=actor_only`` moves the actor only.
        """
        terms = None
        if coaching is not None:
            sample = coaching.relabel(sample, from_replay=not coaching_step)  # eq. (6) once coaching has started
            if coach_rows is not None:  # r_c of R^c rows is computed, R's is read from its cache
                sample = torch.cat([sample, coaching.relabel(coach_rows)])
            if cfg.schedule.kl_states == "all":
                sample.set("kl_rows", torch.full((sample.shape[0], 1), coaching.started, dtype=torch.bool))
            if coaching_step and cfg.schedule.coach_step == "actor_only":
                terms = ("loss_actor", "loss_coach_kl")
        return gradient_step(loss, optimizers, target_updater, sample.to(cfg.device), cfg.optim.max_grad_norm,
                             terms, cfg.optim.grad_clip)

    def log_window() -> None:
        """One metrics.csv row: the window's rewards, HQI rates, losses and env-steps/s."""
        finished = episodes.pop()
        counters["episodes"] += len(finished)
        elapsed = time.perf_counter() - window["start"]
        row = {"env_steps": counters["env_steps"], "updates": counters["updates"],
               "episodes": counters["episodes"],
               "episode_reward": float(np.mean(finished)) if finished else float("nan"),
               "normalized_avg_reward": float(np.mean(window["rewards"])) / max_reward,
               "hqi_rate": float(np.mean(window["hqi"])), "hqi_rate_gt": float(np.mean(window["hqi_gt"])),
               "fps": (counters["env_steps"] - window["steps"]) / max(elapsed, 1e-9)}
        if window["losses"]:
            for key in window["losses"][0]:
                row[key] = float(np.mean([entry[key] for entry in window["losses"]]))
        if window["coach_losses"]:  # the coaching gradient steps, on R^c batches
            for key in ("loss_coach_kl", "coach_kl", "loss_actor", "loss_qvalue"):
                row[f"coach_step_{key}"] = float(np.mean([entry[key] for entry in window["coach_losses"]]))
        logger.log(row)
        progress.set_postfix(fps=f"{row['fps']:.0f}", reward=f"{row['normalized_avg_reward']:.3f}",
                             hqi=f"{row['hqi_rate']:.3f}")
        window.update(rewards=[], hqi=[], hqi_gt=[], losses=[], coach_losses=[], start=time.perf_counter(),
                      steps=counters["env_steps"])

    def checkpoint(finished: bool = False) -> None:
        save_checkpoint(run_dir, {
            "config": run_config, "actor": actor.state_dict(), "loss": loss.state_dict(),
            "optimizers": {k: o.state_dict() for k, o in optimizers.items()},
            "replay_buffer": buffer_contents(buffer),
            "rng": {"torch": torch.get_rng_state(), "env": env.rng_state()},
            "counters": counters, "logger_rows": logger.positions(), "finished": finished,
            "coaching": coaching.state_dict() if coaching is not None else {},
        })

    progress = tqdm(total=cfg.total_steps, initial=counters["env_steps"], unit="step", file=sys.stderr,
                    mininterval=2.0, desc="training")
    started = time.perf_counter() - counters["wall_s"]
    # a run killed after training but before its report has nothing left to collect
    for batch in timer.iterate(collector if counters["env_steps"] < cfg.total_steps else (), "collect"):
        with timer("store"):
            episodes.update(batch)
            quality = reward_rating(batch)
            window["rewards"].append(batch["next", "reward"].mean().item())
            window["hqi"].append((quality >= 4).float().mean().item())
            window["hqi_gt"].append((batch["next", "quality_gt"] >= 4).float().mean().item())
            transitions = storable(batch, is_coach=False)
            indices = buffer.extend(transitions)
            if coaching is not None:
                coaching.stored(indices, transitions)
        frames = batch.numel()
        counters["env_steps"] += frames
        if counters["env_steps"] > cfg.collector.init_random_frames:
            with timer("update"):
                for _ in range(max(1, round(cfg.optim.utd_ratio * frames))):
                    window["losses"].append(update(*regular_batch()))
                    counters["updates"] += 1
            if coaching is not None and coaching.started and not coaching.mixes:
                with timer("coach_update"):
                    for _ in range(cfg.schedule.coach_updates):  # coaching gradient steps on R^c (Algorithm 1)
                        window["coach_losses"].append(update(coaching.coach_batch(), coaching_step=True))
                        counters["updates"] += 1
        if coaching is not None and coaching.due(counters["env_steps"]):
            with timer("coaching"):
                logger.log({"env_steps": counters["env_steps"], **coaching.session(actor, counters["env_steps"])},
                           table="coaching")
        progress.update(frames)
        if counters["env_steps"] >= next_log:
            with timer("logging"):
                log_window()
            next_log += cfg.logger.log_every
        if counters["env_steps"] >= next_checkpoint:
            with timer("checkpoint"):
                counters["wall_s"] = time.perf_counter() - started
                checkpoint()
            next_checkpoint += cfg.logger.checkpoint_every
    progress.close()
    collector.shutdown()
    counters["wall_s"] = time.perf_counter() - started
    checkpoint(finished=True)

    from rus_coach.report import write_report

    evaluations = {}
    for phantom in ("p0", "p1"):
        result = evaluate_policy(actor, phantom, trials=cfg.logger.eval_trials, eval_seed=cfg.eval_seed,
                                 state=cfg.env.state, reward_source=cfg.env.reward_source, eta=cfg.env.eta)
        (run_dir / f"eval_{phantom}.json").write_text(json.dumps(result, indent=2))
        evaluations[phantom] = result
    report = write_report(run_dir, cfg, logger.rows, evaluations, actor)
    logger.finish()
    status = {"finished": True, "env_steps": counters["env_steps"], "updates": counters["updates"],
              "train_wall_s": counters["wall_s"], "report": report.name,  # relative: records hold no absolute paths
              "coaching_sessions": coaching.sessions if coaching is not None else 0,
              "coaching_wall_s": coaching.wall_s if coaching is not None else 0.0,
              "phase_s": timer.totals, "phase_shares": timer.shares()}
    (run_dir / "status.json").write_text(json.dumps(status, indent=2))
    print(f"run finished: {run_dir} (report {report})")
    return status


RESUME_FREE = ("resume", "num_threads")
"""Fields a ``resume=auto`` rerun may change: how it starts and where it runs, not what it trains."""


def settings_changed(requested: TrainConfig, saved: TrainConfig) -> list[str]:
    """``field=saved (asked requested)`` for each dotted field a rerun asks differently from the run's own."""
    def flat(node, prefix=""):
        if isinstance(node, dict):
            return {key: value for name, child in node.items() for key, value in flat(child, f"{prefix}{name}.").items()}
        return {prefix[:-1]: node}

    asked, own = flat(dataclasses.asdict(requested)), flat(dataclasses.asdict(saved))
    return [f"{key}={own.get(key)!r} (asked {asked.get(key)!r})" for key in sorted(asked.keys() | own.keys())
            if key.split(".")[0] not in RESUME_FREE and asked.get(key) != own.get(key)]


def resolve_run(raw) -> tuple[TrainConfig, Path, dict | None]:
    """Validated config, run directory and, when resuming, the checkpoint to continue from."""
    cfg = OmegaConf.to_object(raw)
    if cfg.resume is None:
        return cfg, Path(HydraConfig.get().runtime.output_dir), None
    if cfg.resume == "auto":
        run_dir = Path(HydraConfig.get().runtime.output_dir)
        if not (run_dir / "checkpoint.pt").is_file():
            return cfg, run_dir, None
        payload = load_checkpoint(run_dir)  # killed, or trained but not reported, or finished
    else:
        run_dir = Path(cfg.resume)
        payload = load_checkpoint(run_dir)
        if payload.get("finished"):
            raise SystemExit(f"run {run_dir} already finished; nothing to resume")
    saved = saved_config(payload)
    # resume=auto is a rerun of the same command: other settings would be silently ignored
    changed = settings_changed(cfg, saved) if cfg.resume == "auto" else []
    if changed:
        raise ValueError(f"resume=auto: {run_dir} holds a run trained with other settings: {'; '.join(changed)}. "
                         "Drop those overrides to continue it, or give the new settings a run folder of their "
                         "own (hydra.run.dir / hydra.sweep.dir)")
    if cfg.num_threads is not None:  # where it runs now, not a property of the run
        saved.num_threads = cfg.num_threads
    return saved, run_dir, payload


@hydra.main(version_base=None, config_path="../conf", config_name="train")
def main(raw) -> None:
    try:
        cfg, run_dir, payload = resolve_run(raw)
    except (ValueError, FileNotFoundError) as error:  # bad values: one message, nothing written
        raise SystemExit(f"invalid training config: {error}") from None
    except Exception as error:  # OmegaConf validation errors wrap the ValueError
        raise SystemExit(f"invalid training config: {error}") from None
    if raw.resume == "auto" and run_finished(run_dir):
        print(f"run {run_dir} already finished; skipped")
        return
    train(cfg, run_dir, payload)


if __name__ == "__main__":
    main()
