"""Figure for the README: the cues beside the bladder that tell a policy which way to move.

    python experiments/anatomy_figure.py --out docs/images/anatomy_cues.png [--phantom p0] [--size 192]

For y, roll and yaw, the B-mode image and the tissue labels at the optimum and
offset either way (the others at the optimum): each pair of mirror offsets
shows two different views. A legend names the tissue colours.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rus_coach.sim.imaging import LABEL_NAMES, BModeSimulator
from rus_coach.sim.phantoms import PHANTOMS, get_phantom
from rus_coach.cli.figures import require_image_path

SWEEPS = (("y", 1, 0.008, "mm", 1000.0), ("roll", 2, 0.08, "rad", 1.0), ("yaw", 4, 0.2, "rad", 1.0))
"""(axis name, index, offset, unit, display scale)."""

_PALETTE = np.array(
    [
        [0, 0, 0],
        [150, 150, 150],
        [210, 200, 120],
        [230, 200, 40],
        [250, 250, 250],
        [60, 60, 60],
        [40, 120, 230],
        [180, 100, 200],
        [60, 60, 255],
        [90, 200, 150],
        [40, 80, 140],
        [200, 255, 255],
        [30, 30, 200],
        [120, 120, 230],
        [100, 220, 240],
    ],
    dtype=np.uint8,
)  # BGR per label of LABEL_NAMES


def tiles(phantom_name: str, size: int) -> np.ndarray:
    phantom = get_phantom(phantom_name)
    simulator = BModeSimulator(phantom, size)
    optimum = phantom.optimal_pose
    rows = []
    for name, index, offset, unit, scale in SWEEPS:
        row = []
        for sign in (-1, 0, 1):
            pose = optimum.copy()
            pose[index] += sign * offset
            image = simulator.render(pose[None, :5], pose[5:])[0]
            labels = simulator.render_labels(pose[None, :5], pose[5:])[0]
            text = "optimum" if sign == 0 else f"{name} {sign * offset * scale:+g} {unit}"
            top = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
            bottom = _PALETTE[labels][: int(size * 0.72)]
            tile = np.vstack([top[: int(size * 0.72)], bottom])
            tile = cv2.copyMakeBorder(tile, 18, 2, 2, 2, cv2.BORDER_CONSTANT, value=(255, 255, 255))
            cv2.putText(tile, text, (4, 13), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
            row.append(tile)
        rows.append(np.hstack(row))
    return np.vstack(rows)


def legend(width: int) -> np.ndarray:
    names = [(i, n) for i, n in enumerate(LABEL_NAMES) if n != "none"]
    per_row = 5
    canvas = np.full((22 * ((len(names) + per_row - 1) // per_row) + 6, width, 3), 255, np.uint8)
    step = width // per_row
    for k, (index, name) in enumerate(names):
        x, y = 6 + (k % per_row) * step, 6 + (k // per_row) * 22
        cv2.rectangle(canvas, (x, y), (x + 14, y + 14), tuple(int(c) for c in _PALETTE[index]), -1)
        cv2.rectangle(canvas, (x, y), (x + 14, y + 14), (0, 0, 0), 1)
        cv2.putText(
            canvas, name.replace("_", " "), (x + 18, y + 12), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (0, 0, 0), 1, cv2.LINE_AA
        )
    return canvas


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images/anatomy_cues.png"))
    parser.add_argument("--phantom", default="p0", choices=sorted(PHANTOMS))
    parser.add_argument("--size", type=int, default=192, help="tile size in pixels (>= 64)")
    args = parser.parse_args(argv)
    if args.size < 64:
        parser.error(f"--size must be >= 64, got {args.size}")
    require_image_path(parser, args.out)
    grid = tiles(args.phantom, args.size)
    title = np.full((24, grid.shape[1], 3), 255, np.uint8)
    cv2.putText(
        title,
        f"{args.phantom.upper()}: B-mode (top) and tissues (bottom) either side of the optimum",
        (6, 17),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.5,
        (0, 0, 0),
        1,
        cv2.LINE_AA,
    )
    figure = np.vstack([title, grid, legend(grid.shape[1])])
    if not cv2.imwrite(str(args.out), figure):
        raise SystemExit(f"could not write {args.out}")
    print(f"wrote {args.out} ({figure.shape[1]} x {figure.shape[0]})")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
