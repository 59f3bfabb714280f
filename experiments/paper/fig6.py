"""Fig. 6 (paper III.D): after convergence, cell 15 of the Fig. 5 grid shows a new object."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from experiments import train_gridworld
from experiments.paper import fig5
from experiments.paper.common import Job, gridworld_run
from experiments.paper.report import Report
from experiments.paper.runner import Figure
from experiments.plots import draw_tree
from learner.evaluation import policy_optimality
from sim.objects import N_OBJECTS, object_image

CELL = 15
"""The cell whose image is replaced after convergence (paper III.D)."""


def leaves_reached_at(agent, env, cell: int) -> set[int]:
    """Leaves the agent's greedy rollouts (from every start) reach while standing on ``cell``."""
    grid = env.unwrapped
    found = set()
    for start in grid.free_cells():
        observation, info = env.reset(options={"cell": start})
        agent.begin_episode()
        for _ in range(100):
            traversal, action = agent.decide(observation)
            if info["cell"] == cell:
                found.add(traversal.leaf)
            observation, _, terminated, truncated, info = env.step(action)
            if terminated or truncated:
                break
    return found


def leaves_by_cell(agent, env) -> dict[int, set[int]]:
    grid = env.unwrapped
    return {cell: leaves_reached_at(agent, env, cell) for cell in grid.free_cells()}


def unseen_object(env) -> np.ndarray:
    """The lowest-numbered generated object that no cell shows (Fig. 6's new image)."""
    used = {index for index in env.unwrapped.cell_to_image_index.values() if index is not None}
    return object_image(min(set(range(N_OBJECTS)) - used))


def run(job: Job) -> dict:
    """Fig. 5's history grid; after learning, cell 15 shows an unseen object; learning goes on."""
    task = train_gridworld.GridworldTask(shared_cells=fig5.SHARED_CELLS)
    config = fig5.history_config(job, history=True)
    agent, env, before = gridworld_run(task, config)
    leaves_before = set(agent.tree_.leaves())
    reached_before = leaves_by_cell(agent, env)
    only_old_image = reached_before[CELL] - set().union(
        *(leaves for cell, leaves in reached_before.items() if cell != CELL)
    )
    out = Path(job.out)
    labels = train_gridworld.cell_labels(agent, env)
    draw_tree(agent, out / f"fig6_before_seed{job.seed}.png", labels, title="before the change")
    env.unwrapped.set_cell_image(CELL, unseen_object(env))
    started = time.perf_counter()
    agent.learn(env)
    wall = time.perf_counter() - started
    after = policy_optimality(agent, env)
    leaves_after = set(agent.tree_.leaves())
    kept = [leaf for leaf in sorted(only_old_image) if leaf in leaves_after]
    reached_after = set().union(*leaves_by_cell(agent, env).values())
    labels = train_gridworld.cell_labels(agent, env)
    draw_tree(agent, out / f"fig6_after_seed{job.seed}.png", labels, title="after the change")
    return {
        "before": before,
        "after_policy_optimal_fraction": after["rollout_after_first"],
        "after_mean_greedy_return": after["mean_return"],
        "after_summary": agent.summary(),
        "new_leaves": len(leaves_after - leaves_before),
        "old_only_leaves": sorted(only_old_image),
        "old_only_leaves_removed": sum(leaf not in leaves_after for leaf in only_old_image),
        # why pruning kept the others: the relearning reached them (visits), or greedy rollouts still do
        "old_only_leaves_kept_visited": [leaf for leaf in kept if agent.visits_.get(leaf, 0) > 0],
        "old_only_leaves_kept_reached_greedy": [leaf for leaf in kept if leaf in reached_after],
        "cell15_leaves_after": sorted(leaves_reached_at(agent, env, CELL)),
        "relearn_wall_seconds": wall,
    }


def report(results: Report) -> None:
    records = results.runs("fig6")
    removed = sum(
        r["result"]["old_only_leaves_removed"] == len(r["result"]["old_only_leaves"])
        for r in records
    )
    with_old_only = sum(bool(r["result"]["old_only_leaves"]) for r in records)
    visited = sum(len(r["result"].get("old_only_leaves_kept_visited", [])) for r in records)
    greedy = sum(len(r["result"].get("old_only_leaves_kept_reached_greedy", [])) for r in records)
    measures = (  # name, the paper's value, our measure
        ("optimal before the change", "optimal", "before.policy_optimal_fraction"),
        ("optimal after relearning", "optimal", "after_policy_optimal_fraction"),
        ("new leaves", "3", "new_leaves"),
    )
    rows = [(name, paper, results.mean_std("fig6", "", key)) for name, paper, key in measures]
    rows += [
        (
            "leaves only the old cell-15 image reached, removed by pruning",
            "node 4 removed",
            f"all removed in {removed} of {len(records)} runs ({with_old_only} runs had such a leaf); "
            f"the {visited} kept were reached while relearning, {greedy} of them still by greedy rollouts after it",
        ),
        (
            "states before -> after",
            "n/a",
            f"{results.mean_std('fig6', '', 'before.n_states')} -> "
            f"{results.mean_std('fig6', '', 'after_summary.n_states')}",
        ),
    ]
    results.table(
        "Fig. 6: perturbation of cell 15",
        rows,
        [
            "The Fig. 5 history grid; after learning, cell 15 shows the lowest-numbered "
            "object no cell uses, and `learn` is called again on the same agent. Trees: "
            "`fig6_before_seed<N>.png`, `fig6_after_seed<N>.png`."
        ],
    )


FIGURE = Figure("fig6", ("",), cost=2, run=run, report=report)
