"""Greedy evaluation of a learned agent (docs/algorithm.md, 'Measures').

Works with any Gymnasium environment; the gridworld measure of policy
optimality also uses the environment's ``free_cells()``, ``cell_image()`` and
``optimal_actions()`` (the agent itself never sees positions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Rollout:
    """One greedy episode."""

    episode_return: float
    steps: int
    success: bool  # ended with a positive terminal reward
    collision: bool  # ended with a negative terminal reward
    infos: tuple  # info before each decision
    actions: tuple
    foas: tuple = ()  # a tree's (image FOAs, past-image FOAs) read at each decision


def greedy_rollout(agent, env, reset_options=None, seed=None, max_steps=200) -> Rollout:
    """Run the agent's greedy policy for one episode (history reset at the start); a learned
    agent first checks that ``env`` is the kind it was learned on (``check_env``)."""
    if hasattr(agent, "check_env"):
        agent.check_env(env)
    observation, info = env.reset(seed=seed, options=reset_options)
    agent.begin_episode()
    infos, actions, foas, total, reward, terminated = [], [], [], 0.0, 0.0, False
    tree = getattr(agent, "tree_", None)
    for _ in range(max_steps):
        if tree is not None:  # a saccade tree: what each decision read too
            traversal, action = agent.decide(observation)
            foas.append(tree.foas_read(traversal))
        else:
            action = agent.act(observation)
        infos.append(info)
        actions.append(action)
        observation, reward, terminated, truncated, info = env.step(action)
        total += float(reward)
        if terminated or truncated:
            break
    return Rollout(
        total,
        len(actions),
        bool(terminated and reward > 0),
        bool(terminated and reward < 0),
        tuple(infos),
        tuple(actions),
        tuple(foas),
    )


def policy_optimality(agent, env, max_steps=100) -> dict:
    """Fraction of decisions on a shortest path, in the gridworld.

    ``static``: each free non-goal cell's greedy action with no history (the main
    measure, docs/algorithm.md, 'Measures'). ``rollout_after_first`` and
    ``rollout_first``: greedy rollouts from every start, scoring the decisions after
    the first and the first decisions apart (where history matters, the first
    decision cannot tell aliased cells apart). ``mean_return`` and ``success_rate``
    are those rollouts' figures.
    """
    grid = env.unwrapped
    cells = grid.free_cells()
    static = 0
    for cell in cells:
        agent.begin_episode()
        static += agent.act(grid.cell_image(cell)) in grid.optimal_actions(cell)
    first, later, n_later, returns, successes = 0, 0, 0, [], 0
    for cell in cells:
        rollout = greedy_rollout(agent, env, reset_options={"cell": cell}, max_steps=max_steps)
        for index, (info, action) in enumerate(zip(rollout.infos, rollout.actions, strict=True)):
            good = action in grid.optimal_actions(info["cell"])
            if index == 0:
                first += good
            else:
                later += good
                n_later += 1
        returns.append(rollout.episode_return)
        successes += rollout.success
    return {
        "static": static / len(cells),
        "rollout_first": first / len(cells),
        "rollout_after_first": later / n_later if n_later else 1.0,
        "mean_return": float(np.mean(returns)),
        "success_rate": successes / len(cells),
    }
