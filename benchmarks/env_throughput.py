"""Env throughput: steps/s of the batched scanning env.

    python benchmarks/env_throughput.py [--steps 200] [--batch-sizes 1 16] [--json out.json]
    python benchmarks/env_throughput.py --state ground_truth --reward-source ground_truth --image-size 0

A step is one cell advancing 0.1 s of simulated time (50 physics steps at 500 Hz,
10 controller updates at 100 Hz, one ground-truth quality), plus by default one
B-mode image and the quality network's features and rating (the paper's env);
the second command measures the simulator alone (physics, control, ground
truth). Random actions in increment mode, episodes auto-reset (reset cost
included). Target on a 2-core machine for the simulator alone: >= 500 steps/s at
batch 16.
"""

from __future__ import annotations

import argparse
import platform
from functools import partial

import torch

from timing import parse_args, rate, rate_table, write_results

from rus_coach.envs import make_env
from rus_coach.quality.state import REWARD_SOURCES, STATES


def measure(
    phantom: str, batch_size: int, steps: int, image_size: int = 128, trials: int = 3, seed: int = 0, **options
) -> tuple[float, float]:
    """(best, median) env steps per second, summed over the batch, of ``trials`` runs of ``steps``."""
    env = make_env(phantom, batch_size=batch_size, seed=seed, image_size=image_size, **options)
    torch.manual_seed(seed)
    env.rollout(5, break_when_any_done=False)  # warm-up
    return rate(lambda: env.rollout(steps, break_when_any_done=False), batch_size * steps, trials)


def main() -> None:
    parser = argparse.ArgumentParser(description="Env steps/s of the scanning env")
    parser.add_argument("--steps", type=int, default=200, help="batched steps per measurement")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 16])
    parser.add_argument("--image-size", type=int, default=128, help="B-mode image side; 0 leaves imaging out")
    parser.add_argument("--trials", type=int, default=3, help="repetitions; best and median are reported")
    parser.add_argument(
        "--state",
        default="quality_features",
        choices=STATES,
        help="RL state; 'ground_truth' with --reward-source ground_truth skips the network",
    )
    parser.add_argument("--reward-source", default="predicted", choices=REWARD_SOURCES)
    args = parse_args(parser, json=True)
    options = {"state": args.state, "reward_source": args.reward_source}
    measure_at = partial(measure, steps=args.steps, image_size=args.image_size, trials=args.trials, **options)
    results = rate_table(measure_at, args.batch_sizes, "env steps/s", "steps_per_s")
    print(
        f"state {args.state}, reward {args.reward_source}, image size {args.image_size or 'none'}; "
        f"machine: {platform.machine()}"
    )
    write_results(args.json, results=results)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
