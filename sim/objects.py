"""Generated stand-in for COIL-100: 100 objects rendered with MuJoCo on a turntable.

COIL-100 (Columbia Object Image Library) cannot be downloaded on this project's
machines (docs/image_sources.md), so the gridworld (paper section III.A) and the
object-recognition task (section III.C) can use these objects instead. Like
COIL-100 they are 100 objects, 128 x 128 RGB images on a black background, 72
views at 5 degree steps of a turntable. :mod:`sim.coil` loads the real COIL-100
for users who have it; results must say which source they used.

Each object is made procedurally from its index alone: ``np.random.default_rng(index)``
composes 1-4 primitives (box, sphere, capsule, cylinder, ellipsoid) of varied
size, pose, colour and MuJoCo builtin texture (checker, gradient, flat with
random dots or edge marks), so SIFT finds keypoints on them and their codewords
differ from object to object. The composition is turned so that its widest
side faces the camera at view 0, centred on the turntable axis and scaled so
that the volume it sweeps while turning spans 85 % of the frame (the silhouette
itself about 65-75 %). All 72 views of an object are rendered in one pass and
cached in ``<cache>/objects-v1/obj{index:03d}.npz`` where ``<cache>`` is
``$SACCADE_TREE_CACHE`` or ``~/.cache/saccade-tree``. See docs/image_sources.md.

Objects are numbered 0..99 here; COIL-100 numbers its objects 1..100.

Run ``python -m sim.objects --out DIR`` to write a contact sheet of all objects.
"""

from __future__ import annotations

import argparse
import colorsys
import functools
import hashlib
import numbers
import os
import tempfile
import time
import zipfile
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, replace
from importlib.metadata import version
from pathlib import Path

import cv2
import numpy as np

N_OBJECTS = 100
N_VIEWS = 72
IMAGE_SIZE = 128
DEGREES_PER_VIEW = 360 // N_VIEWS

_CACHE_FOLDER = "objects-v1"  # bump if the file layout changes (the fingerprint covers the rest)
_PRIMITIVES = ("box", "sphere", "capsule", "cylinder", "ellipsoid")
_CUBE_TEXTURES = ("checker", "gradient", "flat")  # MuJoCo builtins, drawn with random dots
_CAMERA_ELEVATION = np.deg2rad(20.0)  # COIL-100 cameras look slightly down on the turntable
_CAMERA_FOVY_DEG = 20.0  # narrow field of view: little perspective distortion
_FILL = 0.85  # half-extent of the swept object over half the frame size
# Rendered at twice the size and area-averaged: offscreen MSAA is off for speed
# (offsamples="0", docs/image_sources.md), and this keeps edges smooth like a photograph.
_SUPERSAMPLE = 2
_GOLDEN_RATIO_CONJUGATE = 0.6180339887498949  # spreads the main hues of successive objects


@dataclass(frozen=True)
class _Part:
    """One primitive of an object, in the object's frame before normalisation."""

    kind: str
    size: np.ndarray  # MuJoCo ``size`` attribute for this geom type
    position: np.ndarray
    rotation: np.ndarray  # 3 x 3 rotation matrix, columns are the part's axes
    texture_xml: str  # attributes of <texture> without name
    material_xml: str  # attributes of <material> without name and texture


def cache_dir() -> Path:
    """Folder holding the rendered views: ``$SACCADE_TREE_CACHE/objects-v1``."""
    root = os.environ.get("SACCADE_TREE_CACHE")
    base = Path(root) if root else Path.home() / ".cache" / "saccade-tree"
    return base / _CACHE_FOLDER


def _check_index(index: int) -> int:
    if isinstance(index, bool) or not isinstance(index, numbers.Integral):
        raise ValueError(f"object index must be an integer in 0..{N_OBJECTS - 1}, got {index!r}")
    if not 0 <= index < N_OBJECTS:
        raise ValueError(f"object index must be in 0..{N_OBJECTS - 1}, got {index!r}")
    return int(index)


def _check_views(views: Sequence[int] | None) -> list[int]:
    if views is None:
        return list(range(N_VIEWS))
    checked = []
    for view in views:
        if isinstance(view, bool) or not isinstance(view, numbers.Integral):
            raise ValueError(f"view must be an integer in 0..{N_VIEWS - 1}, got {view!r}")
        if not 0 <= view < N_VIEWS:
            raise ValueError(
                f"view must be in 0..{N_VIEWS - 1} (angle = {DEGREES_PER_VIEW} * view degrees), "
                f"got {view!r}"
            )
        checked.append(int(view))
    return checked


