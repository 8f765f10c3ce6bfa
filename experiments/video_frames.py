"""Still frames of a run's evaluation video for the README.

    python experiments/video_frames.py RUN_DIR/evaluation.mp4 --out docs/images/evaluation_frames.png [--frames 3]

Takes ``--frames`` frames evenly spread from the first to the last (the robot
view beside the B-mode image and both ratings, as ``rus_coach.runtime.rendering``
writes them) and stacks them top to bottom.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from rus_coach.cli.figures import require_image_path


def read_frames(video: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(video))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("video", type=Path, help="an evaluation.mp4 of a training run")
    parser.add_argument("--out", type=Path, default=Path("docs/images/evaluation_frames.png"))
    parser.add_argument("--frames", type=int, default=3, help="frames to keep (>= 1)")
    args = parser.parse_args(argv)
    if not args.video.is_file():
        parser.error(f"video {str(args.video)!r} does not exist")
    if args.frames < 1:
        parser.error(f"--frames must be >= 1, got {args.frames}")
    require_image_path(parser, args.out)
    frames = read_frames(args.video)
    if not frames:
        raise SystemExit(f"{args.video}: no frames could be read")
    picks = np.linspace(0, len(frames) - 1, args.frames).round().astype(int)
    if not cv2.imwrite(str(args.out), np.vstack([frames[i] for i in picks])):
        raise SystemExit(f"could not write {args.out}")
    print(f"wrote {args.out}: frames {picks.tolist()} of {len(frames)}")


if __name__ == "__main__":
    from rus_coach.cli.ending import freeze_at_exit

    freeze_at_exit()
    main()
