"""Gallery of simulated B-mode images across sweeps of the six action axes.

    python -m rus_coach.sim.gallery --phantom p0 --out gallery.png [--columns 7] [--image-size 128]

Each row sweeps one of x, y, roll, pitch, yaw and fz over the paper's limits
with the other five at the phantom's optimum; each tile is labelled with the
swept value and its ground-truth quality q. ``--phantom all`` stacks P0 and P1.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rus_coach.sim.ground_truth import ground_truth_quality
from rus_coach.sim.imaging import BModeSimulator
from rus_coach.sim.phantoms import PHANTOMS, get_phantom
from rus_coach.sim.task import ACTION_LIMITS, ACTION_NAMES
from rus_coach.cli.figures import require_image_path

_UNITS = ("m", "m", "rad", "rad", "rad", "N")
_FORMATS = ("{:+.3f}", "{:+.3f}", "{:+.2f}", "{:+.2f}", "{:+.2f}", "{:.1f}")


def sweep_poses(phantom_name: str, columns: int) -> np.ndarray:
    """[6, columns, 6] targets: row a sweeps axis a over its limits, the rest at the optimum."""
    optimum = get_phantom(phantom_name).optimal_pose
    poses = np.tile(optimum, (6, columns, 1))
    for axis in range(6):
        poses[axis, :, axis] = np.linspace(*ACTION_LIMITS[axis], columns)
    return poses


def gallery(phantom_name: str, columns: int = 7, image_size: int = 128) -> np.ndarray:
    """Labelled grid (uint8 [H, W]) of B-mode images for one phantom."""
    phantom = get_phantom(phantom_name)
    poses = sweep_poses(phantom_name, columns).reshape(-1, 6)
    images = BModeSimulator(phantom, image_size).render(poses[:, :5], poses[:, 5])
    quality = ground_truth_quality(phantom, poses[:, :5], poses[:, 5])
    tiles = []
    for index, (image, q, pose) in enumerate(zip(images, quality, poses)):
        axis = index // columns
        tile = cv2.copyMakeBorder(image, 16, 2, 2, 2, cv2.BORDER_CONSTANT, value=255)
        text = f"{ACTION_NAMES[axis]}={_FORMATS[axis].format(pose[axis])} q={q}"
        cv2.putText(tile, text, (3, 12), cv2.FONT_HERSHEY_SIMPLEX, 0.33 * image_size / 128, 0, 1, cv2.LINE_AA)
        tiles.append(tile)
    rows = [np.hstack(tiles[r * columns : (r + 1) * columns]) for r in range(6)]
    title = np.full((22, rows[0].shape[1]), 255, np.uint8)
    cv2.putText(
        title,
        f"{phantom_name.upper()}: {phantom.description} (others at the optimum)",
        (4, 16),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        0,
        1,
        cv2.LINE_AA,
    )
    return np.vstack([title] + rows)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description="Grid of simulated B-mode images across action sweeps")
    parser.add_argument("--phantom", default="p0", choices=sorted(PHANTOMS) + ["all"])
    parser.add_argument("--out", type=Path, default=Path("gallery.png"), help="output image (.png or .jpg)")
    parser.add_argument("--columns", type=int, default=7, help="values per sweep (>= 2)")
    parser.add_argument("--image-size", type=int, default=128, help="tile size in pixels (>= 16)")
    args = parser.parse_args(argv)
    require_image_path(parser, args.out)
    if args.columns < 2:
        parser.error(f"--columns must be >= 2, got {args.columns}")
    if args.image_size < 16:
        parser.error(f"--image-size must be >= 16, got {args.image_size}")
    names = sorted(PHANTOMS) if args.phantom == "all" else [args.phantom]
    grid = np.vstack([gallery(name, args.columns, args.image_size) for name in names])
    if not cv2.imwrite(str(args.out), grid):
        raise SystemExit(f"could not write {args.out}")
    print(f"wrote {args.out} ({grid.shape[1]} x {grid.shape[0]})")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
