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
from dataclasses import dataclass
from pathlib import Path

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
"""(x, y, yaw) of the ``home`` keyframe: a free corner, facing the obstacle."""


WALL_STYLES = ("photos", "mosaic")
"""What the walls show: ``"photos"`` (the default), one photo per wall; ``"mosaic"``, per
wall a grid of distinct tiles cut from many photos, each with its own colour gain
(experiments/make_textures.py; docs/epuck.md, "The arena")."""
WALL_SIDES = ("north", "east", "south", "west")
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
    """PNG file under ``assets/textures/`` shown on the object, ``CHECKER`` for the goal's
    checkerboard, or None."""


def _walls(walls: str) -> tuple[ArenaObject, ...]:
    # Every wall is the same box turned by its yaw so that its local -y face, where
    # MuJoCo shows a 2-D texture upright and unmirrored, faces into the arena.
    half = ARENA_SIZE / 2 + WALL_THICKNESS / 2
    length = ARENA_SIZE + 2 * WALL_THICKNESS
    size = (length, WALL_THICKNESS, WALL_HEIGHT)
    placements = {  # in the order of WALL_SIDES
        "north": ((0.0, half), 0.0),
        "east": ((half, 0.0), -math.pi / 2),
        "south": ((0.0, -half), math.pi),
        "west": ((-half, 0.0), math.pi / 2),
    }
    return tuple(
        ArenaObject(
            name=f"wall_{side}",
            shape="box",
            position=(x, y, WALL_HEIGHT / 2),
            size=size,
            yaw=yaw,
            rgba=(1.0, 1.0, 1.0, 1.0),
            texture=wall_texture(side, walls),
        )
        for side, ((x, y), yaw) in placements.items()
    )


def arena_objects(walls: str = "photos") -> tuple[ArenaObject, ...]:
    """The floor, the four walls (in style ``walls``, of ``WALL_STYLES``), the obstacle and
    the goal."""
    check_walls(walls)
    floor_side = ARENA_SIZE + 2 * WALL_THICKNESS
    floor = ArenaObject(
        "floor",
        "plane",
        (0.0, 0.0, 0.0),
        (floor_side, floor_side, 0.0),
        0.0,
        (1.0, 1.0, 1.0, 1.0),
        "floor.png",
    )
    obstacle = ArenaObject(
        "obstacle",
        "box",
        (0.0, 0.0, OBSTACLE_SIZE[2] / 2),
        OBSTACLE_SIZE,
        0.0,
        OBSTACLE_RGBA,
        None,
    )
    corner = ARENA_SIZE / 2
    goal = ArenaObject(
        "goal",
        "box",
        (corner - GOAL_SIZE[0] / 2, corner - GOAL_SIZE[1] / 2, GOAL_SIZE[2] / 2),
        GOAL_SIZE,
        0.0,
        (1.0, 1.0, 1.0, 1.0),
        CHECKER,
    )
    return (floor, *_walls(walls), obstacle, goal, *_posters())


def _posters() -> tuple[ArenaObject, ...]:
    # Flush on the inner faces of the north and east walls, behind and above the goal;
    # visual only (build_arena gives them no collisions), out of every IR ray's reach.
    half = ARENA_SIZE / 2
    along = half - GOAL_SIZE[0] / 2
    inset = half - POSTER_THICKNESS / 2
    size = (GOAL_SIZE[0], POSTER_THICKNESS, POSTER_HEIGHT)
    return tuple(
        ArenaObject(
            f"goal_poster_{side}", "box", (x, y, POSTER_HEIGHT / 2), size, yaw, (1.0,) * 4, CHECKER
        )
        for side, (x, y), yaw in (
            ("north", (along, inset), 0.0),
            ("east", (inset, along), -math.pi / 2),
        )
    )


def arena_description() -> list[dict]:
    """The arena and the robot's body, for drawing them elsewhere (e.g. Foxglove's 3D panel).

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
        for item in arena_objects()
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


def home_qpos() -> list[float]:
    """``qpos`` of the ``home`` keyframe: robot free joint (7) then the two wheels."""
    x, y, yaw = HOME_POSE
    return [x, y, 0.0, *_yaw_quaternion(yaw), 0.0, 0.0]


def build_arena(walls: str = "photos"):
    """Compose the arena and the attached e-puck as a ``dm_control.mjcf`` model.

    Parameters
    ----------
    walls : str
        What the walls show, one of ``WALL_STYLES``: ``"photos"`` (default) or ``"mosaic"``.

    Returns
    -------
    dm_control.mjcf.RootElement
        The arena; compile it with :func:`load_arena_model`.
    """
    objects = arena_objects(walls)  # checks ``walls`` first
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
    arena.visual.headlight.ambient = [0.45, 0.45, 0.45]
    arena.visual.headlight.diffuse = [0.35, 0.35, 0.35]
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
        geom_options = {"name": item.name, "type": item.shape, "rgba": list(item.rgba)}
        if item.name.startswith("goal_poster_"):
            geom_options.update(contype=0, conaffinity=0)
        if item.texture == CHECKER:
            geom_options["material"] = CHECKER
        elif item.texture is not None:
            arena.asset.add(
                "texture", name=item.name, type="2d", file=str(TEXTURE_DIR / item.texture)
            )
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
        if item.shape == "plane":
            geom_options["size"] = [item.size[0] / 2, item.size[1] / 2, 0.05]
        else:
            geom_options["size"] = [extent / 2 for extent in item.size]
        arena.worldbody.add(
            "geom", pos=list(item.position), quat=_yaw_quaternion(item.yaw), **geom_options
        )

    arena.worldbody.add(
        "light",
        name="sun",
        directional=True,
        castshadow=False,
        pos=[0, 0, 2],
        dir=[0.3, 0.2, -1],
        diffuse=[0.45, 0.45, 0.45],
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
    arena.keyframe.add("key", name="home", qpos=home_qpos())
    return arena


def load_arena_model(walls: str = "photos"):
    """Compile the arena with the e-puck (walls in style ``walls``) into a ``mujoco.MjModel``."""
    mujoco = import_mujoco()
    arena = build_arena(walls)
    return mujoco.MjModel.from_xml_string(arena.to_xml_string(), assets=arena.get_assets())
