"""Where a figure may be written: the one check of an image output path that every figure CLI makes."""

from __future__ import annotations

import argparse
from pathlib import Path

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg")


def require_image_path(parser: argparse.ArgumentParser, path: Path, option: str = "--out") -> None:
    """Stop the CLI (``parser.error``) unless ``path`` is a .png/.jpg/.jpeg file in an existing folder."""
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        parser.error(f"{option} must end in .png, .jpg or .jpeg, got {path.name!r}")
    if not path.parent.is_dir():
        parser.error(f"{option} directory {str(path.parent)!r} does not exist")
