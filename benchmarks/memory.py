"""Memory of a training run: peak RSS and its growth from phase to phase.

Each run goes in a fresh process (``multiprocessing`` "spawn"), so that its
peak resident set (``VmHWM``) is its own. A
:class:`PhaseProbe` reads ``VmRSS`` from ``/proc/self/status`` after every
phase. The gridworld run is made to go on for many phases after its tree has
stopped growing (``settle_tolerance=0``: policy phases continue up to
``max_settle_phases``), which shows whether memory grows with the number of
phases or only with the tree. The word cache's effect is measured by running
the same seeded learning with the cache on (its default bound) and off: the
decisions are identical (tests/test_caching.py), only time and memory differ.
"""

from __future__ import annotations

import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor

from benchmarks import check, row, skipped
from learner.events import Callback

#: Long gridworld run: keeps running policy phases after the tree stops growing.
LONG_RUN = {"settle_tolerance": 0.0, "max_settle_phases": 20, "max_iterations": 30}
#: Largest RSS change allowed over the phases run after the tree stopped growing.
TARGET_STABLE_GROWTH_MB = 5.0


def _status_megabytes(field: str) -> float:
    with open("/proc/self/status") as status:
        for line in status:
            if line.startswith(f"{field}:"):
                return int(line.split()[1]) / 1024
    raise RuntimeError(f"/proc/self/status has no {field} line: memory benchmarks need Linux")


def rss_megabytes() -> float:
    """This process's resident set now (``VmRSS``), in MiB."""
    return _status_megabytes("VmRSS")


def peak_rss_megabytes() -> float:
    """This process's peak resident set so far (``VmHWM``), in MiB.

    Not ``getrusage``'s ``ru_maxrss``: Linux carries that over ``fork`` and
    ``exec``, so a spawned child would report its parent's peak.
    """
    return _status_megabytes("VmHWM")


class PhaseProbe(Callback):
    """Records, after every phase, the wall time, the decisions made, the tree's size and ``VmRSS``."""

    def __init__(self):
        self.started = time.perf_counter()
        self.phases: list[dict] = []

    def on_phase_end(self, event) -> None:
        self.phases.append(
            {
                "phase": event.phase,
                "kind": event.phase_kind,
                "n_states": event.n_states,
                "seconds": time.perf_counter() - self.started,
                "rss_mb": rss_megabytes(),
            }
        )


def growth_after_tree_stops(phases: list[dict]) -> dict:
    """RSS from the first phase with the final number of states to the last phase."""
    final = phases[-1]["n_states"]
    first = next(i for i, p in enumerate(phases) if p["n_states"] == final and
                 all(q["n_states"] == final for q in phases[i:]))
    span = len(phases) - 1 - first
    change = phases[-1]["rss_mb"] - phases[first]["rss_mb"]
    return {
        "first_stable_phase": first,
        "stable_phases": span,
        "rss_change_mb": change,
        "rss_change_mb_per_phase": change / span if span else 0.0,
    }


def _gridworld_training(overrides: dict) -> dict:
    """Learn the paper's 4x4 gridworld in this process; runs in the child."""
    from experiments.train_gridworld import GridworldTask
    from learner import SaccadeTreeAgent

    env = GridworldTask().make_env()
    before = rss_megabytes()
    probe = PhaseProbe()
    agent = SaccadeTreeAgent(seed=0, **overrides)
    agent.learn(env, callbacks=[probe])
    return _report(agent, probe, before)


def _epuck_training(overrides: dict) -> dict:
    """A short e-puck learning in this process (the e-puck settings of scripts/train_epuck.py)."""
    from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask
    from learner import SaccadeTreeAgent

    env = EpuckTask().make_env()
    before = rss_megabytes()
    probe = PhaseProbe()
    agent = SaccadeTreeAgent(**{**dict(EPUCK_AGENT_DEFAULTS), **overrides})
    agent.learn(env, callbacks=[probe])
    env.close()
    return _report(agent, probe, before)


