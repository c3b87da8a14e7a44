"""MuJoCo's OpenGL backend, chosen before mujoco is imported (mujoco reads MUJOCO_GL on import).

`kr5sim/__init__.py` (through `kr5sim.viz`) calls `configure()` before anything else; later calls
do nothing. MUJOCO_GL set by the user is kept; unset, it becomes
`egl` when libEGL is installed, else `osmesa` when libOSMesa is. An unusable value (or no library)
sets it to `disable`, so that everything but rendering still works, and `problem` says what to do;
the renderer raises it.

`context(width, height)` is this process's GL context for that size, made on first use and kept, so
that a process rendering several videos opens one (a new context costs 0.2 s with Mesa's software
renderer, and its compiled shaders are lost with it).
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from typing import Any

OFFSCREEN = ("egl", "osmesa")  # the backends that work without a display
_MUJOCO_ACCEPTS = ("", "enable", "enabled", "on", "true", "1", "glfw", "glx", "egl", "osmesa")
_DISABLED = ("disable", "disabled", "off", "false", "0")
INSTALL_HINT = (
    "install Debian's libegl1 and libgl1-mesa-dri for MUJOCO_GL=egl, or libosmesa6 for MUJOCO_GL=osmesa"
)

problem: str | None = None  # why rendering cannot work in this process, if known at import
_configured = False
_contexts: dict[tuple[int, int, int], Any] = {}  # (pid, width, height) -> mujoco's GLContext


def configure() -> None:  # noqa: C901  (one branch per platform and backend MuJoCo can use)
    """Set MUJOCO_GL for this process if the user did not (see the module docstring)."""
    global problem, _configured
    if _configured:
        return
    _configured = True
    value = os.environ.get("MUJOCO_GL", "").strip().lower()
    display = bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if "mujoco" in sys.modules:  # too late to choose: mujoco read MUJOCO_GL when it was imported
        if not value and not display:
            problem = (
                "mujoco was imported before kr5sim without MUJOCO_GL, so it uses GLFW, which needs a "
                "display: set MUJOCO_GL=egl (or osmesa) before importing mujoco, or import kr5sim first"
            )
        return
    if value in _DISABLED:
        problem = f"rendering is disabled (MUJOCO_GL={value!r}): set MUJOCO_GL=egl or osmesa"
        return
    if value:
        if value not in _MUJOCO_ACCEPTS:
            problem = (
                f"MUJOCO_GL={value!r} is not an OpenGL backend: set MUJOCO_GL=egl or osmesa, or unset it"
            )
            os.environ["MUJOCO_GL"] = "disable"  # mujoco refuses to import with an unknown value
        elif value in OFFSCREEN:
            os.environ["PYOPENGL_PLATFORM"] = value  # PyOpenGL must agree, or mujoco refuses
            library = "EGL" if value == "egl" else "OSMesa"
            if not ctypes.util.find_library(library):
                problem = f"MUJOCO_GL={value} needs lib{library}, which is not installed: {INSTALL_HINT}"
        elif not display:
            problem = f"MUJOCO_GL={value!r} needs a display and there is none: set MUJOCO_GL=egl or osmesa"
        return
    platform = os.environ.get("PYOPENGL_PLATFORM", "").strip().lower()
    if platform in OFFSCREEN:  # the user chose through PyOpenGL's variable
        os.environ["MUJOCO_GL"] = platform
        return
    for backend, library in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(library):
            os.environ["MUJOCO_GL"] = os.environ["PYOPENGL_PLATFORM"] = backend
            return
    problem = f"no off-screen OpenGL library found: {INSTALL_HINT}"
    os.environ["MUJOCO_GL"] = "disable"


def backend() -> str:
    """The backend mujoco was (or will be) imported with."""
    return os.environ.get("MUJOCO_GL", "").strip().lower() or "glfw"


def context(width: int, height: int) -> Any:
    """This process's GL context for rendering at width x height [px] (mujoco's `GLContext` of the
    backend), made on first use and kept until the process ends. A forked child does not use or free
    the ones it inherited (see `opened`).

    Args:
        width: the frame's width [px]
        height: its height [px]
    """
    key = (os.getpid(), width, height)
    if key not in _contexts:
        import mujoco

        kept = type("KeptGLContext", (mujoco.GLContext,), {"__del__": lambda self: None})
        _contexts[key] = kept(width, height)
    return _contexts[key]


def opened() -> bool:
    """Whether this process (or the one it was forked from) has opened a GL context through
    `context`: its forked children cannot render (the driver's threads do not survive a fork)."""
    return bool(_contexts)
