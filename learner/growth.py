"""How the agent grows its tree after each tree-update phase: one strategy a class.

``AgentConfig.tree_fitting`` names the strategy; the agent (learner/agent.py) keeps
perception, the episode loop and persistence, and hands each tree-update phase's result
to its strategy's :meth:`TreeGrowth.update`, as scikit-learn keeps its splitter and tree
builder outside the estimator:

- :class:`IncrementalRefinement` (``incremental``, the paper's Table I): aliased leaves
  split one test at a time on a phase's TD errors (Table II, III, eq. 6), Q learned
  online in the policy phases;
- :class:`FittedQIteration` (``fitted-q``, learner/fitted.py): the whole tree regrown by
  fitted Q iteration on the kept experience, one regression tree for the values and the
  partition;
- :class:`TeacherStudent` (``teacher-student``, learner/teacher.py): the values learned
  by an extra-trees ensemble over the kept experience, the acting tree extracted from it.

The last two are batch strategies (``batch``): the agent then reads a grid of tests into
the kept experience at every decision, Q stays fixed in both phases, and the policy
phases only gather (docs/algorithm.md, 'Fitted trees').
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from learner.events import POLICY, TREE_UPDATE
from learner.fitted import fit, tree_values
from learner.memory import LeafMemory, is_aliased, largest_mean_delta
from learner.refinement import best_split
from learner.teacher import EnsembleTeacher, extract
from learner.tree import EqualsTest


@dataclass(frozen=True)
class GrowthStep:
    """What one :meth:`TreeGrowth.update` did, for the phase's record and what runs next."""

    n_aliased: int
    n_splits: int
    memory_items: int
    changed: bool
    """The tree changed (its new form is sent to the callbacks)."""
    finished: bool = False
    """Learning ends here, before another policy phase."""
    policy_epsilon: float | None = None
    """The next policy phase's exploration rate, if not the config's."""


class TreeGrowth:
    """The interface: what a leaf may test, what a learning episode keeps (its
    :meth:`episode_log`) and how a tree-update phase changes the tree (:meth:`update`)."""

    name = ""
    batch = False
    """Whether the tree is refitted from the kept experience (learner/fitted.py): the grid is
    read at every decision and Q stays fixed in both phases."""

    def draw_candidates(self, agent, leaf: int) -> tuple:
        """The candidate tests of a new leaf (Table I's refinement reads them)."""
        return ()

    def episode_log(self, agent, kind: str, memories: dict[int, LeafMemory]) -> EpisodeLog:
        """What one learning episode of phase ``kind`` keeps, step by step (memory items go
        to ``memories``)."""
        raise NotImplementedError

    def update(self, agent, memories: dict[int, LeafMemory]) -> GrowthStep:
        """Change ``agent.tree_`` (and ``agent.q_table_``) after a tree-update phase whose
        memory items are ``memories`` (empty for a batch strategy)."""
        raise NotImplementedError


class EpisodeLog:
    """A learning episode as a strategy keeps it: :meth:`decided` before each env step (the
    history still that of the decision), :meth:`stepped` after it (returns the step's TD
    error ``Delta_t``, eq. 3), :meth:`ended` once (what the episode's record carries)."""

    def __init__(self, agent):
        self.agent = agent

    def decided(self, percept, state: int) -> None:
        pass

    def stepped(self, state: int, action: int, reward: float, next_state: int,
                terminated: bool) -> float:
        return self.agent.q_table_.td_error(state, action, reward, next_state, terminated,
                                            self.agent.config.discount)

    def ended(self, next_percept, terminated: bool):
        return None


class MemoryLog(EpisodeLog):
    """Table I's episode: Q-learning (eq. 2) in a policy phase; in a tree-update phase, Q
    fixed, a memory item a step (eq. 5, 8: the leaf's candidates read, the TD error), each
    given the discounted return that followed it once the episode ends."""

    def __init__(self, agent, kind: str, memories: dict[int, LeafMemory]):
        super().__init__(agent)
        self.learning, self.gathering = kind == POLICY, kind == TREE_UPDATE
        self.memories = memories
        self.items = []  # (memory, index, reward) of this episode's memory items, in order

    def decided(self, percept, state: int) -> None:
        if self.gathering:
            self.candidates = self.agent.tree_.nodes[state].candidates
            self.values = [test.read(percept) for test in self.candidates]

    def stepped(self, state, action, reward, next_state, terminated) -> float:
        if self.learning:
            return self.agent.q_update(state, action, reward, next_state, terminated)
        delta = super().stepped(state, action, reward, next_state, terminated)
        if self.gathering:
            memory = self.memories.get(state)
            if memory is None:
                memory = self.memories[state] = LeafMemory(self.candidates)
            self.items.append((memory, memory.add(self.values, action, delta, reward,
                                                  next_state, terminated), reward))
        return delta

    def ended(self, next_percept, terminated: bool):
        discounted = 0.0  # the returns that followed each item, from the episode's end back
        for memory, index, reward in reversed(self.items):
            discounted = reward + self.agent.config.discount * discounted
            memory.set_return(index, discounted)
        return None


