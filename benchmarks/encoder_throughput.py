"""Quality-network encoder throughput: images/s of ``QualityNet.features`` + rating, batched.

    python benchmarks/encoder_throughput.py [--batch-sizes 16 64 256] [--repeats 20] [--json out.json]

The shipped (default, light) network on random uint8 128 x 128 images, as the
env's transform runs it (inference mode). Target on a 2-core machine: >= 2,000
images/s batched.
"""

from __future__ import annotations

import argparse
import platform

import torch
from timing import parse_args, rate, write_results

from rus_coach.quality.pretrained import load_pretrained
from rus_coach.quality.state import QualityState


def measure(batch_size: int, repeats: int, trials: int = 3) -> tuple[float, float]:
    """(best, median) images/s of ``trials`` runs of ``repeats`` batched state computations."""
    scorer = QualityState(load_pretrained())
    images = torch.randint(0, 256, (batch_size, 1, 128, 128), dtype=torch.uint8)
    forces = torch.full((batch_size, 1), 15.0)
    proprio = torch.zeros(batch_size, 6)
    scorer(images, forces, proprio)  # warm-up

    def run() -> None:
        for _ in range(repeats):
            scorer(images, forces, proprio)

    return rate(run, batch_size * repeats, trials)


def main() -> None:
    parser = argparse.ArgumentParser(description="Images/s of the quality-network encoder")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[16, 64, 256])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--trials", type=int, default=3)
    args = parse_args(parser, json=True)
    results = []
    print("| batch | images/s (best) | median |\n|---|---|---|")
    for batch in args.batch_sizes:
        best, median = measure(batch, args.repeats, args.trials)
        results.append({"batch_size": batch, "images_per_s": best, "median": median})
        print(f"| {batch} | {best:.0f} | {median:.0f} |")
    print(f"machine: {platform.machine()}, {torch.get_num_threads()} torch thread(s)")
    write_results(args.json, results=results)


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
