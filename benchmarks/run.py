"""Run every benchmark of docs/performance.md, print one table and write the results as JSON.

    python -m benchmarks                      # everything (several minutes on 2 cores)
    python -m benchmarks --quick              # smoke run
    python -m benchmarks --sections perception foa-bound --json runs/perception.json

Sections: ``perception`` and ``foa-bound`` (:mod:`benchmarks.perception`),
``foa-margin`` (:mod:`benchmarks.foa_margin`), ``throughput`` (:mod:`benchmarks.learning`), ``memory``
(:mod:`benchmarks.memory`), ``decision-cost`` (:mod:`benchmarks.decision_cost`). Each target (docs/performance.md, 'Results') is printed PASS or FAIL.
The machine (CPU model, cores, load, library versions) is described in the
output and the JSON, because every number depends on it; docs/performance.md
explains the measurements.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
import traceback
from pathlib import Path

SECTIONS = ("perception", "foa-bound", "foa-margin", "throughput", "memory", "decision-cost")
DEFAULT_JSON = Path("runs") / "benchmarks.json"


def cpu_model() -> str:
    """The CPU's model name from ``/proc/cpuinfo`` (``platform.processor()`` elsewhere)."""
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine() -> dict:
    """What the numbers depend on: CPU, cores, load and the versions of the libraries that do the work."""
    import cv2
    import numpy

    from sim.rendering import import_mujoco

    mujoco = import_mujoco()
    return {
        "cpu": cpu_model(),
        "logical_cores": os.cpu_count(),
        "usable_cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "load_average_1_5_15": list(os.getloadavg()),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "opencv": cv2.__version__,
        "opencv_threads": cv2.getNumThreads(),
        "mujoco": mujoco.__version__,
        "mujoco_gl": os.environ.get("MUJOCO_GL"),
    }


def epuck_importable() -> tuple[bool, str]:
    """Whether :mod:`sim.epuck` imports, builds and steps (another helper is finishing it)."""
    try:
        from experiments.epuck import EpuckTask

        env = EpuckTask().make_env()
        try:
            env.reset(seed=0)
            env.step(0)
        finally:
            env.close()
    except Exception as error:
        return False, f"{type(error).__name__}: {error}"
    return True, ""


def format_value(value: float) -> str:
    if isinstance(value, float) and not math.isfinite(value):
        return "-"
    magnitude = abs(value)
    if magnitude >= 100:
        return f"{value:.0f}"
    if magnitude >= 1:
        return f"{value:.2f}"
    return f"{value:.3g}"


def print_table(results: dict) -> None:
    description = results["machine"]
    print(f"machine: {description['cpu']}, {description['usable_cores']} usable cores, "
          f"load {' '.join(f'{v:.1f}' for v in description['load_average_1_5_15'])}; "
          f"python {description['python']}, numpy {description['numpy']}, "
          f"opencv {description['opencv']} ({description['opencv_threads']} threads), "
          f"mujoco {description['mujoco']}")
    width = max([len(r["measure"]) for r in results["rows"]] + [10])
    current = None
    for line in results["rows"]:
        if line["section"] != current:
            current = line["section"]
            print(f"\n[{current}]")
        print(f"  {line['measure']:<{width}}  {format_value(line['value']):>10} {line['unit']:<9} {line['note']}")
    for note in results["notes"]:
        print(f"\nnote: {note}")
    print("\ntargets:")
    for item in results["checks"]:
        verdict = "PASS" if item["passed"] else "FAIL"
        print(f"  {verdict}  {item['check']}: {format_value(item['value'])} (target {item['target']})")
        if not item["passed"] and item.get("waits_for"):
            print(f"        waits for {item['waits_for']}")


def run(sections=SECTIONS, quick: bool = False, model=None) -> dict:
    """Run the chosen sections; returns ``{"machine", "quick", "rows", "checks", "notes", "data"}``;
    ``model`` is the model file the decision-cost section times."""
    from benchmarks import decision_cost, foa_margin, learning, memory, perception

    unknown = sorted(set(sections) - set(SECTIONS))
    if unknown:
        raise ValueError(f"unknown sections {unknown}; choose among {list(SECTIONS)}")
    results = {"machine": machine(), "quick": quick, "rows": [], "checks": [], "notes": [], "data": {},
               "seconds": {}}
    epuck_available, reason = epuck_importable() if {"throughput", "memory"} & set(sections) else (False, "")
    if reason:
        results["notes"].append(f"e-puck rows skipped: sim.epuck does not build yet ({reason})")
    parts = []
    chosen = [s for s in ("perception", "foa-bound") if s in sections]
    if chosen:
        parts.append(("perception", lambda: perception.run(quick, chosen)))
    if "foa-margin" in sections:
        parts.append(("foa-margin", lambda: foa_margin.run(quick)))
    if "throughput" in sections:
        parts.append(("throughput", lambda: learning.run(quick, epuck_available)))
    if "memory" in sections:
        parts.append(("memory", lambda: memory.run(quick, epuck_available)))
    if "decision-cost" in sections:
        parts.append(("decision-cost", lambda: decision_cost.run(quick, model)))
    for name, function in parts:
        started = time.perf_counter()
        try:
            part = function()
        except Exception as error:  # keep the other sections' results
            results["notes"].append(f"section {name} failed: {type(error).__name__}: {error}")
            traceback.print_exc()
            continue
        results["seconds"][name] = time.perf_counter() - started
        results["rows"] += part["rows"]
        results["checks"] += part["checks"]
        results["data"][name] = part["data"]
        results["notes"] += part.get("notes", [])
    results["machine"]["load_average_at_end"] = list(os.getloadavg())
    return results


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="a fast smoke run (fewer rounds, smaller runs)")
    parser.add_argument("--json", type=Path, default=DEFAULT_JSON,
                        help=f"where to write the results (default {DEFAULT_JSON}, relative to the cwd)")
    parser.add_argument("--sections", nargs="+", choices=SECTIONS, default=list(SECTIONS),
                        help="which sections to run (default all)")
    parser.add_argument("--model", type=Path, default=None,
                        help="the model the decision-cost section times (default: runs/epuck/model.json "
                        "if present, else a CI-sized one trained first)")
    args = parser.parse_args(argv)
    results = run(args.sections, args.quick, args.model)
    print_table(results)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(results, indent=1, default=float))
    print(f"\nresults written to {args.json}")
    return results


if __name__ == "__main__":
    main()
