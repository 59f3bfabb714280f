"""Every experiment of the paper's section III but the e-puck, over several seeds, in parallel.

Figures 2-7 and the 100-object recognition of III.C; each run is one process
job (a pure function of its experiment, variant and seed, so the numbers are
the same whatever ``--jobs`` or ``--backend``). The output folder gets one plot per figure, the
Fig. 5 and Fig. 6 trees, ``results.json`` (every run's numbers) and
``results.md`` (for each figure the paper's number beside ours, mean ± std
over seeds).

Examples::

    python scripts/reproduce_paper.py --jobs 2                     # everything, 5 seeds
    python scripts/reproduce_paper.py --quick --out /tmp/paper     # a small end-to-end check (CI)
    python scripts/reproduce_paper.py --only fig2,fig5 --seeds 0,1,2
    python scripts/reproduce_paper.py --backend ray                # as Ray tasks, local instance
    python scripts/reproduce_paper.py --backend ray --address auto # on a Ray cluster (docs/cluster.md)

Where the paper is silent (the Fig. 3 obstacle layout, the episodes of
recognition, which image replaces cell 15 in Fig. 6) the choices are the
constants of each figure's module (experiments/paper/fig3.py ...) and are
written into results.md.
"""

from __future__ import annotations

import argparse
import functools
import importlib
import json
import multiprocessing
import pkgutil
import re
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path

import experiments.paper
from experiments.cluster import cpus, import_ray, ray_session
from experiments.paper.common import PROFILES, Job, Profile
from experiments.paper.report import Report
from experiments.runkit import refuse
from experiments.training import check_output_paths
from learner.jsonable import to_jsonable


@dataclass(frozen=True)
class Figure:
    """One figure of the reproduction; a module of :mod:`experiments.paper` exposing one as
    ``FIGURE`` is a figure the runner runs (``--only`` takes its ``name``)."""

    name: str
    """The module's own name (``fig2``, ``recognition``): the word of ``--only`` and of the records."""
    variants: tuple[str, ...]
    """One job per variant and seed (``("",)`` for a figure of one run)."""
    cost: int
    """Expected wall time of one job, relative to the others (1: a 4x4 gridworld run); with
    ``--jobs`` above 1 the longest jobs start first, so the processes end together."""
    run: Callable[[Job], dict]
    """One job -> its numbers (plain values, lists and dicts); it may draw into ``job.out``."""
    report: Callable[[Report], None]
    """Writes the figure's results.md section and plot from every seed's records."""
    settings: Mapping[str, Mapping[str, int]] = field(default_factory=dict)
    """The figure's own settings per mode (``full``, ``quick``); ``job.profile.settings`` has
    them, under names no other figure uses (``fig3_episodes``)."""


