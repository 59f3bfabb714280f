"""``saccade-sweep-epuck``: a Ray Tune grid search over the e-puck settings and seeds.

Each trial is one whole ``train_epuck`` run (its own run folder, evaluated from the
held-out starts); Tune runs the trials in parallel over the CPUs of a local Ray
instance or of a Ray cluster (``--address``, docs/cluster.md). The sweep folder gets
``runs/<setting=value,...,seed=N>/`` (each trial's run folder), ``sweep.json`` (the
grid, the seeds, the flags every trial shares), Tune's own experiment state, and
``results.md``, ``results.csv`` and ``results.json``: every trial's held-out success
and, per configuration, the mean over seeds, best first.

Examples::

    python scripts/sweep_epuck.py --dry-run                          # the default grid, 3 seeds
    python scripts/sweep_epuck.py --grid radius=15,20 n_codewords=8,16 --seeds 0,1,2 \\
        --out runs/sweep1 -- --max-iterations 12 --eval-starts 50
    python scripts/sweep_epuck.py --grid-file grid.toml --address auto   # on a Ray cluster
    python scripts/sweep_epuck.py --out runs/sweep1 --resume             # after an interruption

A setting of the grid is any flag of ``train_epuck.py`` (the task's and the agent's,
``--help`` there lists them), written with underscores or dashes; the flags after
``--`` go to every trial. A grid file (``.json`` or ``.toml``) maps settings to lists
of values and may hold ``seeds``. ``--resume`` continues an interrupted sweep from
Tune's experiment state: finished trials are kept, and an unfinished trial continues
its run from its checkpoint (``train_epuck.py --resume``). Every trial runs with
``--quiet --no-log``.
"""

from __future__ import annotations

import argparse
import csv
import functools
import itertools
import json
import math
import sys
import time
from dataclasses import fields
from pathlib import Path

from experiments import runkit, train_epuck
from experiments.cluster import cpus, import_ray, ray_session
from experiments.epuck import EpuckTask
from experiments.runkit import refuse
from learner import AgentConfig
from learner.foa import valid_centre_ranges
from sim.arena import CAMERA_HEIGHT, CAMERA_WIDTH

DEFAULT_GRID = {
    "extractor": ["colour", "colour-gradient"],
    "radius": [15, 20],
    "n_codewords": [8, 16],
    "history_depth": [0, 1],
    "max_episodes": [100, 200],
}
"""The settings that matter most for the e-puck (docs/epuck.md): what a FOA reads, how
large it is, the codebook, the history tests, the learning episodes per iteration."""

DEFAULT_SEEDS = (0, 1, 2)

METRICS = ("success_rate", "collision_rate", "random_success_rate", "n_states", "avg_depth",
           "phases", "training_seconds")
"""What a trial reports from its run's summary.json (held-out success first)."""

SETTINGS = tuple(f.name for f in fields(EpuckTask)) + tuple(f.name for f in fields(AgentConfig))
"""The names a grid may set: the task's and the agent's, as train_epuck's flags."""

SWEEP_FLAGS = ("out", "resume", "summary", "log", "log_every", "no_log", "quiet")
"""train_epuck flags the sweep sets itself."""


# -- the grid -----------------------------------------------------------------------------

@functools.cache
def train_parser() -> argparse.ArgumentParser:
    """train_epuck's parser, its errors one line and exit status 2."""
    parser = train_epuck.build_parser()
    parser.error = lambda message: refuse(f"train_epuck: {message}")
    return parser


def _is_switch(parser, name: str) -> bool:
    return any(
        action.dest == name and isinstance(action, argparse.BooleanOptionalAction)
        for action in parser._actions
    )


def setting_flags(parser, name: str, value) -> list[str]:
    """The train_epuck flags that give setting ``name`` the ``value``."""
    flag = "--" + name.replace("_", "-")
    if _is_switch(parser, name):
        truth = value if isinstance(value, bool) else str(value).lower() in ("1", "true", "yes", "on")
        return [flag] if truth else ["--no-" + name.replace("_", "-")]
    if isinstance(value, list | tuple):
        value = ",".join(str(v) for v in value)
    return [flag, str(value)]


