"""The split of a learn() between the env, the tree fits and the rest of the learner
(benchmarks.learning.EnvClock, FitClock)."""

import gymnasium
import numpy as np
import pytest

import benchmarks.learning
from benchmarks.learning import EnvClock, FitClock, learner_share
from learner.events import POLICY, TREE_UPDATE


class FakeClock:
    """``time.perf_counter`` of a world where only ``advance`` moves time: exact seconds."""

    def __init__(self):
        self.now = 0.0

    def perf_counter(self) -> float:
        return self.now

    def advance(self, seconds: float) -> None:
        self.now += seconds


class SlowEnv(gymnasium.Env):
    """An env whose step and reset take 20 ms each (of the fake clock)."""

    observation_space = gymnasium.spaces.Box(0, 1, (1,))
    action_space = gymnasium.spaces.Discrete(2)

    def __init__(self, clock: FakeClock):
        self.clock = clock

    def reset(self, *, seed=None, options=None):
        self.clock.advance(0.02)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.clock.advance(0.02)
        return np.zeros(1, np.float32), 0.0, False, False, {}


def test_the_clock_counts_the_env_and_not_its_caller(monkeypatch):
    fake = FakeClock()
    monkeypatch.setattr(benchmarks.learning, "time", fake)
    clock = EnvClock(SlowEnv(fake))
    clock.reset(seed=0)
    for _ in range(3):
        clock.step(0)
        fake.advance(0.02)  # the caller's own time
    assert clock.seconds == pytest.approx(0.08)  # the env's four calls, not the caller's 0.06
    assert clock.action_space.n == 2  # the wrapped env's spaces pass through
    share = learner_share(fake.now, clock)
    assert share.startswith(f"env step and reset {clock.seconds:.2f} s") and "% of the env's time" in share
    assert "75% of the env's time" in share  # the learner's 0.06 s against the env's 0.08 s


class Phase:
    def __init__(self, kind):
        self.phase_kind = kind


def test_the_fit_clock_counts_from_a_tree_update_phase_last_episode_to_its_end(monkeypatch):
    fake = FakeClock()
    monkeypatch.setattr(benchmarks.learning, "time", fake)
    fits = FitClock()
    for kind, fit in ((TREE_UPDATE, 0.5), (POLICY, 0.25), (TREE_UPDATE, 1.0)):
        for _ in range(2):
            fake.advance(0.1)  # an episode
            fits.on_episode_end(None)
        fake.advance(fit)  # a fit after a tree-update phase; a policy phase's Q bookkeeping
        fits.on_phase_end(Phase(kind))
    assert fits.seconds == pytest.approx(1.5)  # the two fits, not the policy phase's 0.25 s
