"""Training throughput, side by side with Stable-Baselines3 and with this machine's matrix-multiply rate.

    python benchmarks/throughput.py                      # ~6 min on a 2-core CPU
    python benchmarks/throughput.py --steps 1536 --repeats 1 --out /tmp/tp   # a quick look

Everything runs in one process, one measurement after another and, where a
comparison is made, interleaved over ``--repeats`` rounds (the median is kept),
so that the ratios hold on a noisy machine:

1. env steps/s of the paper's env (physics, B-mode imaging, quality encoder) at batch 1 and 16;
2. SAC updates/s of ``CoachedSACLoss`` at the default sizes (a regular batch of 256 and a
   coach batch of 128), TorchRL's ``SACLoss`` code with foreach Adam (``agent.fused_loss=false
   optim.fused_adam=false``, "before") and the defaults ("after"); the update's FLOPs
   (``torch.utils.flop_counter``) over the dense matmul rate measured here at the update's
   own layer shape (256 x 256 x 256), i.e. the fraction of this CPU's matmul speed it reaches;
3. end-to-end ``rus_coach.train`` env-steps/s at UTD 1 (defaults: 8 cells, 16 updates per 16
   env steps, batch 256) without coaching and with coaching from the first update on (a
   session every ``--warmup`` steps), with the time shares of env (+ encoder), updates,
   coaching and logging from the run's phase timer, and the projection of the measured
   per-step and per-session costs to the paper's fastest schedule (every 5k of 200k steps);
4. Stable-Baselines3 SAC on the project's Gymnasium env (``RUSCoach-P0-v0``, quality-network
   features as the state) with the same networks (256-256 ReLU actor and 2 critics), batch
   256, buffer 200k, UTD 1, warm-up and learning rate; 8 envs with 16 gradient steps every 2
   env steps per env (our schedule) and, for reference, SB3's usual 1 env / 1 step.

Writes ``<out>/throughput.json`` (``ratio_vs_sb3``, ``coached_over_uncoached``, ``env_share``,
``update_matmul_fraction``, the raw figures and the machine) and ``<out>/throughput.md``.
SB3 is a benchmark dependency only: ``pip install -e '.[bench]'``.
"""

from __future__ import annotations

import argparse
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
from rus_coach.coaching.expert_policy import make_expert_policy
from rus_coach.coaching.program import storable
from rus_coach.config import (AgentSection, CollectorSection, EnvSection, LoggerSection, OptimSection,
                              ReplayBufferSection, ScheduleSection, TrainConfig, WandbSection)
from rus_coach.losses import CoachedSACLoss
from rus_coach.sac import gradient_step, make_loss, make_optimizers, make_sac_models

PAPER_STEPS, PAPER_WARMUP, PAPER_FASTEST_EVERY = 200_000, 2_000, 5_000
TARGETS = {"ratio_vs_sb3": (">=", 1.3), "coached_over_uncoached": ("<=", 1.10), "env_share": ("<=", 0.15),
           "update_matmul_fraction": (">=", 0.40)}


def machine() -> dict:
    import os

    return {"platform": platform.platform(), "processor": platform.processor() or platform.machine(),
            "cpus": os.cpu_count(), "torch_threads": torch.get_num_threads(), "torch": torch.__version__,
            "python": platform.python_version()}


# ---------------------------------------------------------------- 2. the update against the matmul rate

