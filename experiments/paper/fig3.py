"""Fig. 3 (paper III.A): a 10x10 grid with the f2 features."""

from __future__ import annotations

import matplotlib.pyplot as plt

from experiments import train_gridworld
from experiments.paper.common import Job, gridworld_config, gridworld_run
from experiments.paper.report import Report, bars, mean_std, save
from experiments.paper.runner import Figure
from sim.gridworld import VisualGridworldEnv

OBSTACLES = (13, 14, 15, 24, 36, 37, 38, 42, 52, 55, 56, 63, 68, 69, 72, 77, 84, 85, 88, 91, 96)
"""Our 10 x 10 layout (the paper shows a picture, not the cells): 21 obstacles in
short walls, goal 100, every free cell reaches it, the farthest in 18 steps."""
GOAL = 100

PAPER = {"phases": 9, "n_states": 68, "avg_depth": 3.6, "policy_optimal_fraction": 1}
"""The numbers the paper gives for Fig. 3."""
NAMES = {
    "phases": "phases",
    "n_states": "states",
    "avg_depth": "average depth",
    "policy_optimal_fraction": "optimal policy",
}


def run(job: Job) -> dict:
    task = train_gridworld.GridworldTask(size=10, obstacles=OBSTACLES, goal=GOAL)
    settings = job.profile.settings
    config = gridworld_config(
        job,
        max_episodes=settings["fig3_episodes"],
        max_iterations=settings["fig3_iterations"],
        extractor="f2",
    )
    return gridworld_run(task, config)[2]


def report(results: Report) -> None:
    found = {key: results.values("fig3", "", key) for key in PAPER}
    figure, axes = plt.subplots(1, 4, figsize=(10, 3))
    for panel, key in zip(axes, PAPER, strict=True):
        bars(panel, ["ours"], [found[key]], key, paper=[PAPER[key]])
    figure.suptitle("Fig. 3: 10x10 grid, max_episodes 400, f2 (red: paper)")
    save(figure, results.out / "fig3.png")
    grid = VisualGridworldEnv(10, OBSTACLES, GOAL, render_mode="rgb_array")
    grid.reset(seed=0)
    plt.imsave(results.out / "fig3_grid.png", grid.render())
    results.table(
        "Fig. 3: 10x10 grid",
        [(NAMES[k], str(PAPER[k]), mean_std(found[k])) for k in PAPER],
        [
            f"Our layout (`fig3_grid.png`): obstacles {', '.join(map(str, OBSTACLES))}, "
            f"goal {GOAL}. Plot: `fig3.png`."
        ],
    )


FIGURE = Figure(
    "fig3",
    ("",),
    cost=5,
    run=run,
    report=report,
    settings={
        "full": {"fig3_episodes": 400, "fig3_iterations": 30},
        "quick": {"fig3_episodes": 10, "fig3_iterations": 1},
    },
)