def _canonical(parser, name: str, value):
    """``value`` as train_epuck reads it (typed; a list for a list setting)."""
    parsed = getattr(parser.parse_args(setting_flags(parser, name, value)), name)
    return list(parsed) if isinstance(parsed, tuple) else parsed


def _setting_name(text: str) -> str:
    name = text.strip().lstrip("-").replace("-", "_")
    if name == "seed":
        refuse("give the seeds with --seeds (or 'seeds' in the grid file), not in the grid")
    if name not in SETTINGS:
        refuse(f"unknown setting {text!r}; a grid sets train_epuck's task and agent settings "
                f"({', '.join(SETTINGS)})")
    return name


def read_grid_file(path: Path) -> tuple[dict, tuple[int, ...] | None]:
    """A grid file's settings (name -> values) and its seeds (None if it has none)."""
    try:
        text = path.read_text()
        if path.suffix == ".toml":
            import tomllib  # Python 3.11 on

            data = tomllib.loads(text)
        else:
            data = json.loads(text)
    except ImportError:
        refuse(f"--grid-file {path}: TOML needs Python 3.11 or later; write the grid as JSON")
    except (OSError, ValueError) as error:
        refuse(f"--grid-file {path}: {error}")
    if not isinstance(data, dict):
        refuse(f"--grid-file {path}: expected a table of setting = [values]")
    seeds = data.pop("seeds", None)
    if seeds is not None:
        seeds = tuple(seeds) if isinstance(seeds, list) else (seeds,)
    return {key: value if isinstance(value, list) else [value] for key, value in data.items()}, seeds


def parse_grid_items(items: list[str]) -> dict[str, list[str]]:
    """``["radius=15,20", "extractor=colour"]`` -> ``{"radius": ["15", "20"], ...}``."""
    grid = {}
    for item in items:
        key, equals, values = item.partition("=")
        if not equals or not values.strip():
            refuse(f"--grid {item!r}: expected SETTING=VALUE[,VALUE...]")
        grid[key] = [v.strip() for v in values.split(",") if v.strip()]
    return grid


def build_grid(raw: dict, parser) -> dict[str, list]:
    """Setting names checked and values typed as train_epuck reads them, duplicates dropped."""
    grid = {}
    for key, values in raw.items():
        name = _setting_name(key)
        if not values:
            refuse(f"setting {name} has no values")
        typed = [_canonical(parser, name, value) for value in values]
        grid[name] = [v for i, v in enumerate(typed) if v not in typed[:i]]
    return grid


def trials(grid: dict[str, list], seeds) -> list[dict]:
    """Every grid point at every seed, in grid order (the last setting varies fastest, the
    seed fastest of all)."""
    names = list(grid)
    return [
        {**dict(zip(names, values, strict=True)), "seed": seed}
        for values in itertools.product(*(grid[name] for name in names))
        for seed in seeds
    ]


def trial_name(config: dict) -> str:
    """The trial's run folder name: ``setting=value,...,seed=N``, the settings in
    alphabetical order (whatever order a config dict comes in), the seed last."""
    def text(value):
        return "+".join(map(str, value)) if isinstance(value, list) else str(value)

    names = sorted(config, key=lambda name: (name == "seed", name))
    return ",".join(f"{name}={text(config[name])}".replace("/", "_") for name in names)


def trial_argv(config: dict, flags, run_folder: Path | str) -> list[str]:
    """The train_epuck command line of one trial."""
    parser = train_parser()
    argv = list(flags)
    for name, value in config.items():
        argv += setting_flags(parser, name, value)
    return argv + ["--out", str(run_folder), "--quiet", "--no-log"]


def check_trial(parser, config: dict, flags) -> None:
    """Refuse a trial whose flags or settings train_epuck would refuse."""
    args = parser.parse_args(trial_argv(config, flags, "RUN"))
    try:
        runkit.dataclass_from_args(EpuckTask, args)
        agent = runkit.agent_config(args)
        valid_centre_ranges(CAMERA_WIDTH, CAMERA_HEIGHT, agent.radius)
    except (ValueError, TypeError) as error:
        refuse(f"trial {trial_name(config)}: {error}")


# -- one trial ----------------------------------------------------------------------------