def matmul_rate(size: tuple[int, int, int] = (256, 256, 256), seconds: float = 1.0) -> float:
    """Dense FLOP/s of ``torch.matmul`` on [m, k] x [k, n] (the best of five timed loops)."""
    m, k, n = size
    a, b = torch.randn(m, k), torch.randn(k, n)
    for _ in range(20):
        a @ b
    start = time.perf_counter()
    loops = 0
    while time.perf_counter() - start < 0.1:
        a @ b
        loops += 1
    loops = max(loops * int(seconds / 0.1) // 5, 10)
    best = float("inf")
    for _ in range(5):
        start = time.perf_counter()
        for _ in range(loops):
            a @ b
        best = min(best, (time.perf_counter() - start) / loops)
    return 2 * m * k * n / best


class CountFlops(TorchDispatchMode):
    """Matmul FLOPs of everything run inside, backward included (torch's flop formulas; ``FlopCounterMode``'s
    module tracker cannot walk TensorDict parameter containers)."""

    def __init__(self) -> None:
        super().__init__()
        self.flops = 0

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        out = func(*args, **kwargs)
        if func._overloadpacket in flop_registry:
            self.flops += flop_registry[func._overloadpacket](*args, **kwargs, out_val=out)
        return out


def update_benchmark(repeats: int, updates: int = 60) -> dict:
    """ms per ``CoachedSACLoss`` update, TorchRL's code vs the defaults, regular and coach batches; FLOPs."""
    cfg = TrainConfig()
    torch.manual_seed(0)
    env = train_module.make_train_env(cfg)
    data = storable(env.rollout(64, break_when_any_done=False), is_coach=False)  # 512 transitions
    coach_rows = data[:128].clone()
    coach_rows.set("is_coach", torch.ones(128, 1, dtype=torch.bool))
    variants = {"torchrl": (False, False), "fused": (True, True)}
    setups = {}
    for name, (fused_loss, fused_adam) in variants.items():
        torch.manual_seed(1)
        actor, qvalue = make_sac_models(env, cfg.agent)
        loss, updater = make_loss(actor, qvalue, AgentSection(fused_loss=fused_loss), cfg.optim,
                                  loss_class=CoachedSACLoss, coach_policy=make_expert_policy(actor, 0.3), kl_coef=1.0)
        setups[name] = (loss, make_optimizers(loss, OptimSection(fused_adam=fused_adam)), updater)
    generator = torch.Generator().manual_seed(2)
    batches = {"regular": [data[torch.randint(len(data), (256,), generator=generator)] for _ in range(updates)],
               "coach": [coach_rows] * updates}

    def run(name: str, kind: str) -> float:
        loss, optimizers, updater = setups[name]
        start = time.perf_counter()
        for batch in batches[kind]:
            gradient_step(loss, optimizers, updater, batch, 10.0)
        return (time.perf_counter() - start) / updates

    for name in setups:  # warm-up
        run(name, "regular"), run(name, "coach")
    times = {(name, kind): [] for name in setups for kind in batches}
    for _ in range(repeats):
        for name in setups:
            for kind in batches:
                times[name, kind].append(run(name, kind))
    loss, optimizers, updater = setups["fused"]
    with CountFlops() as counter:
        gradient_step(loss, optimizers, updater, batches["regular"][0], 10.0)
    flops = counter.flops
    rate = matmul_rate()
    result = {f"{name}_{kind}_ms": 1e3 * statistics.median(v) for (name, kind), v in times.items()}
    result.update(flops_per_update=flops, matmul_flops_per_s=rate, matmul_shape=[256, 256, 256],
                  matmul_1024_flops_per_s=matmul_rate((1024, 1024, 1024), seconds=0.5),
                  updates_per_s=1e3 / result["fused_regular_ms"])
    result["update_matmul_fraction"] = flops / rate / (result["fused_regular_ms"] / 1e3)
    result["torchrl_update_matmul_fraction"] = flops / rate / (result["torchrl_regular_ms"] / 1e3)
    return result


# ---------------------------------------------------------------- 3. our end-to-end training

def timed_env_factory(totals: dict):
    """``make_train_env`` whose env (physics, imaging, encoder) adds its step and reset time to ``totals``."""
    original = train_module.make_train_env

    def make(cfg):
        env = original(cfg)
        for method in ("_step", "_reset"):
            inner = getattr(env, method)

            def timed(*args, _inner=inner, **kwargs):
                start = time.perf_counter()
                try:
                    return _inner(*args, **kwargs)
                finally:
                    totals["env_s"] = totals.get("env_s", 0.0) + time.perf_counter() - start
            setattr(env, method, timed)
        return env
    return make


def train_config(steps: int, warmup: int, coached: bool, seed: int) -> TrainConfig:
    schedule = ScheduleSection(every=warmup) if coached else ScheduleSection()
    return TrainConfig(total_steps=steps, seed=seed, env=EnvSection(), agent=AgentSection(),
                       collector=CollectorSection(init_random_frames=warmup), replay_buffer=ReplayBufferSection(),
                       optim=OptimSection(), schedule=schedule,
                       logger=LoggerSection(video=False, eval_trials=1, checkpoint_every=10 * steps,
                                            wandb=WandbSection(mode="disabled")))


def ours(steps: int, warmup: int, coached: bool, seed: int, workdir: Path) -> dict:
    """One ``rus_coach.train`` run in this process; its env-steps/s and where its wall time went."""
    totals: dict = {}
    original = train_module.make_train_env
    train_module.make_train_env = timed_env_factory(totals)
    try:
        run_dir = Path(tempfile.mkdtemp(dir=workdir, prefix="coached-" if coached else "uncoached-"))
        status = train_module.train(train_config(steps, warmup, coached, seed), run_dir)
    finally:
        train_module.make_train_env = original
    wall = status["train_wall_s"]
    phases = dict(status["phase_s"])
    return {"wall_s": wall, "env_steps_per_s": steps / wall, "phase_s": phases, "env_s": totals["env_s"],
            "sessions": status["coaching_sessions"], "updates": status["updates"]}


# ---------------------------------------------------------------- 4. Stable-Baselines3

def sb3(steps: int, warmup: int, n_envs: int, seed: int) -> dict:
    """SB3 SAC on ``n_envs`` Gymnasium scanning envs; env-steps/s and its env and gradient time."""
    import gymnasium as gym
    from stable_baselines3 import SAC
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
    # our schedule: per collection 2 steps of each of 8 cells, then 16 updates (UTD 1)
    train_freq, gradient_steps = (2, 16) if n_envs == 8 else (1, n_envs)
    model = SAC("MlpPolicy", vec, learning_rate=OptimSection().lr, buffer_size=ReplayBufferSection().size,
                learning_starts=warmup, batch_size=ReplayBufferSection().batch_size, tau=0.005, gamma=0.99,
                train_freq=train_freq, gradient_steps=gradient_steps, ent_coef="auto",
                policy_kwargs={"net_arch": [256, 256], "activation_fn": torch.nn.ReLU, "n_critics": 2},
                seed=seed, device="cpu", verbose=0)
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

def project_full_run(uncoached: dict, coached: dict, steps: int, warmup: int) -> dict:
    """Wall time of a 200k-step run without coaching and with a session every 5k, from the measured costs.

    Per env step: collection (env, encoder, policy) and bookkeeping, the same in both runs; per
    env step with updates: the regular updates (with eq. 6's relabelling once coaching has
    started) and the coaching gradient steps; per session: the measured mean session cost.
    """
    def per(phases: dict, key: str, n: int) -> float:
        return phases.get(key, 0.0) / n

    trained = steps - warmup
    shared = sum(per(uncoached["phase_s"], k, steps) for k in ("collect", "store", "logging", "checkpoint"))
    update = per(uncoached["phase_s"], "update", trained)
    coached_update = per(coached["phase_s"], "update", trained)  # coaching starts with the first update here
    coach_update = per(coached["phase_s"], "coach_update", trained)
    session = coached["phase_s"].get("coaching", 0.0) / max(coached["sessions"], 1)
    t_uncoached = shared * PAPER_STEPS + update * (PAPER_STEPS - PAPER_WARMUP)
    coached_steps = PAPER_STEPS - PAPER_FASTEST_EVERY
    t_coached = (shared * PAPER_STEPS + update * (PAPER_FASTEST_EVERY - PAPER_WARMUP)
                 + (coached_update + coach_update) * coached_steps
                 + session * PAPER_STEPS / PAPER_FASTEST_EVERY)
    return {"uncoached_h": t_uncoached / 3600, "coached_every_5k_h": t_coached / 3600,
            "coached_over_uncoached": t_coached / t_uncoached, "session_s": session,
            "per_step_ms": {"collect_and_bookkeeping": 1e3 * shared, "update": 1e3 * update,
                            "update_with_relabel": 1e3 * coached_update, "coach_update": 1e3 * coach_update}}


def judge(value: float, target: tuple[str, float]) -> bool:
    op, bound = target
    return value >= bound if op == ">=" else value <= bound


def markdown(result: dict, command: str) -> str:
    m, u, e = result["machine"], result["update"], result["end_to_end"]
    lines = [
        "# Training throughput", "",
        f"Command: `{command}`  ", f"Machine: {m['processor']}, {m['cpus']} CPUs, torch {m['torch']} "
        f"({m['torch_threads']} threads), Python {m['python']}, {m['platform']}  ",
        f"Measured {result['date']} (UTC); medians of {result['repeats']} interleaved rounds; "
        f"end-to-end runs of {result['steps']} env steps, {result['warmup']} of them random warm-up.", "",
        "## Targets", "", "| metric | measured | target | met |", "|---|---|---|---|"]
    for key, target in TARGETS.items():
        value = result[key]
        lines.append(f"| `{key}` | {value:.3f} | {target[0]} {target[1]} | {'yes' if judge(value, target) else 'no'} |")
    lines += ["", "## 1. Env steps/s (physics, imaging, quality encoder)", "", "| batch | steps/s |", "|---|---|"]
    lines += [f"| {b} | {r:.0f} |" for b, r in result["env"].items()]
    lines += ["", "## 2. One SAC update (`CoachedSACLoss`, defaults)", "",
              "| implementation | regular batch 256 (ms) | coach batch 128 (ms) | fraction of matmul rate |",
              "|---|---|---|---|",
              f"| TorchRL `SACLoss` code, foreach Adam (before) | {u['torchrl_regular_ms']:.2f} | "
              f"{u['torchrl_coach_ms']:.2f} | {u['torchrl_update_matmul_fraction']:.2f} |",
              f"| `FusedSACLoss`, fused Adam (defaults, after) | {u['fused_regular_ms']:.2f} | "
              f"{u['fused_coach_ms']:.2f} | {u['update_matmul_fraction']:.2f} |", "",
              f"{u['flops_per_update'] / 1e9:.3f} GFLOP per regular update; matmul rate "
              f"{u['matmul_flops_per_s'] / 1e9:.0f} GFLOP/s at 256x256x256 "
              f"({u['matmul_1024_flops_per_s'] / 1e9:.0f} GFLOP/s at 1024^3).", "",
              "## 3-4. End-to-end training env-steps/s", "",
              "| run | env-steps/s | wall (s) | env + encoder | updates | coaching | other |", "|---|---|---|---|---|---|---|"]
    for name, run in e.items():
        wall = run["wall_s"]
        if name.startswith("sb3"):
            shares = (run["env_s"] / wall, run["train_s"] / wall, 0.0)
        else:
            p = run["phase_s"]
            shares = (run["env_s"] / wall, (p.get("update", 0) + p.get("coach_update", 0)) / wall,
                      p.get("coaching", 0) / wall)
        lines.append(f"| {name} | {run['env_steps_per_s']:.1f} | {wall:.1f} | {shares[0]:.1%} | {shares[1]:.1%} | "
                     f"{shares[2]:.1%} | {1 - sum(shares):.1%} |")
    p = result["projection"]
    lines += ["", "## Coaching cost over a full run (projection from the measured costs)", "",
              f"Mean session: {p['session_s']:.2f} s; per env step (ms): "
              + ", ".join(f"{k} {v:.2f}" for k, v in p["per_step_ms"].items()) + ".", "",
              f"A 200k-step run: {p['uncoached_h']:.2f} h without coaching, {p['coached_every_5k_h']:.2f} h with a "
              f"session every 5k steps: **{p['coached_over_uncoached']:.3f}x**. The measured runs above coach every "
              f"{result['warmup']} steps ({PAPER_FASTEST_EVERY // result['warmup']}x the paper's fastest rate): "
              f"{result['coached_over_uncoached_measured']:.3f}x.", ""]
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description="Training throughput vs SB3 and the machine's matmul rate")
    parser.add_argument("--steps", type=int, default=3072, help="env steps per end-to-end run (>= 2 x --warmup)")
    parser.add_argument("--warmup", type=int, default=512, help="random warm-up steps (>= 256, the batch size)")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved rounds; medians are reported")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=str(Path(__file__).parent / "results"), help="folder for the JSON and md")
    parser.add_argument("--skip-sb3", action="store_true", help="leave Stable-Baselines3 out")
    args = parser.parse_args()
    if args.warmup < 256 or args.steps < 2 * args.warmup or args.steps % 16 or args.warmup % 16:
        parser.error(f"need --warmup >= 256, --steps >= 2 x --warmup, both multiples of 16 (the collection size); "
                     f"got --steps {args.steps} --warmup {args.warmup}")
    if args.repeats < 1:
        parser.error(f"--repeats must be >= 1, got {args.repeats}")
    if not args.skip_sb3:
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            parser.error("Stable-Baselines3 is missing: pip install -e '.[bench]' (or pass --skip-sb3)")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    torch.manual_seed(args.seed)
    np.random.seed(args.seed)

    env = {}
    for batch in (1, 16):
        env[batch] = env_rate("p0", batch, steps=100 if batch == 1 else 40, trials=3)[0]
        print(f"env batch {batch}: {env[batch]:.0f} steps/s", flush=True)
    update = update_benchmark(args.repeats)
    print(f"update: {update['torchrl_regular_ms']:.2f} ms (TorchRL code) -> {update['fused_regular_ms']:.2f} ms; "
          f"matmul fraction {update['update_matmul_fraction']:.2f}", flush=True)

    runs = {"ours": [], "ours_coached": [], "sb3_8_envs": [], "sb3_1_env": []}
    with tempfile.TemporaryDirectory() as workdir:
        for round_ in range(args.repeats):
            runs["ours"].append(ours(args.steps, args.warmup, False, args.seed, Path(workdir)))
            runs["ours_coached"].append(ours(args.steps, args.warmup, True, args.seed, Path(workdir)))
            if not args.skip_sb3:
                runs["sb3_8_envs"].append(sb3(args.steps, args.warmup, 8, args.seed))
                runs["sb3_1_env"].append(sb3(args.steps, args.warmup, 1, args.seed))
            for name, values in runs.items():
                if values:
                    print(f"round {round_}: {name} {values[-1]['env_steps_per_s']:.1f} env-steps/s", flush=True)
    # the median round of each (by wall time), so that its shares belong to one run
    end_to_end = {name: sorted(values, key=lambda r: r["wall_s"])[(len(values) - 1) // 2]
                  for name, values in runs.items() if values}
    ours_run, coached_run = end_to_end["ours"], end_to_end["ours_coached"]
    projection = project_full_run(ours_run, coached_run, args.steps, args.warmup)
    result = {
        "date": time.strftime("%Y-%m-%d %H:%M", time.gmtime()), "machine": machine(), "steps": args.steps,
        "warmup": args.warmup, "repeats": args.repeats,
        "ratio_vs_sb3": (ours_run["env_steps_per_s"] / end_to_end["sb3_8_envs"]["env_steps_per_s"]
                         if "sb3_8_envs" in end_to_end else float("nan")),
        "ratio_vs_sb3_1_env": (ours_run["env_steps_per_s"] / end_to_end["sb3_1_env"]["env_steps_per_s"]
                               if "sb3_1_env" in end_to_end else float("nan")),
        "coached_over_uncoached": projection["coached_over_uncoached"],
        "coached_over_uncoached_measured": coached_run["wall_s"] / ours_run["wall_s"],
        "env_share": ours_run["env_s"] / ours_run["wall_s"],
        "update_matmul_fraction": update["update_matmul_fraction"],
        "env": env, "update": update, "end_to_end": end_to_end, "all_rounds": runs, "projection": projection,
    }
    command = "python benchmarks/throughput.py " + " ".join(sys.argv[1:])
    (out / "throughput.json").write_text(json.dumps(result, indent=2))
    (out / "throughput.md").write_text(markdown(result, command.strip()))
    print((out / "throughput.md").read_text())


if __name__ == "__main__":
    main()
