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


def offscreen_gl() -> bool:
    """Whether MuJoCo may open an offscreen GL context here: its backend is OSMesa or EGL, or GLFW with a display.

    GLFW without a display (MuJoCo imported before this module could choose) fails to open one, and a
    second try aborts the process, so callers skip the robot view instead of trying.
    """
    import mujoco

    backend = getattr(getattr(mujoco, "GLContext", None), "__module__", "")  # mujoco.osmesa, .egl or .glfw
    if backend.endswith(("osmesa", "egl")):
        return True
    return backend.endswith("glfw") and bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


choose_gl_backend()