def run_trial(config: dict, flags, runs: str) -> dict:
    """One trial's train_epuck run in ``runs/<trial_name>``; its summary plus the folder. A run
    that finished before an interruption is read back; one interrupted mid-way resumes."""
    folder = Path(runs) / trial_name(config)
    summary_file = folder / "summary.json"
    if summary_file.exists():
        summary = json.loads(summary_file.read_text())
    else:
        argv = trial_argv(config, flags, folder)
        if (folder / "checkpoint.json").exists():
            argv.append("--resume")
        summary = train_epuck.main(argv)
    return {**summary, "run_folder": str(folder)}


def tune_trial(config: dict, flags=(), runs: str = "") -> None:
    """The Tune trainable: :func:`run_trial`, its metrics reported to Tune."""
    from ray import tune

    try:
        summary = run_trial(config, flags, runs)
    except SystemExit as stop:  # train_epuck's refusal: a failed trial, not a dead worker
        raise RuntimeError(f"train_epuck stopped with status {stop.code}") from None
    tune.report({**{key: summary[key] for key in METRICS if key in summary},
                 "run_folder": summary["run_folder"]})


# -- the results ----------------------------------------------------------------------------

def _mean(values) -> float | None:
    values = [v for v in values if v is not None and not (isinstance(v, float) and math.isnan(v))]
    return sum(values) / len(values) if values else None


def tabulate(grid: dict, seeds, rows_by_name: dict[str, dict]) -> dict:
    """Every trial's row (in grid order) and every configuration's means over seeds, best
    first (highest mean held-out success, then lowest mean collision rate, then grid order)."""
    rows = []
    for config in trials(grid, seeds):
        found = rows_by_name.get(trial_name(config), {"error": "not run"})
        rows.append({**config, **{key: found.get(key) for key in METRICS},
                     "run_folder": found.get("run_folder"), "error": found.get("error")})
    configurations = []
    for point in trials(grid, [None]):
        point.pop("seed")
        own = [row for row in rows if all(row[k] == v for k, v in point.items())]
        done = [row for row in own if row["success_rate"] is not None]
        configurations.append({
            **point,
            "seeds_done": len(done),
            **{f"mean_{key}": _mean(row[key] for row in done)
               for key in ("success_rate", "collision_rate", "n_states")},
            "success_rates": [row["success_rate"] for row in done],
        })
    ranked = sorted(
        (c for c in configurations if c["seeds_done"]),
        key=lambda c: (-c["mean_success_rate"], c["mean_collision_rate"] or 0.0),
    )
    ranked += [c for c in configurations if not c["seeds_done"]]
    return {"trials": rows, "configurations": ranked, "best": ranked[0] if ranked[0]["seeds_done"] else None}


def _cell(value) -> str:
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.3g}"
    if isinstance(value, list):
        return " ".join(_cell(v) for v in value)
    return str(value)


def describe(point: dict) -> str:
    """``radius=15, extractor=colour``."""
    return ", ".join(f"{name}={_cell(value)}" for name, value in point.items())


def _markdown(columns, rows) -> list[str]:
    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    return lines + ["| " + " | ".join(_cell(row.get(c)) for c in columns) + " |" for row in rows]


def write_results(out: Path, sweep: dict, table: dict, wall_seconds: float) -> Path:
    """results.json, results.csv (one row per trial) and results.md; the path of results.md."""
    names = list(sweep["grid"])
    (out / "results.json").write_text(json.dumps({**sweep, **table}, indent=1))
    columns = [*names, "seed", *METRICS, "run_folder", "error"]
    with open(out / "results.csv", "w", newline="") as stream:
        writer = csv.DictWriter(stream, columns)
        writer.writeheader()
        writer.writerows(table["trials"])
    best = table["best"]
    point = {k: best[k] for k in names} if best else {}
    lines = [
        "# e-puck sweep", "",
        f"{len(table['trials'])} trials: {len(table['configurations'])} configurations x "
        f"seeds {','.join(map(str, sweep['seeds']))}; every trial's flags: "
        f"`{' '.join(sweep['flags']) or '(train_epuck defaults)'}`; wall time of this "
        f"session {wall_seconds / 60:.1f} min.", "",
        "Held-out success is `success_rate` of each run's summary.json (the greedy policy from "
        "the held-out starts); a configuration's is the mean over its seeds.", "",
    ]
    if best:
        flags = trial_argv(point, sweep["flags"], "RUN")[:-4]
        lines += [f"**Best configuration:** {describe(point)}: mean held-out success "
                  f"{best['mean_success_rate']:.0%} over {best['seeds_done']} seed(s) "
                  f"(`python scripts/train_epuck.py {' '.join(flags)}`).", ""]
    lines += ["## Configurations, best first", ""]
    lines += _markdown([*names, "seeds_done", "mean_success_rate", "mean_collision_rate",
                        "mean_n_states", "success_rates"], table["configurations"])
    lines += ["", "## Trials", ""]
    lines += _markdown([*names, "seed", "success_rate", "collision_rate", "random_success_rate",
                        "n_states", "training_seconds", "error"], table["trials"])
    path = out / "results.md"
    path.write_text("\n".join(lines) + "\n")
    return path


