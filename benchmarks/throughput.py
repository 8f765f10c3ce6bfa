"""Training throughput, side by side with Stable-Baselines3 and with TorchRL's plain SAC loss.

    python benchmarks/throughput.py --rounds 2 --update-rounds 10            # ~6 min on a 2-core CPU
    python benchmarks/throughput.py --before OLD/throughput.json            # an earlier commit's record beside
    python benchmarks/throughput.py --steps 1024 --rounds 1 --update-rounds 5 --out /tmp/tp   # a quick look

Everything runs in one process, one measurement after another, and comparisons
are interleaved (rounds of each variant in turn, medians of per-round ratios),
so that the ratios hold on a noisy machine. Every measurement, ours and SB3's, runs on
``--threads`` torch and numba threads (default: all cores, what a lone run takes on an
idle machine):

1. env steps/s of the paper's env (physics, B-mode imaging, quality encoder) at batch 1 and 16;
2. ms per SAC update of ``CoachedSACLoss`` at the default sizes (a regular batch of 256 and a
   coach batch of 128): TorchRL's ``SACLoss`` code (``batched`` off) and the default
   ``BatchedSACLoss`` path, both with fused Adam, and SB3's ``model.train``;
3. end-to-end ``rus_coach.train`` at UTD 1 (defaults: 8 cells, 16 updates per 16 env steps,
   batch 256) without coaching and with coaching from the first update on (a session every
   ``--warmup`` steps), with the time shares of env (+ encoder), updates, coaching and
   logging from the run's phase timer;
4. Stable-Baselines3 SAC on the project's Gymnasium env (``RUSCoach-P0-v0``, quality-network
   features as the state) with the same networks (256-256 ReLU actor, 2 plain critics: our side
   leaves out the LayerNorm the training default has, ``SAME_AS_SB3``), batch 256,
   buffer 200k, UTD 1, warm-up, learning rate and entropy target; 8 envs with 16 gradient
   steps every 2 steps of each (our schedule) and, for reference, SB3's usual 1 env / 1 step.

The targets are judged on a 200k-step run projected from the measured per-step, per-update
and per-session costs (``full_run``), since the benchmark's short runs overweight the
warm-up and coach 10x more often than the paper's fastest schedule. Writes
``<out>/throughput.json`` (``ratio_vs_sb3``, ``coaching_costs_over_uncoached`` (coaching's own
gradient steps and sessions over the uncoached run), ``coached_over_uncoached`` (the two runs'
whole costs, drift included), ``env_share``, the raw figures, the machine and the commit),
``<out>/throughput.md`` and ``<out>/throughput_profile.txt`` (torch.profiler of the update,
cProfile of the env). SB3 is a benchmark dependency only: ``pip install -e '.[bench]'``.
"""

from __future__ import annotations

import argparse
import csv
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rus_coach.runtime.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import numpy as np
import torch

from env_throughput import measure as env_rate
from timing import machine, record_heading

import rus_coach.train as train_module
from rus_coach.coaching.config import CoachingConfig, ExpertSection
from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import SESSION_PARTS, storable
from rus_coach.analysis.paths import portable
from rus_coach.runtime.provenance import code_version
from rus_coach.config import (
    AgentSection,
    CollectorSection,
    EnvSection,
    LoggerSection,
    OptimSection,
    ReplayBufferSection,
    TrainConfig,
    WandbSection,
)
from rus_coach.losses import CoachedSACLoss
from rus_coach.run import Run, make_train_env
from rus_coach.losses.sac import gradient_step, make_loss, make_optimizers, make_sac_models
from rus_coach.runtime.threads import cores_to_itself, machine_cores, machine_load, use_threads

PAPER_STEPS, PAPER_WARMUP, PAPER_FASTEST_EVERY = 200_000, 2_000, 5_000
TARGETS = {"ratio_vs_sb3": (">=", 1.5), "coaching_costs_over_uncoached": ("<=", 1.12)}
"""Issue 38's targets, judged on the projected 200k-step run."""


