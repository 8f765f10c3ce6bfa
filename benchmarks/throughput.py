"""Training throughput, side by side with Stable-Baselines3 and with this machine's matrix-multiply rate.

    python benchmarks/throughput.py                                   # ~8 min on a 2-core CPU
    python benchmarks/throughput.py --steps 1024 --rounds 1 --update-rounds 5 --out /tmp/tp   # a quick look

Everything runs in one process, one measurement after another, and comparisons
are interleaved (rounds of each variant in turn, medians of per-round ratios),
so that the ratios hold on a noisy machine. Every measurement, ours and SB3's, runs on
``--threads`` torch and numba threads (default: all cores, what a lone run takes on an
idle machine):

1. env steps/s of the paper's env (physics, B-mode imaging, quality encoder) at batch 1 and 16;
2. SAC updates/s of ``CoachedSACLoss`` at the default sizes (a regular batch of 256 and a
   coach batch of 128): TorchRL's ``SACLoss`` code with foreach Adam (``agent.fused_loss=false
   optim.fused_adam=false``), the fused terms through autograd op by op (``hand_backward=False``,
   the default until issue 20), the hand-written MLP backward in Python (``agent.native_loss=false``)
   and the defaults (the C++ step of ``rus_coach/losses/native_sac.cpp``); the update's FLOPs over the
   dense matmul rate measured beside each round at the update's own layer shape (256 x 256 x 256):
   the fraction of this CPU's matmul speed the update reaches (the median of the rounds' fractions);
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
warm-up and coach 10x more often than the paper's fastest schedule; the measured ratios of
the runs themselves are reported beside them. Writes ``<out>/throughput.json`` (``ratio_vs_sb3``,
``coached_over_uncoached`` (with ``coaching_costs_over_uncoached``: coaching's own costs alone), ``env_share``,
``update_matmul_fraction``, ``update_overhead_ms`` (the same update at trivial sizes: its Python, dispatch and
autograd time) with ``overhead_free_matmul_fraction`` (what the kernels alone would reach),
``matmul_sequence_fraction`` (the update's own matrix products run back to back with nothing else: the most any
update of these shapes could reach), the raw figures and the machine), ``<out>/throughput.md`` and
``<out>/throughput_profile.txt`` (torch.profiler of the update, cProfile of the env). SB3 is a benchmark dependency
only: ``pip install -e '.[bench]'``.
"""

from __future__ import annotations

import argparse
import csv
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

import rus_coach.rendering  # noqa: F401  (must precede mujoco: picks the GL backend)

import numpy as np
import torch
from torch.utils._python_dispatch import TorchDispatchMode
from torch.utils.flop_counter import flop_registry

from env_throughput import measure as env_rate

import rus_coach.train as train_module
from rus_coach.coaching.config import CoachingConfig, ExpertSection
from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import SESSION_PARTS, storable
from rus_coach.config import (AgentSection, CollectorSection, EnvSection, LoggerSection, OptimSection,
                              ReplayBufferSection, TrainConfig, WandbSection)
from rus_coach.losses import CoachedSACLoss
from rus_coach.run import Run, make_train_env
from rus_coach.losses.sac import gradient_step, make_loss, make_optimizers, make_sac_models
from rus_coach.threads import cores_to_itself, machine_cores, machine_load, use_threads

PAPER_STEPS, PAPER_WARMUP, PAPER_FASTEST_EVERY = 200_000, 2_000, 5_000
TARGETS = {"ratio_vs_sb3": (">=", 1.6), "coached_over_uncoached": ("<=", 1.10), "env_share": ("<=", 0.15),
           "update_matmul_fraction": (">=", 0.50), "coached_run_minutes": ("<=", 40.0)}
"""Issue 20's targets, judged on the projected 200k-step run (the update's fraction on its own timing)."""


# SB3's critics are plain MLPs and its SAC does not clip gradients: our side runs plain critics too (the default
# since issue 16 is LayerNorm critics with per-optimiser clipping), with the joint clip the recorded tables used.
SAME_AS_SB3 = {"agent": {"critic_layer_norm": False}, "optim": {"grad_clip": "joint"}}
TINY_UPDATE = {"hidden_sizes": (8, 8), "batch": 4}
"""The update timed at trivial sizes for its overhead (``update_overhead_ms``)."""


def machine() -> dict:
    import os

    import numba

    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpu_model": cpu_model(), "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "cpus": os.cpu_count(), "torch_threads": torch.get_num_threads(),
            "numba_threads": numba.get_num_threads(), "torch": torch.__version__,
            "python": platform.python_version()}


