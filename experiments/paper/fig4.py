"""Fig. 4 (paper III.A): Saccade-Tree against tabular Q-learning on the position."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np

from experiments import train_gridworld
from experiments.paper.common import Job, gridworld_config, gridworld_run
from experiments.paper.report import Report, save
from experiments.paper.runner import Figure
from learner.tabular import TabularQAgent


def policy_curve(agent) -> list[list[float]]:
    """(episodes so far, mean return) at the end of each policy (tree-fixed) phase, Fig. 4b."""
    episodes = agent.config.max_episodes
    return [
        [(index + 1) * episodes, record["mean_return"]]
        for index, record in enumerate(agent.curve_)
        if record["kind"] == "policy"
    ]


def tabular_greedy_return(agent, env) -> dict:
    """Greedy rollouts of the tabular agent from every free cell (it reads the position)."""
    grid = env.unwrapped
    returns, successes = [], 0
    for cell in grid.free_cells():
        _, info = env.reset(options={"cell": cell})
        total, terminated, truncated = 0.0, False, False
        while not (terminated or truncated):
            _, reward, terminated, truncated, info = env.step(agent.act(info))
            total += float(reward)
        returns.append(total)
        successes += bool(terminated and total > 0)
    optimal = sum(agent.act({"cell": c}) in grid.optimal_actions(c) for c in grid.free_cells())
    return {
        "mean_greedy_return": float(np.mean(returns)),
        "greedy_success_rate": successes / len(returns),
        "policy_optimal_fraction": optimal / len(grid.free_cells()),
    }


def run(job: Job) -> dict:
    # The Fig. 1 grid: 11 distinct objects (condition 2), as in the paper's Fig. 4 comparison.
    task = train_gridworld.GridworldTask(condition=2)
    config = gridworld_config(job)
    agent, _, summary = gridworld_run(task, config)
    tabular = TabularQAgent(
        config.learning_rate,
        config.discount,
        config.epsilon,
        job.profile.settings["tabular_episodes"],
        job.seed,
    )
    env = task.make_env()
    tabular.learn(env)
    return {
        "saccade_tree": {**summary, "policy_curve": policy_curve(agent)},
        "tabular": {
            **tabular.summary(),
            **tabular_greedy_return(tabular, env),
            "grid_cells": env.unwrapped.size**2,
            "curve": tabular.curve_,
        },
    }


def plot(records, path) -> None:
    """a) the tabular agent's return per episode (mean over seeds); b) Saccade-Tree's policy phases."""
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    curves = np.array([r["result"]["tabular"]["curve"] for r in records])
    mean_curve = curves.mean(axis=0)
    window = min(10, len(mean_curve))
    smooth = np.convolve(mean_curve, np.ones(window) / window, mode="valid")
    left.plot(np.arange(1, len(mean_curve) + 1), mean_curve, color="0.7", label="return")
    left.plot(np.arange(window, len(mean_curve) + 1), smooth, "k", label=f"mean of {window}")
    reference = float(np.mean(curves[:, -window:]))
    left.axhline(reference, color="tab:red", lw=1, label="final average")
    left.set_xlabel("episode")
    left.set_ylabel("return (mean over seeds)")
    left.set_title("a) tabular Q-learning on the position")
    left.legend(fontsize=8)
    for record in records:
        points = np.array(record["result"]["saccade_tree"]["policy_curve"])
        right.plot(
            points[:, 0], points[:, 1], "o-", ms=3, alpha=0.7, label=f"seed {record['seed']}"
        )
    right.axhline(reference, color="tab:red", lw=1, label="tabular final average")
    right.set_xlabel("episodes (end of each tree-fixed phase)")
    right.set_ylabel("mean return in the phase")
    right.set_title("b) Saccade-Tree, tree-fixed phases")
    right.legend(fontsize=7)
    save(figure, path)


def report(results: Report) -> None:
    records = results.runs("fig4")
    plot(records, results.out / "fig4.png")
    cells = records[0]["result"]["tabular"]["grid_cells"]
    measures = (  # name, the paper's value, our measure, what follows our number
        ("Saccade-Tree states", "8", "saccade_tree.n_states", ""),
        ("tabular states", "16 (all cells)", "tabular.n_states", f" visited (of {cells} cells)"),
        (
            "Saccade-Tree greedy mean return",
            "same as tabular",
            "saccade_tree.mean_greedy_return",
            "",
        ),
        ("tabular greedy mean return", "same as Saccade-Tree", "tabular.mean_greedy_return", ""),
        ("Saccade-Tree optimal policy", "1", "saccade_tree.policy_optimal_fraction", ""),
        ("tabular optimal policy", "solves the task", "tabular.policy_optimal_fraction", ""),
    )
    rows = [
        (name, paper, results.mean_std("fig4", "", key) + after)
        for name, paper, key, after in measures
    ]
    results.table(
        "Fig. 4: Saccade-Tree against tabular Q-learning on the position",
        rows,
        [
            "The Fig. 1 grid (condition 2, 11 distinct objects). Greedy returns are from every "
            "free start cell. The tabular agent has a Q row for each of the 13 cells where it "
            "decides; the paper counts all 16 cells. Plot: `fig4.png`."
        ],
    )


FIGURE = Figure(
    "fig4",
    ("",),
    cost=1,
    run=run,
    report=report,
    settings={"full": {"tabular_episodes": 100}, "quick": {"tabular_episodes": 30}},
)
