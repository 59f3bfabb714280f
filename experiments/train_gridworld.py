#!/usr/bin/env python
"""Saccade-Tree (or RLVC) on the visual gridworld: paper section III.A-B, Figs. 1, 2, 3, 5.

Examples::

    python scripts/train_gridworld.py                                  # Fig. 1: 4x4, obstacles 6 and 11, goal 16
    python scripts/train_gridworld.py --condition 4                    # Fig. 2, condition 4
    python scripts/train_gridworld.py --shared-cells 2,5,12,15 --history-depth 1   # Fig. 5
    python scripts/train_gridworld.py --size 10 --obstacles 12,13,... --goal 100 --max-episodes 400

The run folder holds config.json, model.json, summary.json, tree.png, tree.html,
learning_curve.png and log.mcap.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

from experiments import runkit
from experiments.training import run_training_command
from learner.evaluation import policy_optimality
from learner.measures import (
    agent_state_reduction_index,
    perception_cost_per_decision,
)
from learner.methods import agent_class
from sim.gridworld import VisualGridworldEnv


@dataclass(frozen=True)
class GridworldTask:
    """The visual gridworld and the method run on it."""

    size: int = 4
    """Side N of the N x N grid."""
    obstacles: tuple = (6, 11)
    """Obstacle cells (numbered 1..N*N row-major from the top-left)."""
    goal: int = 16
    """Goal cell."""
    condition: int = 0
    """Fig. 2 image-sharing condition 1-4 on the paper's 4x4 grid; 0 for none."""
    shared_cells: tuple = ()
    """Cells that all show one image (Fig. 5: 2,5,12,15); empty for none."""
    image_source: str = "objects"
    """objects (generated COIL-100 stand-in), coil (a local COIL-100 folder) or scenes (natural 640x480)."""
    coil_dir: str = ""
    """COIL-100 folder for --image-source coil."""
    n_views: int = 0
    """Transformed views per cell for --image-source scenes (0: the environment's default, 5)."""
    image_seed: int = 0
    """Which images go to which cells."""
    method: str = "saccade-tree"
    """saccade-tree or rlvc (tabular: see scripts/reproduce_paper.py and learner.tabular)."""
    max_episode_steps: int = 100
    """Episode step limit."""

    def __post_init__(self):
        agent_class(self.method)  # a ValueError naming the known methods
        if isinstance(self.max_episode_steps, bool) or self.max_episode_steps < 1:
            raise ValueError(f"max_episode_steps must be >= 1, got {self.max_episode_steps!r}")

    def make_env(self):
        from gymnasium.wrappers import TimeLimit

        kwargs = {"image_source": self.image_source, "image_seed": self.image_seed}
        if self.condition:
            kwargs["condition"] = self.condition
        if self.shared_cells:
            kwargs["shared_cells"] = self.shared_cells
        if self.coil_dir:
            kwargs["coil_dir"] = self.coil_dir
        if self.n_views:
            kwargs["n_views"] = self.n_views
        env = VisualGridworldEnv(self.size, self.obstacles, self.goal, **kwargs)
        return TimeLimit(env, max_episode_steps=self.max_episode_steps)


def cell_labels(agent, env) -> dict[int, str]:
    """Leaf id -> the free cells whose image (with no history) ends there."""
    grid = env.unwrapped
    found: dict[int, list[int]] = {}
    for cell in grid.free_cells():
        agent.begin_episode()
        leaf = agent.decide(grid.cell_image(cell))[0].leaf
        found.setdefault(leaf, []).append(cell)
    return {leaf: ",".join(map(str, cells)) for leaf, cells in found.items()}



def cell_classes(env) -> list[list]:
    """Every view of every free non-goal cell: the classes of the SRI (eq. 9) on the grid."""
    grid = env.unwrapped
    return [
        [grid.cell_image(cell, view) for view in range(grid.n_views)] for cell in grid.free_cells()
    ]


def evaluate(agent, env) -> dict:
    """The measures of docs/algorithm.md: states, depth, phases, policy optimality, SRI, perception cost."""
    config = agent.config
    optimality = policy_optimality(agent, env)
    cost = agent.perception_cost()
    decisions = sum(r["steps"] for r in agent.curve_)
    classes = cell_classes(env)
    grid = env.unwrapped
    optimal_views = 0
    for cell, views in zip(grid.free_cells(), classes, strict=True):
        for image in views:
            agent.begin_episode()
            optimal_views += agent.act(image) in grid.optimal_actions(cell)
    greedy_cost = perception_cost_per_decision(
        agent, [image for views in classes for image in views]
    )
    return {
        **agent.summary(),
        "policy_optimal_fraction": optimality["rollout_after_first"]
        if config.history_depth
        else optimality["static"],
        "policy_optimal_static": optimality["static"],
        "policy_optimal_all_views": optimal_views / sum(len(views) for views in classes),
        "policy_optimal_first_step": optimality["rollout_first"],
        "policy_optimal_after_first": optimality["rollout_after_first"],
        "mean_greedy_return": optimality["mean_return"],
        "greedy_success_rate": optimality["success_rate"],
        "has_history_test": any(
            n.test is not None and n.test.kind == "history" for n in agent.tree_.nodes.values()
        ),
        "sri": agent_state_reduction_index(agent, classes),
        "decisions": decisions,
        "perception_pixels_per_decision": cost["pixels_processed"] / max(decisions, 1),
        "greedy_perception_per_decision": greedy_cost,
        "seed": config.seed,
    }



def build_parser() -> argparse.ArgumentParser:
    return runkit.training_parser(__doc__, GridworldTask)


def main(argv=None) -> dict:
    keys = ("n_states", "avg_depth", "phases", "policy_optimal_fraction", "mean_greedy_return", "converged", "wall_seconds")
    return run_training_command(
        build_parser(), GridworldTask, "gridworld", evaluate, cell_labels, lambda task: VisualGridworldEnv.ACTION_NAMES, keys, argv
    )


if __name__ == "__main__":
    main()
