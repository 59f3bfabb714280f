"""Clients outside the project: Stable-Baselines3 trains on every registered environment.

Skipped unless stable-baselines3 is installed (``pip install stable-baselines3``).
With PyPI's default torch wheel, building an optimiser imports triton, which carries
its own LLVM; Mesa's llvmpipe (the e-puck's EGL rendering) had already put its
LLVM into the global symbol scope, and the import crashed the process (rc 139,
docs/reliability.md). Each run is a fresh interpreter, so that a crash fails the
test instead of killing pytest.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap

import pytest

from sim.registration import ENVIRONMENTS, EPUCK_ID

SB3_RUN = textwrap.dedent(
    """
    import sys
    import gymnasium as gym
    import sim  # registers the ids
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(sys.argv[1])
    check_env(env.unwrapped, warn=True)  # resets and steps: the e-puck renders first
    policy = "MultiInputPolicy" if isinstance(env.observation_space, gym.spaces.Dict) else "CnnPolicy"
    model = PPO(policy, env, n_steps=64, batch_size=32, n_epochs=1, seed=0, device="cpu")
    model.learn(total_timesteps=128)
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
    print("trained", model.num_timesteps)
    """
)

TRITON_AFTER_RENDER = textwrap.dedent(
    """
    import gymnasium as gym
    import sim
    env = gym.make(sys.argv[1])
    env.reset(seed=0)
    env.step(0)  # the EGL context exists and Mesa's LLVM is loaded
    import triton
    import torch
    torch.optim.Adam(torch.nn.Linear(2, 2).parameters())
    env.step(0)
    print("imported")
    """
)


def _run(code: str, env_id: str, tmp_path, timeout: int) -> subprocess.CompletedProcess:
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    return subprocess.run(
        [sys.executable, "-c", "import sys\n" + code, env_id],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        cwd=tmp_path,
    )


@pytest.mark.skipif(importlib.util.find_spec("triton") is None, reason="triton is not installed")
def test_triton_imports_after_the_epuck_has_rendered(tmp_path):
    result = _run(TRITON_AFTER_RENDER, EPUCK_ID, tmp_path, timeout=300)
    assert result.returncode == 0, f"rc {result.returncode}\n{result.stderr[-3000:]}"
    assert result.stdout.split()[-1] == "imported"


@pytest.mark.slow
@pytest.mark.parametrize("env_id", [row.env_id for row in ENVIRONMENTS])
def test_stable_baselines3_ppo_trains_on(env_id, tmp_path):
    pytest.importorskip("stable_baselines3")
    result = _run(SB3_RUN, env_id, tmp_path, timeout=900)
    assert result.returncode == 0, f"rc {result.returncode}\n{result.stderr[-3000:]}"
    assert result.stdout.split()[-2:] == ["trained", "128"]
