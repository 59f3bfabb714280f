"""Visual gridworld (paper III.A): dynamics, BFS, image sharing, sources, errors.

The contract every registered env keeps is in tests/test_env_contract.py.
"""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from sim.gridworld import DOWN, LEFT, RIGHT, UP, VisualGridworldEnv, paper_condition_groups


def synthetic_images(n_images: int, n_views: int = 1, seed: int = 0) -> np.ndarray:
    """Distinct random 8 x 8 RGB images, ``(n_images, n_views, 8, 8, 3)``."""
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (n_images, n_views, 8, 8, 3), dtype=np.uint8)


def paper_env(**kwargs) -> VisualGridworldEnv:
    return VisualGridworldEnv(images=synthetic_images(20), **kwargs)


def distinct_images(env: VisualGridworldEnv, cells: list[int]) -> int:
    return len({env.cell_image(cell).tobytes() for cell in cells})


def test_moves_off_grid_and_into_obstacles_cost_one_and_stay():
    env = paper_env()
    assert env.move(1, UP) == (1, -1.0, False)
    assert env.move(1, LEFT) == (1, -1.0, False)
    assert env.move(4, RIGHT) == (4, -1.0, False)
    assert env.move(13, DOWN) == (13, -1.0, False)
    assert env.move(5, RIGHT) == (5, -1.0, False)  # obstacle 6
    assert env.move(7, DOWN) == (7, -1.0, False)  # obstacle 11
    assert env.move(1, RIGHT) == (2, 0.0, False)
    assert env.move(2, LEFT) == (1, 0.0, False)


def test_step_follows_move_and_goal_ends_the_episode():
    env = paper_env()
    observation, info = env.reset(seed=0, options={"cell": 5})
    assert info == {"cell": 5, "position": (1, 0), "view": 0}
    np.testing.assert_array_equal(observation, env.cell_image(5))
    _, reward, terminated, truncated, info = env.step(RIGHT)
    assert (reward, terminated, truncated, info["cell"]) == (-1.0, False, False, 5)
    env.reset(options={"cell": 12})
    observation, reward, terminated, truncated, info = env.step(DOWN)
    assert (reward, terminated, truncated, info["cell"], info["position"]) == (
        1.0,
        True,
        False,
        16,
        (3, 3),
    )
    np.testing.assert_array_equal(observation, env.cell_image(16))
    with pytest.raises(RuntimeError, match="reset"):
        env.step(UP)


def test_cell_images_are_fresh_copies():
    env = paper_env()
    stored = env.cell_image(5)
    env.cell_image(5)[:] = 0
    np.testing.assert_array_equal(env.cell_image(5), stored)
    assert stored.any()


def test_starts_are_uniform_over_free_non_goal_cells():
    env = paper_env()
    env.reset(seed=0)
    starts = [env.reset()[1]["cell"] for _ in range(1300)]
    counts = np.bincount(starts, minlength=17)
    assert set(starts) == set(env.free_cells())
    assert env.free_cells() == [1, 2, 3, 4, 5, 7, 8, 9, 10, 12, 13, 14, 15]
    assert counts[env.free_cells()].min() > 60  # expected 100 each


def test_reset_at_a_chosen_cell_rejects_obstacles_and_the_goal():
    env = paper_env()
    assert env.reset(options={"cell": 9})[1]["cell"] == 9
    for cell in (6, 16, 0, 17):
        with pytest.raises(ValueError, match=f"got {cell}"):
            env.reset(options={"cell": cell})


def test_breadth_first_optimal_actions_on_the_paper_grid():
    env = paper_env()
    assert env.optimal_actions(12) == {DOWN}
    assert env.optimal_actions(15) == {RIGHT}
    assert env.optimal_actions(5) == {DOWN}
    assert env.optimal_actions(2) == {RIGHT}
    assert env.optimal_actions(7) == {RIGHT}
    assert env.optimal_actions(1) == {RIGHT, DOWN}
    assert env.optimal_actions(9) == {RIGHT, DOWN}
    distances = env.shortest_distances()
    assert distances[16] == 0 and distances[1] == 6 and distances[10] == 3
    assert 6 not in distances and 11 not in distances
    for cell in env.free_cells():  # every optimal action really shortens the path by one
        for action in env.optimal_actions(cell):
            next_cell, _, _ = env.move(cell, action)
            assert distances[next_cell] == distances[cell] - 1


