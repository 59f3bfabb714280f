"""Values from an ensemble, one saccade tree to act (docs/algorithm.md, 'Teacher and student').

Not in the paper. A single regression tree fitted to Q (learner/fitted.py) spends its
leaves on how much a state is worth, while the choice of an action needs the difference
between the actions' values, a smaller signal: its greedy policy is worse than its
features allow. Here the two jobs are split, as VIPER does (Bastani, Pu and Solar-Lezama,
NeurIPS 2018, "Verifiable Reinforcement Learning via Policy Extraction"):

- the **teacher**, :class:`EnsembleTeacher`, learns the values: fitted Q iteration
  (Ernst, Geurts and Wehenkel, JMLR 2005) over the run's kept experience, with
  scikit-learn's extra-trees, the accurate regressor of that paper, reading the whole
  grid of tests (the words at every FOA now and in the previous image, the previous
  action) and the action; lambda-returns (:func:`learner.fitted.targets`) carry the
  rewards far in a few rounds. It learns; it never acts in an evaluation of the tree.
- the **student**, :func:`extract`, is the one saccade tree that acts: the Saccade-Tree's
  multiway splits grown best first by the Gini decrease of the teacher's greedy actions
  on the kept experience (:class:`learner.fitted.LabelGrower`; or binary "FOA ``i``
  shows word ``w``" tests, scikit-learn's CART), each decision weighted
  uniformly or by its Q gap ``max_a Q - min_a Q`` (VIPER's weight, so that leaves go where
  the action matters). Its leaves' Q rows are the teacher's mean Q over their decisions.
  A decision reads only the FOAs on its path.

The experience is the acting tree's own (the agent explores with the student), and each
fit relabels all of it with the newest teacher: DAgger's aggregated data (Ross, Gordon and
Bagnell 2011) with VIPER's Q-DAgger weights.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from sklearn.ensemble import ExtraTreesRegressor
from sklearn.preprocessing import OneHotEncoder
from sklearn.tree import DecisionTreeClassifier

from learner.config import STUDENT_SPLITS, STUDENT_WEIGHTINGS
from learner.fitted import Experience, LabelGrower, targets, to_tree
from learner.history import NULL, History
from learner.qtable import QTable
from learner.tree import EqualsTest, SaccadeTree


class EnsembleTeacher:
    """Q over the grid's rows from an extra-trees ensemble, fitted by fitted Q iteration.

    ``fit`` stores; the learned regressor is ``regressor_``. The features are a row's test
    values (words, ``NULL`` before the episode start, previous actions) and the action, all
    as numbers: an extra-tree's random thresholds on them cut the word ids into groups."""

    def __init__(self, n_actions: int, discount: float, lam: float, n_trees: int = 30,
                 min_leaf: int = 5, max_features: float = 0.3, rounds: int = 3, n_jobs: int = 2):
        self.n_actions, self.discount, self.lam = int(n_actions), float(discount), float(lam)
        self.n_trees, self.min_leaf, self.max_features = int(n_trees), int(min_leaf), max_features
        self.rounds, self.n_jobs = int(rounds), int(n_jobs)
        self.regressor_: ExtraTreesRegressor | None = None

    def q_values(self, rows: np.ndarray) -> np.ndarray:
        """``Q(s, a)`` of each row (``n x tests``) for every action: ``n x n_actions``.

        The trees' predictions are summed in the trees' order, row by row, the rows split
        among ``n_jobs`` threads: the same numbers for any number of threads (scikit-learn's
        own threaded ``predict`` adds the trees in the order the threads finish, so a seed
        would not give one model)."""
        rows = np.asarray(rows, dtype=np.float32)
        n = len(rows)
        features = np.empty((n * self.n_actions, rows.shape[1] + 1), dtype=np.float32)
        features[:, :-1] = np.repeat(rows, self.n_actions, axis=0)
        features[:, -1] = np.tile(np.arange(self.n_actions), n)
        if self.n_jobs == 1 or n < 1000:
            return self._mean_prediction(features).reshape(n, self.n_actions)
        with ThreadPoolExecutor(self.n_jobs) as threads:
            parts = threads.map(self._mean_prediction, np.array_split(features, self.n_jobs))
            return np.concatenate(list(parts)).reshape(n, self.n_actions)

    def _mean_prediction(self, features: np.ndarray) -> np.ndarray:
        total = np.zeros(len(features))
        for tree in self.regressor_.estimators_:  # in order: the same sum in any thread
            total += tree.predict(features, check_input=False)
        return total / len(self.regressor_.estimators_)

    def fit(self, experience: Experience, next_values: np.ndarray, seed: int) -> np.ndarray:
        """``rounds`` rounds of fitted Q iteration on ``experience``, the first targets
        bootstrapping on ``next_values`` (``max_a Q(s', a)`` of each decision, e.g. the acting
        tree's: a warm start); returns the last round's ``Q(s, .)`` of the experience's rows."""
        rows, actions = experience.rows, experience.actions
        features = np.hstack([rows, actions[:, None]]).astype(np.float32)
        # s' of a decision is the next decision's s within an episode: Q of the rows serves
        # both, and only the episodes' last decisions need their own next row
        ends = np.flatnonzero(experience.last)
        values = np.asarray(next_values, dtype=np.float64)
        for round_ in range(self.rounds):
            self.regressor_ = ExtraTreesRegressor(
                n_estimators=self.n_trees, min_samples_leaf=self.min_leaf,
                max_features=self.max_features, n_jobs=self.n_jobs,
                random_state=np.random.SeedSequence([seed, round_]).generate_state(1)[0],
            )
            self.regressor_.fit(features, targets(experience, values, self.discount, self.lam))
            q = self.q_values(rows)
            values = np.empty(len(rows))
            values[:-1] = q[1:].max(axis=1)
            values[ends] = self.q_values(experience.next_rows[ends]).max(axis=1)
        return q


