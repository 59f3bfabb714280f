"""Speed and memory benchmarks of saccade-tree (paper section IV; docs/performance.md).

Run them all with ``python -m benchmarks`` (or ``python -m benchmarks.run``);
``--quick`` is a smoke run. Every comparison is timed side by side in one
process: the timed batches take turns round after round, so a change in the
machine's load touches both sides of a ratio alike, and each side is
summarised by its fastest round (the least disturbed one) and its median.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence


def batch(calls: Sequence[Callable[[], object]]) -> tuple[Callable[[], None], int]:
    """One function making every call of ``calls`` in order, and how many calls that is."""
    calls = list(calls)
    if not calls:
        raise ValueError("a batch needs at least one call")

    def run() -> None:
        for call in calls:
            call()

    return run, len(calls)


def compare(batches: dict[str, tuple[Callable[[], object], int]], rounds: int) -> dict:
    """Time several batches side by side, ``rounds`` times each, taking turns.

    Parameters
    ----------
    batches : dict of str to (callable, int)
        Name -> (a function of no argument, the number of calls it makes), as
        built by :func:`batch`. In each round every batch runs once; the order
        reverses from one round to the next.
    rounds : int
        Rounds; the statistics are over rounds.

    Returns
    -------
    dict
        Name -> ``{"best", "median", "cpu_median"}``: seconds per call in the
        fastest and in the median round (wall clock), and the median CPU time of
        this process per call.
    """
    if rounds < 1:
        raise ValueError(f"rounds must be >= 1, got {rounds!r}")
    walls: dict[str, list[float]] = {name: [] for name in batches}
    cpus: dict[str, list[float]] = {name: [] for name in batches}
    names = list(batches)
    for round_index in range(rounds):
        for name in names if round_index % 2 == 0 else names[::-1]:
            function, calls = batches[name]
            started, started_cpu = time.perf_counter(), time.process_time()
            function()
            walls[name].append((time.perf_counter() - started) / calls)
            cpus[name].append((time.process_time() - started_cpu) / calls)
    return {
        name: {
            "best": min(walls[name]),
            "median": statistics.median(walls[name]),
            "cpu_median": statistics.median(cpus[name]),
        }
        for name in names
    }


def row(section: str, measure: str, value: float, unit: str, note: str = "") -> dict:
    """One line of the results table."""
    return {"section": section, "measure": measure, "value": value, "unit": unit, "note": note}


def skipped(section: str, measure: str, error: Exception) -> dict:
    """A row for a measurement that could not run, naming why."""
    return row(section, measure, float("nan"), "", f"skipped: {type(error).__name__}: {error}")


def check(name: str, value: float, target: str, passed: bool, waits_for: str = "") -> dict:
    """One PASS/FAIL target (the targets are listed in docs/performance.md, 'Results');
    ``waits_for``: the change of the learner a check known to fail on an idle machine waits
    for, printed beside a FAIL."""
    return {"check": name, "value": value, "target": target, "passed": bool(passed), "waits_for": waits_for}