def _quaternion_to_matrix(quaternion: np.ndarray) -> np.ndarray:
    w, x, y, z = quaternion
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def _colour(hue: float, value: float, rng: np.random.Generator) -> np.ndarray:
    return np.array(colorsys.hsv_to_rgb(hue % 1.0, rng.uniform(0.45, 1.0), value))


def _luminance(colour: np.ndarray) -> float:
    return float(colour @ np.array([0.299, 0.587, 0.114]))


def _rgb(colour: np.ndarray) -> str:
    return " ".join(f"{channel:.3f}" for channel in colour)


def _texture(hue: float, rng: np.random.Generator) -> tuple[str, str]:
    """Texture and material attributes: two contrasting colours, a checker or dotted texture."""
    first = _colour(hue, rng.uniform(0.55, 1.0), rng)  # bright enough to stand out on black
    second = _colour(hue + rng.uniform(0.25, 0.75), rng.uniform(0.55, 1.0), rng)
    # The second colour also differs from the first in grey level, since SIFT
    # sees grey: darken it (same hue) or blend it towards white.
    second_darker = _luminance(first) > 0.5
    contrast = rng.uniform(0.25, 0.4)
    target = _luminance(first) - contrast if second_darker else _luminance(first) + contrast
    target = float(np.clip(target, 0.03, 0.97))
    if target < _luminance(second):
        second = second * target / _luminance(second)
    else:
        second = second + (target - _luminance(second)) / (1 - _luminance(second)) * (1 - second)
    style = int(rng.integers(1 + len(_CUBE_TEXTURES)))
    material = f'specular="{rng.uniform(0.1, 0.5):.3f}" shininess="{rng.uniform(0.1, 0.6):.3f}"'
    if style == 0:  # a 2d checker repeated over the surface, edges optionally marked
        repeat = rng.integers(2, 7)
        mark = ' mark="edge" markrgb="0 0 0"' if rng.random() < 0.5 else ""
        texture = (
            f'type="2d" builtin="checker" rgb1="{_rgb(first)}" rgb2="{_rgb(second)}" '
            f'width="64" height="64"{mark}'
        )
        material += f' texrepeat="{repeat} {repeat}"'
    else:  # a cube texture (checker: 2 x 2 per face) sprinkled with dots for SIFT to find
        dots = np.full(3, 0.05 if second_darker else 1.0)
        resolution = rng.choice([16, 24, 32])  # texels per face: the dot size
        texture = (
            f'type="cube" builtin="{_CUBE_TEXTURES[style - 1]}" rgb1="{_rgb(first)}" '
            f'rgb2="{_rgb(second)}" width="{resolution}" height="{resolution}" '
            f'mark="random" random="{rng.uniform(0.08, 0.25):.3f}" markrgb="{_rgb(dots)}"'
        )
    return texture, material


def _size(kind: str, rng: np.random.Generator) -> np.ndarray:
    """MuJoCo ``size`` of a primitive, in units of the object before normalisation."""
    if kind in ("box", "ellipsoid"):
        return rng.uniform(0.12, 0.6, size=3)  # half-sizes / semi-axes
    if kind == "sphere":
        return np.array([rng.uniform(0.25, 0.6)])
    if kind == "cylinder":
        return np.array([rng.uniform(0.15, 0.5), rng.uniform(0.1, 0.6)])  # radius, half-length
    return np.array([rng.uniform(0.1, 0.35), rng.uniform(0.15, 0.6)])  # capsule


def _design(index: int) -> list[_Part]:
    """The primitives of object ``index``, drawn from ``np.random.default_rng(index)``."""
    rng = np.random.default_rng(index)
    n_parts = int(rng.integers(1, 5))
    main_hue = index * _GOLDEN_RATIO_CONJUGATE
    parts = []
    for part in range(n_parts):
        kind = _PRIMITIVES[rng.integers(len(_PRIMITIVES))]
        size = _size(kind, rng)
        if part == 0:
            position = np.zeros(3)
        else:  # attached near the first part so the parts read as one object
            direction = rng.normal(size=3)
            position = direction / np.linalg.norm(direction) * rng.uniform(0.3, 0.7)
        quaternion = rng.normal(size=4)
        quaternion /= np.linalg.norm(quaternion)
        hue = main_hue if part == 0 else main_hue + rng.uniform(0.1, 0.9)
        texture_xml, material_xml = _texture(hue, rng)
        parts.append(
            _Part(
                kind=kind,
                size=size,
                position=position,
                rotation=_quaternion_to_matrix(quaternion),
                texture_xml=texture_xml,
                material_xml=material_xml,
            )
        )
    return parts


