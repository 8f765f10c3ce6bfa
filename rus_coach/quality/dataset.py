"""Labelled B-mode images for the quality network: stratified over the ratings 1..5.

    python -m rus_coach.quality.dataset --phantom p0 --n 80000 --out data/p0_80k.pt [--seed 0] [--speckle-seeds 0 1 2 3]
                                        [--standoff-probability 0.5] [--max-standoff-mm 25]

Probe poses and forces are drawn so that each rating 1..5 gets ``n / 5`` images
(uniform over the workspace alone would give almost no 4s and 5s: the q = 5 set
is under 0.1 % of it). Candidates come from a mixture of uniform draws and
Gaussian draws around the optimum at scales from 2 % to 60 % of each limit's
half-range; their ground-truth rating is computed first (cheap), and candidates
fill each rating's quota in order. Batches are rendered with the speckle textures
in turn, and a share of them under a gel stand-off pad of random thickness and
acoustics (:func:`with_standoff`), labelled for the padded phantom. The file is a
``torch.save`` dict of tensors (uint8 images), loadable with
``torch.load(path, weights_only=True)``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from rus_coach.storage.checkpoint import read_torch_file
from rus_coach.sim.ground_truth import Q_MAX, ground_truth_quality
from rus_coach.sim.imaging import BModeSimulator, ImagingConfig
from rus_coach.sim.phantoms import PHANTOMS, Acoustics, Layer, Phantom, get_phantom
from rus_coach.sim.task import ACTION_LIMITS

RATINGS = tuple(range(1, Q_MAX + 1))
"""Ratings the classifier learns (0 comes from the force rule, not from images)."""

DATASET_KEYS = ("images", "labels", "poses", "forces")
"""What every dataset file holds (newer ones also ``offsets``, ``standoff_mm`` and ``meta``)."""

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


STANDOFF_ACOUSTICS = {
    "attenuation_db_cm_mhz": (0.05, 0.6),
    "impedance_mrayl": (1.45, 1.62),
    "scatter_density": (0.02, 0.3),
    "scatter_strength": (0.1, 0.6),
}
"""Ranges (uniform) of a stand-off pad's acoustics: gel-like, scattering far less than tissue."""


def with_standoff(phantom, thickness: float, acoustics: Acoustics) -> Phantom:
    """``phantom`` under a gel stand-off pad of ``thickness`` (m) and ``acoustics``, as compliant as its top layer
    (so that coupling, and with it the optimal force, stay the phantom's own)."""
    phantom = get_phantom(phantom)
    top = phantom.layers[0]
    pad = Layer("standoff", thickness=thickness, stiffness=top.stiffness, damping=top.damping, acoustics=acoustics)
    return replace(phantom, name=f"{phantom.name}+standoff", layers=(pad, *phantom.layers))


def _random_standoff(phantom, rng: np.random.Generator, max_standoff_mm: float) -> Phantom:
    thickness = rng.uniform(3.0, max_standoff_mm) / 1000.0
    acoustics = Acoustics(**{name: float(rng.uniform(*bounds)) for name, bounds in STANDOFF_ACOUSTICS.items()})
    return with_standoff(phantom, thickness, acoustics)


def generate_dataset(
    phantom,
    n: int,
    seed: int,
    image_size: int = 128,
    batch_size: int = 256,
    progress: bool = False,
    speckle_seeds: tuple[int, ...] = (0,),
    standoff_probability: float = 0.0,
    max_standoff_mm: float = 25.0,
) -> dict[str, torch.Tensor]:
    """``n`` stratified images of ``phantom``: dict with ``images`` uint8 [n, 1, H, W], ``labels`` int64 [n]
    (ground truth 0..5), ``poses`` float32 [n, 5] (x, y, roll, pitch, yaw), ``forces`` float32 [n],
    ``offsets`` float32 [n, 6] (:func:`view_offsets` from the optimum of the phantom each image shows) and
    ``standoff_mm`` float32 [n] (0 without a pad).

    ``speckle_seeds``: speckle textures the batches are rendered with in turn (the env uses seed 0);
    several make a network that cannot learn one texture by heart. ``standoff_probability``: share of the
    batches rendered under a gel stand-off pad (:func:`with_standoff`) 3 mm to ``max_standoff_mm`` thick, with
    gel-like acoustics drawn from :data:`STANDOFF_ACOUSTICS`; their labels and offsets are those of the padded
    phantom, so image and label always agree."""
    phantom = get_phantom(phantom)
    if not speckle_seeds or not all(isinstance(s, (int, np.integer)) and s >= 0 for s in speckle_seeds):
        raise ValueError(f"speckle_seeds must name at least one seed, each an int >= 0, got {speckle_seeds!r}")
    if not 0.0 <= standoff_probability <= 1.0 or not max_standoff_mm >= 3.0:
        raise ValueError(
            f"standoff_probability must be in [0, 1] and max_standoff_mm >= 3, got "
            f"{standoff_probability!r}, {max_standoff_mm!r}"
        )
    rng = np.random.default_rng(seed)
    targets, labels = sample_stratified_poses(phantom, n, rng)
    offsets = view_offsets(phantom, targets[:, :5], targets[:, 5])
    standoff = np.zeros(n)
    simulators = [BModeSimulator(phantom, image_size, config=ImagingConfig(seed=int(s))) for s in speckle_seeds]
    images = np.empty((n, 1, image_size, image_size), np.uint8)
    for index, start in enumerate(
        tqdm(range(0, n, batch_size), desc=f"rendering {phantom.name}", unit="batch", disable=not progress)
    ):
        rows = slice(start, start + batch_size)
        chunk = targets[rows]
        simulator = simulators[index % len(simulators)]
        if standoff_probability > 0 and rng.random() < standoff_probability:
            padded = _random_standoff(phantom, rng, max_standoff_mm)
            simulator = BModeSimulator(padded, image_size, config=simulator.config)
            labels[rows] = ground_truth_quality(padded, chunk[:, :5], chunk[:, 5])
            offsets[rows] = view_offsets(padded, chunk[:, :5], chunk[:, 5])
            standoff[rows] = padded.layers[0].thickness * 1000.0
        images[rows, 0] = simulator.render(chunk[:, :5], chunk[:, 5])
    return {
        "images": torch.from_numpy(images),
        "labels": torch.from_numpy(labels.astype(np.int64)),
        "poses": torch.from_numpy(targets[:, :5].astype(np.float32)),
        "forces": torch.from_numpy(targets[:, 5].astype(np.float32)),
        "offsets": torch.from_numpy(offsets.astype(np.float32)),
        "standoff_mm": torch.from_numpy(standoff.astype(np.float32)),
    }


