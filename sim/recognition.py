"""Object recognition as one-step reinforcement learning (paper III.C).

Class labels take the place of physical actions: the agent sees one image and
answers with a label; the reward comes from an ``n x n`` matrix, +1 on the
diagonal and -1 elsewhere. The same env with natural scenes under random
transformations is the paper's Fig. 7b (16 scenes x 5 views).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from sim.image_sources import (
    DEFAULT_SCENE_VIEWS,
    IMAGE_SOURCES,
    load_source_images,
    source_image_count,
)

PAPER_N_OBJECTS = 100
PAPER_N_SCENES = 16


class ObjectRecognitionEnv(gym.Env):
    """Name the class of one image per episode (paper III.C).

    Action Space
        ``Discrete(n_classes)``: the class label (:attr:`ACTION_NAMES` are
        ``"class 0"``, ``"class 1"``, ...).

    Observation Space
        ``Box(0, 255, (H, W, 3), uint8)``: one view of one class. The step
        that ends the episode returns the same image again. ``info`` carries
        the true ``label`` and the ``view`` shown.

    Rewards
        ``reward_matrix[label, action]``: +1 for the right label, -1 for any
        other (the paper's ``n x n`` matrix).

    Starting State
        A class and one of its views drawn uniformly with ``self.np_random``;
        ``reset(options={"label": k, "view": v})`` chooses them (either key
        alone leaves the other random).

    Episode End
        Always terminated after one step. ``SaccadeTree/ObjectRecognition-v0``
        is registered with ``max_episode_steps=1``, so through
        ``gymnasium.make`` the step is also ``truncated``; read ``terminated``
        (no bootstrap). A second step raises ``RuntimeError`` until :meth:`reset`.

    Arguments
        image_source : {"objects", "coil", "scenes"}, optional
            ``"objects"`` (default): the project's generated objects 0..``n_objects``-1,
            128 x 128, turntable ``views``. ``"coil"``: the same from a local
            COIL-100 folder ``coil_dir`` (class k is ``obj{k+1}``, view v at
            ``5 * v`` degrees). ``"scenes"``: the first ``n_scenes`` (at most 16)
            natural scenes of :func:`sim.scenes.list_scenes`, 640 x 480, each
            with ``n_views`` random translated, scaled and rotated views.
        n_objects : int, default 100
            Classes for ``"objects"`` and ``"coil"`` (the paper's 100 COIL objects).
        views : sequence of int, default (0,)
            Turntable views (5 degree steps) per object; the paper uses one.
        coil_dir : path, optional
            COIL-100 folder, required by ``image_source="coil"``.
        n_scenes : int, default 16
            Classes for ``"scenes"`` (Fig. 7b).
        n_views : int, default 5
            Transformed views per scene (Fig. 7b).
        image_seed : int, default 0
            Seeds the scene views; independent of the episode seed.
        images : array-like, optional
            Explicit ``(n_classes, n_views, H, W, 3)`` uint8 images instead
            of a source. Excludes ``image_source``.
        render_mode : {"rgb_array"}, optional
            ``render()`` then returns the current image, framed green after a
            right answer and red after a wrong one.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        *,
        image_source: str | None = None,
        n_objects: int = PAPER_N_OBJECTS,
        views: Sequence[int] = (0,),
        coil_dir: str | Path | None = None,
        n_scenes: int = PAPER_N_SCENES,
        n_views: int = DEFAULT_SCENE_VIEWS,
        image_seed: int = 0,
        images: Any = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be one of {self.metadata['render_modes']} or None, "
                f"got {render_mode!r}"
            )
        self.render_mode = render_mode
        if images is not None:
            if image_source is not None:
                raise ValueError(
                    f"give images or image_source, not both (image_source={image_source!r})"
                )
            self._images = _validated_class_images(images)
        else:
            self._images = _source_class_images(
                "objects" if image_source is None else image_source,
                n_objects,
                views,
                coil_dir,
                n_scenes,
                n_views,
                image_seed,
            )
        self.n_classes, self.n_views = (int(n) for n in self._images.shape[:2])
        self.image_shape = tuple(int(n) for n in self._images.shape[2:])
        self.ACTION_NAMES = tuple(f"class {k}" for k in range(self.n_classes))
        # Paper III.C: +1 on the diagonal (right label), -1 elsewhere.
        self.reward_matrix = np.full((self.n_classes, self.n_classes), -1.0)
        np.fill_diagonal(self.reward_matrix, 1.0)

        self.action_space = spaces.Discrete(self.n_classes)
        self.observation_space = spaces.Box(0, 255, self.image_shape, dtype=np.uint8)
        self._label: int | None = None
        self._view = 0
        self._answer: int | None = None

    def class_images(self, label: int) -> np.ndarray:
        """A copy of all views of class ``label``: ``(n_views, H, W, 3)``."""
        self._check_index(label, self.n_classes, "label")
        return self._images[label].copy()

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Show a uniformly drawn class and view, or ``options["label"]`` / ``options["view"]``."""
        super().reset(seed=seed)
        options = options or {}
        label = options.get("label", None)
        view = options.get("view", None)
        if label is None:
            label = int(self.np_random.integers(self.n_classes))
        if view is None:
            view = int(self.np_random.integers(self.n_views))
        self._check_index(label, self.n_classes, "label")
        self._check_index(view, self.n_views, "view")
        self._label, self._view, self._answer = int(label), int(view), None
        return self._images[self._label, self._view].copy(), self._info()

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Answer with a class label; the episode always ends here."""
        if self._label is None or self._answer is not None:
            raise RuntimeError("call reset() before step(): each episode is one step")
        if not self.action_space.contains(action):
            raise ValueError(
                f"action must be a class label in 0..{self.n_classes - 1}, got {action!r}"
            )
        self._answer = int(action)
        reward = float(self.reward_matrix[self._label, self._answer])
        return self._images[self._label, self._view].copy(), reward, True, False, self._info()

    def _info(self) -> dict[str, Any]:
        return {"label": self._label, "view": self._view}

    def render(self) -> np.ndarray | None:
        """The current image as an RGB array when ``render_mode="rgb_array"``, else None."""
        if self.render_mode != "rgb_array" or self._label is None:
            return None
        frame = self._images[self._label, self._view].copy()
        if self._answer is not None:
            colour = (0, 200, 0) if self._answer == self._label else (230, 0, 0)
            cv2.rectangle(frame, (0, 0), (frame.shape[1] - 1, frame.shape[0] - 1), colour, 3)
        return frame

    @staticmethod
    def _check_index(value: Any, count: int, name: str) -> None:
        if (
            not isinstance(value, int | np.integer)
            or isinstance(value, bool)
            or not 0 <= value < count
        ):
            raise ValueError(f"{name} must be an int in 0..{count - 1}, got {value!r}")


def _source_class_images(
    image_source: str,
    n_objects: int,
    views: Sequence[int],
    coil_dir: str | Path | None,
    n_scenes: int,
    n_views: int,
    image_seed: int,
) -> np.ndarray:
    if image_source not in IMAGE_SOURCES:
        raise ValueError(f"image_source must be one of {IMAGE_SOURCES}, got {image_source!r}")
    n_classes = n_scenes if image_source == "scenes" else n_objects
    name = "n_scenes" if image_source == "scenes" else "n_objects"
    if not isinstance(n_classes, int | np.integer) or isinstance(n_classes, bool) or n_classes < 2:
        raise ValueError(f"{name} must be an int of at least 2 classes, got {n_classes!r}")
    n_available = source_image_count(image_source, coil_dir)
    if n_classes > n_available:
        raise ValueError(
            f"{name}={n_classes} but image_source={image_source!r} has only {n_available} images"
        )
    if image_source == "scenes":
        return load_source_images(
            "scenes", range(n_classes), n_views=n_views, image_seed=image_seed
        )
    if len(views) == 0:
        raise ValueError(f"views must name at least one turntable view, got {views!r}")
    return load_source_images(image_source, range(n_classes), views=views, coil_dir=coil_dir)


def _validated_class_images(images: Any) -> np.ndarray:
    array = np.asarray(images)
    if (
        array.ndim != 5
        or array.shape[-1] != 3
        or array.dtype != np.uint8
        or array.shape[0] < 2
        or array.shape[1] < 1
    ):
        raise ValueError(
            "images must be uint8 RGB of shape (n_classes >= 2, n_views, H, W, 3), "
            f"got {array.dtype} {array.shape}"
        )
    return array.copy()  # the caller's array may change later