# SB3's critics are plain MLPs and its SAC does not clip gradients: our side runs plain critics too (the default
# since issue 16 is LayerNorm critics with per-optimiser clipping), with the joint clip the recorded tables used.
SAME_AS_SB3 = {"agent": {"critic": {**AgentSection().critic, "layer_norm": False}}, "optim": {"grad_clip": "joint"}}


# ---------------------------------------------------------------- 2. the update


def update_benchmark(rounds: int, chunk: int = 10) -> dict:
    """ms per ``CoachedSACLoss`` update, TorchRL's ``SACLoss`` code vs the defaults, regular and coach batches,
    and SB3's update at the same sizes.

    ``rounds`` rounds of ``chunk`` updates of each variant in turn; medians over the rounds.
    """
    cfg = TrainConfig(agent=AgentSection(**SAME_AS_SB3["agent"]), optim=OptimSection(**SAME_AS_SB3["optim"]))
    torch.manual_seed(0)
    env = make_train_env(cfg)
    data = storable(env.rollout(64, break_when_any_done=False), is_coach=False)  # 512 transitions
    coach_rows = data[:128].clone()
    coach_rows.set("is_coach", torch.ones(128, 1, dtype=torch.bool))

    def setup(batched: bool) -> tuple:
        """(loss, optimisers, target updater) of one variant, from the same seed."""
        torch.manual_seed(1)
        actor, qvalue = make_sac_models(env, cfg.agent)
        loss, updater = make_loss(
            actor,
            qvalue,
            cfg.agent,
            cfg.optim,
            loss_class=CoachedSACLoss,
            coach_policy=make_expert_policy(actor, ExpertSection().min_scale),
            kl_coef=1.0,
        )
        loss.batched = loss.batched and batched  # off: SACLoss's own code on the same networks
        return loss, make_optimizers(loss, cfg.optim), updater

    setups = {"torchrl": setup(False), "ours": setup(True)}
    generator = torch.Generator().manual_seed(2)
    batches = {
        "regular": [data[torch.randint(len(data), (256,), generator=generator)] for _ in range(chunk)],
        "coach": [coach_rows] * chunk,
    }

    from stable_baselines3.common.vec_env import DummyVecEnv

    from rus_coach.envs.gym_env import UltrasoundScanGymEnv

    sb3_model = make_sb3(DummyVecEnv([lambda: UltrasoundScanGymEnv("p0", seed=0)]), warmup=400, seed=0)
    sb3_model.learn(total_timesteps=400)  # fills its buffer; no gradient step before learning_starts

    def run(name: str, kind: str) -> float:
        start = time.perf_counter()
        if name == "sb3":
            sb3_model.train(gradient_steps=chunk, batch_size=256)
        else:
            loss, optimizers, updater = setups[name]
            for batch in batches[kind]:
                gradient_step(loss, optimizers, updater, batch, 10.0, joint_clip=True)
        return (time.perf_counter() - start) / chunk

    names = {"regular": [*setups, "sb3"], "coach": list(setups)}
    for kind, kind_names in names.items():  # warm-up
        for name in kind_names:
            run(name, kind)
    times = {(name, kind): [] for kind, kind_names in names.items() for name in kind_names}
    for _ in range(rounds):
        for kind, kind_names in names.items():
            for name in kind_names:
                times[name, kind].append(run(name, kind))
    result = {f"{name}_{kind}_ms": 1e3 * statistics.median(v) for (name, kind), v in times.items()}
    for other in ("torchrl", "sb3"):
        result[f"ours_over_{other}"] = statistics.median(
            a / b for a, b in zip(times["ours", "regular"], times[other, "regular"])
        )
    result.update(
        updates_per_s=1e3 / result["ours_regular_ms"], rounds=rounds, chunk=chunk, batched=setups["ours"][0].batched
    )
    result["profile"] = update_profile(*setups["ours"], batches["regular"])
    return result


def update_profile(loss, optimizers, updater, batches) -> str:
    """torch.profiler's table (top ops by self CPU time) for the default update."""
    import torch.profiler as profiler

    with profiler.profile(activities=[profiler.ProfilerActivity.CPU]) as prof:
        for batch in batches:
            gradient_step(loss, optimizers, updater, batch, 10.0, joint_clip=True)
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=15)


