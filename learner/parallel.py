"""Table I's phases on worker processes (docs/algorithm.md, 'Parallel phases').

With ``AgentConfig.workers = N > 1`` the agent learns on a :class:`learner.pool.WorkerPool`
of N processes, each holding its own env and, from the start of each phase, a copy of
the model (``agent.to_dict()``). What runs where:

- **Tree-update phases** (tree and Q fixed, lines 3-9): the ``max_episodes`` episodes are
  independent. Episode ``k`` of phase ``p`` is seeded from
  ``SeedSequence([iteration seed, p, k])`` (its env reset and its exploration), starts
  from the tree's visit counts as they were when the phase began, and returns its memory
  items, its visit counts and its figures. They are merged in episode order, so the
  phase's result is the same whichever worker ran which episode, and for any N. The
  episodes a callback wants in full (a recorder's ``log_every``) run in this process, the
  same way, so their images and FOAs reach the callback.
- **Policy phases** (tree fixed, Q changes, lines 15-20): N envs side by side, one per
  worker. A worker steps its env and perceives (its own history, its copy of the tree)
  and returns the leaf reached; this process owns Q and the random generator. In each
  tick it chooses the action of every env that waits for one, in worker order, with
  ``agent.rng_``; then it takes the N replies in worker order and applies each one's
  eq. 2 update in that order. An env whose episode ends starts the phase's next episode
  (numbered in the order episodes start), and that reset's reply is taken in the next
  tick. The order depends on nothing but the replies' contents, so a seed and N give one
  model.
- **Fitted trees** (``tree_fitting = "fitted-q"``): Q is fixed in both phases, so policy
  phases run as tree-update phases do, as independent episodes; each episode's record
  carries the decisions it adds to the kept experience, taken in episode order.
- **Greedy rollouts** (validation and final evaluations): independent episodes on the
  workers, in the order of their start seeds. A fitted tree's validation after a policy
  phase runs later, beside the next fit (which leaves the workers idle), on a copy of that
  phase's model (the model does not change until the fit ends): the learning process fits
  in one thread while a second (a ``concurrent.futures`` thread) hands the rollouts to the
  workers.

Visit counts gathered by the workers are added to the tree at the end of each phase.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from learner.episodes import EpisodeRecord, phase_stats
from learner.evaluation import greedy_rollout
from learner.events import POLICY, TREE_UPDATE, CallbackList
from learner.memory import LeafMemory

#: The perception cost counters of :class:`learner.foa.FoaExtractor` a worker reports back.
COUNTERS = (
    "n_extractions", "pixels_processed", "seconds", "cache_hits", "words_read", "empty_words",
    "n_anchors",
)


def episode_seeds(iteration_seed: int, phase: int, episode: int) -> tuple[int, int]:
    """The env reset seed and the exploration seed of episode ``episode`` of phase ``phase``."""
    state = np.random.SeedSequence([iteration_seed, phase, episode]).generate_state(2)
    return int(state[0] >> 1), int(state[1])


@dataclass
class EpisodeOutcome:
    """An episode run apart: its record and what it adds to the memories and counts."""

    record: EpisodeRecord
    memories: dict
    tree_visits: dict  # node id -> {edge value: traversals}
    state_visits: Counter
    counters: dict = field(default_factory=dict)


def run_phase(agent, pool, env, kind: str, callback: CallbackList, epsilon: float):
    """One phase of ``kind`` on ``pool``: ``(memories, PhaseStats)`` as ``agent._run_phase``."""
    pool.load(agent)
    if kind == TREE_UPDATE or agent.batch:  # Q fixed: independent episodes
        return _independent_phase(agent, pool, env, kind, callback, epsilon)
    return _side_by_side_phase(agent, pool, callback, epsilon)


# -- tree-update phases: independent episodes --------------------------------------------
def run_apart(agent, env, kind, epsilon, seeds, episode, callback) -> EpisodeOutcome:
    """Episode ``episode`` seeded ``seeds``, from the tree's visit counts as they are now,
    which it leaves as they were; its counts are returned instead."""
    tree = agent.tree_
    before = tree.counted = {}  # the counts of the nodes the episode counts in, as they were
    state_visits, agent.visits_ = agent.visits_, Counter()
    memories: dict[int, LeafMemory] = {}
    try:
        observation, info = env.reset(seed=seeds[0])
        record = agent.run_episode(
            env, observation, info, kind, epsilon, np.random.default_rng(seeds[1]), memories,
            callback, episode,
        )
        gathered = _visit_changes(tree, before)
    finally:
        tree.counted = None
        for node_id, visits in before.items():
            tree.nodes[node_id].visits = visits
        state_visits, agent.visits_ = agent.visits_, state_visits
    return EpisodeOutcome(record, memories, gathered, state_visits)


def _episode_task(worker, kind, epsilon, seeds, episode) -> EpisodeOutcome:
    agent = worker.agent
    counters = _counters(agent.extractor_)
    outcome = run_apart(agent, worker.env, kind, epsilon, seeds, episode, CallbackList())
    outcome.counters = _difference(_counters(agent.extractor_), counters)
    return outcome


def _independent_phase(agent, pool, env, kind, callback, epsilon):
    n_episodes = agent.config.max_episodes
    first = agent.episode_index_
    agent.episode_index_ += n_episodes
    seeds = [episode_seeds(agent.iteration_seed_, agent.phase_index_, k) for k in range(n_episodes)]
    here = [callback.wants_full_episode(first + k) for k in range(n_episodes)]
    remote = pool.imap(
        (_episode_task, (kind, epsilon, seeds[k], first + k))
        for k in range(n_episodes)
        if not here[k]
    )
    memories: dict[int, LeafMemory] = {}
    tree_visits: list[dict] = []
    records = []
    for k in range(n_episodes):
        if here[k]:  # the clock moves as the episode runs
            outcome = run_apart(agent, env, kind, epsilon, seeds[k], first + k, callback)
        else:
            outcome = next(remote)
            agent.clock_ns_ += outcome.record.duration_ns
            _add_counters(agent.extractor_, outcome.counters)
        for leaf, memory in outcome.memories.items():
            if leaf not in memories:
                memories[leaf] = LeafMemory(memory.candidates)
            memories[leaf].extend(memory)
        tree_visits.append(outcome.tree_visits)
        agent.visits_.update(outcome.state_visits)
        agent.end_episode(outcome.record, callback)
        records.append(outcome.record)
    for changes in tree_visits:
        _add_visits(agent.tree_, changes)
    return memories, phase_stats(records, n_episodes)


# -- policy phases: N envs side by side ---------------------------------------------------
@dataclass
class _Slot:
    """One worker's env in a policy phase: the episode it runs and where that episode is."""

    episode: int = -1
    full: bool = False
    state: int | None = None  # the leaf to act in; None while its reset's reply is awaited
    action: int = 0
    step: int = 0
    episode_return: float = 0.0
    episode_time: float = 0.0
    started_ns: int = 0
    abs_deltas: list = field(default_factory=list)
    visited: set = field(default_factory=set)
    view: tuple | None = None  # (image, traversal) of the decision, for a full episode


