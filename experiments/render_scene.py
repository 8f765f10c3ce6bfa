"""Pictures for the README: the scanning cell and the ground-truth quality landscape.

    python experiments/render_scene.py --out docs/images        # OSMesa where installed (rus_coach.runtime.rendering)

Writes ``scanner.png`` (the arm holding the probe at each phantom's optimum,
rendered offscreen by MuJoCo; needs a GL backend, e.g. Debian's libosmesa6) and
``quality_map.png`` (ground-truth rating over x-y and over force-yaw around the
optimum, for P0 and P1; needs only OpenCV).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rus_coach.sim import ACTION_LIMITS, PHANTOMS, get_phantom, ground_truth_quality
from rus_coach.envs import make_env

_COLOURS = np.array(
    [[40, 40, 40], [60, 60, 160], [60, 130, 220], [70, 200, 230], [110, 220, 120], [40, 170, 40]], dtype=np.uint8
)  # BGR per quality 0..5


def quality_panel(phantom_name: str, axes: tuple[int, int], size: int = 220) -> np.ndarray:
    """Image of the ground-truth rating over two action axes, the others at the optimum."""
    phantom = get_phantom(phantom_name)
    opt = phantom.optimal_pose
    a, b = axes
    u = np.linspace(*ACTION_LIMITS[a], size)
    v = np.linspace(*ACTION_LIMITS[b], size)
    grid = np.tile(opt, (size * size, 1))
    grid[:, a] = np.repeat(u[None, :], size, 0).reshape(-1)
    grid[:, b] = np.repeat(v[::-1, None], size, 1).reshape(-1)
    q = ground_truth_quality(phantom, grid[:, :5], grid[:, 5]).reshape(size, size)
    img = _COLOURS[q]
    names = ["x", "y", "roll", "pitch", "yaw", "fz"]
    canvas = cv2.copyMakeBorder(img, 28, 22, 8, 8, cv2.BORDER_CONSTANT, value=(255, 255, 255))
    cv2.putText(
        canvas,
        f"{phantom_name.upper()}: {names[a]} (horiz.) vs {names[b]}",
        (8, 19),
        cv2.FONT_HERSHEY_SIMPLEX,
        0.45,
        (0, 0, 0),
        1,
        cv2.LINE_AA,
    )
    return canvas


def quality_map(out: Path) -> Path:
    rows = [
        np.hstack([quality_panel(p, (0, 1)), quality_panel(p, (4, 5)), quality_panel(p, (2, 3))])
        for p in sorted(PHANTOMS)
    ]
    legend = np.full((30, rows[0].shape[1], 3), 255, np.uint8)
    for q in range(6):
        x = 10 + q * 110
        cv2.rectangle(legend, (x, 8), (x + 18, 24), tuple(int(c) for c in _COLOURS[q]), -1)
        cv2.putText(legend, f"q = {q}", (x + 24, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    path = out / "quality_map.png"
    cv2.imwrite(str(path), np.vstack(rows + [legend]))
    return path


def scanner_picture(out: Path) -> Path:
    import mujoco

    frames = []
    for name in sorted(PHANTOMS):
        env = make_env(
            name,
            batch_size=1,
            seed=0,
            action_mode="absolute",
            terminate_quality=None,
            state="ground_truth",
            reward_source="ground_truth",
        )
        env.reset()
        opt = env.phantom.optimal_pose
        action = 2 * (opt - ACTION_LIMITS[:, 0]) / (ACTION_LIMITS[:, 1] - ACTION_LIMITS[:, 0]) - 1
        env.episodes.step(action[None])
        env.episodes.scanner.step(env.episodes.targets, 1.0)
        cell = env.episodes.scanner.cells[0]
        cell.forward()
        with mujoco.Renderer(cell.model, 360, 480) as renderer:
            renderer.update_scene(cell.data, camera="overview")
            rgb = renderer.render()
        frame = cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)
        cv2.putText(
            frame,
            f"{name.upper()}  fz = {cell.contact_force():.1f} N",
            (10, 24),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.6,
            (255, 255, 255),
            1,
            cv2.LINE_AA,
        )
        frames.append(frame)
    path = out / "scanner.png"
    cv2.imwrite(str(path), np.hstack(frames))
    return path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print("wrote", quality_map(args.out))
    print("wrote", scanner_picture(args.out))


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
