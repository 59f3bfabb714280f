"""Learning curves of the saccade tree and of PPO on one figure, from their run folders.

Success of the greedy policy on the same 100 validation starts (``EpuckTask``'s
``phase_eval_starts``, seeds 2000-2099) against **env steps** and against **training
seconds**, for several seeds of each learner, with the seeds' mean and its 95 % interval
(Student's t over the seeds, on a common grid by linear interpolation), and the steps and
seconds each seed needs to reach 50, 80 and 90 % of those starts.

- A tree run is a folder of ``train_epuck.py``: the validation success after each policy
  phase (``model.json``'s curve), the env steps then (the codebook's random walk, a step an
  image, and every decision of the phases so far) and the training seconds then
  (``timeline.json``; they include the validation rollouts, which run beside the next fit).
- A PPO run is a folder of ``epuck_baselines.py --method ppo --save DIR``: its
  checkpoints' validation success, steps and training seconds (``curve.json``; its
  checkpoints are evaluated after training, so its seconds leave the evaluations out).

Neither learner's validation rollouts are counted as steps: with the defaults they choose
nothing (no kept best model), for the tree as for PPO. Writes the figure (``--out``) and,
beside it, the curves and the table as JSON; prints the table in Markdown.

Relearning in a changed room (docs/variations.md, 'Relearning'): a tree run that learned on
from a model (``train_epuck.py --from``) counts its own steps and seconds from 0, its first
point the model's validation success in the room before relearning; a PPO run fine-tuned
from a saved model (``--from``) starts likewise. Runs are grouped by what they are: "saccade
tree" / "PPO" learning anew (in a changed room: "..., from scratch"), "saccade tree, learning
on" (with ``--forget-experience``: "... without its experience") and "PPO, fine-tuned".

    python scripts/curves_epuck.py --tree runs/tree_s0 runs/tree_s1 runs/tree_s2 \\
        --ppo runs/ppo_s0 runs/ppo_s1 runs/ppo_s2 --out docs/img/epuck_curves.png
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy import stats  # noqa: E402

from experiments.runkit import refuse  # noqa: E402

THRESHOLDS = (0.5, 0.8, 0.9)
"""Validation success the table asks each learner's steps and seconds for."""
AXES = ("steps", "seconds")


def read_json(path: Path):
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as error:
        refuse(f"{path} cannot be read as JSON ({error})")


def tree_kind(folder: Path) -> str:
    """What a ``train_epuck.py`` run is, as the figure's groups name it."""
    config = read_json(folder / "config.json")
    if config.get("from"):
        forgotten = config["from"].get("experience_forgotten")
        return "saccade tree, learning on" + (" without its experience" if forgotten else "")
    return "saccade tree, from scratch" if config.get("room") else "saccade tree"


def ppo_kind(folder: Path) -> str:
    summary = read_json(folder / "summary.json") if (folder / "summary.json").exists() else {}
    if summary.get("from"):
        return "PPO, fine-tuned"
    return "PPO, from scratch" if summary.get("room") else "PPO"


def tree_curve(folder: Path) -> list[dict]:
    """``[{"steps", "seconds", "validation_success"}, ...]`` of a ``train_epuck.py`` run folder."""
    for name in ("model.json", "timeline.json", "config.json"):
        if not (folder / name).exists():
            refuse(f"{folder} is not a finished train_epuck.py run with a timeline: it has no {name}")
    curve = read_json(folder / "model.json")["progress"]["curve"]
    seconds = {entry["phase"]: entry["seconds"] for entry in read_json(folder / "timeline.json")}
    config = read_json(folder / "config.json")
    origin = config.get("from")
    points = []
    if origin:  # learning on from a model: its own steps from 0, after the model's phases
        steps, curve = 0, curve[int(origin["phases"]):]
        if origin.get("validation_success") is not None:
            points.append({"steps": 0, "seconds": 0.0, "validation_success": origin["validation_success"]})
    else:
        steps = int(config["agent"]["codebook_images"])
    for record in curve:
        steps += record["steps"]
        if record["kind"] == "policy" and record.get("greedy_success") is not None:
            if record["phase"] not in seconds:
                refuse(f"{folder / 'timeline.json'} has no time for phase {record['phase']}")
            points.append({"steps": steps, "seconds": seconds[record["phase"]],
                           "validation_success": record["greedy_success"]})
    if not points:
        refuse(f"{folder} has no validation success in its curve (run with --phase-eval-starts > 0)")
    return points


def grouped(folders, kind, curve) -> dict:
    """``{group name: [curve of each folder]}``, in the order the groups first appear."""
    groups: dict[str, list] = {}
    for folder in folders:
        points = curve(folder)  # first: it names what a folder lacks
        groups.setdefault(kind(folder), []).append(points)
    return groups


def ppo_curve(folder: Path) -> list[dict]:
    """The curve of an ``epuck_baselines.py --method ppo --save`` run folder."""
    if not (folder / "curve.json").exists():
        refuse(f"{folder} is not a PPO run folder with a curve: it has no curve.json "
               "(epuck_baselines.py --method ppo --save DIR)")
    return read_json(folder / "curve.json")


