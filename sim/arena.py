"""The e-puck visual-servoing arena, composed with ``dm_control.mjcf``.

Paper section III.E and Fig. 8: a square room whose walls and floor are "carpeted with
natural scenes", an obstacle in the middle and a goal box in a corner, "the obstacle and
the goal have different heights and then infrared sensors return different values".
Here (docs/epuck.md, "The arena"):

- interior 0.7 m x 0.7 m, centred on the origin; walls 0.25 m high and 0.02 m thick,
  each carrying one photo (``assets/textures/wall_*.png``, a 2:1 crop shown on a
  0.74 m x 0.25 m face), the floor another; or, with ``walls="mosaic"``, each wall a
  grid of 12 x 4 distinct natural-image tiles (``assets/textures/mosaic/wall_*.png``);
- the obstacle, 0.1 m x 0.1 m x 0.12 m (tall), in the middle;
- the goal, 0.2 m x 0.2 m x 0.045 m (low, lower than the robot's 0.048 m top), flush
  in the +x/+y corner, in a yellow/amber checkerboard (plain yellow gives SIFT almost
  no keypoints), with two checkered posters (visual only, 0.2 m high) on the walls
  behind it so the goal corner shows over the obstacle.

Why the goal is the low box and the walls are 0.25 m: the robot's IR rays rise from
z = 0.033 m (and 0.048 m for the second ring), so a box lower than ~0.035 m is
invisible to every upward ray, and any object as tall as the walls looks like a wall.
With a low goal, the top ring sees the obstacle and the walls (both end the episode
with -1) and never the goal; the main ring sees all three. Walls lower than ~0.25 m
would leave the upper part of most camera images empty sky (the camera, 0.028 m up
with a 37 deg vertical field, sees 0.2 m up at 0.5 m).

That is the training room. :class:`ArenaVariation` changes it for evaluations in rooms the
agent never saw (docs/variations.md): any image file on any wall or the floor, the light's
brightness and colour, a distractor box only the camera sees, the goal moved to another
corner with its posters, the obstacle moved; its defaults build the training room's model
exactly. sim/registration.py names a few such rooms (``VARIATIONS``).

The robot, ``assets/epuck.xml``, is attached at a free-joint attachment frame, so its
elements carry the ``epuck/`` scope (``epuck/ps0``, ``epuck/epuck_camera``). The arena
holds the ``home`` keyframe, the simulation options (4 ms steps, ``implicitfast``,
elliptic cones) and the render settings that keep software rendering fast (320x240
offscreen buffer, no shadows, no multisampling; docs/epuck.md, "The arena").

The model files are found next to the code: ``sim/assets/`` in an installed copy (the
wheel ships the top-level ``assets/`` folder as the package data ``sim.assets``, see
pyproject.toml), ``assets/`` beside ``sim/`` in a source checkout; never from the
working directory.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from sim.rendering import import_mujoco


def _assets_dir() -> Path:
    """The folder holding ``epuck.xml`` and ``textures/``: installed copy first, then checkout."""
    package = Path(__file__).resolve().parent
    installed, checkout = package / "assets", package.parent / "assets"
    return installed if (installed / "epuck.xml").is_file() else checkout


ASSETS_DIR = _assets_dir()
ROBOT_XML = ASSETS_DIR / "epuck.xml"
TEXTURE_DIR = ASSETS_DIR / "textures"

ROBOT_PREFIX = "epuck"
"""Scope of the attached robot's names: ``epuck/ps0``, ``epuck/chassis``, ..."""
ROBOT_BODY_RADIUS = 0.037
"""Radius (m) of the robot's body cylinder, ``chassis_collision`` in ``epuck.xml``."""
ROBOT_BODY_HEIGHT = 0.045
"""Height (m) of that cylinder (tests/test_epuck_assets.py checks both against the file)."""
ROBOT_RGBA = (0.78, 0.8, 0.82, 1.0)
"""Colour of the robot's shell (``body_shell`` in ``epuck.xml``)."""

