#!/usr/bin/env python
"""Where a partition loses: a trained e-puck model's leaves against a pose-tabular oracle.

    python scripts/audit_epuck.py --model RUN/model.json --oracle oracle.json --starts 200 --summary audit.json

The oracle is tabular Q-learning on the true pose (``epuck_baselines.py --states pose``,
saved with ``--save``; without ``--oracle`` it is trained here, as ``epuck_baselines.py
--states pose --episodes 4000`` does, on the model's task). The model is rolled out
greedily from ``--starts`` seeded starts; after each decision the true pose is read
from ``info`` **for this report only** (the model acts on its observations alone) and
the decision is labelled with the oracle's greedy action at that pose. Printed (and
written with ``--summary``):

- agreement: the share of decisions where the model's action is the oracle's;
- purity: the share of a leaf's visits whose label is the leaf's commonest, weighted by
  visits, beside the same purity of simpler groupings (one state, the previous action,
  a 0.1 m position cell, a 30 degree heading sector); and the share of visits in leaves
  of purity below 0.6;
- the busiest leaves: visits, purity, majority and model action, the spread of their poses;
- ``partition bound:``: the success from the same starts when each leaf takes its
  oracle-majority action (leaves never labelled keep the model's), the best a fixed
  action per state does on this partition, roughly; beside it the model's own success;
- the share of decisions where the oracle and where the model choose forward.

docs/epuck.md, 'Auditing a partition', says what each figure tells.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections import Counter, defaultdict
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from experiments import runkit
from experiments.epuck import rates, training_task
from experiments.epuck_baselines import (
    CELL,
    HEADINGS,
    GreedyOnState,
    TabularState,
    learn_tabular,
    pose_cells,
    pose_context,
)
from learner import SaccadeTreeAgent
from learner.evaluation import greedy_rollout
from learner.history import NULL
from learner.tabular import TabularQAgent
from sim.epuck import FORWARD

LOW_PURITY = 0.6
"""A leaf below this purity mixes poses that need different actions."""
BUSIEST = 10
"""Leaves listed in the report."""
#: The task settings an oracle must share with the model (the rest only say how to evaluate).
DYNAMICS = ("max_episode_steps", "turn_angle_deg", "forward_distance", "step_reward", "walls")


class LeafPolicy:
    """The model's leaves with an action per leaf: ``actions[leaf]`` where given, else the
    model's greedy action. The agent's history records the action taken (``decide``'s
    ``choose``), so its history tests read what was done. Records each decision's leaf and
    the model's greedy action there."""

    def __init__(self, agent: SaccadeTreeAgent, actions: dict[int, int] | None = None):
        self.agent, self.actions = agent, actions or {}
        self.leaves: list[int] = []
        self.greedy: list[int] = []

    def check_env(self, env) -> None:
        self.agent.check_env(env)

    def begin_episode(self) -> None:
        self.agent.begin_episode()

    def act(self, observation) -> int:
        traversal, action = self.agent.decide(observation, self._choose)
        self.leaves.append(traversal.leaf)
        return action

    def _choose(self, traversal, greedy: int) -> int:
        self.greedy.append(greedy)
        return self.actions.get(traversal.leaf, greedy)


@dataclass
class Pass:
    """Greedy rollouts of a :class:`LeafPolicy` from seeded starts, one entry per decision."""

    rollouts: list
    leaves: list[int]
    greedy: list[int]
    taken: list[int]
    poses: np.ndarray  # (decisions, 3): x, y, yaw before each decision, from info
    previous: list[int]  # the action before each decision in its episode, or NULL

    @property
    def success_rate(self) -> float:
        return sum(r.success for r in self.rollouts) / len(self.rollouts)

    @property
    def collision_rate(self) -> float:
        return sum(r.collision for r in self.rollouts) / len(self.rollouts)


def roll_out(policy: LeafPolicy, env, starts: int, seed: int, label: str) -> Pass:
    """``policy`` from starts seeded ``seed, seed+1, ...`` (as ``experiments.epuck.rates``)."""
    rollouts = [
        greedy_rollout(policy, env, seed=seed + i, max_steps=10_000)
        for i in tqdm(range(starts), desc=label, unit="start", leave=False)
    ]
    taken = [a for r in rollouts for a in r.actions]
    previous = [p for r in rollouts for p in (NULL, *r.actions[:-1])]
    poses = np.array([np.asarray(info["pose"], dtype=float) for r in rollouts for info in r.infos])
    return Pass(rollouts, policy.leaves, policy.greedy, taken, poses.reshape(-1, 3), previous)


def purity(groups, labels) -> float:
    """Visit-weighted purity: the share of decisions whose label is their group's commonest."""
    counts: dict = defaultdict(Counter)
    for group, label in zip(groups, labels, strict=True):
        counts[group][label] += 1
    return sum(c.most_common(1)[0][1] for c in counts.values()) / max(len(labels), 1)


def heading_spread_deg(yaws: np.ndarray) -> float:
    """Circular standard deviation of headings, degrees (0: all alike)."""
    resultant = float(np.abs(np.mean(np.exp(1j * yaws))))
    return math.degrees(math.sqrt(-2 * math.log(max(resultant, 1e-12))))


