"""Labelled B-mode images for the quality network: stratified over the ratings 1..5.

    python -m rus_coach.quality.dataset --phantom p0 --n 60000 --out data/p0_60k.pt [--seed 0]

Probe poses and forces are drawn so that each rating 1..5 gets ``n / 5`` images
(uniform over the workspace alone would give almost no 4s and 5s: the q = 5 set
is under 0.1 % of it). Candidates come from a mixture of uniform draws and
Gaussian draws around the optimum at scales from 2 % to 60 % of each limit's
half-range; their ground-truth rating is computed first (cheap), and candidates
fill each rating's quota in order. The file is a ``torch.save`` dict of tensors
(uint8 images), loadable with ``torch.load(path, weights_only=True)``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rus_coach.envs.ground_truth import Q_MAX, ground_truth_quality
from rus_coach.envs.imaging import BModeSimulator
from rus_coach.envs.phantoms import PHANTOMS, get_phantom
from rus_coach.envs.task import ACTION_LIMITS

RATINGS = tuple(range(1, Q_MAX + 1))
"""Ratings the classifier learns (0 comes from the force rule, not from images)."""

_CANDIDATES = 20000


def sample_stratified_poses(phantom, n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Targets [n, 6] (x, y, roll, pitch, yaw, fz) and their ratings [n], n / 5 per rating 1..5."""
    if n < len(RATINGS):
        raise ValueError(f"n must be >= {len(RATINGS)} (one image per rating), got {n}")
    low, high = ACTION_LIMITS[:, 0], ACTION_LIMITS[:, 1]
    quota = {q: n // len(RATINGS) + (1 if i < n % len(RATINGS) else 0) for i, q in enumerate(RATINGS)}
    chosen = {q: [] for q in RATINGS}
    optimum, half = phantom.optimal_pose, (high - low) / 2
    for _ in range(10000):
        if all(len(chosen[q]) >= quota[q] for q in RATINGS):
            break
        uniform = rng.uniform(low, high, size=(_CANDIDATES // 4, 6))
        scale = np.exp(rng.uniform(np.log(0.02), np.log(0.6), size=(_CANDIDATES - len(uniform), 1)))
        local = optimum + rng.standard_normal((len(scale), 6)) * scale * half
        candidates = np.clip(np.vstack([uniform, local]), low, high)
        rng.shuffle(candidates)
        ratings = ground_truth_quality(phantom, candidates[:, :5], candidates[:, 5])
        for q in RATINGS:
            missing = quota[q] - len(chosen[q])
            if missing > 0:
                chosen[q].extend(candidates[ratings == q][:missing])
    else:  # pragma: no cover - the mixture reaches every rating within a few rounds
        raise RuntimeError("could not fill every rating's quota")
    poses = np.concatenate([np.asarray(chosen[q]).reshape(-1, 6) for q in RATINGS])
    labels = np.concatenate([np.full(quota[q], q) for q in RATINGS])
    order = rng.permutation(len(poses))
    return poses[order], labels[order]


def generate_dataset(phantom, n: int, seed: int, image_size: int = 128, batch_size: int = 256,
                     progress: bool = False) -> dict[str, torch.Tensor]:
    """``n`` stratified images of ``phantom``: dict with ``images`` uint8 [n, 1, H, W], ``labels`` int64 [n]
    (ground truth 0..5), ``poses`` float32 [n, 5] (x, y, roll, pitch, yaw), ``forces`` float32 [n]."""
    phantom = get_phantom(phantom)
    rng = np.random.default_rng(seed)
    targets, labels = sample_stratified_poses(phantom, n, rng)
    simulator = BModeSimulator(phantom, image_size)
    images = np.empty((n, 1, image_size, image_size), np.uint8)
    for start in tqdm(range(0, n, batch_size), desc=f"rendering {phantom.name}", unit="batch", disable=not progress):
        chunk = targets[start:start + batch_size]
        images[start:start + len(chunk), 0] = simulator.render(chunk[:, :5], chunk[:, 5])
    return {
        "images": torch.from_numpy(images),
        "labels": torch.from_numpy(labels.astype(np.int64)),
        "poses": torch.from_numpy(targets[:, :5].astype(np.float32)),
        "forces": torch.from_numpy(targets[:, 5].astype(np.float32)),
    }


def save_dataset(data: dict[str, torch.Tensor], path: Path, meta: dict) -> None:
    """Write atomically (temporary file, then rename), so an interrupted run leaves no broken file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({**data, "meta": meta}, tmp)
    tmp.replace(path)


def load_dataset(path: Path) -> dict:
    """Read a dataset file without executing code from it."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"dataset file {str(path)!r} does not exist")
    data = torch.load(path, map_location="cpu", weights_only=True)
    missing = {"images", "labels", "poses", "forces"} - set(data)
    if missing:
        raise ValueError(f"{path} is not a rus_coach quality dataset: missing {sorted(missing)}")
    return data


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Generate stratified labelled B-mode images")
    parser.add_argument("--phantom", default="p0", choices=sorted(PHANTOMS))
    parser.add_argument("--n", type=int, default=60000, help="number of images (>= 5)")
    parser.add_argument("--out", type=Path, required=True, help="output file (.pt)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=128)
    args = parser.parse_args(argv)
    if args.n < len(RATINGS):
        parser.error(f"--n must be >= {len(RATINGS)}, got {args.n}")
    if args.image_size < 16:
        parser.error(f"--image-size must be >= 16, got {args.image_size}")
    if args.out.suffix != ".pt":
        parser.error(f"--out must end in .pt, got {args.out.name!r}")
    if not args.out.parent.exists():
        parser.error(f"--out directory {str(args.out.parent)!r} does not exist")
    start = time.perf_counter()
    data = generate_dataset(args.phantom, args.n, args.seed, args.image_size, progress=True)
    meta = {"phantom": args.phantom, "n": args.n, "seed": args.seed, "image_size": args.image_size}
    save_dataset(data, args.out, meta)
    counts = torch.bincount(data["labels"], minlength=Q_MAX + 1).tolist()
    print(f"wrote {args.out}: {args.n} images, per rating 0..5 {counts}, {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