def test_a_larger_grid_walks_its_optimal_actions_to_the_goal():
    env = VisualGridworldEnv(
        10, obstacles=(23, 24, 25, 56, 66, 76), goal=95, images=synthetic_images(100)
    )
    for start in env.free_cells():
        cell, steps, terminated = start, 0, False
        while not terminated:
            cell, reward, terminated = env.move(cell, min(env.optimal_actions(cell)))
            assert reward >= 0
            steps += 1
        assert steps == env.shortest_distances()[start]


@pytest.mark.parametrize(("condition", "expected"), [(1, 13), (2, 11), (3, 7), (4, 2)])
def test_paper_conditions_share_images_only_within_an_optimal_action(condition, expected):
    env = paper_env(condition=condition)
    free = env.free_cells()
    assert distinct_images(env, free) == expected
    assert len({env.cell_to_image_index[cell] for cell in free}) == expected
    by_image: dict[bytes, list[int]] = {}
    for cell in free:
        by_image.setdefault(env.cell_image(cell).tobytes(), []).append(cell)
    for cells in by_image.values():
        assert frozenset.intersection(*(env.optimal_actions(c) for c in cells)), cells
    # obstacles and the goal keep images of their own
    assert distinct_images(env, [*free, 6, 11, 16]) == expected + 3


def test_paper_condition_groups_are_the_documented_cells():
    env = paper_env()
    assert paper_condition_groups(env, 2) == [(13, 14, 15)]
    assert paper_condition_groups(env, 4) == [(1, 2, 3, 7, 13, 14, 15), (4, 5, 8, 9, 10, 12)]


def test_shared_cells_show_one_image_and_the_others_their_own():
    env = paper_env(shared_cells=[2, 5, 12, 15])  # paper Fig. 5
    reference = env.cell_image(2)
    for cell in (5, 12, 15):
        np.testing.assert_array_equal(env.cell_image(cell), reference)
    assert distinct_images(env, list(range(1, 17))) == 13


def test_explicit_cell_images_and_image_seed_assignment():
    images = synthetic_images(20)
    mapping = {cell: cell % 3 for cell in range(1, 17)}
    env = VisualGridworldEnv(images=images, cell_images=mapping)
    assert env.cell_to_image_index == mapping
    np.testing.assert_array_equal(env.cell_image(4), images[1, 0])
    seeded = [
        VisualGridworldEnv(images=images, image_seed=s).cell_to_image_index for s in (0, 0, 1)
    ]
    assert seeded[0] == seeded[1] != seeded[2]
    assert len(set(seeded[0].values())) == 16


def test_set_cell_image_perturbs_one_cell_of_a_shared_group():
    env = paper_env(shared_cells=[2, 5, 12, 15])
    unseen = np.full((8, 8, 3), 7, dtype=np.uint8)
    before = env.cell_image(2)
    env.set_cell_image(15, unseen)  # paper Fig. 6
    np.testing.assert_array_equal(env.cell_image(15), unseen)
    np.testing.assert_array_equal(env.cell_image(2), before)
    assert env.cell_to_image_index[15] is None
    env.reset(options={"cell": 15})
    np.testing.assert_array_equal(env.step(UP)[0], unseen)
    with pytest.raises(ValueError, match=r"\(4, 4, 3\)"):
        env.set_cell_image(15, np.zeros((4, 4, 3), dtype=np.uint8))


def test_each_visit_shows_one_of_the_cell_views():
    images = synthetic_images(20, n_views=4)
    env = VisualGridworldEnv(images=images)
    env.reset(seed=0, options={"cell": 1})
    seen = set()
    for _ in range(40):
        observation, _, _, _, info = env.step(UP)  # bump: stays on cell 1
        np.testing.assert_array_equal(observation, env.cell_image(1, info["view"]))
        seen.add(info["view"])
    assert seen == {0, 1, 2, 3}
    assert env.n_views == 4


def test_scenes_give_several_transformed_views_per_cell():
    env = VisualGridworldEnv(2, obstacles=(), goal=4, image_source="scenes", n_views=3)
    assert env.observation_space.shape == (480, 640, 3)
    views = [env.cell_image(1, view) for view in range(3)]
    assert len({view.tobytes() for view in views}) == 3
    env.reset(seed=0, options={"cell": 1})
    seen = {env.step(UP)[4]["view"] for _ in range(20)}
    assert len(seen) > 1
    again = VisualGridworldEnv(2, obstacles=(), goal=4, image_source="scenes", n_views=3)
    np.testing.assert_array_equal(again.cell_image(1, 2), views[2])


