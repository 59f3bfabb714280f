"""Fig. 5 (paper III.B): four cells with different best actions show one object; history resolves it."""

from __future__ import annotations

from pathlib import Path

from experiments import train_gridworld
from experiments.paper.common import Job, gridworld_config, gridworld_run
from experiments.paper.report import Report, mean_std
from experiments.paper.runner import Figure
from experiments.plots import draw_tree
from learner import AgentConfig

VARIANTS = ("no-history", "history")
SHARED_CELLS = (2, 5, 12, 15)
"""Cells with different best actions that show one object (paper III.B)."""


def history_config(job: Job, history: bool) -> AgentConfig:
    """Fig. 5's settings: history depth 1 with candidates relative to the last FOA (its caption)."""
    if history:
        return gridworld_config(job, history_depth=1, candidate_mode="relative")
    return gridworld_config(job)


def run(job: Job) -> dict:
    task = train_gridworld.GridworldTask(shared_cells=SHARED_CELLS)
    history = job.variant != "no-history"
    agent, env, summary = gridworld_run(task, history_config(job, history))
    if history and job.seed == job.profile.seeds[0]:
        draw_tree(
            agent,
            Path(job.out) / f"fig5_tree_seed{job.seed}.png",
            train_gridworld.cell_labels(agent, env),
            title=f"Fig. 5, seed {job.seed}: history depth 1, relative candidates",
        )
    return summary


def report(results: Report) -> None:
    keys = ("policy_optimal_fraction", "n_states", "avg_depth")
    title = "Fig. 5: cells 2, 5, 12, 15 share one object"
    found = results.bar_figure(
        "fig5", VARIANTS, ["no history", "history 1"], keys, title, "fig5.png"
    )
    history_tests = results.values("fig5", "history", "has_history_test")
    converged = results.values("fig5", "no-history", "converged")
    rows = [
        (
            "no history: optimal policy",
            "not optimal (does not converge)",
            mean_std(found[("no-history", "policy_optimal_fraction")]),
        ),
        ("no history: converged", "no", f"{int(sum(converged))} of {len(converged)} runs"),
        (
            "history 1: optimal policy (decisions after the first)",
            "optimal",
            mean_std(found[("history", "policy_optimal_fraction")]),
        ),
        (
            "history 1: first decision optimal",
            "n/a",
            results.mean_std("fig5", "history", "policy_optimal_first_step"),
        ),
        (
            "history 1: has a history test",
            "yes (previous action)",
            f"{int(sum(history_tests))} of {len(history_tests)} runs",
        ),
        ("history 1: states", "tree of Fig. 5", mean_std(found[("history", "n_states")])),
        ("history 1: average depth", "tree of Fig. 5", mean_std(found[("history", "avg_depth")])),
    ]
    seed = min(int(r["seed"]) for r in results.runs("fig5"))
    results.table(
        "Fig. 5: history (POMDP)",
        rows,
        [
            "History depth 1 with candidates relative to the end of the saccade "
            "(`candidate_mode=relative`, as the Fig. 5 caption says); without history the "
            f"paper's default random candidates. Plot: `fig5.png`; tree: `fig5_tree_seed{seed}.png`."
        ],
    )


FIGURE = Figure("fig5", VARIANTS, cost=1, run=run, report=report)