def audit(agent: SaccadeTreeAgent, oracle, state_of, env, starts: int, seed: int) -> dict:
    """Every figure of the report (module docstring); ``oracle.act({"state": state_of(None, info)})``
    is the label of a decision, read after the fact from the pose in ``info``."""
    model = roll_out(LeafPolicy(agent), env, starts, seed, "model")
    states = [state_of(None, {"pose": pose}) for pose in model.poses]
    unseen = sum(state not in oracle.q_table_.rows for state in states)  # before act adds rows
    labels = [oracle.act({"state": state}) for state in states]
    by_leaf: dict[int, list[int]] = defaultdict(list)
    for index, leaf in enumerate(model.leaves):
        by_leaf[leaf].append(index)
    leaf_purity = {
        leaf: purity([leaf] * len(ix), [labels[i] for i in ix]) for leaf, ix in by_leaf.items()
    }
    majority = {
        leaf: Counter(labels[i] for i in ix).most_common(1)[0][0] for leaf, ix in by_leaf.items()
    }
    bound = roll_out(LeafPolicy(agent, majority), env, starts, seed, "partition bound")
    cells = [pose_cells(CELL, HEADINGS)(None, {"pose": pose}) for pose in model.poses]
    names, numbers = agent.action_names_, agent.tree_.leaf_numbers()
    busiest = sorted(by_leaf, key=lambda leaf: (-len(by_leaf[leaf]), leaf))[:BUSIEST]
    mixed = [leaf for leaf, value in leaf_purity.items() if value < LOW_PURITY]
    n = len(labels)
    return {
        "starts": starts,
        "seed": seed,
        "decisions": n,
        "leaves_visited": len(by_leaf),
        "oracle_unseen_share": unseen / n,
        "agreement": sum(g == o for g, o in zip(model.greedy, labels, strict=True)) / n,
        "purity": {
            "leaf": purity(model.leaves, labels),
            "one_state": purity([0] * n, labels),
            "previous_action": purity(model.previous, labels),
            "position_cell": purity([c[:2] for c in cells], labels),
            "heading_sector": purity([c[2] for c in cells], labels),
        },
        "low_purity_share": sum(len(by_leaf[leaf]) for leaf in mixed) / n,
        "busiest_leaves": [
            {
                "leaf": numbers[leaf],
                "visits": len(by_leaf[leaf]),
                "purity": leaf_purity[leaf],
                "majority_action": names[majority[leaf]],
                "model_action": names[agent.q_table_.greedy(leaf)],
                "x_std": float(np.std(model.poses[by_leaf[leaf], 0])),
                "y_std": float(np.std(model.poses[by_leaf[leaf], 1])),
                "heading_spread_deg": heading_spread_deg(model.poses[by_leaf[leaf], 2]),
            }
            for leaf in busiest
        ],
        "partition_bound": {
            "success_rate": bound.success_rate,
            "collision_rate": bound.collision_rate,
        },
        "model": {"success_rate": model.success_rate, "collision_rate": model.collision_rate},
        "forward_share": {
            "oracle": labels.count(FORWARD) / n,
            "model": model.greedy.count(FORWARD) / n,
        },
    }


def report(figures: dict) -> str:
    """The printed report of :func:`audit`'s figures."""
    p = figures["purity"]
    lines = [
        f"decisions: {figures['decisions']} from {figures['starts']} starts (seed {figures['seed']}), "
        f"{figures['leaves_visited']} leaves visited; {figures['oracle_unseen_share']:.1%} at poses "
        "the oracle never visited",
        f"agreement with the oracle: {figures['agreement']:.1%} of decisions",
        f"purity (visit-weighted): leaves {p['leaf']:.3f}; one state {p['one_state']:.3f}, previous "
        f"action {p['previous_action']:.3f}, {CELL} m cell {p['position_cell']:.3f}, heading sector "
        f"{p['heading_sector']:.3f}",
        f"visits in leaves of purity below {LOW_PURITY}: {figures['low_purity_share']:.1%}",
        f"busiest leaves:\n  {'leaf':>5} {'visits':>6} {'purity':>6}  {'majority':<10} {'model':<10} "
        f"{'x std':>6} {'y std':>6} {'heading':>9}",
    ]
    lines += [
        f"  {b['leaf']:>5} {b['visits']:>6} {b['purity']:>6.2f}  {b['majority_action']:<10} "
        f"{b['model_action']:<10} {b['x_std']:>6.3f} {b['y_std']:>6.3f} {b['heading_spread_deg']:>5.0f} deg"
        for b in figures["busiest_leaves"]
    ]
    bound, model, forward = figures["partition_bound"], figures["model"], figures["forward_share"]
    lines += [
        f"forward: the oracle chooses it in {forward['oracle']:.1%}, the model in "
        f"{forward['model']:.1%} of decisions",
        f"partition bound: success {bound['success_rate']:.1%}, collisions {bound['collision_rate']:.1%} "
        f"(each leaf takes its oracle-majority action); the model {model['success_rate']:.1%}, "
        f"collisions {model['collision_rate']:.1%}, from the same {figures['starts']} starts",
    ]
    return "\n".join(lines)


