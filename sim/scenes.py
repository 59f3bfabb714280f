"""Natural scenes from the public-domain / CC0 photos that scikit-image ships in its wheel.

The paper's natural-scene gridworld and scene recognition (section III.E,
Fig. 7) show each cell a 640 x 480 natural scene "under major translation,
scale and rotation" (5 views per scene, 16 scenes for Fig. 7b); the e-puck
arena carries natural scenes on its walls and floor (section III.F). The
paper's own scenes (its reference [17]) are not available here, so the
project takes the photos in :mod:`skimage.data` that load offline
from the installed wheel (no download): :data:`SCENES` lists them with their
sources and licences, as stated in scikit-image's docstrings. ``moon`` and
``page`` also ship in the wheel but their docstrings state no source or
licence, so they are left out; the other :mod:`skimage.data` images need a
download or are not photographs.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import cv2
import numpy as np

SCENES: dict[str, str] = {
    "astronaut": "Eileen Collins, NASA Great Images database; public domain",
    "chelsea": "Chelsea the cat, photo by Stefan van der Walt; CC0",
    "coffee": "Coffee cup, photo by Rachel Michetti, courtesy of Pikolo Espresso Bar; CC0",
    "rocket": "Falcon 9 launching DSCOVR, SpaceX Photos; public domain",
    "hubble_deep_field": "Hubble eXtreme Deep Field, NASA / HubbleSite; public domain",
    "camera": "Man with a camera, photo by Lav Varshney; CC0",
    "brick": "Brick wall (Bricks25), CC0Textures; CC0",
    "grass": "Grass (Grass-01 by linolafett), DeviantArt; CC0",
    "gravel": "Gravel (Gravel04), CC0Textures; CC0",
    "retina": "Fundus photograph of a normal left eye, Mikael Häggström, Wikimedia Commons; CC0",
    "horse": "Horse silhouette by Andreas Preuss (marauder), openclipart; CC0",
    "text": "Corner test image of text, Wikipedia (File:Corner.png); public domain",
    "immunohistochemistry": (
        "Colonic glands, IHC staining, Center for Microscopy And Molecular Imaging (CMMI); "
        "no known copyright restrictions"
    ),
    "coins": "Greek coins from Pompeii, Brooklyn Museum Collection; no known copyright restrictions",
    "astronaut_portrait": (
        "Derived: top-left crop (60 % x 45 %) of 'astronaut', Eileen Collins, "
        "NASA Great Images database; public domain"
    ),
    "hubble_deep_field_detail": (
        "Derived: top-left quarter of 'hubble_deep_field', NASA / HubbleSite; public domain"
    ),
    "clock": "Motion-blurred wall clock, photo by Stefan van der Walt; public domain",
    "cell": "Cell in saline, quantitative phase image, Paul Müller et al. (2018); CC0",
}
"""Scene name -> attribution and licence, in the stable order of :func:`list_scenes`.