def _unit_sphere_points(count: int = 400) -> np.ndarray:
    """Evenly spread unit vectors (Fibonacci lattice)."""
    k = np.arange(count) + 0.5
    z = 1 - 2 * k / count
    angle = np.pi * (1 + 5**0.5) * k
    radius = np.sqrt(1 - z * z)
    return np.stack([radius * np.cos(angle), radius * np.sin(angle), z], axis=1)


def _surface_points(part: _Part) -> np.ndarray:
    """Points on the part's surface (object frame) that bound its extent."""
    if part.kind == "box":
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
        local = corners * part.size
    elif part.kind in ("sphere", "ellipsoid"):
        local = _unit_sphere_points() * part.size  # a sphere's size broadcasts
    elif part.kind == "cylinder":
        radius, half_length = part.size
        angle = np.linspace(0, 2 * np.pi, 128, endpoint=False)
        rim = np.stack([radius * np.cos(angle), radius * np.sin(angle)], axis=1)
        local = np.concatenate(
            [np.column_stack([rim, np.full(len(rim), z)]) for z in (-half_length, half_length)]
        )
    else:  # capsule: two hemispheres
        radius, half_length = part.size
        sphere = _unit_sphere_points() * radius
        local = sphere + np.outer(np.sign(sphere[:, 2]), [0, 0, half_length])
    return local @ part.rotation.T + part.position


def _normalised(parts: list[_Part]) -> list[_Part]:
    """Turn, centre and scale the object for the turntable.

    The object is turned about z so that its widest horizontal extent faces the
    camera at view 0 (a needle seen end-on would be a dot). Turning about z
    then sweeps it through a cylinder of radius ``R`` and half-height ``h``;
    seen from elevation ``e`` its image has half-width ``R`` and half-height
    ``h cos e + R sin e``. The larger of the two is scaled to 1.
    """
    points = np.concatenate([_surface_points(part) for part in parts])
    angles = np.deg2rad(np.arange(180))
    widths = np.ptp(points[:, :1] * np.cos(angles) + points[:, 1:2] * np.sin(angles), axis=0)
    widest = angles[np.argmax(widths)]
    cosine, sine = np.cos(widest), np.sin(widest)
    # rotation by -widest about z: the widest direction becomes x, across the camera's view
    turn = np.array([[cosine, sine, 0.0], [-sine, cosine, 0.0], [0.0, 0.0, 1.0]])
    parts = [
        replace(part, position=turn @ part.position, rotation=turn @ part.rotation)
        for part in parts
    ]
    points = points @ turn.T
    low, high = points.min(axis=0), points.max(axis=0)
    centre = (low + high) / 2
    radius = np.linalg.norm(points[:, :2] - centre[:2], axis=1).max()
    half_height = (high[2] - low[2]) / 2
    extent = max(
        radius, half_height * np.cos(_CAMERA_ELEVATION) + radius * np.sin(_CAMERA_ELEVATION)
    )
    scale = 1.0 / extent
    return [
        replace(part, size=part.size * scale, position=(part.position - centre) * scale)
        for part in parts
    ]


def _numbers(values: np.ndarray) -> str:
    return " ".join(f"{value:.5f}" for value in values)


