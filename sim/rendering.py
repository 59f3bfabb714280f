"""Offscreen OpenGL backend selection for MuJoCo.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so every
module of :mod:`sim` that renders imports MuJoCo through :func:`import_mujoco`
instead of ``import mujoco``. The backend is EGL (Mesa's llvmpipe on a machine
without a GPU), falling back to OSMesa; when neither can create a
context, :class:`RenderBackendError` says which Debian package to install.
"""

from __future__ import annotations

import os
import sys

_BACKENDS = ("egl", "osmesa")
_PACKAGES = {
    "egl": "libegl1 libgl1-mesa-dri (apt-get install libegl1 libgl1-mesa-dri)",
    "osmesa": "libosmesa6 (apt-get install libosmesa6)",
}


class RenderBackendError(RuntimeError):
    """No offscreen OpenGL backend could render."""


def _probe(backend: str) -> str | None:
    """Return None when ``backend`` can create a context, else the error text."""
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        else:
            from mujoco.osmesa import GLContext
        context = GLContext(64, 64)
        context.make_current()
        context.free()
    except Exception as error:  # any import or driver failure means "unusable"
        return f"{type(error).__name__}: {error}"
    return None


def select_backend() -> str:
    """Choose and set ``MUJOCO_GL`` before MuJoCo is imported; return the backend.

    A backend the user set explicitly is kept (and checked). Otherwise EGL is
    tried, then OSMesa.
    """
    requested = os.environ.get("MUJOCO_GL")
    if "mujoco" in sys.modules and requested:
        return requested
    candidates = (requested,) if requested else _BACKENDS
    failures = []
    for backend in candidates:
        os.environ["MUJOCO_GL"] = backend
        os.environ["PYOPENGL_PLATFORM"] = backend
        if backend not in _PACKAGES:
            return backend  # e.g. "glfw" on a desktop: the user's choice
        failure = _probe(backend)
        if failure is None:
            return backend
        failures.append(f"  {backend}: {failure} -> install {_PACKAGES[backend]}")
    raise RenderBackendError(
        "No offscreen OpenGL backend works for MuJoCo rendering.\n"
        + "\n".join(failures)
        + "\nInstall one of the packages above, or set MUJOCO_GL to a working backend."
    )


def import_mujoco():
    """Import and return :mod:`mujoco` with a working offscreen backend selected."""
    if "mujoco" not in sys.modules:
        select_backend()
    import mujoco

    return mujoco