def results_of(result_grid) -> dict[str, dict]:
    """Tune's ResultGrid -> each trial's reported metrics by trial name (``error`` if it failed)."""
    found = {}
    for result in result_grid:
        if result.config is None:  # a trial an interruption left unstarted
            continue
        config = dict(result.config)
        row = dict(result.metrics or {})
        if result.error is not None:
            row["error"] = str(result.error).strip().splitlines()[-1][:200]
        found[trial_name(config)] = row
    return found


# -- the command ----------------------------------------------------------------------------

def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter,
        usage="%(prog)s [options] [-- train_epuck flags for every trial]",
    )
    parser.add_argument("--grid", nargs="+", default=[], metavar="SETTING=V,V",
                        help="settings and their values (default, with no --grid-file: "
                        + " ".join(f"{k}={','.join(map(str, v))}" for k, v in DEFAULT_GRID.items()) + ")")
    parser.add_argument("--grid-file", type=Path, default=None,
                        help="a .json or .toml file of setting = [values] (and seeds = [...]); "
                        "--grid overrides its settings")
    parser.add_argument("--seeds", default=None,
                        help=f"comma-separated seeds (default: {','.join(map(str, DEFAULT_SEEDS))})")
    parser.add_argument("--out", type=Path, default=None,
                        help="sweep folder (default: runs/sweep-epuck-<time>); on a cluster, a "
                        "folder every node mounts at the same path (docs/cluster.md)")
    parser.add_argument("--address", default=None,
                        help="the Ray cluster (auto, HOST:6379, ray://HOST:10001; default: a "
                        "local Ray instance)")
    parser.add_argument("--cpus", type=int, default=None,
                        help="CPUs of the local Ray instance (default: the machine's)")
    parser.add_argument("--cpus-per-trial", type=float, default=1,
                        help="CPUs Tune reserves for each trial (default: 1)")
    parser.add_argument("--dry-run", action="store_true", help="print the trials and exit")
    parser.add_argument("--resume", action="store_true",
                        help="continue the interrupted sweep in --out (its grid and flags)")
    parser.error = refuse
    return parser


def _split(argv):
    argv = list(sys.argv[1:] if argv is None else argv)
    if "--" in argv:
        at = argv.index("--")
        return argv[:at], argv[at + 1:]
    return argv, []


def _seeds(text: str) -> tuple[int, ...]:
    try:
        seeds = tuple(int(part) for part in str(text).split(",") if part.strip())
    except ValueError:
        refuse(f"--seeds: expected comma-separated whole numbers, got {text!r}")
    if not seeds:
        refuse("--seeds: no seed given")
    return seeds


def plan(args, flags: list[str]) -> dict:
    """The sweep (grid, seeds, shared flags) from the command line, every trial checked."""
    parser = train_parser()
    raw, file_seeds = (read_grid_file(args.grid_file) if args.grid_file else ({}, None))
    raw.update(parse_grid_items(args.grid))
    if not raw:
        raw = dict(DEFAULT_GRID)
    grid = build_grid(raw, parser)
    seeds = _seeds(args.seeds) if args.seeds is not None else (
        _seeds(",".join(map(str, file_seeds))) if file_seeds is not None else DEFAULT_SEEDS)
    given = vars(parser.parse_args(flags))
    for name in SWEEP_FLAGS:
        if given[name] != parser.get_default(name):
            refuse(f"--{name.replace('_', '-')} after '--': the sweep sets it for every trial")
    for name in [*grid, "seed"]:
        if given[name] != parser.get_default(name):
            refuse(f"{name} is set after '--' and by the sweep; give it in one place")
    sweep = {"grid": grid, "seeds": list(seeds), "flags": list(flags),
             "cpus_per_trial": args.cpus_per_trial}
    for config in trials(grid, seeds):
        check_trial(parser, config, flags)
    return sweep


