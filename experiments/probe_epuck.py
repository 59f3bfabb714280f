#!/usr/bin/env python
"""Can a partition of fixed features carry the e-puck task? A supervised probe, in minutes.

    python scripts/probe_epuck.py --oracle oracle.json --episodes 1000 --starts 100 --summary probe.json

Before a 30-minute run tests a kind of state, this asks whether a tree over fixed
features could do the task at all: it gathers decisions from ``--episodes`` episodes
of a policy that takes the pose oracle's action (the pose-tabular Q of
``epuck_baselines.py --states pose --save``, or one trained here) with probability
``--oracle-share`` and a random one otherwise, labels each decision with the oracle's
greedy action at the true pose, fits a classification tree to the labels, and rolls
that tree out greedily from ``--starts`` held-out starts. The pose labels the data only;
the tree acts on what it reads.

Features: the colour words (as the default agent's: ``EPUCK_AGENT_DEFAULTS``) at a
``--grid`` of FOAs over the image, with ``--memory`` ``none``, ``action`` (the previous
action), ``percept`` (the previous image's words) or ``both``. Splits: ``binary``
(scikit-learn's tree on one-hot words: "does FOA i show word w") or ``multiway`` (a
child per word read, as the paper's Saccade-Tree splits), both grown best first by Gini
impurity to ``--leaves`` leaves. ``--labels fitted-q`` fits instead, on the same decisions,
the learner's own fitted Q iteration (learner/fitted.py: multiway splits, targets from the
rewards alone, ``AgentConfig.tree_fitting = "fitted-q"``): what the same features give when no
one says which action is right. docs/epuck.md, 'Probing a partition', has the figures.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from sklearn.preprocessing import OneHotEncoder
from sklearn.tree import DecisionTreeClassifier
from tqdm.auto import tqdm

from experiments import runkit
from experiments.audit_epuck import add_oracle_arguments, check_oracle_arguments, obtain_oracle
from experiments.epuck import EPUCK_AGENT_DEFAULTS, EpuckTask, rates
from experiments.epuck_baselines import fixed_foa_words
from learner.config import AgentConfig
from learner.fitted import Experience, LabelGrower, fit, grid_points, grid_tests, leaves_of

MEMORIES = ("none", "action", "percept", "both")
SPLITS = ("binary", "multiway")
LABELS = ("oracle", "fitted-q")


class Features:
    """A decision's feature row: the words now, those of the previous image and the previous
    action (``-1`` words and action ``n_actions`` where there is no previous decision)."""

    def __init__(self, words_of, n_foas: int, n_actions: int):
        self.words_of, self.n_foas = words_of, n_foas
        self.none_words, self.none_action = (-1,) * n_foas, n_actions

    def columns(self, memory: str) -> np.ndarray:
        """The row's columns a tree with ``memory`` may read."""
        now = list(range(self.n_foas))
        previous = list(range(self.n_foas, 2 * self.n_foas))
        action = [2 * self.n_foas]
        return np.asarray(
            now
            + (previous if memory in ("percept", "both") else [])
            + (action if memory in ("action", "both") else [])
        )

    def begin_episode(self) -> None:
        self.previous_words, self.previous_action = self.none_words, self.none_action

    def row(self, observation) -> tuple[list, tuple]:
        """The feature row of ``observation`` and its words (for :meth:`took`)."""
        words = self.words_of(observation, None)
        return [*words, *self.previous_words, self.previous_action], words

    def took(self, words: tuple, action: int) -> None:
        self.previous_words, self.previous_action = words, action


def gather(env, oracle, state_of, features: Features, episodes: int, share: float, seed: int):
    """Feature rows and the oracle's labels along ``episodes`` episodes (resets seeded
    ``seed, seed+1, ...``) of the mixed policy, and the same decisions as
    :class:`learner.fitted.Experience` (the feature rows before and after each, the actions
    and rewards) for labels fitted from the rewards alone."""
    rng = np.random.default_rng(seed)
    rows, labels = [], []
    experience = Experience(2 * features.n_foas + 1, capacity=10**8)
    for episode in tqdm(range(episodes), desc="gathering", unit="episode", leave=False):
        observation, info = env.reset(seed=seed + episode)
        features.begin_episode()
        taken, rewards = [], []
        while True:
            row, words = features.row(observation)
            label = oracle.act({"state": state_of(None, info)})
            rows.append(row)
            labels.append(label)
            action = label if rng.random() < share else int(rng.integers(env.action_space.n))
            features.took(words, action)
            observation, reward, terminated, truncated, info = env.step(action)
            taken.append(action)
            rewards.append(reward)
            if terminated or truncated:
                break
        after = [] if terminated else [features.row(observation)[0]]
        experience.add(rows[len(rows) - len(taken):] + after, taken, rewards, terminated)
    return np.asarray(rows, dtype=np.int64), np.asarray(labels, dtype=np.int64), experience


