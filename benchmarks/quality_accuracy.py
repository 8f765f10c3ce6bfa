"""Rating accuracy of a quality network on fresh, bare, stratified images of each phantom.

    python benchmarks/quality_accuracy.py [--checkpoint PATH] [--n 5000] [--seed 100]
                                          [--json benchmarks/results/quality_accuracy.json]

For each phantom, ``--n`` images stratified over the ratings 1..5
(``rus_coach.quality.dataset.generate_dataset``: no stand-off pads, the env's
speckle texture), drawn with ``--seed`` plus the phantom's place in
``sorted(PHANTOMS)`` (P0: seed, P1: seed + 1; none of the seeds the shipped
network was trained or tested with: 0, 1, 2): exact and within-one accuracy,
the confusion matrix (rows: ground truth 1..5, columns: predicted) and the view
head's R² per axis (x, y, roll, pitch, yaw, fz).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from timing import check_paths, parse_args, run_record

from rus_coach.analysis.paths import portable
from rus_coach.sim.phantoms import PHANTOMS
from rus_coach.quality.dataset import generate_dataset
from rus_coach.quality.pretrained import load_pretrained, load_quality_net
from rus_coach.quality.train import evaluate


def accuracy(net, n: int, seed: int) -> dict:
    """{phantom: evaluate(...)} on fresh stratified images of each phantom."""
    results = {}
    for index, phantom in enumerate(sorted(PHANTOMS)):
        data = generate_dataset(phantom, n, seed + index)
        results[phantom] = evaluate(net, data["images"], data["labels"], offsets=data["offsets"])
    return results


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Rating accuracy on fresh stratified images of P0 and P1")
    parser.add_argument("--checkpoint", type=Path, help="a quality-network checkpoint (default: the shipped one)")
    parser.add_argument("--n", type=int, default=5000, help="images per phantom (>= 5)")
    parser.add_argument("--seed", type=int, default=100, help="seed of P0's images (P1: seed + 1)")
    args = parse_args(parser, argv, json=True)
    if args.n < 5:
        parser.error(f"--n must be >= 5, got {args.n}")
    check_paths(parser, args.json, checkpoint=args.checkpoint)
    net = load_quality_net(args.checkpoint) if args.checkpoint else load_pretrained()
    results = accuracy(net, args.n, args.seed)
    for phantom, result in results.items():
        print(f"{phantom}: exact {result['exact']:.4f}, within +-1 {result['within_one']:.4f}, n={result['n']}")
    if args.json:
        checkpoint = portable(str(args.checkpoint)) if args.checkpoint else "shipped"
        confusion = {"confusion_rows": "ground-truth rating 1..5", "confusion_columns": "predicted rating 1..5"}
        record = run_record(__file__, argv, args, ("n", "seed"), checkpoint=checkpoint, **confusion, results=results)
        args.json.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
