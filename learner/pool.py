"""Worker processes, each with its own environment, that run episodes for the learner.

A :class:`WorkerPool` starts ``n_workers`` processes (``spawn``: nothing of the parent's
MuJoCo or OpenGL state is inherited) and keeps them for as long as it is open, one
``learn()`` call or a whole command. Each worker builds its environment once, from a
picklable factory (e.g. ``experiments.epuck.EpuckTask().make_env``), on its first
task, and holds a copy of the agent that :meth:`WorkerPool.load` sends it. A task is
a module-level function ``function(worker, *args)`` with ``worker`` the
:class:`Worker` (its ``env`` and ``agent``); what it returns is sent back.

:mod:`learner.parallel` runs Table I's phases on a pool (docs/performance.md, 'Workers').
"""

from __future__ import annotations

import multiprocessing
import os
import traceback
from collections import deque
from multiprocessing.connection import wait


def usable_cores() -> int:
    """The processors this process may run on (its affinity mask), at least 1."""
    if hasattr(os, "sched_getaffinity"):
        return max(1, len(os.sched_getaffinity(0)))
    return max(1, os.cpu_count() or 1)


class WorkerError(RuntimeError):
    """A task failed in a worker; the message holds the worker's traceback."""


class Worker:
    """What a worker process holds: its environment (built on first use) and the agent sent to it."""

    def __init__(self, env_factory):
        self.env_factory = env_factory
        self._env = None
        self.agent = None
        self.percept = None  # the decision in progress of a policy phase's episode
        self.loaded_visits: dict[int, dict[int, int]] = {}

    @property
    def env(self):
        if self._env is None:
            self._env = self.env_factory()
        return self._env

    def load(self, model: dict) -> None:
        """Rebuild the agent from ``model`` (``agent.to_dict()``), keeping the word cache when
        the codebook is the one already held (words depend on the codebook only)."""
        from learner.agent import SaccadeTreeAgent

        agent = SaccadeTreeAgent.from_dict(model)
        if self.agent is not None and self.agent.codebook_.to_dict() == model["codebook"]:
            agent.extractor_ = self.agent.extractor_
        self.agent = agent
        self.loaded_visits = {i: dict(node.visits) for i, node in agent.tree_.nodes.items()}

    def close(self) -> None:
        if self._env is not None:
            self._env.close()


#: How much lower than its parent a worker runs (``os.nice``). While the parent fits a tree
#: and the workers roll out the last phase's validation beside it (learner/parallel.py), the
#: fit keeps a core to itself and the rollouts share the other: the fit, which everything
#: after it waits for, runs at full speed. Elsewhere the parent only merges, logs and runs
#: the episodes a recorder wants in full, which the in-order merge waits for too.
WORKER_NICENESS = 5


def _serve(connection, env_factory) -> None:
    """A worker's loop: run each ``(function, args)`` received and send back ``("ok", result)``
    or ``("error", traceback)``, until ``None``."""
    if hasattr(os, "nice"):
        os.nice(WORKER_NICENESS)
    worker = Worker(env_factory)
    try:
        while True:
            message = connection.recv()
            if message is None:
                break
            function, args = message
            try:
                reply = ("ok", function(worker, *args))
            except BaseException:  # reported to the parent, which raises it
                reply = ("error", traceback.format_exc())
            connection.send(reply)
    except (EOFError, KeyboardInterrupt):
        pass  # the parent went away or was interrupted: stop quietly
    finally:
        worker.close()


def _load(worker: Worker, model: dict) -> None:
    worker.load(model)


class WorkerPool:
    """``n_workers`` processes that each own an env made by ``env_factory`` (picklable).

    Use it as a context manager (or call :meth:`close`); the processes are daemons, so
    they end with the parent in any case.
    """

    def __init__(self, n_workers: int, env_factory, start_method: str = "spawn"):
        if isinstance(n_workers, bool) or int(n_workers) != n_workers or n_workers < 1:
            raise ValueError(f"a worker pool needs a whole number >= 1 of workers, got {n_workers!r}")
        context = multiprocessing.get_context(start_method)
        self._connections, self._processes = [], []
        for _ in range(int(n_workers)):
            parent, child = context.Pipe()
            process = context.Process(target=_serve, args=(child, env_factory), daemon=True)
            process.start()
            child.close()
            self._connections.append(parent)
            self._processes.append(process)
        self._pending = [0] * len(self._connections)  # tasks sent to each worker, not yet received

    def __len__(self) -> int:
        return len(self._connections)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    @property
    def pids(self) -> list[int]:
        return [process.pid for process in self._processes]

    def send(self, index: int, function, *args) -> None:
        """Queue ``function(worker, *args)`` on worker ``index``; :meth:`receive` gets the results
        of a worker's tasks in the order they were sent."""
        self._connections[index].send((function, args))
        self._pending[index] += 1

    def receive(self, index: int):
        """The result of the task running on worker ``index`` (waits for it)."""
        try:
            status, value = self._connections[index].recv()
        except (EOFError, OSError) as error:
            self._pending[index] = 0
            raise WorkerError(f"worker {index} (pid {self._processes[index].pid}) died") from error
        self._pending[index] -= 1
        if status == "error":
            raise WorkerError(f"a task failed in worker {index}:\n{value}")
        return value

    def broadcast(self, function, *args) -> list:
        """Run ``function(worker, *args)`` on every worker; the results in worker order."""
        for index in range(len(self)):
            self.send(index, function, *args)
        try:
            return [self.receive(index) for index in range(len(self))]
        finally:
            self.drain()

    def drain(self) -> None:
        """Wait for every task still running and drop its result (after a failure: the
        pool can then be used again)."""
        for index in range(len(self)):
            while self._pending[index]:
                try:
                    self.receive(index)
                except WorkerError:
                    pass

    def load(self, agent) -> None:
        """Send every worker a copy of ``agent`` (its ``to_dict()``)."""
        self.broadcast(_load, agent.to_dict(memories=False))

    def imap(self, tasks, depth: int = 2):
        """Run ``tasks`` (``(function, args)`` pairs, independent) on whichever worker is free,
        each worker holding up to ``depth`` of them (so that it keeps working while the
        caller is busy between two results); yield their results in the order of ``tasks``."""
        tasks = list(tasks)
        results: dict[int, object] = {}
        running: dict[int, deque] = {index: deque() for index in range(len(self))}
        queued = deque(enumerate(tasks))
        next_result = 0
        try:
            while next_result < len(tasks):
                for _ in range(depth):  # one task a worker at a time: tasks go round the workers
                    for index in range(len(self)):
                        if queued and len(running[index]) < depth:
                            number, (function, args) = queued.popleft()
                            self.send(index, function, *args)
                            running[index].append(number)
                ready = wait([self._connections[i] for i in running if running[i]])
                for index in [i for i in running if running[i] and self._connections[i] in ready]:
                    results[running[index].popleft()] = self.receive(index)
                while next_result in results:
                    yield results.pop(next_result)
                    next_result += 1
        finally:
            self.drain()  # an abandoned or failed map leaves no reply pending

    def close(self) -> None:
        """Stop the workers (each closes its env)."""
        for connection, process in zip(self._connections, self._processes, strict=True):
            if process.is_alive():
                try:
                    connection.send(None)
                except OSError:
                    pass
        for connection, process in zip(self._connections, self._processes, strict=True):
            process.join(timeout=10)
            if process.is_alive():
                process.terminate()
                process.join()
            connection.close()
        self._connections, self._processes, self._pending = [], [], []