ARENA_SIZE = 0.7
"""Side of the square interior (m)."""
WALL_HEIGHT = 0.25
WALL_THICKNESS = 0.02
OBSTACLE_SIZE = (0.1, 0.1, 0.12)
"""Full extents (m) of the tall obstacle in the middle."""
GOAL_SIZE = (0.2, 0.2, 0.045)
"""Full extents (m) of the low goal box flush in the +x/+y corner."""
GOAL_RGBA = (0.95, 0.78, 0.05, 1.0)
CHECKER_DARK_RGB = (0.72, 0.45, 0.0)
"""The goal's checkerboard (MuJoCo's builtin ``checker`` texture) alternates
``GOAL_RGBA`` yellow with this amber: the corners give SIFT keypoints, and any patch of
it, averaged, is still a saturated yellow that nothing else in the room shows, so a
colour word reads the goal as itself (yellow with black averaged to the brown of the
cat photo; docs/epuck.md)."""
GOAL_CHECKER_SQUARE = 0.0225
"""Side (m) of a checker square: two rows of squares up the goal's 0.045 m faces."""
CHECKER = "checker"
"""``ArenaObject.texture`` of the objects that wear the goal's checkerboard."""
POSTER_HEIGHT = 0.2
"""Height (m) of the two checkered posters on the walls of the goal corner, each as wide
as the goal: they show the goal's direction over the obstacle from anywhere."""
POSTER_THICKNESS = 0.002
OBSTACLE_RGBA = (0.12, 0.3, 0.85, 1.0)
TIMESTEP = 0.004
CAMERA_WIDTH = 320
CAMERA_HEIGHT = 240
ROBOT_CAMERA = f"{ROBOT_PREFIX}/epuck_camera"
OVERHEAD_CAMERA = "overhead"
HOME_POSE = (-0.2, -0.2, math.pi / 4)
"""(x, y, yaw) of the ``home`` keyframe: a free corner, facing the obstacle (in the training
room; :attr:`ArenaVariation.home_pose` where the goal moves)."""


WALL_STYLES = ("photos", "mosaic")
"""What the walls show: ``"photos"`` (the default), one photo per wall; ``"mosaic"``, per
wall a grid of distinct tiles cut from many photos, each with its own colour gain
(experiments/make_textures.py; docs/epuck.md, "The arena")."""
WALL_SIDES = ("north", "east", "south", "west")
WALL_YAWS = {"north": 0.0, "east": -math.pi / 2, "south": math.pi, "west": math.pi / 2}
"""Yaw of each wall's box (and of a poster on it): its local -y face, where MuJoCo shows a
2-D texture upright and unmirrored, then faces into the arena."""
MOSAIC_SUBDIR = "mosaic"
"""Folder of the mosaic walls' textures under ``assets/textures/``."""


def check_walls(walls: str) -> str:
    """Return ``walls`` if it names a wall style of ``WALL_STYLES``, else raise ValueError."""
    if walls not in WALL_STYLES:
        raise ValueError(f"walls must be one of {WALL_STYLES}, got {walls!r}")
    return walls


def wall_texture(side: str, walls: str = "photos") -> str:
    """The PNG, relative to ``assets/textures/``, of the wall on ``side`` in style ``walls``."""
    check_walls(walls)
    name = f"wall_{side}.png"
    return name if walls == "photos" else f"{MOSAIC_SUBDIR}/{name}"


GOAL_CORNERS = {
    "north-east": (1, 1),
    "north-west": (-1, 1),
    "south-east": (1, -1),
    "south-west": (-1, -1),
}
"""Where the goal can stand: corner -> the signs of its centre's (x, y) (north is +y, east
+x). The training room's goal is in the ``"north-east"`` corner."""
HEADLIGHT_AMBIENT = 0.45
HEADLIGHT_DIFFUSE = 0.35
SUN_DIFFUSE = 0.45
"""The training room's light: the headlight's ambient and diffuse and the sun's diffuse
intensity, grey (the same in red, green and blue); :class:`ArenaVariation` scales and
tints all three."""
MAX_LIGHT_BRIGHTNESS = 2.0
"""Largest light factor (at 1.25 the faces the light meets head-on already saturate)."""
DISTRACTOR = "distractor"
"""Name of the distractor box (:class:`Distractor`)."""
VARIATION_TEXTURE_SUBDIR = "variations"
"""Folder under ``assets/textures/`` of the images the named variations show
(sim/registration.py ``VARIATIONS``; experiments/make_textures.py makes them)."""