class MultiwayTree:
    """A classification tree whose splits give every value of one column its own child (the
    Saccade-Tree's split), grown best first by the Gini decrease to ``max_leaves`` leaves:
    the student's grower (:class:`learner.fitted.LabelGrower`), each decision weighted alike,
    a leaf labelled by its commonest label (the first on ties)."""

    def __init__(self, max_leaves: int, n_classes: int):
        self.max_leaves, self.n_classes = max_leaves, n_classes

    def fit(self, rows: np.ndarray, labels: np.ndarray) -> MultiwayTree:
        grower = LabelGrower(rows, labels, self.n_classes, self.max_leaves, min_items=1)
        self.nodes = grower.grow(np.ones(len(labels)))
        self.labels = {index: int(np.bincount(labels[node.items], minlength=self.n_classes).argmax())
                       for index, node in enumerate(self.nodes) if node.children is None}
        self.n_leaves = len(self.labels)
        return self

    def predict_one(self, row) -> int:
        """The label of ``row``'s leaf; a value the fit never saw at a node goes to its child
        of the commonest value (as at a saccade tree's traversal)."""
        index = 0
        while self.nodes[index].children is not None:
            node = self.nodes[index]
            commonest = max(node.counts, key=node.counts.get)  # the first on ties, in value order
            index = node.children.get(int(row[node.column]), node.children[commonest])
        return self.labels[index]


class BinaryTree:
    """scikit-learn's tree on the one-hot features ("does column i read value v"), grown best
    first to ``max_leaves`` leaves."""

    def __init__(self, max_leaves: int, seed: int):
        self.encoder = OneHotEncoder(handle_unknown="ignore")
        self.tree = DecisionTreeClassifier(max_leaf_nodes=max_leaves, random_state=seed)

    def fit(self, rows: np.ndarray, labels: np.ndarray) -> BinaryTree:
        self.tree.fit(self.encoder.fit_transform(rows), labels)
        self.n_leaves = int(self.tree.get_n_leaves())
        return self

    def predict_one(self, row) -> int:
        return int(self.tree.predict(self.encoder.transform(np.asarray([row])))[0])


class FittedQ:
    """The learner's own fit (:func:`learner.fitted.fit`: fitted Q iteration, multiway splits)
    on the gathered decisions, from their rewards alone: the oracle labels nothing."""

    def __init__(self, max_leaves: int, tests: tuple, n_actions: int, lam: float = 0.0,
                 iterations: int = 40):
        self.max_leaves, self.tests, self.n_actions = max_leaves, tests, n_actions
        self.lam, self.iterations = lam, iterations

    def fit(self, experience: Experience, columns: np.ndarray) -> FittedQ:
        readable = experience.select(columns)
        self.tests = tuple(self.tests[c] for c in columns)
        config = AgentConfig(**EPUCK_AGENT_DEFAULTS)
        self.tree, self.q_table = fit(
            readable, self.tests, self.n_actions, config.discount, self.max_leaves,
            config.fitted_min_items, self.iterations, lam=self.lam,
        )
        self.n_leaves = self.tree.n_leaves
        return self

    def predict_one(self, row) -> int:
        return self.q_table.greedy(int(leaves_of(self.tree, self.tests, np.asarray([row]))[0]))


class TreePolicy:
    """A fitted tree acting on the features it was fitted to (``rates``' policy interface)."""

    def __init__(self, model, features: Features, columns: np.ndarray):
        self.model, self.features, self.columns = model, features, columns

    def begin_episode(self) -> None:
        self.features.begin_episode()

    def act(self, observation) -> int:
        row, words = self.features.row(observation)
        action = self.model.predict_one(np.asarray(row)[self.columns])
        self.features.took(words, action)
        return action


def parse_list(text: str, allowed: tuple | None = None, kind=str) -> list:
    items = [kind(part) for part in text.split(",") if part]
    if not items or (allowed and any(item not in allowed for item in items)):
        raise argparse.ArgumentTypeError(f"expected a comma list of {allowed or kind.__name__}, got {text!r}")
    return items


