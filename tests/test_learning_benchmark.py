"""The split of a learn() between the env and the learner (benchmarks.learning.EnvClock)."""

import time

import gymnasium
import numpy as np

from benchmarks.learning import EnvClock, learner_share


class SlowEnv(gymnasium.Env):
    """An env whose step and reset take 20 ms each."""

    observation_space = gymnasium.spaces.Box(0, 1, (1,))
    action_space = gymnasium.spaces.Discrete(2)

    def reset(self, *, seed=None, options=None):
        time.sleep(0.02)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        time.sleep(0.02)
        return np.zeros(1, np.float32), 0.0, False, False, {}


def test_the_clock_counts_the_env_and_not_its_caller():
    clock = EnvClock(SlowEnv())
    started = time.perf_counter()
    clock.reset(seed=0)
    for _ in range(3):
        clock.step(0)
        time.sleep(0.01)  # the caller's own time
    wall = time.perf_counter() - started
    assert 0.08 <= clock.seconds < wall - 0.025
    assert clock.action_space.n == 2  # the wrapped env's spaces pass through
    share = learner_share(wall, clock)
    assert share.startswith(f"env step and reset {clock.seconds:.2f} s") and "% of the env's time" in share
