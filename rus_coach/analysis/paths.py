"""Paths as records may keep them: records hold no absolute paths (command lines of benchmarks, run folders)."""

from __future__ import annotations

from pathlib import Path


def portable(argument: str) -> str:
    """An argument as a record may keep it: an absolute path inside the working directory made relative to it,
    one outside reduced to its file name (records hold no absolute paths)."""
    path = Path(argument)
    if not path.is_absolute():
        return argument
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return path.name
