"""The e-puck env in the ecosystem's vector envs: Gymnasium's async one on the platform's
start method (fork on Linux) and its sync one, and stable-baselines3's SubprocVecEnv. A
process that has already rendered cannot fork envs that render (Mesa's state does not
survive a fork): they refuse in one line instead of hanging."""

import importlib.util
import subprocess
import sys
import textwrap

import gymnasium
import numpy as np
import pytest

import sim  # noqa: F401  (registers the environments)
from sim.registration import EPUCK_ID

ASYNC = textwrap.dedent(f"""
    import gymnasium, numpy as np, sim
    {{before}}
    envs = gymnasium.make_vec("{EPUCK_ID}", num_envs=2, vectorization_mode="async")
    try:
        observation, _ = envs.reset(seed=0)
        assert observation["image"].shape == (2, 240, 320, 3)
        assert not np.array_equal(observation["image"][0], observation["image"][1])
        for _ in range(3):
            observation, reward, *_ = envs.step(np.array([0, 2]))
        print("stepped", reward.shape)
    finally:
        envs.close()
""")


def run_fresh(before: str = "") -> subprocess.CompletedProcess:
    """The async vector env in a new interpreter (this one has rendered in other tests)."""
    return subprocess.run([sys.executable, "-c", ASYNC.replace("{before}", before)],
                          capture_output=True, text=True, timeout=120)


def test_two_copies_step_in_gymnasiums_async_vector_env_forked_from_a_fresh_process():
    done = run_fresh()
    assert done.returncode == 0, done.stderr[-2000:]
    assert "stepped (2,)" in done.stdout


def test_forked_from_a_process_that_rendered_they_refuse_at_once_naming_spawn():
    done = run_fresh(f'gymnasium.make("{EPUCK_ID}").reset(seed=1)  # this process renders')
    assert done.returncode != 0
    assert "forked from process" in done.stderr and "'spawn'" in done.stderr


def test_two_copies_step_in_gymnasiums_sync_vector_env():
    envs = gymnasium.make_vec(EPUCK_ID, num_envs=2, vectorization_mode="sync")
    try:
        observation, _ = envs.reset(seed=0)
        assert observation["image"].shape == (2, 240, 320, 3)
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
