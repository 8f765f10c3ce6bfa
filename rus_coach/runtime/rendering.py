"""Pick MuJoCo's offscreen GL backend before ``mujoco`` is imported.

MuJoCo reads ``MUJOCO_GL`` once, at import. A user's own setting always wins;
otherwise OSMesa (CPU, Debian's ``libosmesa6``) is chosen when its library is
installed. Without any GL the simulator still runs; only the robot view (in the
evaluation video and the coaching console) is skipped, with a warning that says
why (``why_no_offscreen_gl``); the ultrasound images need no GL.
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


def why_no_offscreen_gl() -> str | None:
    """Why MuJoCo cannot open an offscreen GL context here, or None where its backend can try.

    OSMesa, EGL, macOS's CGL and Windows' WGL can; GLFW can where there is a display (always on macOS and
    Windows). On Linux without a display (MuJoCo imported before this module could choose) GLFW fails to
    open one, and a second try aborts the process, so callers skip the robot view instead of trying.
    """
    import mujoco

    backend = getattr(getattr(mujoco, "GLContext", None), "__module__", "")  # mujoco.osmesa, .egl, .glfw, ...
    name = backend.rsplit(".", 1)[-1]
    if name in ("osmesa", "egl", "cgl", "wgl"):
        return None
    if name == "glfw":
        if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            return (
                "MuJoCo's backend is GLFW without a display: install libosmesa6, or set MUJOCO_GL=osmesa or egl "
                "before importing mujoco"
            )
        return None
    return (
        f"MuJoCo has no usable GL backend (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')!r}, "
        f"{backend or 'no GL context class'})"
    )


def offscreen_renderer(model, height: int, width: int):
    """A ``mujoco.Renderer`` of ``model``, or a RuntimeError saying why this machine cannot open one."""
    import mujoco

    reason = why_no_offscreen_gl()
    if reason:
        raise RuntimeError(reason)
    return mujoco.Renderer(model, height, width)


choose_gl_backend()
