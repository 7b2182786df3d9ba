"""The offscreen OpenGL context (``MUJOCO_GL``, egl by default), or an error that says what to install."""

from __future__ import annotations

import os

from knee_testbed.errors import KneeTestbedError

GL_PACKAGES: dict[str, str] = {
    "egl": "libegl1 and libgl1-mesa-dri (Debian/Ubuntu: apt-get install libegl1 libgl1-mesa-dri)",
    "osmesa": "libosmesa6 (Debian/Ubuntu: apt-get install libosmesa6)",
    "glfw": "libglfw3 and a display (or use MUJOCO_GL=egl)",
}
"""MUJOCO_GL backend -> the system packages it needs."""


class GLUnavailableError(KneeTestbedError, RuntimeError):
    """No OpenGL backend could create an offscreen context: says what to install.

    A :class:`~knee_testbed.errors.KneeTestbedError` (the machine lacks a library, which
    the user can install) and, as before, a :class:`RuntimeError`.

    Parameters
    ----------
    reason : str
        What failed and which system packages to install (``GL_PACKAGES``).
    argument : str, optional
        Not used by ``gl_context``; kept from the base class.
    """


def gl_context(width: int, height: int):
    """An offscreen GL context for ``MUJOCO_GL`` (egl by default).

    Parameters
    ----------
    width, height : int
        The framebuffer's size, px.

    Returns
    -------
    mujoco.egl.GLContext, mujoco.osmesa.GLContext or mujoco.glfw.GLContext
        The context of the backend ``MUJOCO_GL`` names.

    Raises
    ------
    GLUnavailableError
        If rendering is disabled (``MUJOCO_GL=disable``) or the backend cannot create a
        context; the message names the system packages to install (``GL_PACKAGES``).
    """
    backend = os.environ.get("MUJOCO_GL", "egl").lower()
    if backend in ("disable", "disabled", "off", "false", "0"):
        raise GLUnavailableError(
            "offscreen rendering needs libEGL (MUJOCO_GL=egl) or libOSMesa, and neither was"
            f" found; install {GL_PACKAGES['egl']}, or record no video (video=False)"
        )
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.glfw import GLContext
        return GLContext(width, height)
    except Exception as error:  # ImportError, RuntimeError, OSError, EGL's own errors
        needs = GL_PACKAGES.get(backend, GL_PACKAGES["egl"])
        raise GLUnavailableError(
            f"offscreen rendering with MUJOCO_GL={backend} failed ({type(error).__name__}: {error});"
            f" install {needs}, or record no video (video=False)"
        ) from error