def object_xml(index: int) -> str:
    """MJCF of object ``index`` on a turntable (hinge joint ``turntable`` about z).

    The camera ``view`` looks at the object's centre from 20 degrees above the
    horizon, with no floor or skybox, so the background renders black.
    """
    parts = _normalised(_design(_check_index(index)))
    half_frame = 1.0 / _FILL
    distance = half_frame / np.tan(np.deg2rad(_CAMERA_FOVY_DEG) / 2)
    sine, cosine = np.sin(_CAMERA_ELEVATION), np.cos(_CAMERA_ELEVATION)
    camera_position = _numbers(np.array([0.0, -distance * cosine, distance * sine]))
    size = IMAGE_SIZE * _SUPERSAMPLE
    assets = "\n".join(
        f'    <texture name="texture{k}" {part.texture_xml}/>\n'
        f'    <material name="material{k}" texture="texture{k}" {part.material_xml}/>'
        for k, part in enumerate(parts)
    )
    geoms = "\n".join(
        f'      <geom name="part{k}" type="{part.kind}" size="{_numbers(part.size)}" '
        f'pos="{_numbers(part.position)}" xyaxes="{_numbers(part.rotation.T[:2].ravel())}" '
        f'material="material{k}"/>'
        for k, part in enumerate(parts)
    )
    return f"""<mujoco model="object{index:03d}">
  <visual>
    <global offwidth="{size}" offheight="{size}"/>
    <quality shadowsize="0" offsamples="0"/>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5" specular="0.1 0.1 0.1"/>
    <map znear="0.01"/>
    <rgba haze="0 0 0 1"/>
  </visual>
  <statistic center="0 0 0" extent="2"/>
  <asset>
{assets}
  </asset>
  <worldbody>
    <light name="key" directional="true" pos="0 0 5" dir="-0.4 0.6 -1" diffuse="0.5 0.5 0.5"/>
    <camera name="view" pos="{camera_position}" xyaxes="1 0 0 0 {sine:.6f} {cosine:.6f}"
            fovy="{_CAMERA_FOVY_DEG}"/>
    <body name="object">
      <joint name="turntable" type="hinge" axis="0 0 1"/>
{geoms}
    </body>
  </worldbody>
</mujoco>
"""


def _render_views(index: int) -> np.ndarray:
    """Render all 72 turntable views of object ``index``: (72, 128, 128, 3) uint8."""
    from sim.rendering import import_mujoco, new_renderer

    mujoco = import_mujoco()
    model = mujoco.MjModel.from_xml_string(object_xml(index))
    data = mujoco.MjData(model)
    size = IMAGE_SIZE * _SUPERSAMPLE
    views = np.empty((N_VIEWS, IMAGE_SIZE, IMAGE_SIZE, 3), dtype=np.uint8)
    renderer = new_renderer(model, size, size)
    try:
        for view in range(N_VIEWS):
            data.qpos[0] = np.deg2rad(DEGREES_PER_VIEW * view)
            mujoco.mj_forward(model, data)
            renderer.update_scene(data, camera="view")
            views[view] = cv2.resize(
                renderer.render(), (IMAGE_SIZE, IMAGE_SIZE), interpolation=cv2.INTER_AREA
            )
    finally:
        renderer.close()
    return views


@functools.lru_cache(maxsize=N_OBJECTS)
def _fingerprint(index: int) -> str:
    """Hash of everything the pixels depend on: a cache made otherwise is rendered again."""
    recipe = f"{object_xml(index)}\nsupersample={_SUPERSAMPLE}\nmujoco={version('mujoco')}"
    return hashlib.sha256(recipe.encode()).hexdigest()


def _read_cache(path: Path, fingerprint: str) -> np.ndarray | None:
    """The cached views, or None when the file is missing, corrupt, stale or of the wrong shape."""
    try:
        # open the file here: np.load leaks its handle when the zip is truncated
        with open(path, "rb") as file, np.load(file, allow_pickle=False) as archive:
            views = archive["views"]
            cached_fingerprint = str(archive["fingerprint"])
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error):
        return None  # a corrupt file: render again and overwrite it
    if cached_fingerprint != fingerprint:
        return None  # made by another object design, rendering setting or MuJoCo version
    if views.shape != (N_VIEWS, IMAGE_SIZE, IMAGE_SIZE, 3) or views.dtype != np.uint8:
        return None
    return views


