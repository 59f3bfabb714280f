"""The e-puck env in the ecosystem's vector envs: Gymnasium's async (on the platform's start
method, fork on Linux) and sync ones, and stable-baselines3's SubprocVecEnv."""

import importlib.util

import gymnasium
import numpy as np
import pytest

import sim  # noqa: F401  (registers the environments)
from sim.registration import EPUCK_ID


@pytest.mark.parametrize("mode", ["async", "sync"])
def test_two_copies_step_in_gymnasiums_vector_envs(mode):
    envs = gymnasium.make_vec(EPUCK_ID, num_envs=2, vectorization_mode=mode)
    try:
        observation, _ = envs.reset(seed=0)
        assert observation["image"].shape == (2, 240, 320, 3)
        assert not np.array_equal(observation["image"][0], observation["image"][1])  # two starts
        for _ in range(3):
            observation, reward, terminated, truncated, _ = envs.step(np.array([0, 2]))
        assert reward.shape == (2,) and observation["image"].dtype == np.uint8
    finally:
        envs.close()


@pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                    reason="stable-baselines3 is the sb3 extra")
def test_two_copies_step_in_stable_baselines3s_subprocess_vector_env():
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # "sim:" imports the module that registers the id, in each subprocess (forkserver here)
    envs = SubprocVecEnv([lambda: gymnasium.make(f"sim:{EPUCK_ID}")] * 2)
    try:
        envs.seed(0)
        observation = envs.reset()
        assert observation["image"].shape == (2, 240, 320, 3)
        for _ in range(3):
            observation, reward, done, _ = envs.step(np.array([1, 2]))
        assert reward.shape == (2,)
    finally:
        envs.close()
