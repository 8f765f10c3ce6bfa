"""Does the RL state show which way to move? A linear probe from quality-network features to the pose offset.

    python benchmarks/state_probe.py [--checkpoint PATH] [--n-train 3000] [--n-test 1000] [--seed 0]
                                     [--json benchmarks/results/state_probe.json]

For each phantom (P0, and the unseen P1, both read by the P0-trained network):
probe poses are drawn around the phantom's optimum, a Gaussian of 0.35 x each
axis's half-range on x, y, roll, pitch, yaw and of 6 N on the force (clipped to
the action limits); each is rendered with ``BModeSimulator(phantom, 128)`` (the
env's images) and turned into the network's feature vector, the RL state. A
ridge regression (``sklearn.linear_model.RidgeCV``, features standardised, a
penalty per axis chosen by leave-one-out on the training part) is fitted on ``n_train``
feature vectors to the signed offset from the optimum, one output per axis, and
scored on ``n_test`` held-out ones:

* **sign accuracy**: how often the predicted offset has the right sign where the
  true offset exceeds half its spread (half the Gaussian's standard deviation):
  does the state say which way to go?
* **R²** of the offset on all held-out poses: how far?

Chance is 0.5 and 0. The draws are fixed by ``--seed`` (P1 uses seed + 1), and
differ from anything the network was trained on.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from timing import check_paths, parse_args, run_record

from rus_coach.analysis.paths import portable
from rus_coach.sim.imaging import BModeSimulator
from rus_coach.sim.phantoms import PHANTOMS, get_phantom
from rus_coach.sim.task import ACTION_LIMITS, ACTION_NAMES
from rus_coach.quality.pretrained import load_pretrained, load_quality_net

SCALE = 0.35
"""Standard deviation of the probe poses' offsets, as a fraction of each axis's half-range."""
FORCE_SIGMA = 6.0
"""Standard deviation (N) of the probe forces around the optimal force."""


def probe_poses(phantom, n: int, seed: int) -> np.ndarray:
    """Targets [n, 6] (x, y, roll, pitch, yaw, fz) around ``phantom``'s optimum, clipped to the action limits."""
    phantom = get_phantom(phantom)
    low, high = ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1]
    sigma = np.r_[SCALE * (high - low)[:5] / 2, FORCE_SIGMA]
    rng = np.random.default_rng(seed)
    return np.clip(phantom.optimal_pose + rng.standard_normal((n, 6)) * sigma, low, high)


def spread() -> np.ndarray:
    """[6] the probe offsets' standard deviation per axis (before clipping)."""
    return np.r_[SCALE * (ACTION_LIMITS[:5, 1] - ACTION_LIMITS[:5, 0]) / 2, FORCE_SIGMA]


@torch.no_grad()
def features(net, phantom, targets: np.ndarray, batch_size: int = 250) -> np.ndarray:
    """The network's feature vectors [n, D] of the images at ``targets`` [n, 6]."""
    simulator = BModeSimulator(phantom, net.config.image_size)
    inference = net.for_inference()
    out = []
    for start in range(0, len(targets), batch_size):
        chunk = targets[start : start + batch_size]
        images = torch.from_numpy(simulator.render(chunk[:, :5], chunk[:, 5])).unsqueeze(1)
        out.append(inference.features(images).numpy())
    return np.concatenate(out)


def fit_and_score(train_x, train_y, test_x, test_y) -> dict:
    """Ridge from features to offsets; per-axis sign accuracy (|offset| > half the spread) and R²."""
    from sklearn.linear_model import RidgeCV
    from sklearn.metrics import r2_score
    from sklearn.pipeline import make_pipeline
    from sklearn.preprocessing import StandardScaler

    # one penalty per axis (the offsets are in m, rad and N: a shared one would favour the largest)
    model = make_pipeline(StandardScaler(), RidgeCV(alphas=np.logspace(-2, 4, 13), alpha_per_target=True))
    model.fit(train_x, train_y)
    predicted = model.predict(test_x)
    result = {}
    for axis, name in enumerate(ACTION_NAMES):
        truth = test_y[:, axis]
        large = np.abs(truth) > 0.5 * spread()[axis]
        result[name] = {
            "sign_accuracy": float(np.mean(np.sign(predicted[large, axis]) == np.sign(truth[large]))),
            "r2": float(r2_score(truth, predicted[:, axis])),
            "n_scored": int(large.sum()),
        }
    result["alpha"] = dict(zip(ACTION_NAMES, np.asarray(model[-1].alpha_, float).tolist()))
    return result


def run_probe(net, phantoms=("p0", "p1"), n_train: int = 3000, n_test: int = 1000, seed: int = 0) -> dict:
    """The probe on each phantom: {phantom: {axis: {sign_accuracy, r2, n_scored}, alpha}}.

    Each phantom draws its poses with ``seed`` plus its place in ``sorted(PHANTOMS)`` (P0: seed, P1: seed + 1),
    whichever others are probed with it."""
    if len(set(phantoms)) != len(phantoms):
        raise ValueError(f"each phantom at most once, got {list(phantoms)}")
    results = {}
    for name in phantoms:
        phantom = get_phantom(name)
        targets = probe_poses(phantom, n_train + n_test, seed + sorted(PHANTOMS).index(phantom.name))
        offsets = targets - phantom.optimal_pose
        x = features(net, phantom, targets)
        results[phantom.name] = fit_and_score(x[:n_train], offsets[:n_train], x[n_train:], offsets[n_train:])
    return results


def table(results: dict) -> str:
    """Markdown table: one row per phantom and metric, one column per axis."""
    lines = ["| phantom | metric | " + " | ".join(ACTION_NAMES) + " |", "|---|---|" + "---|" * len(ACTION_NAMES)]
    for name, result in results.items():
        for metric in ("sign_accuracy", "r2"):
            lines.append(
                f"| {name} | {metric} | " + " | ".join(f"{result[a][metric]:.2f}" for a in ACTION_NAMES) + " |"
            )
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Linear probe from quality-network features to the pose offset")
    parser.add_argument("--checkpoint", type=Path, help="a quality-network checkpoint (default: the shipped one)")
    parser.add_argument("--phantom", action="append", choices=sorted(PHANTOMS), help="default: p0 and p1")
    parser.add_argument("--n-train", type=int, default=3000)
    parser.add_argument("--n-test", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0, help="seed of the P0 probe poses (P1: seed + 1)")
    args = parse_args(parser, argv, json=True)
    if args.n_train < 50 or args.n_test < 20:
        parser.error(f"--n-train must be >= 50 and --n-test >= 20, got {args.n_train} and {args.n_test}")
    check_paths(parser, args.json, checkpoint=args.checkpoint)
    if args.phantom and len(set(args.phantom)) != len(args.phantom):
        parser.error(f"--phantom names each phantom at most once, got {args.phantom}")
    net = load_quality_net(args.checkpoint) if args.checkpoint else load_pretrained()
    results = run_probe(net, tuple(args.phantom or sorted(PHANTOMS)), args.n_train, args.n_test, args.seed)
    print(table(results))
    if args.json:
        checkpoint = portable(str(args.checkpoint)) if args.checkpoint else "shipped"
        record = run_record(__file__, argv, args, ("n_train", "n_test", "seed"), checkpoint=checkpoint, results=results)
        args.json.write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