def _natural(name: str) -> list:
    """Sort key: ``fig2`` < ``fig7a`` < ``fig10`` < ``recognition``."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", name)]


@functools.cache
def figures() -> dict[str, Figure]:
    """Every module of :mod:`experiments.paper` with a ``FIGURE``, by name, in natural order."""
    found = {}
    for module in pkgutil.iter_modules(experiments.paper.__path__):
        figure = getattr(
            importlib.import_module(f"experiments.paper.{module.name}"), "FIGURE", None
        )
        if figure is None:
            continue
        if figure.name != module.name:
            raise ValueError(
                f"experiments/paper/{module.name}.py names its figure {figure.name!r}; "
                f"name it {module.name!r}, after its module"
            )
        found[figure.name] = figure
    return {name: found[name] for name in sorted(found, key=_natural)}


def profile_for(mode: str, seeds: Sequence[int] = ()) -> Profile:
    """The ``mode``'s profile (``full`` or ``quick``) with every figure's settings; ``seeds``
    (if any) replace its seeds."""
    settings: dict[str, int] = {}
    for figure in figures().values():
        own = figure.settings.get(mode, {})
        taken = sorted(set(own) & set(settings))
        if taken:
            raise ValueError(f"{figure.name}'s settings {taken} are another figure's; rename them")
        settings.update(own)
    profile = replace(PROFILES[mode], settings=settings)
    return replace(profile, seeds=tuple(seeds)) if seeds else profile


def jobs_for(names: Sequence[str], profile: Profile, out: Path | str) -> list[Job]:
    """One job per variant and seed of each figure in ``names``, in figure order."""
    return [
        Job(name, variant, seed, profile, str(out))
        for name, figure in figures().items()
        if name in names
        for variant in figure.variants
        for seed in profile.seeds
    ]


def run_job(job: Job) -> dict:
    """One job (in this process or a worker): its numbers, JSON-ready, and its wall time."""
    started = time.perf_counter()
    result = figures()[job.experiment].run(job)
    return {
        "experiment": job.experiment,
        "variant": job.variant,
        "seed": job.seed,
        "result": to_jsonable(result),
        "job_seconds": time.perf_counter() - started,
    }


def run_jobs(jobs: list[Job], n_workers: int) -> list[dict]:
    """Run every job, in ``n_workers`` processes (1: in this one); results in job order."""
    if n_workers <= 1:
        return [_progress(run_job(job), index, len(jobs)) for index, job in enumerate(jobs)]
    order = _longest_first(jobs)
    results: list[dict | None] = [None] * len(jobs)
    # "spawn": a forked child of a process that already ran OpenCV can deadlock in its thread pool.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n_workers, mp_context=context) as pool:
        futures = {pool.submit(run_job, jobs[i]): i for i in order}
        for done, future in enumerate(as_completed(futures)):
            results[futures[future]] = _progress(future.result(), done, len(jobs))
    return results


def _longest_first(jobs: list[Job]) -> list[int]:
    """The jobs' indices, longest first (a 100-object recognition takes the longest), so that
    parallel workers end together."""
    return sorted(range(len(jobs)), key=lambda i: -figures()[jobs[i].experiment].cost)


def run_job_shipping_files(job: Job) -> tuple[dict, dict[str, bytes]]:
    """:func:`run_job` with ``job.out`` a fresh folder of this (maybe remote) worker: the
    record and the files the job drew there, by name, for the caller to write into its own."""
    with tempfile.TemporaryDirectory(prefix="saccade-job-") as folder:
        record = run_job(replace(job, out=folder))
        return record, {path.name: path.read_bytes() for path in Path(folder).iterdir()}


def run_jobs_on_ray(jobs: list[Job], address: str | None = None, num_cpus: int | None = None) -> list[dict]:
    """Run every job as a Ray task of one CPU, on the cluster at ``address`` or on a local
    instance of ``num_cpus`` CPUs (None: the machine's); results in job order, the same as
    :func:`run_jobs` gives. The files a job draws come back with its record into its
    ``job.out``, so the workers need no filesystem shared with this process."""
    with ray_session(address, num_cpus, "--backend ray") as ray:
        print(f"Ray: {cpus(ray)} CPUs", flush=True)
        task = ray.remote(num_cpus=1)(run_job_shipping_files)
        pending = {task.remote(jobs[i]): i for i in _longest_first(jobs)}
        results: list[dict | None] = [None] * len(jobs)
        while pending:
            (done,), _ = ray.wait(list(pending), num_returns=1)
            index = pending.pop(done)
            record, files = ray.get(done)
            for name, data in files.items():
                (Path(jobs[index].out) / name).write_bytes(data)
            results[index] = _progress(record, len(jobs) - len(pending) - 1, len(jobs))
    return results


def _progress(record: dict, index: int, total: int) -> dict:
    print(
        f"[{index + 1}/{total}] {record['experiment']} {record['variant'] or '-'} "
        f"seed {record['seed']}: {record['job_seconds']:.0f} s",
        flush=True,
    )
    return record


def write_results(
    records: list[dict], out: Path, mode: str, profile: Profile, started: float
) -> Path:
    """results.json (the profile and every record) and results.md with each figure's section
    and plot, and the total wall time since ``started`` (a ``time.perf_counter()``); the path
    of results.md."""
    (out / "results.json").write_text(
        json.dumps({"profile": profile.to_json(), "runs": records}, indent=1)
    )
    report = Report(records, out, mode, profile)
    for name, figure in figures().items():
        if report.done(name):
            figure.report(report)
    return report.write(time.perf_counter() - started)


def build_parser() -> argparse.ArgumentParser:
    names = tuple(figures())
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="few seeds, few episodes (CI)")
    parser.add_argument(
        "--seeds",
        type=lambda text: tuple(int(p) for p in text.split(",") if p.strip()),
        default=None,
        help="comma-separated seeds (default: 0,1,2,3,4; with --quick 0,1)",
    )
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        help="worker processes (default: 1); with --backend ray, the CPUs of the local Ray "
        "instance (default: the machine's)",
    )
    parser.add_argument(
        "--backend",
        choices=("local", "ray"),
        default="local",
        help="local: --jobs processes of this machine; ray: one Ray task per run, on a local "
        "Ray instance or the cluster at --address (needs the cluster extra; docs/cluster.md)",
    )
    parser.add_argument(
        "--address",
        default=None,
        help="with --backend ray: the Ray cluster to run on (auto, HOST:6379, ray://HOST:10001; "
        "default: start a local instance)",
    )
    parser.add_argument(
        "--only",
        type=lambda text: tuple(p.strip() for p in text.split(",") if p.strip()),
        default=names,
        help=f"comma-separated experiments among {','.join(names)} (default: all)",
    )
    parser.add_argument(
        "--out", type=Path, default=None, help="output folder (default: runs/paper-<time>)"
    )
    return parser


def main(argv=None) -> Path:
    args = build_parser().parse_args(argv)
    names = list(figures())
    unknown = sorted(set(args.only) - set(names))
    if unknown:
        refuse(f"unknown experiments {unknown}; choose among {names}")
    if args.seeds is not None and not args.seeds:
        refuse("--seeds names no seed; give comma-separated whole numbers such as 0,1,2")
    if args.seeds and min(args.seeds) < 0:
        refuse(f"--seeds must be whole numbers >= 0, got {args.seeds}")
    if args.jobs is not None and args.jobs < 1:
        refuse(f"--jobs must be at least 1, got {args.jobs}")
    if args.address and args.backend != "ray":
        refuse("--address is the Ray cluster of --backend ray")
    if args.address and args.jobs is not None:
        refuse("--jobs sizes a local Ray instance; on --address the cluster's CPUs run the jobs")
    check_output_paths(args)
    if args.backend == "ray":
        import_ray("--backend ray")  # before any work
    mode = "quick" if args.quick else "full"
    profile = profile_for(mode, args.seeds or ())
    out = args.out or Path("runs") / f"paper-{time.strftime('%Y%m%d-%H%M%S')}"
    out.mkdir(parents=True, exist_ok=True)
    jobs = jobs_for(args.only, profile, out)
    started = time.perf_counter()
    if args.backend == "ray":
        where = args.address or "a local Ray instance"
        print(f"{len(jobs)} runs as Ray tasks on {where}; output in {out}", flush=True)
        records = run_jobs_on_ray(jobs, args.address, args.jobs)
    else:
        print(f"{len(jobs)} runs in {args.jobs or 1} process(es); output in {out}", flush=True)
        records = run_jobs(jobs, args.jobs or 1)
    path = write_results(records, out, mode, profile, started)
    print(f"results: {path}")
    return path
