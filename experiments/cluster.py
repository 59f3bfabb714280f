"""Ray, for the commands that run many independent jobs (docs/cluster.md).

``reproduce_paper.py --backend ray`` and ``sweep_epuck.py`` run their jobs on a Ray
cluster, or on a local Ray instance sized to this machine. Ray is the optional
``cluster`` extra (``pip install -e ".[cluster]"``): this module imports it only
when a command asks for it, and a command without it stops with one line saying so.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

from experiments.runkit import refuse

INSTALL = 'pip install -e ".[cluster]"'


def import_ray(what: str):
    """The ``ray`` module, or exit status 2 after one line on stderr saying how to install it."""
    try:
        import ray
    except ImportError:
        refuse(f"{what} needs Ray: {INSTALL} (docs/cluster.md)")
    return ray


def worker_env() -> dict[str, str]:
    """The environment every Ray worker gets: MuJoCo's offscreen backend (EGL unless this
    process chose another), whatever the worker's own shell had."""
    return {"MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}


@contextlib.contextmanager
def ray_session(address: str | None = None, num_cpus: int | None = None, what: str = "this") -> Iterator:
    """Ray, connected: to the cluster at ``address`` (``auto``, ``HOST:6379``,
    ``ray://HOST:10001``), or else to a new local instance of ``num_cpus`` CPUs (None: the
    machine's), without its dashboard. A Ray this process already connected (a test's) is
    used as it is and left running; one started here is shut down on leaving."""
    ray = import_ray(what)
    if ray.is_initialized():
        yield ray
        return
    runtime_env = {"env_vars": worker_env()}
    if address:
        ray.init(address=address, runtime_env=runtime_env)
    else:
        ray.init(num_cpus=num_cpus, include_dashboard=False, runtime_env=runtime_env)
    try:
        yield ray
    finally:
        ray.shutdown()


def cpus(ray) -> int:
    """The CPUs of the cluster ``ray`` is connected to."""
    return int(ray.cluster_resources().get("CPU", 0))