def first_reaching(curve: list[dict], threshold: float, axis: str):
    """The ``axis`` value of the first point at or above ``threshold``, or None."""
    return next((point[axis] for point in curve if point["validation_success"] >= threshold), None)


def mean_band(curves: list[list[dict]], axis: str, points: int = 200) -> dict:
    """The seeds' mean success and its 95 % t interval on a grid over the range all cover."""
    low = max(curve[0][axis] for curve in curves)
    high = min(curve[-1][axis] for curve in curves)
    grid = np.linspace(low, high, points)
    values = np.array([
        np.interp(grid, [p[axis] for p in curve], [p["validation_success"] for p in curve])
        for curve in curves
    ])
    mean = values.mean(axis=0)
    if len(curves) > 1:
        half = stats.t.ppf(0.975, len(curves) - 1) * values.std(axis=0, ddof=1) / np.sqrt(len(curves))
    else:
        half = np.zeros_like(mean)
    return {"grid": grid, "mean": mean, "low": np.clip(mean - half, 0, 1), "high": np.clip(mean + half, 0, 1)}


def reaching_table(learners: dict) -> list[dict]:
    """Per learner and threshold: each seed's steps and seconds to reach it (None: never)."""
    rows = []
    for name, curves in learners.items():
        for threshold in THRESHOLDS:
            row = {"learner": name, "threshold": threshold}
            for axis in AXES:
                row[axis] = [first_reaching(curve, threshold, axis) for curve in curves]
            rows.append(row)
    return rows


def summarise(values: list) -> str:
    """``mean (min-max), k/n seeds`` of the seeds that reached, for the Markdown table."""
    reached = [v for v in values if v is not None]
    if not reached:
        return f"not reached (0/{len(values)} seeds)"
    text = f"{np.mean(reached):,.0f} ({min(reached):,.0f}-{max(reached):,.0f})"
    return text if len(reached) == len(values) else f"{text}, {len(reached)}/{len(values)} seeds"


def markdown(rows: list[dict]) -> str:
    lines = ["| learner | success | env steps: mean (min-max) | training seconds: mean (min-max) |",
             "|---|---|---|---|"]
    for row in rows:
        lines.append(f"| {row['learner']} | {row['threshold']:.0%} | {summarise(row['steps'])} "
                     f"| {summarise(row['seconds'])} |")
    return "\n".join(lines)


def draw(learners: dict, path: Path, title: str) -> None:
    figure, panels = plt.subplots(1, 2, figsize=(11, 4.2), sharey=True)
    colours = {"saccade tree": "tab:green", "PPO": "tab:blue", "saccade tree, learning on": "tab:green",
               "saccade tree, learning on without its experience": "tab:purple",
               "saccade tree, from scratch": "tab:olive", "PPO, fine-tuned": "tab:blue",
               "PPO, from scratch": "tab:cyan"}
    for panel, axis in zip(panels, AXES, strict=True):
        for name, curves in learners.items():
            colour = colours.get(name)
            for curve in curves:
                panel.plot([p[axis] for p in curve], [p["validation_success"] for p in curve],
                           color=colour, lw=0.6, alpha=0.35)
            band = mean_band(curves, axis)
            panel.plot(band["grid"], band["mean"], color=colour, lw=2,
                       label=f"{name}: mean of {len(curves)} seeds")
            panel.fill_between(band["grid"], band["low"], band["high"], color=colour, alpha=0.2,
                               label=f"{name}: 95 % interval of the mean")
        for threshold in THRESHOLDS:
            panel.axhline(threshold, color="grey", lw=0.5, ls=":")
        panel.set_xlabel("env steps" if axis == "steps" else "training seconds (this machine)")
        panel.set_ylim(-0.02, 1.02)
        panel.grid(alpha=0.3)
    panels[0].set_ylabel("greedy success, 100 validation starts")
    panels[0].legend(fontsize=7, loc="lower right")
    figure.suptitle(title)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tree", type=Path, nargs="+", required=True, help="train_epuck.py run folders")
    parser.add_argument("--ppo", type=Path, nargs="*", default=[],
                        help="epuck_baselines.py --method ppo --save run folders")
    parser.add_argument("--out", type=Path, default=Path("runs/epuck_curves.png"),
                        help="the figure (default: runs/epuck_curves.png); the JSON lands beside it")
    parser.add_argument("--title", default="e-puck: the saccade tree's defaults against PPO on the camera image",
                        help="the figure's title")
    return parser


def main(argv=None) -> dict:
    args = build_parser().parse_args(argv)
    if args.out.suffix.lower() not in (".png", ".svg", ".pdf"):
        refuse(f"--out {args.out} must end in .png, .svg or .pdf")
    learners = {**grouped(args.tree, tree_kind, tree_curve), **grouped(args.ppo, ppo_kind, ppo_curve)}
    rows = reaching_table(learners)
    draw(learners, args.out, args.title)
    result = {"runs": {"saccade tree": [str(f) for f in args.tree], "PPO": [str(f) for f in args.ppo]},
              "curves": learners, "reaching": rows}
    args.out.with_suffix(".json").write_text(json.dumps(result, indent=1))
    print(markdown(rows))
    print(f"figure: {args.out}; curves and table: {args.out.with_suffix('.json')}")
    return result
