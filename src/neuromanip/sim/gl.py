"""MuJoCo's OpenGL backend: EGL on a headless Linux machine, chosen before mujoco loads.

MuJoCo picks its OpenGL backend when it is first imported. On a Linux machine without a
display, the default (GLFW) cannot create a context, while EGL renders headless; so
importing this module chooses EGL there unless the user chose a backend. Every module of
``neuromanip.sim`` that imports mujoco imports this one first (too late if mujoco was
imported before).
"""

from __future__ import annotations

import os
import sys


def headless() -> bool:
    """True on a Linux machine without an X11 or Wayland display."""
    return (
        sys.platform.startswith("linux")
        and not os.environ.get("DISPLAY")
        and not os.environ.get("WAYLAND_DISPLAY")
    )


if headless():
    os.environ.setdefault("MUJOCO_GL", "egl")


def check_gl_backend() -> None:
    """Refuse to render with GLFW on a headless machine (GLFW would abort the process)."""
    from mujoco import gl_context

    backend = getattr(getattr(gl_context, "GLContext", None), "__module__", "") or ""
    if headless() and backend.startswith("mujoco.glfw"):
        raise RuntimeError(
            "MuJoCo chose its GLFW backend, which cannot render without a display; set "
            "MUJOCO_GL=egl (or osmesa) in the environment before mujoco is first imported"
        )