def main(argv=None) -> list[dict]:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_oracle_arguments(parser)
    parser.add_argument("--episodes", type=int, default=1000, help="episodes gathered (default: 1000)")
    parser.add_argument(
        "--oracle-share",
        type=float,
        default=0.7,
        help="share of the gathering policy's actions that are the oracle's (default: 0.7)",
    )
    parser.add_argument(
        "--grid", default="8x6", help="FOAs as COLUMNSxROWS over the image (default: 8x6)"
    )
    parser.add_argument(
        "--memory",
        type=lambda t: parse_list(t, MEMORIES),
        default=["action"],
        help=f"comma list of {', '.join(MEMORIES)} (default: action)",
    )
    parser.add_argument(
        "--splits",
        type=lambda t: parse_list(t, SPLITS),
        default=list(SPLITS),
        help="comma list of binary, multiway (default: both)",
    )
    parser.add_argument(
        "--labels",
        type=lambda t: parse_list(t, LABELS),
        default=["oracle"],
        help="comma list of oracle (trees fitted to the oracle's actions) and fitted-q (the "
        "learner's fitted Q iteration on the same decisions' rewards, multiway; the oracle "
        "labels nothing) (default: oracle)",
    )
    parser.add_argument(
        "--fitted-lambda",
        type=float,
        default=0.0,
        help="lambda of fitted-q's lambda-return targets (AgentConfig.fitted_lambda; default: 0, "
        "one-step targets)",
    )
    parser.add_argument(
        "--leaves",
        type=lambda t: parse_list(t, kind=int),
        default=[200, 800],
        help="comma list of leaf counts (default: 200,800)",
    )
    parser.add_argument("--starts", type=int, default=100, help="held-out starts (default: 100)")
    parser.add_argument(
        "--eval-seed", type=int, default=1000, help="seed of the first start (default: 1000)"
    )
    parser.add_argument(
        "--seed", type=int, default=0, help="seed of the gathering and the codebook (default: 0)"
    )
    parser.add_argument("--summary", default=None, help="write the results as JSON here")
    args = parser.parse_args(argv)
    check_oracle_arguments(args)
    try:
        columns, rows = (int(n) for n in args.grid.lower().split("x"))
    except ValueError:
        runkit.refuse(f"--grid must be COLUMNSxROWS such as 8x6, got {args.grid!r}")
    if (
        min(args.episodes, args.starts, columns, rows, *args.leaves) < 1
        or not 0 <= args.oracle_share <= 1
        or not 0 <= args.fitted_lambda <= 1
    ):
        runkit.refuse(
            "--episodes, --starts, --grid and --leaves must be >= 1, --oracle-share and "
            "--fitted-lambda in [0, 1]"
        )
    task = EpuckTask()
    env = task.make_env()
    oracle, state_of = obtain_oracle(args, task)
    height, width = env.observation_space["image"].shape[:2]
    foas = grid_points(width, height, EPUCK_AGENT_DEFAULTS["radius"], columns, rows)
    features = Features(fixed_foa_words(env, foas, args.seed), len(foas), env.action_space.n)
    started = time.perf_counter()
    data, labels, experience = gather(
        env, oracle, state_of, features, args.episodes, args.oracle_share, 50_000 + args.seed
    )
    gathered = time.perf_counter() - started
    print(f"gathered {len(data)} decisions from {args.episodes} episodes in {gathered:.0f} s")
    results = []
    tests = grid_tests(foas, past_lags=1, action_lags=1)  # the columns of Features.row, in order
    fits = [(labels_, splits) for labels_ in args.labels
            for splits in (args.splits if labels_ == "oracle" else ["multiway"])]
    for memory in args.memory:
        readable = features.columns(memory)
        for labels_, splits in fits:
            for leaves in args.leaves:
                if labels_ == "fitted-q":
                    model = FittedQ(leaves, tests, env.action_space.n, args.fitted_lambda).fit(
                        experience, readable
                    )
                elif splits == "binary":
                    model = BinaryTree(leaves, args.seed).fit(data[:, readable], labels)
                else:
                    model = MultiwayTree(leaves, env.action_space.n).fit(data[:, readable], labels)
                found = rates(TreePolicy(model, features, readable), env, args.starts, args.eval_seed)
                results.append(
                    {
                        "memory": memory,
                        "labels": labels_,
                        "splits": splits,
                        "leaves": model.n_leaves,
                        "max_leaves": leaves,
                        **found,
                    }
                )
                print(
                    f"memory {memory:8s} {labels_:8s} {splits:8s} {model.n_leaves:4d} leaves: success "
                    f"{found['success_rate']:.1%} (95 % {found['success_interval_95'][0]:.0%}-"
                    f"{found['success_interval_95'][1]:.0%}), collisions "
                    f"{found['collision_rate']:.1%}, timeouts {found['timeout_rate']:.1%}",
                    flush=True,
                )
    if args.summary:
        runkit.write_summary_file(
            args.summary,
            {
                "grid": args.grid,
                "foas": foas,
                "episodes": args.episodes,
                "decisions": int(len(data)),
                "oracle_share": args.oracle_share,
                "fitted_lambda": args.fitted_lambda,
                "seed": args.seed,
                "eval_seed": args.eval_seed,
                "starts": args.starts,
                "results": results,
            },
        )
    return results


if __name__ == "__main__":
    main()