def _write_cache(path: Path, views: np.ndarray, fingerprint: str) -> None:
    """Write atomically: a temporary file in the same folder, then ``os.replace``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    descriptor, temporary = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    try:
        with os.fdopen(descriptor, "wb") as file:
            np.savez_compressed(file, views=views, fingerprint=np.array(fingerprint))
            file.flush()
            os.fsync(file.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def object_views(index: int, views: Sequence[int] | None = None) -> np.ndarray:
    """Turntable views of stand-in object ``index``.

    Parameters
    ----------
    index : int
        Object number, 0..99 (COIL-100's object ``i`` is numbered ``i`` in 1..100).
    views : sequence of int, optional
        View numbers in 0..71; view ``v`` shows the object turned by ``5 * v``
        degrees. All 72 views when omitted.

    Returns
    -------
    np.ndarray
        ``(len(views), 128, 128, 3)`` uint8 RGB, black background. A new array.

    Raises
    ------
    ValueError
        If ``index`` is not in 0..99 or a view is not in 0..71.

    Notes
    -----
    The first call for an object renders all of its 72 views and caches them
    (see :func:`cache_dir`) with a fingerprint of the object's MJCF, the
    rendering settings and the MuJoCo version; a missing, corrupt or stale
    cache file is rendered again.
    """
    index = _check_index(index)
    selected = _check_views(views)
    path = cache_dir() / f"obj{index:03d}.npz"
    fingerprint = _fingerprint(index)
    all_views = _read_cache(path, fingerprint)
    if all_views is None:
        all_views = _render_views(index)
        _write_cache(path, all_views, fingerprint)
    return all_views[selected]


def object_image(index: int, view: int = 0) -> np.ndarray:
    """One view of stand-in object ``index``: (128, 128, 3) uint8 RGB (see :func:`object_views`)."""
    return object_views(index, [view])[0]


def object_dataset(n_objects: int = N_OBJECTS, views: Sequence[int] = (0,)) -> np.ndarray:
    """Objects ``0..n_objects-1`` at the given views: (n_objects, len(views), 128, 128, 3) uint8.

    The recognition task of paper section III.C uses all 100 objects with one
    view each, the default.
    """
    if isinstance(n_objects, bool) or not isinstance(n_objects, numbers.Integral):
        raise ValueError(f"n_objects must be an integer in 1..{N_OBJECTS}, got {n_objects!r}")
    if not 1 <= n_objects <= N_OBJECTS:
        raise ValueError(f"n_objects must be in 1..{N_OBJECTS}, got {n_objects!r}")
    selected = _check_views(views)
    return np.stack([object_views(index, selected) for index in range(n_objects)])


def contact_sheet(view: int = 0, tile: int = IMAGE_SIZE) -> np.ndarray:
    """All 100 objects at one view in a 10 x 10 grid of ``tile``-pixel squares, RGB uint8."""
    if isinstance(tile, bool) or not isinstance(tile, numbers.Integral) or tile < 1:
        raise ValueError(f"tile must be a positive number of pixels, got {tile!r}")
    images = object_dataset(N_OBJECTS, [view])[:, 0]
    columns = 10
    rows = N_OBJECTS // columns
    sheet = np.zeros((rows * tile, columns * tile, 3), dtype=np.uint8)
    for index, image in enumerate(images):
        row, column = divmod(index, columns)
        sheet[row * tile : (row + 1) * tile, column * tile : (column + 1) * tile] = cv2.resize(
            image, (tile, tile), interpolation=cv2.INTER_AREA
        )
    return sheet


def main(argv: Sequence[str] | None = None) -> None:
    """``python -m sim.objects --out DIR``: write ``DIR/objects_sheet.png``."""
    parser = argparse.ArgumentParser(
        prog="python -m sim.objects",
        description="Render (or load from the cache) the 100 stand-in objects and write a "
        "contact sheet of one view of each, 10 x 10.",
    )
    parser.add_argument("--out", type=Path, required=True, help="folder for objects_sheet.png")
    parser.add_argument(
        "--view", type=int, default=0, help=f"view 0..{N_VIEWS - 1} to show (default 0)"
    )
    parser.add_argument(
        "--tile",
        type=int,
        default=IMAGE_SIZE,
        help=f"pixels per object in the sheet (default {IMAGE_SIZE})",
    )
    arguments = parser.parse_args(argv)
    started = time.perf_counter()
    sheet = contact_sheet(arguments.view, arguments.tile)
    elapsed = time.perf_counter() - started
    arguments.out.mkdir(parents=True, exist_ok=True)
    path = arguments.out / "objects_sheet.png"
    if not cv2.imwrite(str(path), cv2.cvtColor(sheet, cv2.COLOR_RGB2BGR)):
        raise OSError(f"could not write {path}")
    print(
        f"wrote {path} ({elapsed:.1f} s to render or load {N_OBJECTS} objects; cache {cache_dir()})"
    )


if __name__ == "__main__":
    main()