def load_oracle(path: Path, task) -> TabularQAgent:
    """A pose table saved by ``epuck_baselines.py --save`` for ``task``'s dynamics, else refuse."""
    try:
        oracle = TabularQAgent.load(path)
    except (ValueError, FileNotFoundError) as error:
        runkit.refuse(error)
    context = oracle.context_
    if context.get("states") != "pose":
        runkit.refuse(
            f"{path} holds a {context.get('states')!r} table; the audit needs a pose oracle "
            "(epuck_baselines.py --states pose --save FILE)"
        )
    trained = context.get("task", {})
    differ = [name for name in DYNAMICS if trained.get(name) != getattr(task, name)]
    if differ:
        runkit.refuse(
            f"{path} was learned on another task than the model's ({', '.join(differ)} differ); "
            "train an oracle on the model's task (omit --oracle)"
        )
    return oracle


def add_oracle_arguments(parser) -> None:
    """``--oracle``, or the episodes and seed of one trained here, and ``--save-oracle``."""
    parser.add_argument(
        "--oracle",
        type=Path,
        default=None,
        help="pose table saved by epuck_baselines.py --states pose --save (default: train one here)",
    )
    parser.add_argument(
        "--oracle-episodes",
        type=int,
        default=4000,
        help="learning episodes of an oracle trained here (default: 4000, about 5 min)",
    )
    parser.add_argument(
        "--oracle-seed", type=int, default=0, help="seed of an oracle trained here (default: 0)"
    )
    parser.add_argument(
        "--save-oracle", type=Path, default=None, help="write the oracle trained here, for --oracle"
    )


def check_oracle_arguments(args) -> None:
    if args.oracle_episodes < 1:
        runkit.refuse(f"--oracle-episodes must be >= 1, got {args.oracle_episodes}")
    if args.oracle and args.save_oracle:
        runkit.refuse("--save-oracle writes an oracle trained here; with --oracle none is trained")


def obtain_oracle(args, task) -> tuple[TabularQAgent, object]:
    """The pose oracle of ``--oracle`` (checked against ``task``) or one trained here, and its
    state function (the pose binned as it was learned)."""
    if args.oracle:
        oracle = load_oracle(args.oracle, task)
        state_of = pose_cells(oracle.context_["cell"], oracle.context_["headings"])
    else:
        print(
            f"training the pose oracle: {args.oracle_episodes} episodes, seed {args.oracle_seed}",
            flush=True,
        )
        state_of = pose_cells(CELL, HEADINGS)
        oracle = learn_tabular(
            TabularState(task.make_env(), state_of), args.oracle_episodes, args.oracle_seed
        )
        if args.save_oracle:
            oracle.save(args.save_oracle, pose_context(task, CELL, HEADINGS))
    return oracle, state_of


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--model", type=Path, required=True, help="model.json written by train_epuck.py"
    )
    add_oracle_arguments(parser)
    parser.add_argument("--starts", type=int, default=200, help="seeded start poses (default: 200)")
    parser.add_argument(
        "--seed",
        type=int,
        default=1000,
        help="seed of the first start pose (default: 1000, the held-out ones)",
    )
    parser.add_argument(
        "--summary", type=Path, default=None, help="write every figure as JSON here"
    )
    args = parser.parse_args(argv)
    if args.starts < 1:
        runkit.refuse(f"--starts must be >= 1, got {args.starts}")
    check_oracle_arguments(args)
    try:
        agent = SaccadeTreeAgent.load(args.model)
    except (ValueError, FileNotFoundError) as error:
        runkit.refuse(error)
    task = training_task(args.model)
    env = task.make_env()
    try:
        agent.check_env(env)
    except ValueError as error:
        runkit.refuse(f"{args.model}: {error}")
    oracle, state_of = obtain_oracle(args, task)
    figures = audit(agent, oracle, state_of, env, args.starts, args.seed)
    wrapped = TabularState(task.make_env(), state_of)
    oracle_rates = rates(GreedyOnState(oracle, wrapped), wrapped, args.starts, args.seed)
    print(
        f"task: {task.turn_angle_deg} deg turns, {task.forward_distance} m forward, at most "
        f"{task.max_episode_steps} steps; oracle: pose-tabular Q, {oracle.n_episodes} episodes, "
        f"success {oracle_rates['success_rate']:.1%} from the same starts"
    )
    figures["oracle"] = {
        "file": args.oracle,
        "episodes": oracle.n_episodes,
        "seed": oracle.seed,
        "success_rate": oracle_rates["success_rate"],
        "collision_rate": oracle_rates["collision_rate"],
    }
    figures["model_file"] = args.model
    figures["task"] = dataclasses.asdict(task)
    print(report(figures))
    if args.summary:
        runkit.write_summary_file(args.summary, figures)
    return figures


if __name__ == "__main__":
    main()
