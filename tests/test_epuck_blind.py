"""The e-puck learner decides from what the robot senses, never from the simulator's truth."""

import gymnasium
import numpy as np
import pytest
from gymnasium.wrappers import TimeLimit

from learner import SaccadeTreeAgent
from sim.epuck import EpuckServoEnv

SETTINGS = dict(
    extractor="colour", radius=20, n_codewords=4, history_depth=1, max_episodes=4,
    max_iterations=2, codebook_images=8, mem_threshold=2, aliasing_threshold=0.0, seed=3, prune=False,
)


class ScrambledTruth(gymnasium.Wrapper):
    """Replaces every entry of ``info`` the robot could not sense (pose, contacts, event)
    with noise; keeps the clock, which only stamps the log."""

    def __init__(self, env, seed):
        super().__init__(env)
        self.noise = np.random.default_rng(seed)

    def _scramble(self, info):
        return {
            "time": info["time"],
            "pose": self.noise.uniform(-1, 1, 3),
            "contacts": [("noise", str(self.noise.integers(99)))],
            "event": str(self.noise.integers(99)),
        }

    def reset(self, **kwargs):
        observation, info = self.env.reset(**kwargs)
        return observation, self._scramble(info)

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated, truncated, self._scramble(info)


#: Every kind of memory the learner may read: past actions and states, past percepts' FOAs.
MEMORIES = {"history": {}, "past percepts": {"n_past_candidates": 8, "past_lags": 2}}


def learned_model(scramble_seed=None, memory=()):
    env = TimeLimit(EpuckServoEnv(forward_distance=0.08), max_episode_steps=10)
    if scramble_seed is not None:
        env = ScrambledTruth(env, scramble_seed)
    agent = SaccadeTreeAgent(**SETTINGS, **dict(memory)).learn(env)
    model = agent.to_dict()
    decisions = []
    for seed in range(3):
        observation, _ = env.reset(seed=500 + seed)
        agent.begin_episode()
        for _ in range(4):
            decisions.append(agent.act(observation))
            observation, *_ = env.step(decisions[-1])
    env.close()
    return model, decisions


@pytest.mark.parametrize("memory", list(MEMORIES))
def test_decisions_do_not_depend_on_the_true_pose(memory):
    settings = MEMORIES[memory]
    honest, honest_decisions = learned_model(memory=settings)
    assert len(honest["tree"]["nodes"]) > 1  # it did learn a tree
    if settings:  # the memory under test was offered to every leaf
        assert any(
            c["kind"] == "past-saccade" for n in honest["tree"]["nodes"] for c in n["candidates"]
        )
    for seed in (1, 2):
        scrambled, scrambled_decisions = learned_model(seed, settings)
        assert scrambled["tree"] == honest["tree"]
        assert scrambled["q_table"] == honest["q_table"]
        assert scrambled_decisions == honest_decisions
