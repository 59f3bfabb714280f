"""Learning on worker processes (learner/pool.py, learner/parallel.py): a seed and a worker
count always give one model, workers=1 is the sequential learner, and greedy rollouts on
the workers equal the sequential ones."""

from __future__ import annotations

import pytest

from experiments.train_gridworld import GridworldTask
from learner import SaccadeTreeAgent
from learner.events import Callback
from learner.parallel import greedy_rollouts
from learner.pool import WorkerError, WorkerPool

SETTINGS = {"seed": 1, "max_episodes": 12, "max_iterations": 3}


def learned(workers: int, pool=None, callbacks=()):
    agent = SaccadeTreeAgent(workers=workers, **SETTINGS)
    agent.learn(GridworldTask().make_env(), pool=pool, callbacks=callbacks)
    return agent


def model(agent) -> dict:
    data = agent.to_dict()
    return {"tree": data["tree"], "q_table": data["q_table"], "progress": data["progress"]}


class Steps(Callback):
    """Counts the decisions reported in full and the episode ends, and when they came."""

    def __init__(self, every: int):
        self.every, self.steps, self.ends = every, 0, []

    def wants_full_episode(self, episode):
        return episode % self.every == 0

    def on_step(self, event):
        self.steps += 1

    def on_episode_end(self, event):
        self.ends.append((event.episode, event.time_ns, event.steps))


@pytest.fixture(scope="module")
def pool():
    with WorkerPool(2, GridworldTask().make_env) as workers:
        yield workers


def test_two_runs_with_the_same_seed_and_two_workers_learn_the_same_tree_and_q(pool):
    first, second = learned(2, pool), learned(2, pool)
    assert model(first) == model(second)
    assert first.tree_.n_leaves > 1  # it learned something: the comparison is not of empty models


def test_the_recorder_s_full_episodes_run_here_and_change_nothing(pool):
    steps = Steps(every=5)
    recorded = learned(2, pool, callbacks=[steps])
    assert model(recorded) == model(learned(2, pool))
    full = [end for end in steps.ends if end[0] % 5 == 0]
    assert steps.steps == sum(end[2] for end in full) > 0
    times = [end[1] for end in steps.ends]
    assert times == sorted(times)  # the simulated clock only moves forward


def test_one_worker_is_the_sequential_learner_and_needs_no_pool():
    assert model(learned(1)) == model(SaccadeTreeAgent(**SETTINGS).learn(GridworldTask().make_env()))


def test_more_workers_than_processes_given_is_refused(pool):
    with pytest.raises(ValueError, match="needs learn"):
        learned(3)
    with pytest.raises(ValueError, match="the pool has 2 workers"):
        learned(3, pool)


def test_greedy_rollouts_on_the_workers_equal_the_sequential_ones(pool):
    agent, env = learned(1), GridworldTask().make_env()
    seeds = range(6)
    here = greedy_rollouts(agent, env, seeds, max_steps=30)
    there = greedy_rollouts(agent, env, seeds, max_steps=30, pool=pool)
    assert [(r.actions, r.episode_return) for r in here] == [(r.actions, r.episode_return) for r in there]


def _fail(worker):
    raise KeyError("no such thing")


def test_a_failing_task_raises_here_with_the_worker_s_traceback(pool):
    with pytest.raises(WorkerError, match="KeyError: 'no such thing'"):
        pool.broadcast(_fail)
    assert pool.broadcast(_count_workers_env) == [True, True]  # the pool still works


def _count_workers_env(worker):
    return worker.env is not None