def extract(experience: Experience, q: np.ndarray, tests: tuple, max_leaves: int,
            min_items: int, weighting: str = "uniform", splits: str = "multiway",
            seed: int = 0) -> tuple[SaccadeTree, QTable]:
    """The student: a saccade tree grown to imitate the greedy actions of ``q`` (the
    teacher's ``Q(s, .)`` of each of ``experience``'s decisions), each decision weighted by
    ``weighting``; each leaf's Q row is the mean of ``q`` over its decisions. ``splits``:
    a child per word read (``multiway``, the Saccade-Tree's), or "test ``i`` reads ``w``"
    against the rest (``binary``: scikit-learn's CART on the one-hot tests, best first,
    its ties broken by ``seed``; the tree's tests are then :class:`EqualsTest`)."""
    if weighting not in STUDENT_WEIGHTINGS:
        raise ValueError(f"weighting must be one of {STUDENT_WEIGHTINGS}, got {weighting!r}")
    if splits not in STUDENT_SPLITS:
        raise ValueError(f"splits must be one of {STUDENT_SPLITS}, got {splits!r}")
    n_actions = q.shape[1]
    labels = q.argmax(axis=1)
    weights = np.ones(len(q)) if weighting == "uniform" else q.max(axis=1) - q.min(axis=1)
    if splits == "binary":
        return _binary_student(experience.rows, labels, weights, q, tests, max_leaves,
                               min_items, seed)
    nodes = LabelGrower(experience.rows, labels, n_actions, max_leaves, min_items).grow(weights)
    for node in nodes:
        node.q = q[node.items].mean(axis=0)
    return to_tree(nodes, tests, n_actions)


def _binary_student(rows, labels, weights, q, tests, max_leaves, min_items, seed):
    """CART on the one-hot tests (a column per (test, value) read), as a saccade tree of
    equals tests: sklearn's left child (the column is 0) is the tree's child 0."""
    encoder = OneHotEncoder(handle_unknown="ignore")
    features = encoder.fit_transform(rows)
    cart = DecisionTreeClassifier(max_leaf_nodes=max(max_leaves, 2), min_samples_leaf=min_items,
                                  random_state=seed)
    cart.fit(features, labels, sample_weight=weights)
    pairs = [(column, int(value)) for column, values in enumerate(encoder.categories_)
             for value in values]
    grown, leaf_of = cart.tree_, cart.apply(features)
    tree, q_table = SaccadeTree(), QTable(q.shape[1])
    stack = [(0, tree.root)]
    while stack:
        node, node_id = stack.pop()
        left, right = grown.children_left[node], grown.children_right[node]
        if left == -1:  # a leaf
            q_table.row(node_id)[:] = q[leaf_of == node].mean(axis=0)
            continue
        column, value = pairs[grown.feature[node]]
        counts = {0: int(grown.n_node_samples[left]), 1: int(grown.n_node_samples[right])}
        other, equal = tree.split(node_id, EqualsTest(tests[column], value), counts)
        stack += [(left, other), (right, equal)]
    return tree, q_table


class TeacherPolicy:
    """The teacher's own greedy policy, which reads the whole grid at every decision through
    ``agent``'s perception: what the values alone achieve, measured beside the acting tree
    (it says how much of a gap lies in the values and how much in the extraction).

    On a worker pool it perceives through the worker's copy of the agent
    (:func:`learner.parallel.greedy_rollouts`); it pickles without it."""

    perceives_through_agent = True

    def __init__(self, agent, teacher: EnsembleTeacher):
        self.agent, self.teacher = agent, teacher
        self.history = History(agent.history_length())

    def __getstate__(self) -> dict:
        return {**self.__dict__, "agent": None}


    def begin_episode(self) -> None:
        self.history.reset()

    def act(self, observation) -> int:
        percept = self.agent.percept(observation, self.history)
        row = np.asarray([self.agent.grid_row(percept)])
        action = int(self.teacher.q_values(row)[0].argmax())
        self.history.push(action, NULL, percept)
        return action