def _report(agent, probe: PhaseProbe, before: float) -> dict:
    return {
        "rss_before_learn_mb": before,
        "peak_rss_mb": peak_rss_megabytes(),
        "phases": probe.phases,
        "wall_seconds": probe.phases[-1]["seconds"],
        "decisions": sum(record["steps"] for record in agent.curve_),
        "n_states": agent.tree_.n_leaves,
        "perception": agent.perception_cost(),
    }


def in_fresh_process(function, *args):
    """``function(*args)`` in a new spawned Python process (its own peak RSS)."""
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn")) as pool:
        return pool.submit(function, *args).result()


def run(quick: bool = False, epuck_available: bool = True) -> dict:
    """The memory section; returns ``{"data", "rows", "checks"}`` for :mod:`benchmarks.run`."""
    short = {"max_episodes": 10, "max_iterations": 2} if quick else {"max_iterations": 2}
    long_run = {**LONG_RUN, "max_episodes": 20, "max_iterations": 8} if quick else LONG_RUN
    data = {"gridworld_long": in_fresh_process(_gridworld_training, long_run)}
    for label, cache in (("cache on", {}), ("cache off", {"cache_size": 0})):
        data[f"gridworld_short_{label}"] = in_fresh_process(_gridworld_training, {**short, **cache})
    long = data["gridworld_long"]
    growth = growth_after_tree_stops(long["phases"])
    data["gridworld_long"]["growth"] = growth
    rows = [
        row("memory", "gridworld long run: peak RSS", long["peak_rss_mb"], "MiB",
            f"{len(long['phases'])} phases, {long['decisions']} decisions, "
            f"RSS before learn() {long['rss_before_learn_mb']:.0f} MiB"),
        row("memory", "gridworld: RSS change once the tree stopped", growth["rss_change_mb"], "MiB",
            f"over the last {growth['stable_phases']} phases "
            f"({growth['rss_change_mb_per_phase']:+.2f} MiB/phase), {long['n_states']} states"),
    ]
    for label in ("cache on", "cache off"):
        measured = data[f"gridworld_short_{label}"]
        cost = measured["perception"]
        rows.append(
            row("memory", f"gridworld {short}, {label}: peak RSS", measured["peak_rss_mb"], "MiB",
                f"learn() {measured['wall_seconds']:.1f} s, {cost['extractions']} SIFT extractions, "
                f"{cost['cache_hits']} cache hits, {measured['decisions']} decisions")
        )
    if epuck_available:
        epuck_run = {"max_episodes": 3, "max_iterations": 1} if quick else {"max_episodes": 10, "max_iterations": 3}
        # the e-puck script turns the cache off; on, every camera image adds new words
        for label, cache in (("cache off", {}), ("cache on", {"cache_size": 200_000})):
            try:
                epuck = in_fresh_process(_epuck_training, {**epuck_run, **cache})
            except Exception as error:  # the e-puck env is another helper's work in progress
                rows.append(skipped("memory", f"e-puck run, {label}", error))
                continue
            data[f"epuck_{label}"] = epuck
            phases = epuck["phases"]
            rows.append(row(
                "memory", f"e-puck {epuck_run}, {label}: peak RSS", epuck["peak_rss_mb"], "MiB",
                f"RSS {phases[0]['rss_mb']:.1f} -> {phases[-1]['rss_mb']:.1f} MiB over {len(phases)} phases, "
                f"{epuck['decisions']} decisions, {epuck['perception']['cache_hits']} cache hits, "
                f"learn() {epuck['wall_seconds']:.0f} s"))
    checks = [
        check(f"gridworld RSS change over {growth['stable_phases']} phases after the tree stopped (MiB)",
              growth["rss_change_mb"], f"<= {TARGET_STABLE_GROWTH_MB:.0f}",
              growth["rss_change_mb"] <= TARGET_STABLE_GROWTH_MB)
    ]
    return {"data": data, "rows": rows, "checks": checks}