The first twelve are the project's first choice of photos, kept in that order
(docs/image_sources.md). The first sixteen are the ones rich in SIFT keypoints
(Fig. 7b needs 16 scenes, the 4 x 4 gridworld up to 16 cells): two of them are crops
of larger photos, because ``clock`` (motion-blurred) and ``cell`` (a smooth blob)
give almost no keypoints; those two come last. Every other name is a :mod:`skimage.data`
function.
"""

_CROPS: dict[str, tuple[str, tuple[float, float, float, float]]] = {
    "astronaut_portrait": ("astronaut", (0.0, 0.0, 0.6, 0.45)),
    "hubble_deep_field_detail": ("hubble_deep_field", (0.0, 0.0, 0.5, 0.5)),
}
"""Derived scene -> (source photo, (left, top, right, bottom) as fractions of its size)."""


def list_scenes() -> list[str]:
    """Names of the available scenes, always in the same order (that of :data:`SCENES`)."""
    return list(SCENES)


@functools.lru_cache(maxsize=len(SCENES))
def _photo(name: str) -> np.ndarray:
    """The photo as shipped (or cropped, see ``_CROPS``), uint8 RGB, read-only: it is shared."""
    if name in _CROPS:
        source, (left, top, right, bottom) = _CROPS[name]
        photo = _photo(source)
        height, width = photo.shape[:2]
        rows = slice(round(top * height), round(bottom * height))
        columns = slice(round(left * width), round(right * width))
        return photo[rows, columns]

    import skimage.data

    loader: Callable[[], np.ndarray] = getattr(skimage.data, name)
    photo = np.asarray(loader())
    if photo.dtype == bool:  # the horse silhouette
        photo = photo.astype(np.uint8) * 255
    if photo.ndim == 2:
        photo = cv2.cvtColor(photo, cv2.COLOR_GRAY2RGB)
    photo.setflags(write=False)
    return photo


def _check_size(size: tuple[int, int]) -> tuple[int, int]:
    width, height = size
    if width < 1 or height < 1:
        raise ValueError(f"size must be (width, height) in positive pixels, got {size!r}")
    return int(width), int(height)


def load_scene(name: str, size: tuple[int, int] = (640, 480)) -> np.ndarray:
    """A natural scene as an RGB image that fills ``size``.

    Parameters
    ----------
    name : str
        One of :func:`list_scenes`.
    size : tuple of int
        ``(width, height)`` in pixels; 640 x 480 as in the paper's section III.E.

    Returns
    -------
    np.ndarray
        ``(height, width, 3)`` uint8 RGB, a new array. Grey photos are
        repeated over the three channels. The photo is centre-cropped to the
        aspect ratio of ``size`` and resized with ``cv2.INTER_AREA`` when
        shrinking, ``cv2.INTER_LINEAR`` when enlarging (``text`` and the
        crops are smaller than 640 x 480).

    Raises
    ------
    ValueError
        For an unknown ``name`` (the message lists the valid names) or a
        non-positive size.
    """
    if name not in SCENES:
        raise ValueError(f"unknown scene {name!r}; valid names are {', '.join(SCENES)}")
    width, height = _check_size(size)
    photo = _photo(name)
    photo_height, photo_width = photo.shape[:2]
    # largest centred crop with the target aspect ratio
    crop_width = min(photo_width, round(photo_height * width / height))
    crop_height = min(photo_height, round(photo_width * height / width))
    top = (photo_height - crop_height) // 2
    left = (photo_width - crop_width) // 2
    crop = photo[top : top + crop_height, left : left + crop_width]
    shrinking = crop_width >= width and crop_height >= height
    interpolation = cv2.INTER_AREA if shrinking else cv2.INTER_LINEAR
    return cv2.resize(crop, (width, height), interpolation=interpolation)


def transformed_views(
    image: np.ndarray,
    n_views: int,
    rng: np.random.Generator,
    max_shift: float = 0.15,
    scale_range: tuple[float, float] = (0.8, 1.25),
    max_rotation_deg: float = 20.0,
) -> list[np.ndarray]:
    """Random similarity transforms of ``image``: the paper's "major translation, scale and rotation".

    Section III.E shows each gridworld cell one of 5 views of its scene. Each
    view turns the image about its centre by an angle drawn uniformly from
    ``[-max_rotation_deg, max_rotation_deg]``, scales it by a factor drawn
    log-uniformly from ``scale_range`` (so 0.8 and 1.25 are equally likely),
    and shifts it by fractions of its width and height drawn uniformly from
    ``[-max_shift, max_shift]``. Pixels brought in from outside the image are
    the image mirrored at its border (``cv2.BORDER_REFLECT``).

    Parameters
    ----------
    image : np.ndarray
        ``(height, width)`` or ``(height, width, channels)`` image.
    n_views : int
        Number of views, >= 1.
    rng : np.random.Generator
        The only source of randomness: the same generator state gives the
        same views.
    max_shift : float
        Largest shift, as a fraction of the image size, in ``[0, 1)``.
    scale_range : tuple of float
        ``(smallest, largest)`` scale factor, ``0 < smallest <= largest``.
    max_rotation_deg : float
        Largest rotation in degrees, >= 0.

    Returns
    -------
    list of np.ndarray
        ``n_views`` new arrays of the same shape and dtype as ``image``.
    """
    if n_views < 1:
        raise ValueError(f"n_views must be at least 1, got {n_views!r}")
    if not 0 <= max_shift < 1:
        raise ValueError(f"max_shift must be a fraction in [0, 1), got {max_shift!r}")
    smallest, largest = scale_range
    if not 0 < smallest <= largest:
        raise ValueError(
            f"scale_range must be (smallest, largest) with 0 < smallest <= largest, "
            f"got {scale_range!r}"
        )
    if max_rotation_deg < 0:
        raise ValueError(f"max_rotation_deg must be >= 0, got {max_rotation_deg!r}")
    if image.ndim not in (2, 3) or image.shape[0] < 1 or image.shape[1] < 1:
        raise ValueError(
            f"image must be (height, width) or (height, width, channels), got shape {image.shape}"
        )
    image = np.ascontiguousarray(image)
    height, width = image.shape[:2]
    return [
        cv2.warpAffine(
            image, matrix, (width, height), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT
        ).reshape(image.shape)  # OpenCV drops a single channel axis
        for matrix in view_transforms(
            (width, height), n_views, rng, max_shift, scale_range, max_rotation_deg
        )
    ]


def view_transforms(
    size: tuple[int, int],
    n_views: int,
    rng: np.random.Generator,
    max_shift: float = 0.15,
    scale_range: tuple[float, float] = (0.8, 1.25),
    max_rotation_deg: float = 20.0,
) -> list[np.ndarray]:
    """The 2 x 3 matrices that :func:`transformed_views` warps an image of ``size``
    ``(width, height)`` with, drawn from ``rng`` in the same order: a pixel ``p`` of the
    image goes to ``matrix[:, :2] @ p + matrix[:, 2]`` in the view."""
    width, height = size
    centre = ((width - 1) / 2, (height - 1) / 2)
    smallest, largest = scale_range
    matrices = []
    for _ in range(n_views):
        angle = rng.uniform(-max_rotation_deg, max_rotation_deg)
        scale = np.exp(rng.uniform(np.log(smallest), np.log(largest)))
        shift_x, shift_y = rng.uniform(-max_shift, max_shift, size=2) * (width, height)
        matrix = cv2.getRotationMatrix2D(centre, angle, scale)
        matrix[:, 2] += (shift_x, shift_y)
        matrices.append(matrix)
    return matrices


def scene_views(
    name: str, n_views: int, seed: int, size: tuple[int, int] = (640, 480)
) -> list[np.ndarray]:
    """``n_views`` transformed views of scene ``name``: :func:`load_scene` then
    :func:`transformed_views` with ``np.random.default_rng(seed)`` and the default ranges."""
    return transformed_views(load_scene(name, size), n_views, np.random.default_rng(seed))