def rendering_variety(settings) -> dict:
    """The ``speckle_seeds``, ``standoff_probability`` and ``max_standoff_mm`` of ``settings`` (this module's CLI
    arguments, a ``QualityTrainConfig``), as :func:`generate_dataset` takes them."""
    return {
        "speckle_seeds": tuple(settings.speckle_seeds),
        "standoff_probability": settings.standoff_probability,
        "max_standoff_mm": settings.max_standoff_mm,
    }


def view_offsets(phantom, poses, forces) -> np.ndarray:
    """Signed offsets [n, 6] of probe poses [n, 5] and forces [n] from ``phantom``'s optimum, each over its
    action half-range: the view head's targets (x, y, roll, pitch, yaw, fz; 0 at the optimum)."""
    phantom = get_phantom(phantom)
    measured = np.concatenate([np.asarray(poses, float), np.asarray(forces, float).reshape(-1, 1)], axis=1)
    half_range = (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) / 2
    return (measured - phantom.optimal_pose) / half_range


def save_dataset(data: dict[str, torch.Tensor], path: Path, meta: dict) -> None:
    """Write atomically (temporary file, then rename), so an interrupted run leaves no broken file."""
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    torch.save({**data, "meta": meta}, tmp)
    tmp.replace(path)


def load_dataset(path: Path) -> dict:
    """Read a dataset file without executing code from it; a corrupt or foreign one raises ``CheckpointError``."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"dataset file {str(path)!r} does not exist")
    return read_torch_file(path, "rus_coach quality dataset", DATASET_KEYS)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Generate stratified labelled B-mode images")
    parser.add_argument("--phantom", default="p0", choices=sorted(PHANTOMS))
    parser.add_argument("--n", type=int, default=80000, help="number of images (>= 5)")
    parser.add_argument("--out", type=Path, required=True, help="output file (.pt)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--image-size", type=int, default=128)
    parser.add_argument(
        "--speckle-seeds",
        type=int,
        nargs="+",
        default=[0, 1, 2, 3],
        help="speckle textures the batches are rendered with in turn (as the trainer's default)",
    )
    parser.add_argument(
        "--standoff-probability",
        type=float,
        default=0.5,
        help="share of the batches rendered under a gel stand-off pad (as the trainer's default)",
    )
    parser.add_argument("--max-standoff-mm", type=float, default=25.0, help="thickest pad (mm, >= 3)")
    args = parser.parse_args(argv)
    if args.n < len(RATINGS):
        parser.error(f"--n must be >= {len(RATINGS)}, got {args.n}")
    if args.image_size < 16:
        parser.error(f"--image-size must be >= 16, got {args.image_size}")
    if min(args.speckle_seeds) < 0:
        parser.error(f"--speckle-seeds must be ints >= 0, got {args.speckle_seeds}")
    if not 0.0 <= args.standoff_probability <= 1.0 or args.max_standoff_mm < 3.0:
        parser.error(
            f"--standoff-probability must be in [0, 1] and --max-standoff-mm >= 3, got "
            f"{args.standoff_probability} and {args.max_standoff_mm}"
        )
    if args.out.suffix != ".pt":
        parser.error(f"--out must end in .pt, got {args.out.name!r}")
    if not args.out.parent.exists():
        parser.error(f"--out directory {str(args.out.parent)!r} does not exist")
    start = time.perf_counter()
    data = generate_dataset(args.phantom, args.n, args.seed, args.image_size, progress=True, **rendering_variety(args))
    meta = {
        "phantom": args.phantom,
        "n": args.n,
        "seed": args.seed,
        "image_size": args.image_size,
        "speckle_seeds": list(args.speckle_seeds),
        "standoff_probability": args.standoff_probability,
        "max_standoff_mm": args.max_standoff_mm,
    }
    save_dataset(data, args.out, meta)
    counts = torch.bincount(data["labels"], minlength=Q_MAX + 1).tolist()
    print(f"wrote {args.out}: {args.n} images, per rating 0..5 {counts}, {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