def _start_task(worker, reset_seed, full):
    """Reset this worker's env and perceive: ``(leaf, info, view)``."""
    agent = worker.agent
    observation, info = worker.env.reset(seed=reset_seed)
    percept, traversal = agent.first_percept(observation, agent.history)
    worker.percept = percept
    return traversal.leaf, _info_back(info, full), _view(percept, traversal, full)


def _step_task(worker, state, action, full):
    """Take ``action`` in ``state`` and perceive: ``(reward, terminated, truncated, info,
    next leaf or None, view)``."""
    agent = worker.agent
    reward, terminated, truncated, info, percept, traversal = agent.advance(
        worker.env, agent.history, worker.percept, state, action
    )
    worker.percept = percept
    leaf = None if terminated else traversal.leaf
    return reward, terminated, truncated, _info_back(info, full), leaf, _view(percept, traversal, full)


def _phase_end_task(worker) -> tuple[dict, dict]:
    """The visit counts this worker's tree gathered since the model was loaded, and its
    perception counters (then zeroed)."""
    agent = worker.agent
    counters = _counters(agent.extractor_)
    agent.extractor_.reset_counters()
    return _visit_changes(agent.tree_, worker.loaded_visits), counters


def _side_by_side_phase(agent, pool, callback, epsilon):
    config = agent.config
    n_episodes = config.max_episodes
    first = agent.episode_index_
    agent.episode_index_ += n_episodes
    pool.broadcast(_zero_counters)
    slots = [_Slot() for _ in range(len(pool))]
    records = []
    started = 0

    def start(index: int) -> None:
        nonlocal started
        slot = slots[index] = _Slot(episode=first + started, full=callback.wants_full_episode(first + started))
        seeds = episode_seeds(agent.iteration_seed_, agent.phase_index_, started)
        started += 1
        pool.send(index, _start_task, seeds[0], slot.full)

    for index in range(min(len(pool), n_episodes)):
        start(index)
    active = [index for index in range(len(pool)) if slots[index].episode >= 0]
    while active:
        for index in active:  # choose, in worker order, with Q as the last tick left it
            slot = slots[index]
            if slot.state is not None:
                slot.action = agent.q_table_.select(
                    slot.state, agent.rng_, config.selection, epsilon, config.temperature
                )
                pool.send(index, _step_task, slot.state, slot.action, slot.full)
        for index in list(active):  # then learn from the replies, in worker order
            slot = slots[index]
            if slot.state is None:
                slot.state, info, slot.view = pool.receive(index)
                slot.episode_time, slot.started_ns = float(info.get("time", 0.0)), agent.clock_ns_
                continue
            reward, terminated, truncated, info, leaf, view = pool.receive(index)
            state, action = slot.state, slot.action
            agent.visits_[state] += 1
            slot.visited.add(state)
            delta = agent.q_update(state, action, reward, state if terminated else leaf, terminated)
            slot.abs_deltas.append(abs(delta))
            slot.episode_return += reward
            slot.episode_time = agent.advance_clock(info, slot.episode_time)
            if slot.full:
                image, traversal = slot.view
                callback.on_step(
                    agent.step_event(POLICY, slot.episode, slot.step, image, traversal, state,
                                      action, reward, delta, terminated, truncated, info)
                )
            slot.step += 1
            slot.state, slot.view = leaf, view
            if terminated or truncated:
                record = EpisodeRecord(
                    slot.episode, POLICY, slot.step, slot.episode_return,
                    bool(terminated and reward > 0), slot.abs_deltas, slot.visited,
                    agent.clock_ns_ - slot.started_ns,
                )
                agent.end_episode(record, callback)
                records.append(record)
                if started < n_episodes:
                    start(index)
                else:
                    active.remove(index)
    for changes, counters in pool.broadcast(_phase_end_task):
        _add_visits(agent.tree_, changes)
        _add_counters(agent.extractor_, counters)
    records.sort(key=lambda record: record.episode)
    return {}, phase_stats(records, n_episodes)