def test_generated_objects_are_the_default_source():
    from sim.objects import object_image

    env = gymnasium.make("SaccadeTree/VisualGridworld-v0", size=2, obstacles=(), goal=4)
    assert env.spec.max_episode_steps == 100
    assert env.observation_space.shape == (128, 128, 3)
    world = env.unwrapped
    assert len(set(world.cell_to_image_index.values())) == 4
    for cell, index in world.cell_to_image_index.items():
        np.testing.assert_array_equal(world.cell_image(cell), object_image(index))
    observation, info = env.reset(seed=0)
    np.testing.assert_array_equal(
        observation, object_image(world.cell_to_image_index[info["cell"]])
    )


def test_registered_env_is_time_limited_to_100_steps():
    env = gymnasium.make("SaccadeTree/VisualGridworld-v0", images=synthetic_images(20))
    assert env.spec.max_episode_steps == 100
    env.reset(seed=0, options={"cell": 1})
    for step in range(1, 101):
        _, reward, terminated, truncated, _ = env.step(UP)
        assert reward == -1.0 and not terminated
        assert truncated == (step == 100)


def test_render_tiles_the_grid_and_outlines_the_agent():
    env = paper_env(render_mode="rgb_array")
    env.reset(options={"cell": 1})
    first = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3
    assert first.shape[0] == first.shape[1] == 4 * 8 + 5 * 2
    env.step(RIGHT)
    assert not np.array_equal(env.render(), first)
    assert paper_env().render() is None


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"size": 1}, "size must be an int of at least 2, got 1"),
        ({"goal": 17}, "goal must be a cell number in 1..16, got 17"),
        ({"obstacles": (0,)}, "obstacle must be a cell number in 1..16, got 0"),
        ({"obstacles": (16,)}, "obstacle 16 is on the goal"),
        ({"obstacles": (6, 6)}, r"duplicate cells \[6\]"),
        (
            {"obstacles": (12, 15)},
            r"free cells \[1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 14\] cannot",
        ),
        ({"obstacles": (2, 5)}, r"free cells \[1\] cannot reach the goal 16"),
        ({"condition": 5}, "condition must be 1, 2, 3 or 4"),
        ({"condition": 2, "obstacles": (6,)}, "condition applies only to the paper's 4x4 grid"),
        ({"shared_cells": (2, 6)}, r"obstacle cells \[6\]"),
        ({"shared_cells": (2,)}, "at least 2 cells"),
        ({"shared_cells": (2, 2)}, "duplicate"),
        ({"condition": 1, "shared_cells": (2, 5)}, "at most one of"),
        ({"cell_images": {1: 0}}, r"missing \[2, 3,"),
        ({"cell_images": dict.fromkeys(range(1, 17), 25)}, r"indices \[25\]"),
        ({"render_mode": "human"}, "render_mode must be one of"),
    ],
)
def test_invalid_layouts_and_sharing_raise_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        paper_env(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"images": synthetic_images(15)}, "needs 16 distinct images but the source has 15"),
        ({"images": synthetic_images(20)[:, 0, :, :, 0]}, r"images must be uint8 RGB"),
        ({"images": synthetic_images(20).astype(np.float32)}, "float32"),
        ({"images": synthetic_images(20), "image_source": "objects"}, "not both"),
        ({"images": synthetic_images(20), "n_views": 2}, "n_views=2 comes from the images"),
        ({"image_source": "photos"}, "image_source must be one of"),
        ({"image_source": "coil"}, "needs coil_dir"),
        ({"image_source": "objects", "n_views": 3}, "n_views=3 applies to image_source='scenes'"),
    ],
)
def test_invalid_image_sources_raise_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        VisualGridworldEnv(**kwargs)


def test_helpers_reject_bad_cells_actions_and_views():
    env = paper_env()
    with pytest.raises(ValueError, match="got 6"):
        env.optimal_actions(6)
    with pytest.raises(ValueError, match="got 16"):
        env.move(16, UP)
    with pytest.raises(ValueError, match="got 4"):
        env.move(1, 4)
    with pytest.raises(ValueError, match="got 17"):
        env.cell_image(17)
    with pytest.raises(ValueError, match="got 1"):
        env.cell_image(1, view=1)
    with pytest.raises(RuntimeError, match="reset"):
        paper_env().step(UP)
