"""B-mode imaging throughput: images/s of ``BModeSimulator.render`` at 128 x 128.

    python benchmarks/imaging_throughput.py [--repeats 30] [--batch-sizes 1 16] [--json out.json]

Random probe poses and forces over the paper's workspace (a fresh set per call),
after one warm-up call that also compiles the Numba kernel. Target on a 2-core
machine: >= 2,000 images/s at batch 16.
"""

from __future__ import annotations

import argparse
import platform
from functools import partial

import numba
import numpy as np
from timing import parse_args, rate, rate_table, write_results

from rus_coach.sim import ACTION_LIMITS
from rus_coach.sim.imaging import BModeSimulator


def measure(
    phantom: str, batch_size: int, repeats: int, image_size: int = 128, trials: int = 3, seed: int = 0
) -> tuple[float, float]:
    """(best, median) images per second of ``trials`` runs of ``repeats`` ``render`` calls."""
    sim = BModeSimulator(phantom, image_size)
    rng = np.random.default_rng(seed)
    batches = [rng.uniform(ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1], size=(batch_size, 6)) for _ in range(repeats)]
    sim.render(batches[0][:, :5], batches[0][:, 5])  # warm-up (JIT compile or cache load)

    def run() -> None:
        for poses in batches:
            sim.render(poses[:, :5], poses[:, 5])

    return rate(run, batch_size * repeats, trials)


def main() -> None:
    parser = argparse.ArgumentParser(description="Images/s of the B-mode simulator")
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[1, 16])
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument("--trials", type=int, default=3, help="repetitions; best and median are reported")
    args = parse_args(parser, json=True)
    measure_at = partial(measure, repeats=args.repeats, image_size=args.image_size, trials=args.trials)
    results = rate_table(measure_at, args.batch_sizes, "images/s", "images_per_s")
    print(
        f"image {args.image_size} x {args.image_size}; machine: {platform.machine()}, "
        f"{numba.get_num_threads()} numba thread(s)"
    )
    write_results(args.json, image_size=args.image_size, results=results)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