class ExperienceLog(EpisodeLog):
    """A batch strategy's episode, Q fixed: what the grid's tests read at each decision (and
    at the percept the last one led to, unless it ended the episode), the actions and the
    rewards: ``(rows, actions, rewards, terminated)`` for the kept experience."""

    def __init__(self, agent):
        super().__init__(agent)
        self.rows, self.actions, self.rewards = [], [], []

    def decided(self, percept, state: int) -> None:
        self.rows.append(self.agent.grid_row(percept))

    def stepped(self, state, action, reward, next_state, terminated) -> float:
        self.actions.append(action)
        self.rewards.append(reward)
        return super().stepped(state, action, reward, next_state, terminated)

    def ended(self, next_percept, terminated: bool):
        if not terminated:
            self.rows.append(self.agent.grid_row(next_percept))
        return self.rows, self.actions, self.rewards, bool(terminated)


class IncrementalRefinement(TreeGrowth):
    """Table I's refinement (lines 10-14): every leaf with more than ``mem_threshold`` items
    that Table II finds aliased is split on the candidate of eq. 6; a phase that finds none
    ends learning once Q has settled (docs/algorithm.md, 'Learning')."""

    name = "incremental"

    def draw_candidates(self, agent, leaf: int) -> tuple:
        return agent.candidates_.draw(agent.tree_.path_tests(leaf), agent.rng_)

    def episode_log(self, agent, kind: str, memories: dict[int, LeafMemory]) -> EpisodeLog:
        return MemoryLog(agent, kind, memories)

    def update(self, agent, memories: dict[int, LeafMemory]) -> GrowthStep:
        config = agent.config
        n_actions = agent.q_table_.n_actions
        if config.kept_items:
            memories = self._keep(agent, memories)
        aliased = [
            leaf
            for leaf, memory in sorted(memories.items())
            if len(memory) > config.mem_threshold
            and is_aliased(memory, n_actions, config.aliasing_threshold)
        ]
        held = sum(len(memory) for memory in memories.values())
        n_splits = self._refine(agent, aliased, memories)
        step = {"n_aliased": len(aliased), "n_splits": n_splits, "memory_items": held,
                "changed": bool(n_splits)}
        if aliased:
            return GrowthStep(**step)
        q_error = max((largest_mean_delta(m, n_actions) for m in memories.values()), default=0.0)
        if q_error < config.settle_tolerance or agent.settle_rounds_ >= config.max_settle_phases:
            agent.converged_ = not agent.unresolved_
            return GrowthStep(**step, finished=True)
        agent.settle_rounds_ += 1
        # Q-learning is off-policy: settling explores with settle_epsilon so that rarely
        # chosen actions of every state get their values too (docs/algorithm.md, 'Learning').
        return GrowthStep(**step, policy_epsilon=config.settle_epsilon)

    def _keep(self, agent, memories: dict[int, LeafMemory]) -> dict[int, LeafMemory]:
        """The kept memory (``kept_items``): this phase's items added to each leaf's, the
        newest ``kept_items`` kept, every item's TD error recomputed with today's Q."""
        kept = agent.memories_
        for leaf, memory in memories.items():
            if leaf in kept:
                kept[leaf].extend(memory)
            else:
                kept[leaf] = memory
            kept[leaf].keep_last(agent.config.kept_items)
        worth: dict[int, float] = {}
        tree, q_table = agent.tree_, agent.q_table_

        def value(node: int) -> float:  # max_a Q at a leaf; a since-split state's children
            if node not in worth:
                worth[node] = tree.expected(node, q_table.value)
            return worth[node]

        gamma = agent.config.discount
        for leaf, memory in kept.items():
            memory.recompute_deltas(
                lambda action, reward, next_state, terminated, leaf=leaf: q_table.td_error(
                    leaf, action, reward, next_state, terminated, gamma, value
                )
            )
        return kept

    def _refine(self, agent, aliased: list[int], memories: dict[int, LeafMemory]) -> int:
        """Table III for every aliased leaf; returns the number of leaves split. With a kept
        memory, an aliased leaf no candidate splits keeps its candidates until its memory is
        full (``kept_items``), so evidence for a split can build up over phases; the memory
        of a leaf split or given new candidates is forgotten (its items read other tests)."""
        config, tree = agent.config, agent.tree_
        agent.unresolved_ = set()
        n_splits = 0
        for leaf in aliased:
            split = best_split(
                memories[leaf],
                agent.q_table_.n_actions,
                config.min_gain,
                config.min_child_items,
                config.max_p_value,
                config.split_by_significance,
                config.binary_splits,
                config.split_criterion,
                agent.q_table_.row(leaf),
            )
            if split is None:
                agent.unresolved_.add(leaf)
                if len(memories[leaf]) >= config.kept_items:  # else: more evidence, same tests
                    tree.nodes[leaf].candidates = self.draw_candidates(agent, leaf)
                    agent.memories_.pop(leaf, None)
                continue
            agent.memories_.pop(leaf, None)
            test = tree.nodes[leaf].candidates[split.candidate]
            if split.value is not None:
                test = EqualsTest(test, split.value)
            children = tree.split(leaf, test, split.value_counts)
            agent.q_table_.inherit(leaf, children)
            for child in children:
                tree.nodes[child].candidates = self.draw_candidates(agent, child)
            n_splits += 1
        return n_splits