# -- greedy rollouts -----------------------------------------------------------------------
def _rollout_task(worker, policy, seed, max_steps):
    return greedy_rollout(worker.agent if policy is None else policy, worker.env, seed=seed,
                          max_steps=max_steps)


def _hold_task(worker, policy) -> None:
    policy.agent = worker.agent
    worker.held = policy


def _held_rollout_task(worker, seed, max_steps):
    return greedy_rollout(worker.held, worker.env, seed=seed, max_steps=max_steps)


def greedy_rollouts(policy, env, seeds, max_steps: int, pool=None) -> list:
    """:func:`learner.evaluation.greedy_rollout` of ``policy`` from each seed, in order.

    With a pool they run on its workers: a fitted agent is sent to them first; another
    policy that perceives through an agent (``policy.agent``, ``perceives_through_agent``: a
    :class:`learner.teacher.TeacherPolicy`) is sent once, beside that agent; any other
    policy must be picklable and must draw the same actions for a start whichever
    episodes it ran before (``policy.at_episode(i)`` gives it as it is at start ``i``)."""
    seeds = [int(seed) for seed in seeds]
    if pool is None:
        return [greedy_rollout(policy, env, seed=seed, max_steps=max_steps) for seed in seeds]
    if hasattr(policy, "to_dict") and hasattr(policy, "tree_"):
        pool.load(policy)
        tasks = [(_rollout_task, (None, seed, max_steps)) for seed in seeds]
    elif getattr(policy, "perceives_through_agent", False):  # the agent, then the policy, sent once
        pool.load(policy.agent)
        pool.broadcast(_hold_task, policy)
        tasks = [(_held_rollout_task, (seed, max_steps)) for seed in seeds]
    else:
        tasks = [(_rollout_task, (policy.at_episode(i), seed, max_steps)) for i, seed in enumerate(seeds)]
    return list(pool.imap(tasks))


# -- helpers -------------------------------------------------------------------------------
def _info_back(info: dict, full: bool) -> dict:
    """What the parent needs of a step's info: all of it for a full episode, else its clock."""
    return dict(info) if full else ({"time": info["time"]} if "time" in info else {})


def _view(percept, traversal, full: bool):
    return (percept.image, traversal) if full and percept is not None else None


def _visit_changes(tree, before: dict) -> dict:
    """The visit counts gained since ``before`` (node id -> counts then) by its nodes."""
    changes = {}
    for node_id, old in before.items():
        node = tree.nodes[node_id]
        moved = {key: count - old.get(key, 0) for key, count in node.visits.items() if count != old.get(key, 0)}
        if moved:
            changes[node_id] = moved
    return changes


def _add_visits(tree, changes: dict) -> None:
    for node_id, moved in changes.items():
        visits = tree.nodes[node_id].visits
        for key, count in moved.items():
            visits[key] = visits.get(key, 0) + count


def _counters(extractor) -> dict:
    return {name: getattr(extractor, name) for name in COUNTERS}


def _difference(after: dict, before: dict) -> dict:
    return {name: after[name] - before[name] for name in COUNTERS}


def _add_counters(extractor, counters: dict) -> None:
    for name, value in counters.items():
        setattr(extractor, name, getattr(extractor, name) + value)


def _zero_counters(worker) -> None:
    worker.agent.extractor_.reset_counters()