def footprint_gap(x: float, y: float, centre: Sequence[float], size: Sequence[float]) -> float:
    """Horizontal distance from (x, y) to the footprint of an axis-aligned box (0 inside)."""
    dx = max(abs(x - centre[0]) - size[0] / 2, 0.0)
    dy = max(abs(y - centre[1]) - size[1] / 2, 0.0)
    return math.hypot(dx, dy)


_SLACK = 1e-9
"""Rounding allowed in the placement checks (0.32 + 0.03 is 0.35000000000000003)."""


def _inside_arena(centre: Sequence[float], size: Sequence[float]) -> bool:
    """The footprint of a box of full extents ``size`` at ``centre`` lies within the interior."""
    return all(
        abs(c) + s / 2 <= ARENA_SIZE / 2 + _SLACK for c, s in zip(centre, size[:2], strict=True)
    )


def _footprints_overlap(centre_a, size_a, centre_b, size_b) -> bool:
    """Two axis-aligned footprints share area (touching is not overlapping)."""
    return all(
        abs(a - b) < (extent_a + extent_b) / 2 - _SLACK
        for a, b, extent_a, extent_b in zip(
            centre_a[:2], centre_b[:2], size_a[:2], size_b[:2], strict=True
        )
    )


def _finite_numbers(what: str, value, count: int) -> tuple[float, ...]:
    """``value`` as ``count`` finite floats, or a one-line ValueError naming ``what``."""
    try:
        numbers = tuple(float(item) for item in value)
    except (TypeError, ValueError):
        numbers = ()
    if len(numbers) != count or not all(math.isfinite(number) for number in numbers):
        raise ValueError(f"{what} must be {count} finite numbers, got {value!r}")
    return numbers


