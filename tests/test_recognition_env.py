"""Object recognition env (paper III.C): reward matrix, one-step episodes, sources.

The contract every registered env keeps is in tests/test_env_contract.py.
"""

from __future__ import annotations

import cv2
import gymnasium
import numpy as np
import pytest

from sim.recognition import ObjectRecognitionEnv


def synthetic_images(n_classes: int = 5, n_views: int = 3, seed: int = 0) -> np.ndarray:
    """Distinct random 8 x 8 RGB images, ``(n_classes, n_views, 8, 8, 3)``."""
    rng = np.random.default_rng(seed)
    return rng.integers(0, 256, (n_classes, n_views, 8, 8, 3), dtype=np.uint8)


def test_reward_matrix_is_plus_one_on_the_diagonal_and_minus_one_elsewhere():
    env = ObjectRecognitionEnv(images=synthetic_images(4))
    expected = 2 * np.eye(4) - 1
    np.testing.assert_array_equal(env.reward_matrix, expected)
    assert env.ACTION_NAMES == ("class 0", "class 1", "class 2", "class 3")
    assert env.action_space.n == 4


def test_every_episode_is_one_step_rewarded_by_the_matrix():
    images = synthetic_images(4)
    env = ObjectRecognitionEnv(images=images)
    env.reset(seed=0)
    for label in range(4):
        for action in range(4):
            observation, info = env.reset(options={"label": label, "view": 2})
            assert info == {"label": label, "view": 2}
            np.testing.assert_array_equal(observation, images[label, 2])
            after, reward, terminated, truncated, info = env.step(action)
            assert reward == env.reward_matrix[label, action]
            assert (terminated, truncated, info) == (True, False, {"label": label, "view": 2})
            np.testing.assert_array_equal(after, images[label, 2])
            with pytest.raises(RuntimeError, match="reset"):
                env.step(action)


def test_resets_draw_every_class_and_view_uniformly():
    env = ObjectRecognitionEnv(images=synthetic_images(5, n_views=3))
    env.reset(seed=1)
    draws = [env.reset()[1] for _ in range(1500)]
    counts = np.zeros((5, 3), dtype=int)
    for info in draws:
        counts[info["label"], info["view"]] += 1
    assert counts.min() > 60  # expected 100 each
    assert {env.reset(options={"label": 3})[1]["view"] for _ in range(30)} == {0, 1, 2}


def test_class_images_are_copies_of_all_views():
    images = synthetic_images()
    env = ObjectRecognitionEnv(images=images)
    views = env.class_images(1)
    np.testing.assert_array_equal(views, images[1])
    views[:] = 0
    np.testing.assert_array_equal(env.class_images(1), images[1])
    images[:] = 0  # the env keeps its own copy of the caller's images
    assert env.class_images(1).any()


def test_registered_env_ends_after_one_step():
    env = gymnasium.make("SaccadeTree/ObjectRecognition-v0", images=synthetic_images())
    assert env.spec.max_episode_steps == 1
    env.reset(seed=0)
    assert env.step(0)[2] is True


def test_generated_objects_are_the_default_source():
    from sim.objects import object_image

    env = ObjectRecognitionEnv(n_objects=3, views=(0, 18))
    assert (env.n_classes, env.n_views, env.observation_space.shape) == (3, 2, (128, 128, 3))
    for label in range(3):
        np.testing.assert_array_equal(env.class_images(label)[1], object_image(label, view=18))


def test_coil_folder_objects_and_angles(tmp_path):
    rng = np.random.default_rng(0)
    images = rng.integers(0, 256, (3, 2, 128, 128, 3), dtype=np.uint8)
    for index in range(3):
        for view, angle in enumerate((0, 10)):  # views 0 and 2 at 5 degrees a view
            bgr = cv2.cvtColor(images[index, view], cv2.COLOR_RGB2BGR)
            assert cv2.imwrite(str(tmp_path / f"obj{index + 1}__{angle}.png"), bgr)
    env = ObjectRecognitionEnv(image_source="coil", coil_dir=tmp_path, n_objects=3, views=(0, 2))
    for label in range(3):
        np.testing.assert_array_equal(env.class_images(label), images[label])
    with pytest.raises(FileNotFoundError, match="obj4__0.png"):
        ObjectRecognitionEnv(image_source="coil", coil_dir=tmp_path, n_objects=4)


def test_scenes_give_transformed_views_of_each_class():
    env = ObjectRecognitionEnv(image_source="scenes", n_scenes=2, n_views=3, image_seed=5)
    assert (env.n_classes, env.n_views, env.observation_space.shape) == (2, 3, (480, 640, 3))
    views = env.class_images(0)
    assert len({view.tobytes() for view in views}) == 3
    again = ObjectRecognitionEnv(image_source="scenes", n_scenes=2, n_views=3, image_seed=5)
    np.testing.assert_array_equal(again.class_images(1), env.class_images(1))


def test_render_frames_the_answer():
    images = synthetic_images()
    env = ObjectRecognitionEnv(images=images, render_mode="rgb_array")
    env.reset(seed=0, options={"label": 2, "view": 0})
    np.testing.assert_array_equal(env.render(), images[2, 0])
    env.step(2)
    assert tuple(env.render()[0, 0]) == (0, 200, 0)
    env.reset(options={"label": 2, "view": 0})
    env.step(1)
    assert tuple(env.render()[0, 0]) == (230, 0, 0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"images": synthetic_images()[:, 0]}, r"images must be uint8 RGB of shape"),
        ({"images": synthetic_images(1)}, r"n_classes >= 2"),
        ({"images": synthetic_images().astype(np.float64)}, "float64"),
        ({"images": synthetic_images(), "image_source": "objects"}, "not both"),
        ({"image_source": "photos"}, "image_source must be one of"),
        ({"image_source": "coil"}, "needs coil_dir"),
        ({"n_objects": 101}, "n_objects=101 but image_source='objects' has only 100"),
        ({"n_objects": 1}, "n_objects must be an int of at least 2 classes, got 1"),
        ({"n_objects": 2, "views": ()}, "views must name at least one"),
        ({"n_objects": 2, "views": (72,)}, "72"),
        ({"image_source": "scenes", "n_scenes": 0}, "n_scenes must be an int"),
        (
            {"image_source": "scenes", "n_scenes": 17},
            "n_scenes=17 but image_source='scenes' has only 16",
        ),
        ({"image_source": "scenes", "n_scenes": 2, "n_views": 0}, "n_views must be a positive"),
        ({"render_mode": "human"}, "render_mode must be one of"),
    ],
)
def test_invalid_arguments_raise_naming_the_value(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ObjectRecognitionEnv(**kwargs)


def test_invalid_labels_views_and_actions_raise():
    env = ObjectRecognitionEnv(images=synthetic_images())
    with pytest.raises(ValueError, match="label must be an int in 0..4, got 5"):
        env.reset(options={"label": 5})
    with pytest.raises(ValueError, match="view must be an int in 0..2, got -1"):
        env.reset(options={"view": -1})
    with pytest.raises(ValueError, match="label must be an int in 0..4, got 7"):
        env.class_images(7)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action must be a class label in 0..4, got 5"):
        env.step(5)
    with pytest.raises(RuntimeError, match="reset"):
        ObjectRecognitionEnv(images=synthetic_images()).step(0)
