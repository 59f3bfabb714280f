"""Fig. 2 (paper III.A): the 4x4 grid under the four image-sharing conditions."""

from __future__ import annotations

import matplotlib.pyplot as plt

from experiments import train_gridworld
from experiments.paper.common import Job, gridworld_config, gridworld_run
from experiments.paper.report import Report, bars, mean_std, save
from experiments.paper.runner import Figure

VARIANTS = ("1", "2", "3", "4")
"""The sharing conditions."""


def run(job: Job) -> dict:
    task = train_gridworld.GridworldTask(condition=int(job.variant))
    return gridworld_run(task, gridworld_config(job))[2]


def report(results: Report) -> None:
    states = [results.values("fig2", c, "n_states") for c in VARIANTS]
    depth = [results.values("fig2", c, "avg_depth") for c in VARIANTS]
    optimal = [results.values("fig2", c, "policy_optimal_fraction") for c in VARIANTS]
    figure, (top, bottom) = plt.subplots(2, 1, figsize=(5, 6), sharex=True)
    labels = [f"condition {c}" for c in VARIANTS]
    bars(top, labels, states, "states (leaves)", paper=[None, None, None, 2])
    bars(bottom, labels, depth, "average depth", paper=[None, None, None, 1])
    top.set_title("Fig. 2: 4x4 grid, obstacles 6, 11, goal 16")
    save(figure, results.out / "fig2.png")
    rows = []
    for index, condition in enumerate(VARIANTS):
        paper_states, paper_depth = ("2", "1") if condition == "4" else ("bar chart", "bar chart")
        rows += [
            (f"condition {condition}: states", paper_states, mean_std(states[index])),
            (f"condition {condition}: average depth", paper_depth, mean_std(depth[index])),
            (f"condition {condition}: optimal policy", "1 (all cases)", mean_std(optimal[index])),
        ]
    results.table(
        "Fig. 2: sharing conditions",
        rows,
        ["Plot: `fig2.png`. The paper gives condition 4's numbers in the text only."],
    )


FIGURE = Figure("fig2", VARIANTS, cost=1, run=run, report=report)
