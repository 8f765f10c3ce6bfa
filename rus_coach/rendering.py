"""Pick MuJoCo's offscreen GL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at import. A user's own setting always wins;
otherwise OSMesa (CPU, Debian's ``libosmesa6``) is chosen when its library is
installed. Without any GL the simulator still runs; only the robot view in
videos and figures is skipped (with a warning), the ultrasound images need no GL.
"""

from __future__ import annotations

import ctypes.util
import os
import sys


def choose_gl_backend() -> str | None:
    """Set ``MUJOCO_GL`` if unset and a backend is available; returns the backend in force."""
    if "mujoco" in sys.modules or "MUJOCO_GL" in os.environ:
        return os.environ.get("MUJOCO_GL")
    if ctypes.util.find_library("OSMesa"):
        os.environ["MUJOCO_GL"] = "osmesa"
    return os.environ.get("MUJOCO_GL")


choose_gl_backend()
