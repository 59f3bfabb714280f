#!/usr/bin/env python
"""The zero-shot table of docs/variations.md: trained models in every named room, from the
held-out starts, beside the training room.

Each model (the tree's ``--tree RUN/model.json``, PPO's ``--ppo RUN/model.zip``) is
evaluated greedily by ``eval_epuck.py`` in each named variation (``--variants``, default
all of sim/registration.py ``VARIATIONS``) and in the training room, from the same
``--starts`` held-out starts (seeds 1000 on). Each evaluation's summary lands in ``--out``
as ``<run folder's name>_<variant>.json``; one already there is read, not run again, so
an interrupted table goes on where it stopped and a seed added later costs only its own
evaluations. The table gives, for each learner and room, every seed's success, their mean
with its 95 % interval over the seeds (Student's t, a seed one model; cut to 0-100 %) and the mean drop
from the training room, in points; ``table.json`` and ``table.md`` in ``--out`` hold it.

    python scripts/zero_shot_epuck.py --tree runs/tree_s*/model.json --ppo runs/ppo_s*/model.zip \\
        --starts 200 --out runs/zero_shot
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy import stats

from experiments import eval_epuck
from experiments.runkit import refuse
from sim.registration import VARIATIONS, variation


def evaluation(kind: str, model: Path, name: str, starts: int, out: Path) -> dict:
    """``eval_epuck.py``'s summary of ``model`` in variation ``name`` (read if already written)."""
    path = out / f"{model.parent.name}_{name}.json"
    if not path.exists():
        eval_epuck.main([f"--{kind}", str(model), "--variant", name, "--starts", str(starts),
                         "--summary", str(path)])
    result = json.loads(path.read_text())
    if result["training_room"]["starts"] != starts:
        refuse(f"{path} holds {result['training_room']['starts']} starts, not --starts {starts}; "
               "move it away or give its --starts")
    return result


def mean_interval(values: list[float]) -> tuple[float, float, float]:
    """The mean and its 95 % Student-t interval over the seeds, within [0, 1] (a success rate;
    the mean itself for one seed)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.975, len(values) - 1) * np.std(values, ddof=1) / np.sqrt(len(values))
    return mean, max(0.0, mean - half), min(1.0, mean + half)


def row(results: list[dict]) -> dict:
    """One learner in one room: every seed's success there and in the training room, the means."""
    changed = [r["changed_room"]["success_rate"] for r in results]
    training = [r["training_room"]["success_rate"] for r in results]
    mean, low, high = mean_interval(changed)
    return {"seeds": changed, "training_room": training, "mean": mean, "interval_95": [low, high],
            "drop": float(np.mean(training)) - mean}


def markdown(table: dict, learners: list[str]) -> str:
    def cell(entry: dict) -> str:
        seeds = " / ".join(f"{100 * value:.1f}" for value in entry["seeds"])
        low, high = entry["interval_95"]
        return (f"{seeds} ({100 * entry['mean']:.1f} %, [{100 * low:.1f}, {100 * high:.1f}]) "
                f"| {100 * entry['drop']:.1f} points")

    header = "| group | room | " + " | ".join(f"{name}: seeds (mean, 95 % interval) | its drop" for name in learners)
    lines = [header + " |", "| --- | --- |" + " --- | --- |" * len(learners)]
    for name, entries in table.items():
        lines.append(f"| {variation(name).group} | {name} | "
                     + " | ".join(cell(entries[learner]) for learner in learners) + " |")
    return "\n".join(lines)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tree", type=Path, nargs="*", default=[], help="the tree's model.json files, a seed each")
    parser.add_argument("--ppo", type=Path, nargs="*", default=[], help="PPO's model.zip files, a seed each")
    parser.add_argument("--variants", default=",".join(row.name for row in VARIATIONS),
                        help="comma-separated named variations (default: all)")
    parser.add_argument("--starts", type=int, default=200, help="held-out starts (default: 200)")
    parser.add_argument("--out", type=Path, default=Path("runs/zero_shot"),
                        help="folder of the evaluations and the table (default: runs/zero_shot)")
    args = parser.parse_args(argv)
    if not (args.tree or args.ppo):
        refuse("give --tree or --ppo models (or both)")
    names = [name.strip() for name in args.variants.split(",") if name.strip()]
    try:
        for name in names:
            variation(name)
    except ValueError as error:
        refuse(f"--variants: {error}")
    for model in [*args.tree, *args.ppo]:
        if not model.is_file():
            refuse(f"no model file at {model}")
    folders = [model.parent.name for model in [*args.tree, *args.ppo]]
    if len(set(folders)) != len(folders):
        refuse("two models live in folders of the same name; their evaluations would share files")
    args.out.mkdir(parents=True, exist_ok=True)
    learners = {"saccade tree": ("model", args.tree), "PPO": ("ppo", args.ppo)}
    learners = {name: kind_models for name, kind_models in learners.items() if kind_models[1]}
    table = {
        name: {learner: row([evaluation(kind, model, name, args.starts, args.out) for model in models])
               for learner, (kind, models) in learners.items()}
        for name in names
    }
    text = markdown(table, list(learners))
    (args.out / "table.json").write_text(json.dumps(
        {"starts": args.starts, "models": {learner: [str(m) for m in models] for learner, (_, models) in learners.items()},
         "rooms": table}, indent=1))
    (args.out / "table.md").write_text(text + "\n")
    print(text)
    return table


if __name__ == "__main__":
    main()
