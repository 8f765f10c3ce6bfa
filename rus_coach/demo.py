"""Scripted scanning episode on P0 and P1: what the simulator sees, step by step.

``python -m rus_coach.demo [--steps 30] [--seed 0]`` starts each phantom's probe
at a random pose in contact and moves it with a scripted sonographer that knows
the ground-truth optimum (bounded increments towards it, the same action space a
policy uses), printing the measured pose, force, the ground-truth quality, the
quality network's rating and the paper's reward on it.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from rus_coach.sim import PHANTOMS
from rus_coach.envs import make_env
from rus_coach.sim.task import ACTION_NAMES
from rus_coach.policies import scripted_action


def run_episode(phantom: str, steps: int, seed: int, out=print) -> dict:
    """Run one scripted episode; returns the per-step records."""
    env = make_env(phantom, batch_size=1, seed=seed, terminate_quality=None, max_episode_steps=steps)
    # the paper's env: state = quality-network features, reward = eq. (2) on its predicted rating
    optimum = env.phantom.optimal_pose
    td = env.reset()
    out(f"\n=== phantom {phantom}: {env.phantom.description} ===")
    out("optimum    " + "  ".join(f"{n}={v:+.3f}" for n, v in zip(ACTION_NAMES, optimum)))
    out(
        f"{'step':>4} {'x (m)':>8} {'y (m)':>8} {'z (m)':>8} {'roll':>7} {'pitch':>7} {'yaw':>7} "
        f"{'fz (N)':>7} {'q_gt':>4} {'q_net':>5} {'reward':>7}"
    )
    records = []

    def show(step, td, reward):
        pose = td["probe_pose"][0].numpy()
        force, quality = float(td["force"][0, 0]), int(td["quality_gt"][0, 0])
        predicted = int(td["quality"][0, 0])
        out(
            f"{step:>4} {pose[0]:+8.4f} {pose[1]:+8.4f} {pose[2]:+8.4f} {pose[3]:+7.3f} {pose[4]:+7.3f} "
            f"{pose[5]:+7.3f} {force:7.2f} {quality:>4} {predicted:>5} {reward:7.2f}"
        )
        records.append(
            {"step": step, "pose": pose, "force": force, "quality": quality, "predicted": predicted, "reward": reward}
        )

    show(0, td, float("nan"))
    for step in range(1, steps + 1):
        action = scripted_action(td["target_pose"].numpy(), optimum, env.config.task.max_increment)
        td = env.step(td.set("action", torch.as_tensor(action, dtype=torch.float32)))["next"]
        show(step, td, float(td["reward"][0, 0]))
        if td["done"].item():
            break
    first_q5 = next((r["step"] for r in records if r["quality"] == 5), None)
    agree = np.mean([r["quality"] == r["predicted"] for r in records])
    out(
        f"first q = 5 at step {first_q5}; network agrees with the ground truth on {agree:.0%} of steps; "
        f"peak force {max(r['force'] for r in records):.2f} N (ceiling {env.config.force_ceiling:g} N)"
    )
    return {"records": records, "first_q5": first_q5}


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=30, help="episode length (policy steps of 0.1 s)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random initial pose")
    parser.add_argument(
        "--phantom", choices=sorted(PHANTOMS), action="append", help="phantom(s) to scan (default: all)"
    )
    args = parser.parse_args(argv)
    if args.steps < 1:
        parser.error(f"--steps must be >= 1, got {args.steps}")
    for phantom in args.phantom or sorted(PHANTOMS):
        run_episode(phantom, args.steps, args.seed)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
