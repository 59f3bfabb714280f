"""The command-line flags of a changed room (docs/variations.md): ``--variant NAME`` and one
flag per option of ``sim.arena.ArenaVariation``, for the commands that run a policy in a
room it was not trained in.

Every flag's value is checked as it is read, over ``--variant``'s options and the flags
before it (``--goal-corner`` before ``--obstacle-position``, so that an obstacle is checked
against the moved goal); a bad one is refused in one line naming the flag (exit 2).
"""

from __future__ import annotations

import argparse
import json

from experiments.runkit import refuse
from learner.jsonable import to_jsonable
from sim.arena import GOAL_CORNERS, MAX_LIGHT_BRIGHTNESS, WALL_SIDES, ArenaVariation
from sim.registration import VARIATIONS, variation


def variations_table() -> str:
    """The named variations, one line each: name, group and what changes (for ``--help``)."""
    rows = [f"  {row.name:<18} {row.group:<16} {row.description}" for row in VARIATIONS]
    return "named variations (--variant NAME; sim/registration.py VARIATIONS):\n" + "\n".join(rows)


def add_room_arguments(parser: argparse.ArgumentParser) -> None:
    """The ``--variant`` flag and one flag per room option, as plain text (checked by
    :func:`room_options`, so that a bad value is refused in one line)."""
    group = parser.add_argument_group("the changed room (docs/variations.md); combine freely")
    group.add_argument("--variant", metavar="NAME", help="a named variation (listed below)")
    group.add_argument(
        "--wall-image",
        action="append",
        default=[],
        metavar="SIDE=FILE",
        help=f"show image FILE on the wall SIDE ({', '.join(WALL_SIDES)}); any format OpenCV reads, "
        "any size (stretched over the 0.74 m x 0.25 m face); repeatable",
    )
    group.add_argument(
        "--floor-image", metavar="FILE", help="show image FILE on the floor (stretched)"
    )
    group.add_argument(
        "--light-brightness",
        metavar="F",
        help=f"a factor in (0, {MAX_LIGHT_BRIGHTNESS:g}] on the light (training room: 1)",
    )
    group.add_argument(
        "--light-colour",
        metavar="R,G,B",
        help="an RGB tint of the light, each in [0, 1] (training room: 1,1,1)",
    )
    group.add_argument(
        "--distractor",
        metavar="R,G,B,SX,SY,SZ,X,Y",
        help="add a box only the camera sees: colour R,G,B in [0, 1], full size SX,SY,SZ m, "
        "footprint centred at X,Y m inside the arena",
    )
    group.add_argument(
        "--goal-corner",
        metavar="CORNER",
        help=f"move the goal and its posters to CORNER: {', '.join(GOAL_CORNERS)} (training room: north-east)",
    )
    group.add_argument(
        "--obstacle-position",
        metavar="X,Y",
        help="move the obstacle's centre to X,Y m, clear of the goal and the home pose (training room: 0,0; "
        "a negative X takes '=': --obstacle-position=-0.2,0.1)",
    )


def _numbers(text: str, count: int) -> tuple[float, ...]:
    try:
        numbers = tuple(float(part) for part in text.split(","))
    except ValueError:
        numbers = ()
    if len(numbers) != count:
        raise ValueError(f"expected {count} comma-separated number{'s' * (count > 1)}")
    return numbers


def _wall_image(text: str, options: dict) -> dict:
    side, equals, path = text.partition("=")
    if not (equals and path):
        raise ValueError("expected SIDE=FILE, e.g. north=my_photo.jpg")
    return {"wall_images": {**options.get("wall_images", {}), side: path}}


def _distractor(text: str, options: dict) -> dict:
    numbers = _numbers(text, 8)
    return {"distractor": {"rgb": numbers[:3], "size": numbers[3:6], "position": numbers[6:]}}


_FLAGS = (  # flag, its argparse dest, the options its text sets (given the options so far)
    ("--floor-image", "floor_image", lambda text, options: {"floor_image": text}),
    (
        "--light-brightness",
        "light_brightness",
        lambda text, options: {"light_brightness": _numbers(text, 1)[0]},
    ),
    ("--light-colour", "light_colour", lambda text, options: {"light_colour": _numbers(text, 3)}),
    ("--distractor", "distractor", _distractor),
    ("--goal-corner", "goal_corner", lambda text, options: {"goal_corner": text}),
    (
        "--obstacle-position",
        "obstacle_position",
        lambda text, options: {"obstacle_position": _numbers(text, 2)},
    ),
)


def room_options(args: argparse.Namespace) -> dict:
    """The ``EpuckServoEnv`` keyword arguments of the room the flags ask for: ``--variant``'s
    options, then each flag's over them; ``{}`` for the training room. Refuses a bad value
    in one line naming its flag."""
    options = {}
    if args.variant is not None:
        try:
            options = dict(variation(args.variant).options)
        except ValueError as error:
            refuse(f"--variant: {error}")
    given = [("--wall-image", text, _wall_image) for text in args.wall_image] + [
        (flag, getattr(args, dest), parse)
        for flag, dest, parse in _FLAGS
        if getattr(args, dest) is not None
    ]
    for flag, text, parse in given:
        try:
            options = {**options, **parse(text, options)}
            ArenaVariation(**options)
        except ValueError as error:
            refuse(f"{flag} {text}: {error}")
    return options


def describe_room(variant: str | None, options: dict) -> str:
    """One line: the named variation (its group and description) and the options of the room."""
    named = variation(variant) if variant else None
    label = f"{named.name} ({named.group}: {named.description}); " if named else ""
    return label + json.dumps(to_jsonable(options))
