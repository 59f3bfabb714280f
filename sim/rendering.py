"""Offscreen OpenGL backend selection for MuJoCo.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, so every
module of :mod:`sim` that renders imports MuJoCo through :func:`import_mujoco`
instead of ``import mujoco``. The backend is EGL (Mesa's llvmpipe on a machine
without a GPU), falling back to OSMesa; when neither can create a
context, :class:`RenderBackendError` says which Debian package to install.

Mesa loads its driver (``swrast_dri.so``, llvmpipe) with ``RTLD_GLOBAL``, which puts
its ``libLLVM-NN.so`` into the process's global symbol scope as soon as an EGL display
is initialised (``dm_control.mjcf`` does that on import). A Python extension loaded
later that carries its own copy of LLVM with exported symbols then binds to Mesa's LLVM
instead of its own and crashes in its static initialisers: ``import triton`` (which
PyTorch does when building an optimiser) segfaults. :func:`preload_llvm_extensions`
loads such extensions (``triton``) first, ``RTLD_LOCAL``, so that each keeps its own
LLVM; :func:`import_mujoco` calls it before anything loads Mesa. docs/reliability.md
has the details.
"""

from __future__ import annotations

import ctypes
import importlib.util
import os
import sys

_BACKENDS = ("egl", "osmesa")
_PACKAGES = {
    "egl": "libegl1 libgl1-mesa-dri (apt-get install libegl1 libgl1-mesa-dri)",
    "osmesa": "libosmesa6 (apt-get install libosmesa6)",
}


#: Extensions that link a private LLVM with exported symbols: (package, path of the library
#: inside the package). Loaded before Mesa, so that Mesa's LLVM cannot interpose on them.
_LLVM_EXTENSIONS = (("triton", ("_C", "libtriton.so")),)
#: Set to ``0`` to skip :func:`preload_llvm_extensions`.
PRELOAD_VARIABLE = "SACCADE_TREE_PRELOAD_LLVM"
_preloaded: list[str] | None = None


def _mesa_llvm_loaded() -> bool:
    """Whether a ``libLLVM`` shared library (Mesa's) is mapped into this process."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as maps:
            return any("/libLLVM" in line for line in maps)
    except OSError:
        return False


def preload_llvm_extensions() -> list[str]:
    """Load the installed LLVM-carrying extensions (``triton``) before Mesa; return their paths.

    Only the shared library is loaded (``RTLD_NOW | RTLD_LOCAL``, about 0.05 s and 75 MB of
    resident memory for triton), not the Python package; a later ``import triton`` reuses
    it. If Mesa's LLVM is already loaded (MuJoCo rendering was set up before
    :mod:`sim`), ``RTLD_DEEPBIND`` keeps the library's own symbols first. Runs once; does
    nothing where the package is not installed, where it is already imported, or when
    ``SACCADE_TREE_PRELOAD_LLVM=0``.
    """
    global _preloaded
    if _preloaded is not None:
        return _preloaded
    _preloaded = []
    if os.environ.get(PRELOAD_VARIABLE, "1") == "0":
        return _preloaded
    for package, relative in _LLVM_EXTENSIONS:
        if package in sys.modules:
            continue  # already loaded, before Mesa or not: nothing left to choose
        try:
            spec = importlib.util.find_spec(package)  # finds the package without importing it
        except (ImportError, ValueError):
            continue
        for location in (spec.submodule_search_locations or []) if spec else []:
            path = os.path.join(location, *relative)
            if not os.path.isfile(path):
                continue
            flags = os.RTLD_NOW | os.RTLD_LOCAL
            if _mesa_llvm_loaded():
                flags |= getattr(os, "RTLD_DEEPBIND", 0)
            try:
                ctypes.CDLL(path, mode=flags)
            except OSError:
                continue  # a broken install: let the real import report it
            _preloaded.append(path)
            break
    return _preloaded


class RenderBackendError(RuntimeError):
    """No offscreen OpenGL backend could render."""


def _probe(backend: str) -> str | None:
    """Return None when ``backend`` can create a context, else the error text.

    The context is made in a forked child where the platform forks (Linux): a process that
    has initialised EGL or OSMesa cannot fork a child that renders (Mesa's state and its
    threads do not survive a fork; the child hangs at its first render), and Gymnasium's
    async vector env forks its envs from the process that imported this module. The
    renderer itself is made on the first image, in whichever process renders."""
    if not hasattr(os, "fork"):
        return _probe_here(backend)
    read_end, write_end = os.pipe()
    child = os.fork()
    if child == 0:  # the child: probe, report, leave without running the parent's exit code
        os.close(read_end)
        failure = _probe_here(backend)
        os.write(write_end, (failure or "").encode()[:4000])
        os._exit(0)
    os.close(write_end)
    with os.fdopen(read_end, "rb") as pipe:
        failure = pipe.read().decode()
    _, status = os.waitpid(child, 0)
    if status != 0:
        return f"the probe's process ended with status {status}"
    return failure or None


def _probe_here(backend: str) -> str | None:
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
    preload_llvm_extensions()  # before the probe's context loads Mesa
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


class RenderForkError(RuntimeError):
    """This process was forked from one that had already rendered: Mesa cannot render here."""


#: The process that made this module's first renderer (None: none yet). A fork copies it, so a
#: child can tell that its parent had a GL context before the fork.
_rendering_pid: int | None = None


def new_renderer(model, height: int, width: int):
    """``mujoco.Renderer(model, height, width)``, refused in one line where it would hang: in a
    process forked from one that had already rendered, Mesa's EGL or OSMesa state (and its
    threads) did not survive the fork, and the first render waits forever. Gymnasium's async
    vector env forks its envs on Linux: from a process that has not rendered yet they render;
    from one that has, give them another start method."""
    global _rendering_pid
    if _rendering_pid is not None and _rendering_pid != os.getpid():
        raise RenderForkError(
            f"this process was forked from process {_rendering_pid}, which had already rendered "
            "with MuJoCo; Mesa cannot render in a forked copy of it: start the envs with "
            "'spawn' or 'forkserver' instead (gymnasium.make_vec(..., vectorization_mode="
            "'async', vector_kwargs={'context': 'spawn'}), or SubprocVecEnv(..., "
            "start_method='spawn'))"
        )
    renderer = import_mujoco().Renderer(model, height, width)
    _rendering_pid = os.getpid()
    return renderer


def import_mujoco():
    """Import and return :mod:`mujoco` with a working offscreen backend selected."""
    preload_llvm_extensions()  # also when mujoco was imported first: Mesa loads later
    if "mujoco" not in sys.modules:
        select_backend()
    import mujoco

    return mujoco