def env_profile(steps: int = 50) -> str:
    """cProfile of the batch-8 training env (physics, imaging, encoder), top functions by own time."""
    import cProfile
    import io
    import pstats

    env = make_train_env(TrainConfig())
    env.rollout(3, break_when_any_done=False)
    profile = cProfile.Profile()
    profile.enable()
    env.rollout(steps, break_when_any_done=False)
    profile.disable()
    text = io.StringIO()
    pstats.Stats(profile, stream=text).sort_stats("tottime").print_stats(15)
    # records hold no absolute paths: the repository's and the installed packages' files by their short names
    root, site = str(Path(__file__).resolve().parents[1]) + "/", str(Path(np.__file__).resolve().parents[1]) + "/"
    return text.getvalue().replace(root, "").replace(site, "")


# ---------------------------------------------------------------- 3. our end-to-end training


def time_env_steps(env, totals: dict) -> None:
    """Make ``env`` (physics, imaging, encoder) add its step and reset time to ``totals['env_s']``."""
    for method in ("_step", "_reset"):
        inner = getattr(env, method)

        def timed(*args, _inner=inner, **kwargs):
            start = time.perf_counter()
            try:
                return _inner(*args, **kwargs)
            finally:
                totals["env_s"] = totals.get("env_s", 0.0) + time.perf_counter() - start

        setattr(env, method, timed)


def train_config(steps: int, warmup: int, coached: bool, seed: int) -> TrainConfig:
    coaching = CoachingConfig(every=warmup if coached else 0)
    # every run on the benchmark's thread count (--threads), like SB3 and the update timing, rather than the
    # load-based choice (which once took the benchmark's own load for another job's and gave its runs one core)
    return TrainConfig(
        total_steps=steps,
        seed=seed,
        num_threads=torch.get_num_threads(),
        env=EnvSection(),
        agent=AgentSection(**SAME_AS_SB3["agent"]),
        collector=CollectorSection(init_random_frames=warmup),
        replay_buffer=ReplayBufferSection(),
        optim=OptimSection(**SAME_AS_SB3["optim"]),
        coaching=coaching,
        logger=LoggerSection(
            video=False, eval_trials=1, checkpoint_every=10 * steps, wandb=WandbSection(mode="disabled")
        ),
    )


def ours(steps: int, warmup: int, coached: bool, seed: int, workdir: Path) -> dict:
    """One ``rus_coach.train`` run in this process; its env-steps/s and where its wall time went."""
    totals: dict = {}
    cfg = train_config(steps, warmup, coached, seed)
    run_dir = Path(tempfile.mkdtemp(dir=workdir, prefix="coached-" if coached else "uncoached-"))
    run = Run.from_config(cfg, run_dir)
    time_env_steps(run.env, totals)
    status = train_module.train(cfg, run_dir, run=run)
    wall = status["train_wall_s"]
    phases = dict(status["phase_s"])
    return {
        "wall_s": wall,
        "env_steps_per_s": steps / wall,
        "phase_s": phases,
        "env_s": totals["env_s"],
        "sessions": status["coaching_sessions"],
        "updates": status["updates"],
        "session_parts_s": session_parts(run_dir),
    }


def session_parts(run_dir: Path) -> dict[str, float]:
    """Mean seconds per session of each of its parts, from the run's ``coaching.csv`` (empty without sessions)."""
    path = run_dir / "coaching.csv"
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        rows = [row for row in csv.DictReader(f) if row.get("coach_rollouts_s")]  # skipped sessions have no parts
    return (
        {part: statistics.mean(float(row[f"coach_{part}_s"]) for row in rows) for part in SESSION_PARTS} if rows else {}
    )


# ---------------------------------------------------------------- 4. Stable-Baselines3