class FittedQIteration(TreeGrowth):
    """The tree and Q regrown from the kept experience by fitted Q iteration with one
    regression tree (learner/fitted.py), warm-started from the last fit's tree."""

    name = "fitted-q"
    batch = True

    def episode_log(self, agent, kind: str, memories: dict[int, LeafMemory]) -> EpisodeLog:
        return ExperienceLog(agent)

    def update(self, agent, memories: dict[int, LeafMemory]) -> GrowthStep:
        config = agent.config
        agent.tree_, agent.q_table_ = fit(
            agent.experience_, agent.fitted_tests_, agent.q_table_.n_actions, config.discount,
            config.fitted_leaves, config.fitted_min_items, config.fitted_iterations,
            previous=(agent.tree_, agent.q_table_), lam=config.fitted_lambda,
        )
        return self._refitted(agent)

    @staticmethod
    def _refitted(agent) -> GrowthStep:
        agent.visits_ = Counter()  # the new tree's leaves: reached from here on
        return GrowthStep(0, agent.tree_.n_leaves - 1, len(agent.experience_), changed=True)


class TeacherStudent(FittedQIteration):
    """Values from an ensemble (the teacher), one saccade tree extracted to act (the
    student; learner/teacher.py). The teacher's first targets bootstrap on the acting
    tree's values, so a run resumed from a checkpoint fits the same teacher; the newest
    teacher is kept in ``teacher_`` (not saved) for measuring its own greedy policy."""

    name = "teacher-student"

    def __init__(self):
        self.teacher_: EnsembleTeacher | None = None

    def update(self, agent, memories: dict[int, LeafMemory]) -> GrowthStep:
        config, experience, tests = agent.config, agent.experience_, agent.fitted_tests_
        teacher = EnsembleTeacher(
            agent.q_table_.n_actions, config.discount, config.fitted_lambda,
            config.teacher_trees, config.teacher_min_leaf, config.teacher_max_features,
            config.teacher_rounds, n_jobs=config.teacher_jobs,
        )
        warm = tree_values(agent.tree_, agent.q_table_, tests, experience.next_rows)
        q = teacher.fit(experience, warm, seed=int(agent.rng_.integers(2**31 - 1)))
        agent.tree_, agent.q_table_ = extract(
            experience, q, tests, config.fitted_leaves, config.fitted_min_items,
            config.student_weighting, config.student_splits, seed=config.seed,
        )
        self.teacher_ = teacher
        return self._refitted(agent)


#: The strategies by ``AgentConfig.tree_fitting`` name.
GROWTHS = {kind.name: kind for kind in (IncrementalRefinement, FittedQIteration, TeacherStudent)}
