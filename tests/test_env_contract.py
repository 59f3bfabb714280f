"""The contract every registered environment keeps, run over the registration table.

For each id of :data:`sim.registration.ENVIRONMENTS` (as dm_control's suite tests
every task): Gymnasium's ``check_env`` and its passive checker pass without a
warning, the same seed gives the same trajectory, returned arrays are fresh, and
every observation lies in the observation space. Env-specific behaviour is tested in
tests/test_gridworld_env.py, tests/test_recognition_env.py and tests/test_epuck_env.py.
"""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim  # noqa: F401  (registers the environments)
from sim.registration import ENVIRONMENTS, GRIDWORLD_ID, RECOGNITION_ID, register_envs

N_STEPS = 4
"""Steps of each checked rollout: the e-puck renders at every step."""


def synthetic_images(n_images: int, n_views: int) -> np.ndarray:
    """Distinct random 8 x 8 RGB images, ``(n_images, n_views, 8, 8, 3)``."""
    rng = np.random.default_rng(0)
    return rng.integers(0, 256, (n_images, n_views, 8, 8, 3), dtype=np.uint8)


SMALL_KWARGS = {
    GRIDWORLD_ID: {"images": synthetic_images(20, n_views=3)},
    RECOGNITION_ID: {"images": synthetic_images(5, n_views=3)},
}
"""Keyword arguments that keep an env CI-sized: small images instead of the rendered
objects (several views, so that observations draw on ``np_random``). An id without
an entry is checked as registered."""


@pytest.fixture(params=[registration.env_id for registration in ENVIRONMENTS])
def make(request):
    """A factory of the env ``request.param``, through ``gymnasium.make``; closes what it made."""
    made = []

    def factory(**kwargs):
        env = gymnasium.make(request.param, **SMALL_KWARGS.get(request.param, {}), **kwargs)
        made.append(env)
        return env

    yield factory
    for env in made:
        env.close()


def leaves(value) -> list:
    """The values inside nested dicts, lists and tuples, in a fixed order."""
    if isinstance(value, dict):
        return [leaf for key in sorted(value) for leaf in leaves(value[key])]
    if isinstance(value, list | tuple):
        return [leaf for item in value for leaf in leaves(item)]
    return [value]


def assert_same(first, second) -> None:
    """``first`` and ``second`` hold the same structure, values and array dtypes."""
    assert type(first) is type(second)
    if isinstance(first, dict):
        assert sorted(first) == sorted(second)
        for key in first:
            assert_same(first[key], second[key])
    elif isinstance(first, list | tuple):
        assert len(first) == len(second)
        for item_a, item_b in zip(first, second, strict=True):
            assert_same(item_a, item_b)
    elif isinstance(first, np.ndarray):
        assert first.dtype == second.dtype
        np.testing.assert_array_equal(first, second)
    else:
        assert first == second


def rollout(env: gymnasium.Env, seed: int, scribble: bool = False) -> tuple[list, list]:
    """``reset(seed)``, then ``N_STEPS`` steps with actions seeded by ``seed``, resetting at
    episode ends.

    Returns what the env returned, every ``(observation, info)`` and ``(observation,
    reward, terminated, truncated, info)``, and copies of it taken as it was returned.
    With ``scribble`` every returned array is overwritten once copied: an env that kept
    a reference to one would then return something else later.
    """
    returned, copies = [], []

    def record(result: tuple) -> tuple:
        returned.append(result)
        copies.append(_copied(result))
        for leaf in leaves(result) if scribble else ():
            if isinstance(leaf, np.ndarray):
                leaf[...] = 0
        return result

    env.action_space.seed(seed)
    record(env.reset(seed=seed))
    for _ in range(N_STEPS):
        _, _, terminated, truncated, _ = record(env.step(env.action_space.sample()))
        if terminated or truncated:
            record(env.reset())
    return returned, copies


def _copied(value):
    if isinstance(value, dict):
        return {key: _copied(item) for key, item in value.items()}
    if isinstance(value, list | tuple):
        return type(value)(_copied(item) for item in value)
    return value.copy() if isinstance(value, np.ndarray) else value


def test_check_env_and_the_passive_checker_pass_without_warnings(make):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        env = make()
        assert "PassiveEnvChecker" in str(env)  # gymnasium.make's checker of reset and step
        rollout(env, seed=0)
        check_env(env.unwrapped)  # with the spec: also builds the env in each render mode


def test_registration_sets_the_step_limit_and_arguments_of_the_table(make):
    env = make()
    (registration,) = [r for r in ENVIRONMENTS if r.env_id == env.spec.id]
    assert env.spec.max_episode_steps == registration.max_episode_steps
    for name, value in registration.kwargs.items():  # envs keep their arguments by name
        assert getattr(env.unwrapped, name) == value, name
    spec = gymnasium.spec(registration.env_id)
    register_envs()  # registering again changes nothing
    assert gymnasium.spec(registration.env_id) is spec


def test_same_seed_gives_the_same_trajectory(make):
    _, first = rollout(make(), seed=3)
    assert_same(first, rollout(make(), seed=3)[1])
    env = make()  # also when the same env is reset with the seed again
    _, other = rollout(env, seed=5)
    assert_same(first, rollout(env, seed=3)[1])
    with pytest.raises(AssertionError):  # and the seed matters
        assert_same(first, other)


def test_returned_arrays_are_fresh(make):
    returned, copies = rollout(make(), seed=7)
    assert_same(returned, copies)  # later steps left the earlier arrays alone
    arrays = [leaf for item in returned for leaf in leaves(item) if isinstance(leaf, np.ndarray)]
    for index, array in enumerate(arrays):  # no array shares memory with another
        assert not any(np.shares_memory(array, other) for other in arrays[index + 1 :])
    # Writing into returned arrays changes nothing the env returns later, also when the
    # same seed brings the same images back.
    env = make()
    assert_same(copies, rollout(env, seed=7, scribble=True)[1])
    assert_same(copies, rollout(env, seed=7)[1])


def test_observations_lie_in_the_observation_space(make):
    env = make()
    for item in rollout(env, seed=11)[1]:
        assert env.observation_space.contains(item[0])