def make_sb3(vec_env, warmup: int, seed: int):
    """SB3 SAC with our networks, batch, buffer, learning rate, Polyak rate, entropy tuning and UTD 1."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger

    # our schedule with 8 cells: per collection 2 steps of each, then 16 updates (UTD 1)
    train_freq, gradient_steps = (2, 16) if vec_env.num_envs == 8 else (1, vec_env.num_envs)
    model = SAC(
        "MlpPolicy",
        vec_env,
        learning_rate=OptimSection().lr,
        buffer_size=ReplayBufferSection().size,
        learning_starts=warmup,
        batch_size=ReplayBufferSection().batch_size,
        tau=0.005,
        gamma=0.99,
        train_freq=train_freq,
        gradient_steps=gradient_steps,
        ent_coef="auto",
        policy_kwargs={"net_arch": [256, 256], "activation_fn": torch.nn.ReLU, "n_critics": 2},
        seed=seed,
        device="cpu",
        verbose=0,
    )
    # a logger of its own: without one, every learn() leaves an empty SB3-<date> folder in the temp directory
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def sb3(steps: int, warmup: int, n_envs: int, seed: int) -> dict:
    """SB3 SAC on ``n_envs`` Gymnasium scanning envs; env-steps/s and its env and gradient time."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from rus_coach.envs.gym_env import UltrasoundScanGymEnv

    totals = {"env_s": 0.0, "train_s": 0.0}

    class Timed(gym.Wrapper):
        def step(self, action):
            start = time.perf_counter()
            try:
                return self.env.step(action)
            finally:
                totals["env_s"] += time.perf_counter() - start

        def reset(self, **kwargs):
            start = time.perf_counter()
            try:
                return self.env.reset(**kwargs)
            finally:
                totals["env_s"] += time.perf_counter() - start

    vec = DummyVecEnv([lambda i=i: Timed(UltrasoundScanGymEnv("p0", seed=seed + i)) for i in range(n_envs)])
    model = make_sb3(vec, warmup, seed)
    train_freq, gradient_steps = model.train_freq.frequency, model.gradient_steps
    inner_train = model.train

    def timed_train(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner_train(*args, **kwargs)
        finally:
            totals["train_s"] += time.perf_counter() - start

    model.train = timed_train
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    wall = time.perf_counter() - start
    updates = int(model._n_updates)
    return {
        "wall_s": wall,
        "env_steps_per_s": steps / wall,
        "env_s": totals["env_s"],
        "train_s": totals["train_s"],
        "updates": updates,
        "n_envs": n_envs,
        "train_freq": train_freq,
        "gradient_steps": gradient_steps,
    }


# ---------------------------------------------------------------- the full-run projection


def full_run(run: dict, steps: int, warmup: int, uncoached_update_ms: float | None = None) -> dict:
    """Per-step costs of a measured run and the wall time of a 200k-step run (2k warm-up) they imply.

    A run's wall time is (per env step) collection, env and bookkeeping for every step plus (per
    env step with updates) the updates after the warm-up; for coached runs also the coaching
    gradient steps, eq. 6's relabelling (inside ``update``) and the sessions. The benchmark's
    runs are short and start updating early, so their warm-up weighs more than in a real run;
    the projection weighs each cost as a 200k-step run does. ``uncoached_update_ms``: a coached
    run's update cost before its first session, taken from the uncoached run of the same round.
    """
    trained = steps - warmup
    if "phase_s" not in run:  # SB3: the env and its gradient steps, everything else per env step
        per_update = run["train_s"] / trained
        per_step = (run["wall_s"] - run["train_s"]) / steps
        hours = (per_step * PAPER_STEPS + per_update * (PAPER_STEPS - PAPER_WARMUP)) / 3600
        return {
            "per_step_ms": 1e3 * per_step,
            "update_ms": 1e3 * per_update,
            "hours": hours,
            "env_steps_per_s": PAPER_STEPS / (3600 * hours),
            "env_share": run["env_s"] / steps * PAPER_STEPS / (3600 * hours),
        }
    phases = run["phase_s"]
    per_step = sum(phases.get(k, 0.0) for k in ("collect", "store", "logging", "checkpoint")) / steps
    update = phases.get("update", 0.0) / trained
    coach_update = phases.get("coach_update", 0.0) / trained
    session = phases.get("coaching", 0.0) / max(run["sessions"], 1)
    if run["sessions"]:  # a session every 5k steps; coaching steps and relabelling from the first one on
        uncoached_update = uncoached_update_ms / 1e3
        seconds = (
            per_step * PAPER_STEPS
            + uncoached_update * (PAPER_FASTEST_EVERY - PAPER_WARMUP)
            + update * (PAPER_STEPS - PAPER_FASTEST_EVERY)
            + coaching_seconds(coach_update, session)
        )
    else:
        seconds = per_step * PAPER_STEPS + update * (PAPER_STEPS - PAPER_WARMUP)
    return {
        "per_step_ms": 1e3 * per_step,
        "update_ms": 1e3 * update,
        "coach_update_ms": 1e3 * coach_update,
        "session_s": session,
        "hours": seconds / 3600,
        "env_steps_per_s": PAPER_STEPS / seconds,
        "env_share": run["env_s"] / steps * PAPER_STEPS / seconds,
    }


def coaching_seconds(coach_update_s: float, session_s: float) -> float:
    """Seconds of coaching's own work in a 200k-step run coached every 5k: its gradient steps (``coach_update_s``
    per env step) from the first session on, and the sessions (``session_s`` each)."""
    return coach_update_s * (PAPER_STEPS - PAPER_FASTEST_EVERY) + session_s * PAPER_STEPS / PAPER_FASTEST_EVERY


def judge(value: float, target: tuple[str, float]) -> bool:
    op, bound = target
    return value >= bound if op == ">=" else value <= bound


def before_cell(before: dict | None, path: tuple, digits: int = 2) -> str:
    """A figure of the ``--before`` record (an earlier commit's, the same machine), '-' where it has none."""
    value = before
    for key in path:
        value = value.get(key) if isinstance(value, dict) else None
    return "-" if value is None else f"{value:.{digits}f}"


def markdown(result: dict, command: str) -> str:
    u, e, f = result["update"], result["end_to_end"], result["full_run"]
    before = result.get("before")
    then = f"`{before['commit'][:7]}`" if before and before.get("commit") else "the `--before` record"
    lines = [
        *record_heading("Training throughput", command, result),
        f"Measured {result['date']} (UTC). Updates: medians of {u['rounds']} interleaved rounds of {u['chunk']}. "
        f"Training: {result['rounds']} rounds of four runs in turn (ours, SB3 8 envs, ours coached, SB3 1 env), "
        f"{result['steps']} env steps each, the first {result['warmup']} random; ratios are medians of the "
        "per-round ratios."
        + (
            f" Beside: {then}, measured {before['date']} on this machine by its own benchmark (`{before['file']}`)."
            if before
            else ""
        ),
        "",
        "## Targets",
        "",
        "Judged on a 200k-step run (2k warm-up, coaching every 5k: the paper's fastest schedule), projected from "
        "the per-step, per-update and per-session costs measured in the runs below (`full_run` in the JSON), "
        "each target's lowest and highest round beside it.",
        "",
        f"| metric | 200k-step run | target | met | rounds (min-max) | {then} |",
        "|---|---|---|---|---|---|",
    ]
    for key, target in TARGETS.items():
        value, spread = result[key], result["target_rounds"][key]
        lines.append(
            f"| `{key}` | {value:.3f} | {target[0]} {target[1]} | {'yes' if judge(value, target) else 'no'} "
            f"| {min(spread):.3f}-{max(spread):.3f} | {before_cell(before, (key,), 3)} |"
        )
    lines += [
        f"| `coached_over_uncoached` (whole runs, drift included) | {result['coached_over_uncoached']:.3f} | "
        f"- | - | - | {before_cell(before, ('coached_over_uncoached',), 3)} |",
        f"| `env_share` | {result['env_share']:.3f} | - | - | - | {before_cell(before, ('env_share',), 3)} |",
        "",
        "## 1. Env steps/s (physics, imaging, quality encoder)",
        "",
        f"| batch | steps/s | {then} |",
        "|---|---|---|",
    ]
    lines += [f"| {b} | {r:.0f} | {before_cell(before, ('env', str(b)), 0)} |" for b, r in result["env"].items()]
    lines += [
        "",
        "## 2. One SAC update (`CoachedSACLoss`, default sizes, fused Adam)",
        "",
        f"| implementation | regular batch 256 (ms) | coach batch 128 (ms) | {then}: its default, regular (ms) |",
        "|---|---|---|---|",
        f"| TorchRL's `SACLoss` code (`batched` off) | {u['torchrl_regular_ms']:.2f} | "
        f"{u['torchrl_coach_ms']:.2f} | - |",
        f"| `BatchedSACLoss` (the default) | {u['ours_regular_ms']:.2f} | {u['ours_coach_ms']:.2f} | "
        f"{before_cell(before, ('update', 'default_regular_ms'))} |",
        f"| Stable-Baselines3 SAC (`model.train`, same sizes) | {u['sb3_regular_ms']:.2f} | - | "
        f"{before_cell(before, ('update', 'sb3_regular_ms'))} |",
        "",
        f"Time per regular update, medians of per-round ratios: ours / TorchRL {u['ours_over_torchrl']:.2f}, "
        f"ours / SB3 {u['ours_over_sb3']:.2f}.",
        "",
        "## 3-4. End-to-end training (the median round)",
        "",
        "| run | env-steps/s | wall (s) | env + encoder | updates | coaching | other | 200k-step run (h) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, run in e.items():
        wall = run["wall_s"]
        if name.startswith("sb3"):
            shares = (run["env_s"] / wall, run["train_s"] / wall, 0.0)
        else:
            p = run["phase_s"]
            shares = (
                run["env_s"] / wall,
                (p.get("update", 0) + p.get("coach_update", 0)) / wall,
                p.get("coaching", 0) / wall,
            )
        lines.append(
            f"| {name} | {run['env_steps_per_s']:.1f} | {wall:.1f} | {shares[0]:.1%} | {shares[1]:.1%} | "
            f"{shares[2]:.1%} | {1 - sum(shares):.1%} | {f[name]['hours']:.2f} |"
        )
    c = f["ours_coached"]
    parts = result["end_to_end"]["ours_coached"].get("session_parts_s") or {}
    in_parts = (
        " (by `coaching.csv`: " + ", ".join(f"{name} {seconds:.2f} s" for name, seconds in parts.items()) + ")"
        if parts
        else ""
    )
    lines += [
        "",
        f"Coached runs: {c['session_s']:.2f} s per session{in_parts}, {c['coach_update_ms']:.2f} ms of "
        f"coaching gradient steps per env step, updates with eq. 6's relabelling {c['update_ms']:.2f} ms per "
        f"env step (uncoached {f['ours']['update_ms']:.2f}). The benchmark runs coach every "
        f"{result['warmup']} steps ({PAPER_FASTEST_EVERY / result['warmup']:.0f}x the paper's fastest rate). "
        "`coaching_costs_over_uncoached` is 1 plus the coached run's coaching gradient steps and sessions, "
        "weighed as in the projection, over the same round's uncoached run (eq. 6's relabelling left out); "
        "`coached_over_uncoached` compares the two runs' whole costs, which drift between them.",
        "",
        "Profiles: `throughput_profile.txt` beside this file.",
        "",
    ]
    return "\n".join(lines)


def read_before(path: Path) -> dict:
    """The figures of an earlier commit's ``throughput.json`` that the table shows beside this run's."""
    record = json.loads(path.read_text())
    keep = {
        key: record.get(key)
        for key in (
            "date",
            "commit",
            "ratio_vs_sb3",
            "coaching_costs_over_uncoached",
            "coached_over_uncoached",
            "env_share",
            "env",
        )
    }
    update = record["update"]  # the default update's time: ours_regular_ms, fused_regular_ms before the rename
    keep["update"] = {
        "default_regular_ms": update.get("ours_regular_ms", update.get("fused_regular_ms")),
        "sb3_regular_ms": update.get("sb3_regular_ms"),
    }
    return {**keep, "file": path.name}


def main() -> None:
    parser = argparse.ArgumentParser(description="Training throughput vs SB3 and TorchRL's plain SAC loss")
    parser.add_argument("--steps", type=int, default=2048, help="env steps per end-to-end run (>= 2 x --warmup)")
    parser.add_argument("--warmup", type=int, default=512, help="random warm-up steps (>= 256, the batch size)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the four end-to-end runs")
    parser.add_argument("--update-rounds", type=int, default=20, help="interleaved rounds of the update timing")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--threads",
        type=int,
        default=machine_cores(),
        help="torch and numba threads of every measurement, ours and SB3's (default: all cores, "
        "as a lone run takes them on an idle machine)",
    )
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"), help="folder for the JSON and md")
    parser.add_argument(
        "--before",
        type=Path,
        default=None,
        help="an earlier commit's throughput.json, measured on this machine: shown beside",
    )
    parser.add_argument("--before-commit", default=None, help="the commit that wrote --before (its JSON may not say)")
    args = parser.parse_args()
    if args.warmup < 256 or args.steps < 2 * args.warmup or args.steps % 16 or args.warmup % 16:
        parser.error(
            f"need --warmup >= 256, --steps >= 2 x --warmup, both multiples of 16 (the collection size); "
            f"got --steps {args.steps} --warmup {args.warmup}"
        )
    if args.rounds < 1 or args.update_rounds < 1:
        parser.error(f"--rounds and --update-rounds must be >= 1, got {args.rounds} and {args.update_rounds}")
    if not 1 <= args.threads <= machine_cores():
        parser.error(f"--threads must be between 1 and this machine's {machine_cores()} cores, got {args.threads}")
    if args.before is not None and not args.before.is_file():
        parser.error(f"--before {args.before}: no such file (an earlier run's throughput.json)")
    try:
        before = read_before(args.before) if args.before else None
    except (ValueError, KeyError) as error:
        parser.error(f"--before {args.before}: not a throughput.json ({error})")
    if before is not None and args.before_commit:
        before["commit"] = before.get("commit") or args.before_commit
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        parser.error("Stable-Baselines3 is missing: pip install -e '.[bench]'")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load = machine_load()  # measured once: the check and the message must name the same load
    # other jobs hold cores: the figures would be theirs as much as ours
    if cores_to_itself(machine_cores(), load) < args.threads:
        print(
            f"warning: other processes are using this machine's cores (load {load:.1f}); the figures "
            f"will be slower than on an idle machine",
            file=sys.stderr,
        )
    use_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    env = {}
    for batch in (1, 16):
        env[batch] = env_rate("p0", batch, steps=100 if batch == 1 else 40, trials=3)[0]
        print(f"env batch {batch}: {env[batch]:.0f} steps/s", flush=True)
    update = update_benchmark(args.update_rounds)
    print(
        f"update: {update['torchrl_regular_ms']:.2f} ms (TorchRL code) -> {update['ours_regular_ms']:.2f} ms",
        flush=True,
    )

    runs = {"ours": [], "sb3_8_envs": [], "ours_coached": [], "sb3_1_env": []}
    with tempfile.TemporaryDirectory() as workdir:
        for round_ in range(args.rounds):
            runs["ours"].append(ours(args.steps, args.warmup, False, args.seed, Path(workdir)))
            runs["sb3_8_envs"].append(sb3(args.steps, args.warmup, 8, args.seed))
            runs["ours_coached"].append(ours(args.steps, args.warmup, True, args.seed, Path(workdir)))
            runs["sb3_1_env"].append(sb3(args.steps, args.warmup, 1, args.seed))
            for name, values in runs.items():
                print(f"round {round_}: {name} {values[-1]['env_steps_per_s']:.1f} env-steps/s", flush=True)
    result = summarise(
        runs,
        env,
        {k: v for k, v in update.items() if not k.startswith("profile")},
        args.steps,
        args.warmup,
        date=time.strftime("%Y-%m-%d %H:%M", time.gmtime()),
        machine=machine(threads=True),
    )
    code = code_version()
    result.update(commit=code["commit"], dirty=code["dirty"], before=before)
    command = "python benchmarks/throughput.py " + " ".join(portable(argument) for argument in sys.argv[1:])
    (out / "throughput.json").write_text(json.dumps(result, indent=2))
    (out / "throughput.md").write_text(markdown(result, command.strip()))
    (out / "throughput_profile.txt").write_text(
        "# Default SAC update (BatchedSACLoss, fused Adam), torch.profiler\n\n"
        + update["profile"]
        + "\n\n# Training env, batch 8 (physics, imaging, quality encoder), cProfile\n\n"
        + env_profile()
    )
    print((out / "throughput.md").read_text())


def target_rounds(full: dict[str, list[dict]]) -> dict[str, list[float]]:
    """Each end-to-end target's value in each round's 200k-step projection (the record's figure is the median)."""
    ours, coached, sb3 = full["ours"], full["ours_coached"], full["sb3_8_envs"]
    return {
        "ratio_vs_sb3": [o["env_steps_per_s"] / b["env_steps_per_s"] for o, b in zip(ours, sb3)],
        "coached_over_uncoached": [c["hours"] / o["hours"] for c, o in zip(coached, ours)],
        "env_share": [o["env_share"] for o in ours],
        "coaching_costs_over_uncoached": coaching_cost_rounds(full),
    }


def coaching_cost_rounds(full: dict[str, list[dict]]) -> list[float]:
    """Per round, 1 + coaching's own costs (its gradient steps and sessions, weighed as in ``full_run``) over the
    same round's uncoached 200k-step run: ``coached_over_uncoached`` as it would be if the coached run's env,
    bookkeeping and regular updates cost what the uncoached run's did (they are the same work but for eq. 6's
    relabelling, which this leaves out). Unlike the target's ratio, it does not carry the two runs' drift."""
    return [
        1.0 + coaching_seconds(coached["coach_update_ms"] / 1e3, coached["session_s"]) / (3600 * uncoached["hours"])
        for coached, uncoached in zip(full["ours_coached"], full["ours"])
    ]


def summarise(
    runs: dict[str, list[dict]], env: dict, update: dict, steps: int, warmup: int, *, date: str, machine: dict
) -> dict:
    """The JSON record of the measured rounds: each run projected to 200k steps, medians of per-round ratios."""
    rounds = len(runs["ours"])
    trained = steps - warmup
    full = {name: [] for name in runs}
    for r in range(rounds):
        uncoached_update_ms = 1e3 * runs["ours"][r]["phase_s"]["update"] / trained
        for name in runs:
            full[name].append(full_run(runs[name][r], steps, warmup, uncoached_update_ms))

    def median_ratio(numerator, denominator) -> float:
        return statistics.median(numerator(r) / denominator(r) for r in range(rounds))

    per_round = target_rounds(full)

    median_round = sorted(range(rounds), key=lambda r: runs["ours"][r]["wall_s"])[(rounds - 1) // 2]
    return {
        "date": date,
        "machine": machine,
        "steps": steps,
        "warmup": warmup,
        "rounds": rounds,
        "ratio_vs_sb3": statistics.median(per_round["ratio_vs_sb3"]),
        "ratio_vs_sb3_measured": median_ratio(
            lambda r: runs["ours"][r]["env_steps_per_s"], lambda r: runs["sb3_8_envs"][r]["env_steps_per_s"]
        ),
        "ratio_vs_sb3_1_env": median_ratio(
            lambda r: full["ours"][r]["env_steps_per_s"], lambda r: full["sb3_1_env"][r]["env_steps_per_s"]
        ),
        "coached_over_uncoached": statistics.median(per_round["coached_over_uncoached"]),
        "coached_over_uncoached_measured": median_ratio(
            lambda r: runs["ours_coached"][r]["wall_s"], lambda r: runs["ours"][r]["wall_s"]
        ),
        "coaching_costs_over_uncoached": statistics.median(per_round["coaching_costs_over_uncoached"]),
        "env_share": statistics.median(per_round["env_share"]),
        "env_share_measured": statistics.median(
            runs["ours"][r]["env_s"] / runs["ours"][r]["wall_s"] for r in range(rounds)
        ),
        "target_rounds": per_round,
        "env": env,
        "update": update,
        "end_to_end": {name: runs[name][median_round] for name in runs},
        "full_run": {name: full[name][median_round] for name in runs},
        "all_rounds": runs,
        "all_full_runs": full,
    }


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
