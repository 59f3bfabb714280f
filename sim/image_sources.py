"""Image sources shared by the gridworld and the recognition env.

The paper carpets its gridworld (section III.A) with COIL-100 objects and its
natural-scene world with 640 x 480 scenes under translation, scale and rotation
(section III.E, Fig. 7); its recognition task (section III.C, Fig. 7b) classifies
the same images. :class:`sim.gridworld.VisualGridworldEnv` and
:class:`sim.recognition.ObjectRecognitionEnv` both take ``image_source`` =
``"objects"`` (the generated stand-in of :mod:`sim.objects`), ``"coil"`` (a local
COIL-100 folder, :mod:`sim.coil`) or ``"scenes"`` (:mod:`sim.scenes`) and read the
pixels through :func:`load_source_images`. See docs/image_sources.md.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

IMAGE_SOURCES = ("objects", "coil", "scenes")
DEFAULT_SCENE_VIEWS = 5
"""Transformed views per natural scene in the paper's invariance analysis (III.E)."""

N_SOURCE_SCENES = 16
"""Scenes offered by ``image_source="scenes"``: the first 16 of :func:`sim.scenes.list_scenes`,
the ones rich in SIFT keypoints (the paper's Fig. 7 uses 16 scenes); the last ones
give almost no keypoints and would make cells unrecognisable."""


def source_image_count(image_source: str, coil_dir: str | Path | None = None) -> int:
    """How many distinct images ``image_source`` offers (image indices ``0..count-1``)."""
    if image_source == "objects":
        from sim.objects import N_OBJECTS

        return N_OBJECTS
    if image_source == "coil":
        if coil_dir is None:
            raise ValueError(
                "image_source='coil' needs coil_dir, the folder of COIL-100's obj{i}__{angle}.png"
            )
        from sim.coil import N_OBJECTS

        return N_OBJECTS
    if image_source == "scenes":
        return N_SOURCE_SCENES
    raise ValueError(f"image_source must be one of {IMAGE_SOURCES}, got {image_source!r}")


def load_source_images(
    image_source: str,
    indices: Sequence[int],
    *,
    views: Sequence[int] = (0,),
    coil_dir: str | Path | None = None,
    n_views: int | None = None,
    image_seed: int = 0,
) -> np.ndarray:
    """Images ``indices`` of ``image_source`` as ``(len(indices), n_views, H, W, 3)`` uint8.

    Parameters
    ----------
    image_source : {"objects", "coil", "scenes"}
        ``"objects"``: the generated stand-in objects of :mod:`sim.objects`
        (index k is object k). ``"coil"``: a local COIL-100 folder read by
        :func:`sim.coil.load_coil` (index k is COIL-100's ``obj{k+1}``).
        ``"scenes"``: the natural scenes ``sim.scenes.list_scenes()[k]``,
        640 x 480, ``k < N_SOURCE_SCENES``.
    indices : sequence of int
        Image indices, ``0..source_image_count(image_source) - 1``.
    views : sequence of int, default (0,)
        Turntable views of objects and COIL images: view ``v`` is the object
        turned by ``5 * v`` degrees.
    coil_dir : path, optional
        COIL-100 folder, required for ``"coil"``.
    n_views : int, optional
        Random transformed views per scene (default 5, paper III.E); scenes only.
    image_seed : int, default 0
        Seeds the scene views: scene ``k`` gets :func:`sim.scenes.transformed_views`
        drawn with ``np.random.default_rng((image_seed, k))``, the same whichever
        other scenes are loaded.
    """
    if image_source not in IMAGE_SOURCES:
        raise ValueError(f"image_source must be one of {IMAGE_SOURCES}, got {image_source!r}")
    n_available = source_image_count(image_source, coil_dir)
    out_of_range = [i for i in indices if not 0 <= i < n_available]
    if out_of_range:
        raise ValueError(
            f"image indices {out_of_range} are outside 0..{n_available - 1} of {image_source!r}"
        )
    if image_source != "scenes":
        if n_views is not None:
            raise ValueError(
                f"n_views={n_views!r} applies to image_source='scenes' only; "
                f"{image_source!r} images have their turntable views instead"
            )
        if image_source == "objects":
            from sim.objects import object_views

            return np.stack([object_views(int(i), views=tuple(views)) for i in indices])
        from sim.coil import load_coil
        from sim.objects import DEGREES_PER_VIEW

        return load_coil(
            coil_dir,
            objects=[int(i) + 1 for i in indices],
            angles=[DEGREES_PER_VIEW * int(v) for v in views],
        )
    from sim.scenes import list_scenes, load_scene, transformed_views

    n_views = DEFAULT_SCENE_VIEWS if n_views is None else n_views
    if not isinstance(n_views, int | np.integer) or isinstance(n_views, bool) or n_views < 1:
        raise ValueError(f"n_views must be a positive int, got {n_views!r}")
    names = list_scenes()
    return np.stack(
        [
            np.stack(
                transformed_views(
                    load_scene(names[i]), int(n_views), np.random.default_rng((image_seed, int(i)))
                )
            )
            for i in indices
        ]
    )