def cpu_model() -> str:
    """The CPU's model name as the kernel reports it (/proc/cpuinfo), or platform's processor elsewhere: the
    machines this benchmark runs on change between sessions, and the matmul rate with them."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


# ---------------------------------------------------------------- 2. the update against the matmul rate

def matmul_rate(size: tuple[int, int, int] = (256, 256, 256), seconds: float = 1.0) -> float:
    """Dense FLOP/s of ``torch.matmul`` on [m, k] x [k, n] (the best of five timed loops)."""
    m, k, n = size
    return 2 * m * k * n / matmul_sequence_s([((m, k), (k, n))], seconds)


def memory_bandwidth(megabytes: int = 16, seconds: float = 0.1) -> float:
    """Bytes/s of ``copy_`` between two float tensors of ``megabytes`` each, beyond a core's caches (bytes read
    plus written; the best of five timed loops): the machine's memory phase, which slows the update's passes
    (and the env, and TorchRL's update) while the in-cache matmul rate stays put (docs/performance.md)."""
    source = torch.empty(megabytes * 2**20 // 4).normal_(generator=torch.Generator().manual_seed(0))
    target = torch.empty_like(source)
    target.copy_(source)
    loops = max(int(seconds / 5 / 1e-3), 2)  # about 1 ms per copy at 30 GB/s
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(loops):
            target.copy_(source)
        best = min(best, (time.perf_counter() - start) / loops)
    return 2 * source.numel() * 4 / best


class CountFlops(TorchDispatchMode):
    """Matmul FLOPs of everything run inside, backward included (torch's flop formulas; ``FlopCounterMode``'s
    module tracker cannot walk TensorDict parameter containers)."""

    def __init__(self) -> None:
        super().__init__()
        self.flops = 0
        self.products: list[tuple[tuple, tuple]] = []
        """The operand shapes of each matrix product run inside, in order (``matmul_sequence_ms``)."""

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        if func._overloadpacket in flop_registry:
            self.flops += flop_registry[func._overloadpacket](*args, **kwargs, out_val=out)
            operands = args[1:3] if func._overloadpacket in (torch.ops.aten.addmm, torch.ops.aten.baddbmm) \
                else args[:2]
            if all(isinstance(t, torch.Tensor) and t.dim() in (2, 3) for t in operands):
                self.products.append(tuple(tuple(t.shape) for t in operands))
        return out


def matmul_sequence_s(products: list[tuple[tuple, tuple]], seconds: float = 1.0) -> float:
    """Seconds to run these matrix products back to back on contiguous random operands, nothing else in
    between (the best of five timed loops of about ``seconds`` / 5 each); for the update's products, the floor
    of its time."""
    generator = torch.Generator().manual_seed(0)  # not the global stream: the update timing's draws stay put
    pairs = [(torch.randn(a, generator=generator), torch.randn(b, generator=generator)) for a, b in products]

    def run() -> None:
        for a, b in pairs:
            torch.matmul(a, b)

    for _ in range(20):
        run()
    start, loops = time.perf_counter(), 0
    while time.perf_counter() - start < 0.1:
        run()
        loops += 1
    loops = max(loops * int(seconds / 0.1) // 5, 10)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(loops):
            run()
        best = min(best, (time.perf_counter() - start) / loops)
    return best


def update_benchmark(rounds: int, chunk: int = 10) -> dict:
    """ms per ``CoachedSACLoss`` update, TorchRL's code vs the defaults, regular and coach batches; FLOPs.

    ``rounds`` rounds of ``chunk`` updates of each variant in turn; medians over the rounds.
    """
    cfg = TrainConfig(agent=AgentSection(**SAME_AS_SB3["agent"]), optim=OptimSection(**SAME_AS_SB3["optim"]))
    torch.manual_seed(0)
    env = make_train_env(cfg)
    data = storable(env.rollout(64, break_when_any_done=False), is_coach=False)  # 512 transitions
    coach_rows = data[:128].clone()
    coach_rows.set("is_coach", torch.ones(128, 1, dtype=torch.bool))
    def setup(fused_loss: bool, fused_adam: bool, hand_backward: bool | None, native: bool = True,
              **agent) -> tuple:
        """(loss, optimisers, target updater) of one variant, from the same seed."""
        agent = AgentSection(**{**SAME_AS_SB3["agent"], "fused_loss": fused_loss, "native_loss": native, **agent})
        torch.manual_seed(1)
        actor, qvalue = make_sac_models(env, agent)
        loss, updater = make_loss(actor, qvalue, agent, cfg.optim, loss_class=CoachedSACLoss,
                                  coach_policy=make_expert_policy(actor, ExpertSection().min_scale), kl_coef=1.0,
                                  **({} if hand_backward is None else {"hand_backward": hand_backward}))
        return loss, make_optimizers(loss, OptimSection(fused_adam=fused_adam, **SAME_AS_SB3["optim"])), updater

    # TorchRL's code; the fused terms through autograd op by op (the default until issue 20); the hand-written
    # backward in Python (the default until the C++ step); the defaults; and
    # the defaults at trivial sizes (hidden 8, batch 4): the same calls with kernels of a few microseconds, so
    # its time stands for the update's Python, dispatch and autograd overhead (an estimate)
    setups = {"torchrl": setup(False, False, None), "fused_autograd": setup(True, True, False),
              "fused_python": setup(True, True, True, native=False), "fused": setup(True, True, True),
              "fused_tiny": setup(True, True, True, hidden_sizes=list(TINY_UPDATE["hidden_sizes"]))}
    generator = torch.Generator().manual_seed(2)
    batches = {"regular": [data[torch.randint(len(data), (256,), generator=generator)] for _ in range(chunk)],
               "coach": [coach_rows] * chunk,
               "tiny": [data[torch.randint(len(data), (TINY_UPDATE["batch"],), generator=generator)]
                        for _ in range(chunk)]}

    from stable_baselines3.common.vec_env import DummyVecEnv

    from rus_coach.scanning.gym_env import UltrasoundScanGymEnv

    sb3_model = make_sb3(DummyVecEnv([lambda: UltrasoundScanGymEnv("p0", seed=0)]), warmup=400, seed=0)
    sb3_model.learn(total_timesteps=400)  # fills its buffer; no gradient step before learning_starts

    def run(name: str, kind: str) -> float:
        start = time.perf_counter()
        if name == "sb3":
            sb3_model.train(gradient_steps=chunk, batch_size=256)
        else:
            loss, optimizers, updater = setups[name]
            for batch in batches[kind]:
                gradient_step(loss, optimizers, updater, batch, 10.0, "joint")
        return (time.perf_counter() - start) / chunk

    full_size = [name for name in setups if name != "fused_tiny"]
    names = {"regular": [*full_size, "sb3"], "coach": full_size, "tiny": ["fused_tiny"]}
    for kind, kind_names in names.items():  # warm-up
        for name in kind_names:
            run(name, kind)
    loss, optimizers, updater = setups["fused"]
    with CountFlops() as counter:  # one more update of the defaults: its FLOPs and its products' shapes
        gradient_step(loss, optimizers, updater, batches["regular"][0], 10.0, "joint")
    flops = counter.flops
    times = {(name, kind): [] for kind, kind_names in names.items() for name in kind_names}
    rates = []  # the matmul rate beside each round: the rate and the update under the same conditions
    sequences = []  # and the update's own products back to back
    bandwidths = []  # and the memory phase (a copy beyond the caches)
    for _ in range(rounds):
        rates.append(matmul_rate(seconds=0.2))
        bandwidths.append(memory_bandwidth())
        sequences.append(matmul_sequence_s(counter.products, seconds=0.2))
        for kind, kind_names in names.items():
            for name in kind_names:
                times[name, kind].append(run(name, kind))

    def fraction_rounds(name: str) -> list[float]:
        """The update's FLOPs over the matmul rate of its round, per round."""
        return [flops / rate / t for rate, t in zip(rates, times[name, "regular"])]

    def fraction(name: str) -> float:
        return statistics.median(fraction_rounds(name))

    result = {f"{name}_{kind}_ms": 1e3 * statistics.median(v) for (name, kind), v in times.items()}
    result["fused_over_torchrl"] = statistics.median(
        f / t for f, t in zip(times["fused", "regular"], times["torchrl", "regular"]))
    result["fused_over_fused_autograd"] = statistics.median(
        f / t for f, t in zip(times["fused", "regular"], times["fused_autograd", "regular"]))
    result["fused_over_fused_python"] = statistics.median(
        f / t for f, t in zip(times["fused", "regular"], times["fused_python", "regular"]))
    result["native_loss"] = setups["fused"][0].native
    result["fused_over_sb3"] = statistics.median(
        f / t for f, t in zip(times["fused", "regular"], times["sb3", "regular"]))
    result.update(flops_per_update=flops, matmul_flops_per_s=statistics.median(rates),
                  matmul_flops_per_s_rounds=rates, matmul_shape=[256, 256, 256],
                  matmul_1024_flops_per_s=matmul_rate((1024, 1024, 1024), seconds=0.5),
                  memory_bytes_per_s=statistics.median(bandwidths), memory_bytes_per_s_rounds=bandwidths,
                  updates_per_s=1e3 / result["fused_regular_ms"], rounds=rounds, chunk=chunk)
    result["update_matmul_fraction"] = fraction("fused")
    result["update_matmul_fraction_rounds"] = fraction_rounds("fused")
    result["torchrl_update_matmul_fraction"] = fraction("torchrl")
    result["fused_autograd_update_matmul_fraction"] = fraction("fused_autograd")
    result["fused_python_update_matmul_fraction"] = fraction("fused_python")
    result["sb3_update_matmul_fraction"] = fraction("sb3")
    # the update's matmuls alone, back to back, against the same rate: the highest fraction the update could
    # reach with no other work at all (its products are not all of the 256 x 256 x 256 shape)
    result["matmul_sequence_ms"] = 1e3 * statistics.median(sequences)
    result["matmul_sequence_fraction"] = statistics.median(flops / rate / t for rate, t in zip(rates, sequences))
    result["matmul_products_per_update"] = len(counter.products)
    result["update_overhead_ms"] = 1e3 * statistics.median(times["fused_tiny", "tiny"])
    # the fraction the default update's kernels would reach with none of that overhead around them: an estimate
    # of what removing Python and dispatch alone (a compiled update) could give (rounds where noise left no
    # kernel time are skipped)
    kernel_fractions = [flops / rate / (t - tiny)
                        for rate, t, tiny in zip(rates, times["fused", "regular"], times["fused_tiny", "tiny"])
                        if t > tiny]
    result["overhead_free_matmul_fraction"] = statistics.median(kernel_fractions) if kernel_fractions \
        else float("nan")
    result["tiny_update"] = dict(TINY_UPDATE)
    result["profile"] = update_profile(*setups["fused"], batches["regular"])
    result["profile_before"] = update_profile(*setups["fused_python"], batches["regular"])
    return result


def update_profile(loss, optimizers, updater, batches) -> str:
    """torch.profiler's table (top ops by self CPU time) for the default update."""
    import torch.profiler as profiler

    with profiler.profile(activities=[profiler.ProfilerActivity.CPU]) as prof:
        for batch in batches:
            gradient_step(loss, optimizers, updater, batch, 10.0, "joint")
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
    return TrainConfig(total_steps=steps, seed=seed, num_threads=torch.get_num_threads(),
                       env=EnvSection(), agent=AgentSection(**SAME_AS_SB3["agent"]),
                       collector=CollectorSection(init_random_frames=warmup), replay_buffer=ReplayBufferSection(),
                       optim=OptimSection(**SAME_AS_SB3["optim"]), coaching=coaching,
                       logger=LoggerSection(video=False, eval_trials=1, checkpoint_every=10 * steps,
                                            wandb=WandbSection(mode="disabled")))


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
    return {"wall_s": wall, "env_steps_per_s": steps / wall, "phase_s": phases, "env_s": totals["env_s"],
            "sessions": status["coaching_sessions"], "updates": status["updates"],
            "session_parts_s": session_parts(run_dir)}


def session_parts(run_dir: Path) -> dict[str, float]:
    """Mean seconds per session of each of its parts, from the run's ``coaching.csv`` (empty without sessions)."""
    path = run_dir / "coaching.csv"
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        rows = [row for row in csv.DictReader(f) if row.get("coach_rollouts_s")]  # skipped sessions have no parts
    return {part: statistics.mean(float(row[f"coach_{part}_s"]) for row in rows) for part in SESSION_PARTS} if rows \
        else {}


# ---------------------------------------------------------------- 4. Stable-Baselines3

def make_sb3(vec_env, warmup: int, seed: int):
    """SB3 SAC with our networks, batch, buffer, learning rate, Polyak rate, entropy tuning and UTD 1."""
    from stable_baselines3 import SAC
    from stable_baselines3.common.logger import Logger

    # our schedule with 8 cells: per collection 2 steps of each, then 16 updates (UTD 1)
    train_freq, gradient_steps = (2, 16) if vec_env.num_envs == 8 else (1, vec_env.num_envs)
    model = SAC("MlpPolicy", vec_env, learning_rate=OptimSection().lr, buffer_size=ReplayBufferSection().size,
                learning_starts=warmup, batch_size=ReplayBufferSection().batch_size, tau=0.005, gamma=0.99,
                train_freq=train_freq, gradient_steps=gradient_steps, ent_coef="auto",
                policy_kwargs={"net_arch": [256, 256], "activation_fn": torch.nn.ReLU, "n_critics": 2},
                seed=seed, device="cpu", verbose=0)
    # a logger of its own: without one, every learn() leaves an empty SB3-<date> folder in the temp directory
    model.set_logger(Logger(folder=None, output_formats=[]))
    return model


def sb3(steps: int, warmup: int, n_envs: int, seed: int) -> dict:
    """SB3 SAC on ``n_envs`` Gymnasium scanning envs; env-steps/s and its env and gradient time."""
    import gymnasium as gym
    from stable_baselines3.common.vec_env import DummyVecEnv

    from rus_coach.scanning.gym_env import UltrasoundScanGymEnv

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
    return {"wall_s": wall, "env_steps_per_s": steps / wall, "env_s": totals["env_s"], "train_s": totals["train_s"],
            "updates": updates, "n_envs": n_envs, "train_freq": train_freq, "gradient_steps": gradient_steps}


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
        return {"per_step_ms": 1e3 * per_step, "update_ms": 1e3 * per_update, "hours": hours,
                "env_steps_per_s": PAPER_STEPS / (3600 * hours), "env_share": run["env_s"] / steps * PAPER_STEPS
                / (3600 * hours)}
    phases = run["phase_s"]
    per_step = sum(phases.get(k, 0.0) for k in ("collect", "store", "logging", "checkpoint")) / steps
    update = phases.get("update", 0.0) / trained
    coach_update = phases.get("coach_update", 0.0) / trained
    session = phases.get("coaching", 0.0) / max(run["sessions"], 1)
    if run["sessions"]:  # a session every 5k steps; coaching steps and relabelling from the first one on
        uncoached_update = uncoached_update_ms / 1e3
        seconds = (per_step * PAPER_STEPS + uncoached_update * (PAPER_FASTEST_EVERY - PAPER_WARMUP)
                   + update * (PAPER_STEPS - PAPER_FASTEST_EVERY) + coaching_seconds(coach_update, session))
    else:
        seconds = per_step * PAPER_STEPS + update * (PAPER_STEPS - PAPER_WARMUP)
    return {"per_step_ms": 1e3 * per_step, "update_ms": 1e3 * update, "coach_update_ms": 1e3 * coach_update,
            "session_s": session, "hours": seconds / 3600, "env_steps_per_s": PAPER_STEPS / seconds,
            "env_share": run["env_s"] / steps * PAPER_STEPS / seconds}


def coaching_seconds(coach_update_s: float, session_s: float) -> float:
    """Seconds of coaching's own work in a 200k-step run coached every 5k: its gradient steps (``coach_update_s``
    per env step) from the first session on, and the sessions (``session_s`` each)."""
    return coach_update_s * (PAPER_STEPS - PAPER_FASTEST_EVERY) + session_s * PAPER_STEPS / PAPER_FASTEST_EVERY


def judge(value: float, target: tuple[str, float]) -> bool:
    op, bound = target
    return value >= bound if op == ">=" else value <= bound


def rate_rounds(update: dict) -> str:
    """The per-round matmul rates' range, where the record has them (the fraction is taken round by round)."""
    rates = update.get("matmul_flops_per_s_rounds")
    if not rates:
        return ""
    return (f", the median of one measurement beside each round ({min(rates) / 1e9:.0f}-{max(rates) / 1e9:.0f} "
            "GFLOP/s), each round's update against its own")


def bandwidth_sentence(u: dict) -> str:
    """The memory phase beside the rounds, where the record has it (records before it do not)."""
    rounds = u.get("memory_bytes_per_s_rounds")
    if not rounds:
        return ""
    return (f" Memory copy beyond the caches (16 MiB, read plus written) beside each round: "
            f"{u['memory_bytes_per_s'] / 1e9:.0f} GB/s ({min(rounds) / 1e9:.0f}-{max(rounds) / 1e9:.0f}), the "
            "machine's memory phase, which the update's passes follow and the matmul rate does not.")


def overhead_lines(u: dict) -> list[str]:
    """The overhead paragraph, where the record has the tiny update (records before it do not)."""
    if "update_overhead_ms" not in u:
        return []
    tiny = u["tiny_update"]
    return [f"Overhead: the same update at hidden {tiny['hidden_sizes'][0]}, batch {tiny['batch']} (the same calls, "
            f"trivial kernels) takes {u['update_overhead_ms']:.2f} ms; without it the default update's kernels "
            f"would reach about {u['overhead_free_matmul_fraction']:.2f} of the matmul rate (median of the "
            "per-round figures): "
            + ("what the update's kernels would reach with none of the Python, dispatch and optimiser calls that "
               "remain around the C++ step " if u.get("native_loss") else
               "about what a compiled update that leaves the kernels as they are could give ")
            + "(an estimate: the tiny update stands for the overhead, which the full-size kernels' threading and "
            "allocations may add to).", ""]


def sequence_lines(u: dict) -> list[str]:
    """The matmul-floor paragraph, where the record has it (records before it do not)."""
    if "matmul_sequence_ms" not in u:
        return []
    return [f"The update's {u['matmul_products_per_update']} matrix products alone, back to back on contiguous "
            f"operands of their shapes, take {u['matmul_sequence_ms']:.2f} ms: "
            f"{u['matmul_sequence_fraction']:.2f} of the matmul rate (median of the per-round figures), the "
            "fraction an update with no other work at all would reach.", ""]


def coaching_costs_sentence(result: dict) -> str:
    """Coaching's own costs over the uncoached run, where the record has them (records before it do not)."""
    if "coaching_costs_over_uncoached" not in result:
        return ""
    rounds = result["coaching_costs_over_uncoached_rounds"]
    return (f" Coaching's own costs (its gradient steps and sessions, weighed as in the projection) over the same "
            f"round's uncoached run: {result['coaching_costs_over_uncoached']:.3f} (rounds {min(rounds):.3f}-"
            f"{max(rounds):.3f}), what `coached_over_uncoached` would be if the coached run's env, bookkeeping and "
            "regular updates cost what the uncoached run's did (eq. 6's relabelling left out); the target's figure "
            "compares the two runs' whole costs, which drift between them.")


def markdown(result: dict, command: str) -> str:
    m, u, e, f = result["machine"], result["update"], result["end_to_end"], result["full_run"]
    lines = [
        "# Training throughput", "",
        f"Command: `{command}`  ", f"Machine: {m['processor']}, "
        + (f"{m['cpu_model']} (torch's {m['cpu_capability']} kernels), " if "cpu_model" in m else "")
        + f"{m['cpus']} CPUs, torch {m['torch']} "
        f"({m['torch_threads']} threads), Python {m['python']}, {m['platform']}  ",
        f"Measured {result['date']} (UTC). Updates: medians of {u['rounds']} interleaved rounds of {u['chunk']}. "
        f"Training: {result['rounds']} rounds of four runs in turn (ours, SB3 8 envs, ours coached, SB3 1 env), "
        f"{result['steps']} env steps each, the first {result['warmup']} random; ratios are medians of the "
        "per-round ratios.", "",
        "## Targets", "",
        "Judged on a 200k-step run (2k warm-up, coaching every 5k: the paper's fastest schedule), projected from "
        "the per-step, per-update and per-session costs measured in the runs below (`full_run` in the JSON); "
        "each target's lowest and highest round beside it (the median is the record's figure); the runs' own "
        "figures are in the last column.", "",
        "| metric | 200k-step run | target | met | rounds (min-max) | benchmark runs |", "|---|---|---|---|---|---|"]
    spreads = {**result.get("target_rounds", {}), "update_matmul_fraction": u.get("update_matmul_fraction_rounds")}
    measured = {"ratio_vs_sb3": result["ratio_vs_sb3_measured"],
                "coached_over_uncoached": result["coached_over_uncoached_measured"],
                "env_share": result["env_share_measured"], "update_matmul_fraction": result["update_matmul_fraction"],
                "coached_run_minutes": float("nan")}
    for key, target in TARGETS.items():
        value = result[key]
        spread = spreads.get(key)
        lines.append(f"| `{key}` | {value:.3f} | {target[0]} {target[1]} | {'yes' if judge(value, target) else 'no'} "
                     f"| {f'{min(spread):.3f}-{max(spread):.3f}' if spread else '-'} "
                     f"| {'-' if measured[key] != measured[key] else f'{measured[key]:.3f}'} |")
    lines += ["", "## 1. Env steps/s (physics, imaging, quality encoder)", "", "| batch | steps/s |", "|---|---|"]
    lines += [f"| {b} | {r:.0f} |" for b, r in result["env"].items()]
    lines += ["", "## 2. One SAC update (`CoachedSACLoss`, default sizes)", "",
              "| implementation | regular batch 256 (ms) | coach batch 128 (ms) | fraction of matmul rate |",
              "|---|---|---|---|",
              f"| TorchRL `SACLoss` code, foreach Adam (before) | {u['torchrl_regular_ms']:.2f} | "
              f"{u['torchrl_coach_ms']:.2f} | {u['torchrl_update_matmul_fraction']:.2f} |",
              f"| `FusedSACLoss` through autograd op by op, fused Adam (`hand_backward=False`) | "
              f"{u['fused_autograd_regular_ms']:.2f} | {u['fused_autograd_coach_ms']:.2f} | "
              f"{u['fused_autograd_update_matmul_fraction']:.2f} |",
              *([f"| `FusedSACLoss`, hand-written MLP backward in Python, fused Adam (`agent.native_loss=false`) | "
                 f"{u['fused_python_regular_ms']:.2f} | {u['fused_python_coach_ms']:.2f} | "
                 f"{u['fused_python_update_matmul_fraction']:.2f} |"] if "fused_python_regular_ms" in u else []),
              f"| `FusedSACLoss`, {'the C++ step (`native_sac.cpp`)' if u.get('native_loss') else 'hand-written MLP backward'}"
              f", fused Adam (defaults) | {u['fused_regular_ms']:.2f} | "
              f"{u['fused_coach_ms']:.2f} | {u['update_matmul_fraction']:.2f} |",
              f"| Stable-Baselines3 SAC (`model.train`, same sizes) | {u['sb3_regular_ms']:.2f} | - | "
              f"{u['sb3_update_matmul_fraction']:.2f} |", "",
              f"Time per regular update, medians of per-round ratios: fused / TorchRL {u['fused_over_torchrl']:.2f}, "
              + (f"defaults / autograd op by op {u['fused_over_fused_autograd']:.2f}, C++ step / Python "
                 f"{u['fused_over_fused_python']:.2f}, " if "fused_over_fused_python" in u else
                 f"hand-written backward / autograd {u['fused_over_fused_autograd']:.2f}, ")
              + f"fused / SB3 {u['fused_over_sb3']:.2f}. "
              f"{u['flops_per_update'] / 1e9:.3f} GFLOP per regular update (forward and backward matmuls); matmul "
              f"rate {u['matmul_flops_per_s'] / 1e9:.0f} GFLOP/s at 256x256x256, the update's layer shape"
              f"{rate_rounds(u)}; {u['matmul_1024_flops_per_s'] / 1e9:.0f} GFLOP/s at 1024^3, measured once."
              + bandwidth_sentence(u), "",
              *overhead_lines(u), *sequence_lines(u),
              "## 3-4. End-to-end training (the median round)", "",
              "| run | env-steps/s | wall (s) | env + encoder | updates | coaching | other | 200k-step run (h) |",
              "|---|---|---|---|---|---|---|---|"]
    for name, run in e.items():
        wall = run["wall_s"]
        if name.startswith("sb3"):
            shares = (run["env_s"] / wall, run["train_s"] / wall, 0.0)
        else:
            p = run["phase_s"]
            shares = (run["env_s"] / wall, (p.get("update", 0) + p.get("coach_update", 0)) / wall,
                      p.get("coaching", 0) / wall)
        lines.append(f"| {name} | {run['env_steps_per_s']:.1f} | {wall:.1f} | {shares[0]:.1%} | {shares[1]:.1%} | "
                     f"{shares[2]:.1%} | {1 - sum(shares):.1%} | {f[name]['hours']:.2f} |")
    c = f["ours_coached"]
    parts = result["end_to_end"]["ours_coached"].get("session_parts_s") or {}
    in_parts = (" (by `coaching.csv`: " + ", ".join(f"{name} {seconds:.2f} s" for name, seconds in parts.items()) + ")"
                if parts else "")
    lines += ["", f"Coached runs: {c['session_s']:.2f} s per session{in_parts}, {c['coach_update_ms']:.2f} ms of "
              f"coaching gradient steps per env step, updates with eq. 6's relabelling {c['update_ms']:.2f} ms per env "
              "step "
              f"(uncoached {f['ours']['update_ms']:.2f}). The benchmark runs coach every {result['warmup']} steps "
              f"({PAPER_FASTEST_EVERY / result['warmup']:.0f}x the paper's fastest rate)."
              + coaching_costs_sentence(result), "",
              "Profiles: `throughput_profile.txt` beside this file.", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description="Training throughput vs SB3 and the machine's matmul rate")
    parser.add_argument("--steps", type=int, default=2048, help="env steps per end-to-end run (>= 2 x --warmup)")
    parser.add_argument("--warmup", type=int, default=512, help="random warm-up steps (>= 256, the batch size)")
    parser.add_argument("--rounds", type=int, default=3, help="rounds of the four end-to-end runs")
    parser.add_argument("--update-rounds", type=int, default=20, help="interleaved rounds of the update timing")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=machine_cores(),
                        help="torch and numba threads of every measurement, ours and SB3's (default: all cores, "
                             "as a lone run takes them on an idle machine)")
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"), help="folder for the JSON and md")
    args = parser.parse_args()
    if args.warmup < 256 or args.steps < 2 * args.warmup or args.steps % 16 or args.warmup % 16:
        parser.error(f"need --warmup >= 256, --steps >= 2 x --warmup, both multiples of 16 (the collection size); "
                     f"got --steps {args.steps} --warmup {args.warmup}")
    if args.rounds < 1 or args.update_rounds < 1:
        parser.error(f"--rounds and --update-rounds must be >= 1, got {args.rounds} and {args.update_rounds}")
    if not 1 <= args.threads <= machine_cores():
        parser.error(f"--threads must be between 1 and this machine's {machine_cores()} cores, got {args.threads}")
    try:
        import stable_baselines3  # noqa: F401
    except ImportError:
        parser.error("Stable-Baselines3 is missing: pip install -e '.[bench]'")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    load = machine_load()  # measured once: the check and the message must name the same load
    # other jobs hold cores: the figures would be theirs as much as ours
    if cores_to_itself(machine_cores(), load) < args.threads:
        print(f"warning: other processes are using this machine's cores (load {load:.1f}); the figures "
              f"will be slower than on an idle machine", file=sys.stderr)
    use_threads(args.threads)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    env = {}
    for batch in (1, 16):
        env[batch] = env_rate("p0", batch, steps=100 if batch == 1 else 40, trials=3)[0]
        print(f"env batch {batch}: {env[batch]:.0f} steps/s", flush=True)
    update = update_benchmark(args.update_rounds)
    print(f"update: {update['torchrl_regular_ms']:.2f} ms (TorchRL code) -> {update['fused_regular_ms']:.2f} ms; "
          f"matmul fraction {update['update_matmul_fraction']:.2f}", flush=True)

    runs = {"ours": [], "sb3_8_envs": [], "ours_coached": [], "sb3_1_env": []}
    with tempfile.TemporaryDirectory() as workdir:
        for round_ in range(args.rounds):
            runs["ours"].append(ours(args.steps, args.warmup, False, args.seed, Path(workdir)))
            runs["sb3_8_envs"].append(sb3(args.steps, args.warmup, 8, args.seed))
            runs["ours_coached"].append(ours(args.steps, args.warmup, True, args.seed, Path(workdir)))
            runs["sb3_1_env"].append(sb3(args.steps, args.warmup, 1, args.seed))
            for name, values in runs.items():
                print(f"round {round_}: {name} {values[-1]['env_steps_per_s']:.1f} env-steps/s", flush=True)
    result = summarise(runs, env, {k: v for k, v in update.items() if not k.startswith("profile")}, args.steps,
                       args.warmup,
                       date=time.strftime("%Y-%m-%d %H:%M", time.gmtime()), machine=machine())
    command = "python benchmarks/throughput.py " + " ".join(sys.argv[1:])
    (out / "throughput.json").write_text(json.dumps(result, indent=2))
    (out / "throughput.md").write_text(markdown(result, command.strip()))
    (out / "throughput_profile.txt").write_text(
        "# Default SAC update (FusedSACLoss by the C++ step, fused Adam), torch.profiler\n\n"
        + update["profile"]
        + "\n\n# Before: the hand-written MLP backward in Python (agent.native_loss=false), torch.profiler\n\n"
        + update["profile_before"]
        + "\n\n# Training env, batch 8 (physics, imaging, quality encoder), cProfile\n\n" + env_profile())
    print((out / "throughput.md").read_text())


def target_rounds(full: dict[str, list[dict]]) -> dict[str, list[float]]:
    """Each end-to-end target's value in each round's 200k-step projection (the record's figure is the median)."""
    ours, coached, sb3 = full["ours"], full["ours_coached"], full["sb3_8_envs"]
    return {"ratio_vs_sb3": [o["env_steps_per_s"] / b["env_steps_per_s"] for o, b in zip(ours, sb3)],
            "coached_over_uncoached": [c["hours"] / o["hours"] for c, o in zip(coached, ours)],
            "env_share": [o["env_share"] for o in ours],
            "coached_run_minutes": [60 * c["hours"] for c in coached]}


def coaching_cost_rounds(full: dict[str, list[dict]]) -> list[float]:
    """Per round, 1 + coaching's own costs (its gradient steps and sessions, weighed as in ``full_run``) over the
    same round's uncoached 200k-step run: ``coached_over_uncoached`` as it would be if the coached run's env,
    bookkeeping and regular updates cost what the uncoached run's did (they are the same work but for eq. 6's
    relabelling, which this leaves out). Unlike the target's ratio, it does not carry the two runs' drift."""
    return [1.0 + coaching_seconds(coached["coach_update_ms"] / 1e3, coached["session_s"]) / (3600 * uncoached["hours"])
            for coached, uncoached in zip(full["ours_coached"], full["ours"])]


def summarise(runs: dict[str, list[dict]], env: dict, update: dict, steps: int, warmup: int, *, date: str,
              machine: dict) -> dict:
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
    coaching_rounds = coaching_cost_rounds(full)

    median_round = sorted(range(rounds), key=lambda r: runs["ours"][r]["wall_s"])[(rounds - 1) // 2]
    return {
        "date": date, "machine": machine, "steps": steps, "warmup": warmup, "rounds": rounds,
        "ratio_vs_sb3": statistics.median(per_round["ratio_vs_sb3"]),
        "ratio_vs_sb3_measured": median_ratio(lambda r: runs["ours"][r]["env_steps_per_s"],
                                              lambda r: runs["sb3_8_envs"][r]["env_steps_per_s"]),
        "ratio_vs_sb3_1_env": median_ratio(lambda r: full["ours"][r]["env_steps_per_s"],
                                           lambda r: full["sb3_1_env"][r]["env_steps_per_s"]),
        "coached_over_uncoached": statistics.median(per_round["coached_over_uncoached"]),
        "coached_over_uncoached_measured": median_ratio(lambda r: runs["ours_coached"][r]["wall_s"],
                                                        lambda r: runs["ours"][r]["wall_s"]),
        "coaching_costs_over_uncoached": statistics.median(coaching_rounds),
        "coaching_costs_over_uncoached_rounds": coaching_rounds,
        "env_share": statistics.median(per_round["env_share"]),
        "env_share_measured": statistics.median(runs["ours"][r]["env_s"] / runs["ours"][r]["wall_s"]
                                                for r in range(rounds)),
        "update_matmul_fraction": update["update_matmul_fraction"],
        "coached_run_minutes": statistics.median(per_round["coached_run_minutes"]),
        "target_rounds": per_round,
        "env": env, "update": update,
        "end_to_end": {name: runs[name][median_round] for name in runs},
        "full_run": {name: full[name][median_round] for name in runs},
        "all_rounds": runs, "all_full_runs": full,
    }


if __name__ == "__main__":
    main()