def main(argv=None) -> dict:
    own, flags = _split(argv)
    args = build_parser().parse_args(own)
    if args.cpus is not None and (args.cpus < 1 or args.address):
        refuse("--cpus sizes a local Ray instance: a whole number >= 1, without --address")
    if args.cpus_per_trial <= 0:
        refuse(f"--cpus-per-trial must be positive, got {args.cpus_per_trial}")
    if args.resume:
        if args.out is None:
            refuse("--resume needs --out, the sweep folder to continue")
        if args.grid or args.grid_file or args.seeds or flags:
            refuse(f"--resume continues the grid and flags of {args.out / 'sweep.json'}; give no others")
        if not (args.out / "sweep.json").is_file():
            refuse(f"nothing to resume: {args.out / 'sweep.json'} does not exist")
        sweep = json.loads((args.out / "sweep.json").read_text())
    else:
        sweep = plan(args, flags)
    todo = trials(sweep["grid"], sweep["seeds"])
    if args.dry_run:
        print(f"{len(todo)} trials ({len(todo) // len(sweep['seeds'])} configurations x "
              f"{len(sweep['seeds'])} seed(s)), each: python scripts/train_epuck.py ...")
        for config in todo:
            print("  " + " ".join(trial_argv(config, sweep["flags"], f"<out>/runs/{trial_name(config)}")))
        return {**sweep, "trials": todo}
    import_ray("the sweep")
    out = (args.out or Path("runs") / f"sweep-epuck-{time.strftime('%Y%m%d-%H%M%S')}").resolve()
    if not args.resume and (out / "sweep.json").exists():
        refuse(f"{out} holds a sweep already: --resume to continue it, or another --out")
    out.mkdir(parents=True, exist_ok=True)
    (out / "sweep.json").write_text(json.dumps(sweep, indent=1))
    started = time.perf_counter()
    with ray_session(args.address, args.cpus, "the sweep") as ray:
        grid = run_tune(ray, out, sweep, args.resume)
    table = tabulate(sweep["grid"], sweep["seeds"], results_of(grid))
    path = write_results(out, sweep, table, time.perf_counter() - started)
    best = table["best"]
    if best:
        point = {k: best[k] for k in sweep["grid"]}
        print(f"best: {describe(point)}: mean held-out success {best['mean_success_rate']:.0%} "
              f"over {best['seeds_done']} seed(s)")
    missing = sum(row["error"] == "not run" for row in table["trials"])
    if missing:
        print(f"{missing} of {len(todo)} trials did not run; continue the sweep with: "
              f"python scripts/sweep_epuck.py --out {out} --resume")
    print(f"results: {path}")
    return {**sweep, **table, "results": str(path)}


def run_tune(ray, out: Path, sweep: dict, resume: bool):
    """Tune's ResultGrid of the sweep in ``out`` (its experiment state there; restored with ``resume``)."""
    from ray import tune

    trainable = tune.with_resources(
        tune.with_parameters(tune_trial, flags=tuple(sweep["flags"]), runs=str(out / "runs")),
        {"cpu": sweep["cpus_per_trial"]},
    )
    print(f"Ray: {cpus(ray)} CPUs; {len(trials(sweep['grid'], sweep['seeds']))} trials; "
          f"sweep folder {out}", flush=True)
    if resume:
        if not tune.Tuner.can_restore(str(out)):
            refuse(f"nothing to resume: {out} holds no Tune experiment state")
        tuner = tune.Tuner.restore(str(out), trainable, resume_unfinished=True, resume_errored=True)
    else:
        space = {name: tune.grid_search(values) for name, values in sweep["grid"].items()}
        tuner = tune.Tuner(
            trainable,
            param_space={**space, "seed": tune.grid_search(sweep["seeds"])},
            run_config=tune.RunConfig(name=out.name, storage_path=str(out.parent), verbose=1),
        )
    return tuner.fit()


if __name__ == "__main__":
    main()