def read_image(path, what: str) -> np.ndarray:
    """The image file at ``path`` as a BGR ``uint8`` array (any format and size OpenCV reads),
    or a one-line ValueError naming ``what`` and the fix."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what}: no file {path}; give the path of an image file (PNG, JPEG, ...)")
    image = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError(
            f"{what}: {path} cannot be read as an image; give a readable PNG, JPEG, BMP, TIFF or WebP file"
        )
    return image


@dataclass(frozen=True)
class Distractor:
    """A box that only shows (:attr:`ArenaVariation.distractor`): the camera sees it, nothing else.

    It is built as a MuJoCo site, not a geom: a site has no contacts, and the IR
    rangefinders' rays meet geoms only (a rangefinder takes no geom-group filter, so a geom
    in any group would read as an object and end episodes). The robot neither senses nor
    bumps into it and drives through it; only its camera image changes. Start poses do
    not avoid it, so a room with a distractor keeps the training room's starts.
    """

    rgb: tuple[float, float, float]
    """Colour, each channel in [0, 1]."""
    size: tuple[float, float, float]
    """Full extents (m): x, y and height; it stands on the floor."""
    position: tuple[float, float]
    """Centre of its footprint (m), which must lie inside the arena."""

    def __post_init__(self):
        rgb = _finite_numbers("the distractor's rgb", self.rgb, 3)
        size = _finite_numbers("the distractor's size", self.size, 3)
        position = _finite_numbers("the distractor's position", self.position, 2)
        if not all(0.0 <= channel <= 1.0 for channel in rgb):
            raise ValueError(f"the distractor's rgb must lie in [0, 1], got {rgb}")
        if not (
            all(0.0 < extent <= ARENA_SIZE for extent in size[:2]) and 0.0 < size[2] <= WALL_HEIGHT
        ):
            raise ValueError(
                f"the distractor's size must lie in (0, {ARENA_SIZE}] x (0, {ARENA_SIZE}] x "
                f"(0, {WALL_HEIGHT}] m, got {size}"
            )
        if not _inside_arena(position, size):
            raise ValueError(
                f"the distractor at {position} of size {size[:2]} reaches out of the arena; keep "
                f"|x| + sx/2 and |y| + sy/2 at most {ARENA_SIZE / 2} m"
            )
        for name, value in (("rgb", rgb), ("size", size), ("position", position)):
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class ArenaVariation:
    """How a room differs from the training room; the defaults are the training room.

    With the defaults, :func:`build_arena` builds exactly the training room's model (the
    same XML; tests/test_arena_variations.py pins it). Every value is checked here, each
    with a one-line ValueError naming it and the fix (docs/variations.md).

    - ``wall_images``: ``{side: image file}`` for any of ``WALL_SIDES``, in place of that
      wall's texture: any format OpenCV reads, any size. MuJoCo stretches the image over
      the 0.74 m x 0.25 m face: the shipped walls are 2:1 crops shown twice as stretched
      across as up, and an image of another aspect ratio is stretched to the face likewise;
    - ``floor_image``: an image file for the floor, stretched over its 0.74 m x 0.74 m;
    - ``light_brightness``: a factor in (0, ``MAX_LIGHT_BRIGHTNESS``] on the headlight's
      ambient and diffuse and the sun's diffuse intensity (1: the training room's);
    - ``light_colour``: an RGB tint in [0, 1]^3 multiplying them (white: the training room's);
    - ``distractor``: a :class:`Distractor` (or a mapping of its fields), or None;
    - ``goal_corner``: one of ``GOAL_CORNERS``; the goal's two posters move to the walls
      behind it and the ``home`` keyframe to the corner opposite (:attr:`home_pose`);
    - ``obstacle_position``: (x, y) of the obstacle's centre: inside the arena, not
      overlapping the goal nor the robot's body at the home pose.

    Image paths are kept absolute, so the images are read wherever the room is built.
    """

    wall_images: Mapping[str, str | Path] = field(default_factory=dict)
    floor_image: str | Path | None = None
    light_brightness: float = 1.0
    light_colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    distractor: Distractor | Mapping | None = None
    goal_corner: str = "north-east"
    obstacle_position: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self):
        normal = {
            "wall_images": _checked_wall_images(self.wall_images),
            "floor_image": None
            if self.floor_image is None
            else _checked_image(self.floor_image, "the floor's image"),
            "light_brightness": _checked_brightness(self.light_brightness),
            "light_colour": _checked_colour(self.light_colour),
            "distractor": _checked_distractor(self.distractor),
            "goal_corner": _checked_corner(self.goal_corner),
        }
        for name, value in normal.items():
            object.__setattr__(self, name, value)
        # Last: the obstacle is checked against the goal's corner and the home pose.
        object.__setattr__(
            self, "obstacle_position", self._checked_obstacle(self.obstacle_position)
        )

    @property
    def goal_centre(self) -> tuple[float, float]:
        """(x, y) of the goal's centre, flush in :attr:`goal_corner`."""
        sign_x, sign_y = GOAL_CORNERS[self.goal_corner]
        corner = ARENA_SIZE / 2
        return sign_x * (corner - GOAL_SIZE[0] / 2), sign_y * (corner - GOAL_SIZE[1] / 2)

    @property
    def home_pose(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the ``home`` keyframe: ``HOME_POSE`` mirrored into the corner
        opposite the goal (so a goal moved to the home corner never covers it), facing the
        room's centre; ``HOME_POSE`` itself in the training room."""
        sign_x, sign_y = GOAL_CORNERS[self.goal_corner]
        x, y, _ = HOME_POSE
        return sign_x * x, sign_y * y, math.atan2(sign_y, sign_x)

    def _checked_obstacle(self, position) -> tuple[float, float]:
        x, y = _finite_numbers("obstacle_position", position, 2)
        home_x, home_y, _ = self.home_pose
        if not _inside_arena((x, y), OBSTACLE_SIZE):
            limit = ARENA_SIZE / 2 - OBSTACLE_SIZE[0] / 2
            raise ValueError(
                f"obstacle_position {(x, y)} puts the obstacle out of the arena; keep |x| and |y| "
                f"at most {limit:g} m"
            )
        if _footprints_overlap((x, y), OBSTACLE_SIZE, self.goal_centre, GOAL_SIZE):
            apart = (OBSTACLE_SIZE[0] + GOAL_SIZE[0]) / 2
            goal_x, goal_y = self.goal_centre
            raise ValueError(
                f"obstacle_position {(x, y)} overlaps the goal in the {self.goal_corner} corner; "
                f"keep it at least {apart:g} m from the goal's centre ({goal_x:g}, {goal_y:g}) in x or y"
            )
        if footprint_gap(home_x, home_y, (x, y), OBSTACLE_SIZE) < ROBOT_BODY_RADIUS:
            raise ValueError(
                f"obstacle_position {(x, y)} overlaps the robot at its home pose ({home_x:g}, "
                f"{home_y:g}); keep the obstacle's edges at least {ROBOT_BODY_RADIUS} m from it"
            )
        return x, y


def _checked_image(path, what: str) -> Path:
    read_image(path, what)
    return Path(path).resolve()


def _checked_wall_images(images) -> dict[str, Path]:
    if not isinstance(images, Mapping):
        raise ValueError(
            f"wall_images must map wall sides to image files, e.g. {{'north': 'my.png'}}, got {images!r}"
        )
    unknown = sorted(str(side) for side in set(images) - set(WALL_SIDES))
    if unknown:
        raise ValueError(
            f"wall_images has no side {unknown[0]!r}; the sides are {', '.join(WALL_SIDES)}"
        )
    return {
        side: _checked_image(images[side], f"the {side} wall's image")
        for side in WALL_SIDES
        if side in images
    }


def _checked_brightness(value) -> float:
    try:
        brightness = float(value)
    except (TypeError, ValueError):
        brightness = math.nan
    if not 0.0 < brightness <= MAX_LIGHT_BRIGHTNESS:
        raise ValueError(
            f"light_brightness must lie in (0, {MAX_LIGHT_BRIGHTNESS:g}] (1 is the training room's light), got {value!r}"
        )
    return brightness


def _checked_colour(value) -> tuple[float, float, float]:
    colour = _finite_numbers("light_colour", value, 3)
    if not (all(0.0 <= channel <= 1.0 for channel in colour) and max(colour) > 0.0):
        raise ValueError(
            f"light_colour must be an RGB tint in [0, 1]^3, not black ((1, 1, 1) is the training "
            f"room's white), got {colour}"
        )
    return colour


def _checked_distractor(value) -> Distractor | None:
    if value is None or isinstance(value, Distractor):
        return value
    if isinstance(value, Mapping) and set(value) == {"rgb", "size", "position"}:
        return Distractor(**value)
    raise ValueError(
        f"distractor must be a Distractor or a mapping of its rgb, size and position, got {value!r}"
    )


def _checked_corner(value) -> str:
    if not (isinstance(value, str) and value in GOAL_CORNERS):
        raise ValueError(f"goal_corner must be one of {', '.join(GOAL_CORNERS)}, got {value!r}")
    return value


TRAINING_ROOM = ArenaVariation()
"""The room the project trains in: no variation."""


@dataclass(frozen=True)
class ArenaObject:
    """A static part of the arena, in the terms :func:`arena_description` reports."""

    name: str
    shape: str
    """``"box"`` or ``"plane"``."""
    position: tuple[float, float, float]
    """Centre (m)."""
    size: tuple[float, float, float]
    """Full extents (m); a plane's third extent is 0."""
    yaw: float
    """Rotation about +z (rad)."""
    rgba: tuple[float, float, float, float]
    texture: str | None
    """PNG file under ``assets/textures/`` shown on the object (a relative path), the
    absolute path of an image file of :class:`ArenaVariation`, ``CHECKER`` for the goal's
    checkerboard, or None."""


def _walls(walls: str, images: Mapping[str, Path]) -> tuple[ArenaObject, ...]:
    # Every wall is the same box turned by its yaw (WALL_YAWS) to face into the arena.
    half = ARENA_SIZE / 2 + WALL_THICKNESS / 2
    length = ARENA_SIZE + 2 * WALL_THICKNESS
    size = (length, WALL_THICKNESS, WALL_HEIGHT)
    centres = {
        "north": (0.0, half),
        "east": (half, 0.0),
        "south": (0.0, -half),
        "west": (-half, 0.0),
    }
    return tuple(
        ArenaObject(
            name=f"wall_{side}",
            shape="box",
            position=(*centres[side], WALL_HEIGHT / 2),
            size=size,
            yaw=WALL_YAWS[side],
            rgba=(1.0, 1.0, 1.0, 1.0),
            texture=str(images[side]) if side in images else wall_texture(side, walls),
        )
        for side in WALL_SIDES
    )


def arena_objects(
    walls: str = "photos", variation: ArenaVariation | None = None
) -> tuple[ArenaObject, ...]:
    """The floor, the four walls (in style ``walls``, of ``WALL_STYLES``), the obstacle, the
    goal, its two posters and, if ``variation`` has one, the distractor: the training room
    changed by ``variation`` (None: unchanged)."""
    check_walls(walls)
    variation = variation or TRAINING_ROOM
    floor_side = ARENA_SIZE + 2 * WALL_THICKNESS
    floor = ArenaObject(
        "floor",
        "plane",
        (0.0, 0.0, 0.0),
        (floor_side, floor_side, 0.0),
        0.0,
        (1.0, 1.0, 1.0, 1.0),
        "floor.png" if variation.floor_image is None else str(variation.floor_image),
    )
    obstacle = ArenaObject(
        "obstacle",
        "box",
        (*variation.obstacle_position, OBSTACLE_SIZE[2] / 2),
        OBSTACLE_SIZE,
        0.0,
        OBSTACLE_RGBA,
        None,
    )
    goal = ArenaObject(
        "goal",
        "box",
        (*variation.goal_centre, GOAL_SIZE[2] / 2),
        GOAL_SIZE,
        0.0,
        (1.0, 1.0, 1.0, 1.0),
        CHECKER,
    )
    distractor = () if variation.distractor is None else (_distractor(variation.distractor),)
    return (
        floor, *_walls(walls, variation.wall_images), obstacle, goal,
        *_posters(variation.goal_corner), *distractor,
    )  # fmt: skip


def _posters(goal_corner: str) -> tuple[ArenaObject, ...]:
    # Flush on the inner faces of the two walls behind the goal, above it; visual only
    # (build_arena gives them no collisions), out of every IR ray's reach.
    sign_x, sign_y = GOAL_CORNERS[goal_corner]
    half = ARENA_SIZE / 2
    along = half - GOAL_SIZE[0] / 2
    inset = half - POSTER_THICKNESS / 2
    size = (GOAL_SIZE[0], POSTER_THICKNESS, POSTER_HEIGHT)
    behind_y = "north" if sign_y > 0 else "south"
    behind_x = "east" if sign_x > 0 else "west"
    return tuple(
        ArenaObject(
            f"goal_poster_{side}",
            "box",
            (x, y, POSTER_HEIGHT / 2),
            size,
            WALL_YAWS[side],
            (1.0,) * 4,
            CHECKER,
        )
        for side, (x, y) in (
            (behind_y, (sign_x * along, sign_y * inset)),
            (behind_x, (sign_x * inset, sign_y * along)),
        )
    )


def _distractor(distractor: Distractor) -> ArenaObject:
    height = distractor.size[2]
    return ArenaObject(
        DISTRACTOR,
        "box",
        (*distractor.position, height / 2),
        distractor.size,
        0.0,
        (*distractor.rgb, 1.0),
        None,
    )


def arena_description(walls: str = "photos", variation: ArenaVariation | None = None) -> list[dict]:
    """The arena (walls in style ``walls``, changed by ``variation``) and the robot's body,
    for drawing them elsewhere (e.g. Foxglove's 3D panel).

    Returns
    -------
    list of dict
        One dict per static object, then one for the robot's body, each with ``name``,
        ``shape`` (``"box"``, ``"plane"`` or ``"cylinder"``), ``frame``, ``position``
        ``[x, y, z]`` of the centre (m), ``size`` full extents ``[sx, sy, sz]`` (m; 0
        height for the floor plane), ``yaw`` (rad, about +z) and ``rgba`` (textured
        objects report white). The static objects are in the ``"world"`` frame; the
        robot, named and framed ``ROBOT_PREFIX`` (``"epuck"``), is a cylinder of radius
        ``ROBOT_BODY_RADIUS`` and height ``ROBOT_BODY_HEIGHT`` placed in the robot's own
        frame (origin on the floor under the axle centre, x forward), which moves with
        the robot. Plain Python floats, JSON-ready.
    """
    static = [
        {
            "name": item.name,
            "shape": item.shape,
            "frame": "world",
            "position": [float(value) for value in item.position],
            "size": [float(value) for value in item.size],
            "yaw": float(item.yaw),
            "rgba": [float(value) for value in item.rgba],
        }
        for item in arena_objects(walls, variation)
    ]
    diameter = 2 * ROBOT_BODY_RADIUS
    robot = {
        "name": ROBOT_PREFIX,
        "shape": "cylinder",
        "frame": ROBOT_PREFIX,
        "position": [0.0, 0.0, ROBOT_BODY_HEIGHT / 2],
        "size": [diameter, diameter, ROBOT_BODY_HEIGHT],
        "yaw": 0.0,
        "rgba": list(ROBOT_RGBA),
    }
    return [*static, robot]


def _yaw_quaternion(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


def home_qpos(pose: tuple[float, float, float] = HOME_POSE) -> list[float]:
    """``qpos`` of the ``home`` keyframe at ``pose`` (x, y, yaw): robot free joint (7) then
    the two wheels."""
    x, y, yaw = pose
    return [x, y, 0.0, *_yaw_quaternion(yaw), 0.0, 0.0]


def _light(intensity: float, variation: ArenaVariation) -> list[float]:
    """An RGB light intensity of the training room, scaled and tinted by ``variation``."""
    return [intensity * variation.light_brightness * channel for channel in variation.light_colour]


def _texture_file(texture: str):
    """A texture's ``file``: a shipped PNG (relative to ``TEXTURE_DIR``) by its path, as the
    training room has always named it; a variation's image file (absolute, any format)
    re-encoded as a PNG asset, since MuJoCo reads no JPEG, BMP, ..."""
    if not Path(texture).is_absolute():
        return str(TEXTURE_DIR / texture)
    from dm_control import mjcf

    _, png = cv2.imencode(".png", read_image(texture, texture))
    return mjcf.Asset(png.tobytes(), ".png")


def _add_object(arena, item: ArenaObject) -> None:
    """Add ``item`` to ``arena``'s world body: a geom, or a site for the distractor."""
    size = (
        [item.size[0] / 2, item.size[1] / 2, 0.05]
        if item.shape == "plane"
        else [e / 2 for e in item.size]
    )
    placement = {"pos": list(item.position), "quat": _yaw_quaternion(item.yaw)}
    if item.name == DISTRACTOR:  # a site: drawn by the camera, met by no ray and no contact
        arena.worldbody.add(
            "site", name=item.name, type=item.shape, rgba=list(item.rgba), size=size, **placement
        )
        return
    geom_options = {"name": item.name, "type": item.shape, "rgba": list(item.rgba)}
    if item.name.startswith("goal_poster_"):
        geom_options.update(contype=0, conaffinity=0)
    if item.texture == CHECKER:
        geom_options["material"] = CHECKER
    elif item.texture is not None:
        arena.asset.add("texture", name=item.name, type="2d", file=_texture_file(item.texture))
        arena.asset.add(
            "material",
            name=item.name,
            texture=item.name,
            texrepeat=[1, 1],
            texuniform=False,
            specular=0.0,
            shininess=0.0,
        )
        geom_options["material"] = item.name
    arena.worldbody.add("geom", size=size, **placement, **geom_options)


def build_arena(walls: str = "photos", variation: ArenaVariation | None = None):
    """Compose the arena and the attached e-puck as a ``dm_control.mjcf`` model.

    Parameters
    ----------
    walls : str
        What the walls show, one of ``WALL_STYLES``: ``"photos"`` (default) or ``"mosaic"``.
    variation : ArenaVariation, optional
        How the room differs from the training room (images, light, distractor, goal and
        obstacle places); None or the defaults build the training room.

    Returns
    -------
    dm_control.mjcf.RootElement
        The arena; compile it with :func:`load_arena_model`.
    """
    objects = arena_objects(walls, variation)  # checks ``walls`` first
    variation = variation or TRAINING_ROOM
    import_mujoco()  # select the GL backend before dm_control imports mujoco
    from dm_control import mjcf

    arena = mjcf.RootElement(model="epuck_arena")
    arena.option.timestep = TIMESTEP
    arena.option.integrator = "implicitfast"
    arena.option.cone = "elliptic"
    offscreen = getattr(arena.visual, "global")  # "global" is a Python keyword
    offscreen.offwidth = CAMERA_WIDTH
    offscreen.offheight = CAMERA_HEIGHT
    arena.visual.quality.shadowsize = 0
    arena.visual.quality.offsamples = 0
    # Near plane = znear * extent = 2 mm: the robot camera sits 1 mm ahead of the body
    # and 28 mm above the floor, and must still see a wall a few millimetres away.
    arena.statistic.extent = 1.0
    arena.statistic.center = [0.0, 0.0, 0.1]
    arena.visual.map.znear = 0.002
    arena.visual.map.zfar = 5.0
    arena.visual.headlight.ambient = _light(HEADLIGHT_AMBIENT, variation)
    arena.visual.headlight.diffuse = _light(HEADLIGHT_DIFFUSE, variation)
    arena.visual.headlight.specular = [0.0, 0.0, 0.0]

    arena.asset.add(
        "texture",
        name="sky",
        type="skybox",
        builtin="gradient",
        rgb1=[0.75, 0.85, 0.95],
        rgb2=[0.35, 0.45, 0.6],
        width=64,
        height=64,
    )
    # 2 x 2 squares per texture cell, repeated per metre (texuniform) so the squares keep
    # their size on every face.
    arena.asset.add(
        "texture",
        name=CHECKER,
        type="2d",
        builtin="checker",
        rgb1=list(GOAL_RGBA[:3]),
        rgb2=list(CHECKER_DARK_RGB),
        width=64,
        height=64,
    )
    repeat = 1.0 / (2 * GOAL_CHECKER_SQUARE)
    arena.asset.add(
        "material",
        name=CHECKER,
        texture=CHECKER,
        texrepeat=[repeat, repeat],
        texuniform=True,
        specular=0.0,
        shininess=0.0,
    )
    for item in objects:
        _add_object(arena, item)

    arena.worldbody.add(
        "light",
        name="sun",
        directional=True,
        castshadow=False,
        pos=[0, 0, 2],
        dir=[0.3, 0.2, -1],
        diffuse=_light(SUN_DIFFUSE, variation),
        specular=[0, 0, 0],
    )
    # Looks straight down; 50 deg vertical field covers the wall tops at +-0.54 m.
    arena.worldbody.add(
        "camera", name=OVERHEAD_CAMERA, pos=[0, 0, 1.45], xyaxes=[1, 0, 0, 0, 1, 0], fovy=50
    )

    robot = mjcf.from_path(str(ROBOT_XML))
    robot.model = ROBOT_PREFIX
    attachment_frame = arena.attach(robot)
    attachment_frame.add("freejoint")
    arena.keyframe.add("key", name="home", qpos=home_qpos(variation.home_pose))
    return arena


def load_arena_model(walls: str = "photos", variation: ArenaVariation | None = None):
    """Compile the arena with the e-puck (walls in style ``walls``, the room changed by
    ``variation``) into a ``mujoco.MjModel``."""
    mujoco = import_mujoco()
    arena = build_arena(walls, variation)
    return mujoco.MjModel.from_xml_string(arena.to_xml_string(), assets=arena.get_assets())
