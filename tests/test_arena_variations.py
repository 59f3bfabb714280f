"""Arena variations (sim/arena.py ``ArenaVariation``, sim/registration.py ``VARIATIONS``,
docs/variations.md): the defaults build today's room bit for bit, each option changes what
it should and nothing else, bad values are refused in one line, the named rooms pass
Gymnasium's env checker, and eval_epuck.py prints a model's success in a changed room beside
the training room's."""

from __future__ import annotations

import hashlib
import importlib.util
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import cv2
import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim  # noqa: F401  (registers the environments)
from experiments import eval_epuck, train_epuck
from sim.arena import (
    ARENA_SIZE,
    GOAL_SIZE,
    OBSTACLE_SIZE,
    ROBOT_BODY_RADIUS,
    ArenaVariation,
    build_arena,
    footprint_gap,
)
from sim.epuck import FORWARD, START_CLEARANCE, EpuckServoEnv
from sim.registration import VARIATION_GROUPS, VARIATIONS

ROOT = Path(__file__).resolve().parents[1]
HALF = ARENA_SIZE / 2

TODAYS_XML = {"photos": "53f8c7f40dc7a94e", "mosaic": "f4ee425685206924"}
"""sha256 (first 16 hex digits) of ``build_arena(walls).to_xml_string()`` before the variations
came (commit 97c869e): the file names in it carry the textures' own digests."""
TODAYS_IMAGE = "d9249cfdd1bd1127"
"""sha256 of the camera image of ``EpuckServoEnv().reset(seed=0)`` at that commit, rendered
by Mesa's llvmpipe through EGL (another renderer may differ by a grey level here and there)."""

FACING = {  # a pose 0.2-0.25 m before the middle of each wall, looking at it
    "north": (-0.2, 0.1, math.pi / 2),
    "east": (0.1, -0.2, 0.0),
    "south": (-0.2, -0.1, -math.pi / 2),
    "west": (-0.1, -0.2, math.pi),
}
OVERVIEW = (0.2, -0.25, 3 * math.pi / 4)
"""From the south-east, looking north-west: the north and west walls, the floor, the
obstacle's old and new places, the north-west corner and the RedBox distractor in view."""


def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def solid_image(path: Path, bgr, size=(30, 20)) -> Path:
    """A one-colour image file of ``size`` (width, height) pixels in the format of ``path``'s suffix."""
    width, height = size
    assert cv2.imwrite(str(path), np.full((height, width, 3), bgr, np.uint8))
    return path


def view(env, pose) -> np.ndarray:
    return env.reset(options={"pose": pose})[0]["image"].astype(float)


def unit_colour(pixels: np.ndarray) -> np.ndarray:
    """Mean RGB of ``pixels`` scaled to length 1: its hue and saturation, whatever the light."""
    mean = pixels.reshape(-1, 3).mean(axis=0)
    return mean / np.linalg.norm(mean)


@pytest.fixture(scope="module")
def training_room():
    env = EpuckServoEnv()
    yield env
    env.close()


def test_the_defaults_build_todays_room_bit_for_bit():
    for walls, expected in TODAYS_XML.items():
        assert digest(build_arena(walls).to_xml_string().encode()) == expected
        assert digest(build_arena(walls, ArenaVariation()).to_xml_string().encode()) == expected
    explicit = EpuckServoEnv(  # every option at its default, spelt out
        wall_images={}, floor_image=None, light_brightness=1.0, light_colour=(1.0, 1.0, 1.0),
        distractor=None, goal_corner="north-east", obstacle_position=(0.0, 0.0),
    )  # fmt: skip
    image = explicit.reset(seed=0)[0]["image"]
    explicit.close()
    assert digest(image.tobytes()) == TODAYS_IMAGE


def test_a_wall_image_made_on_the_spot_shows_on_its_wall_only(tmp_path):
    """Four files of four formats and sizes (none 2:1), one per wall: facing a wall, the camera
    sees that wall's colour."""
    colours = {
        "north": (255, 0, 255),
        "east": (255, 255, 0),
        "south": (0, 128, 255),
        "west": (0, 255, 0),
    }  # BGR
    files = {
        side: solid_image(tmp_path / f"{side}{suffix}", colours[side], size)
        for (side, suffix, size) in (
            ("north", ".png", (30, 20)), ("east", ".jpg", (64, 64)),
            ("south", ".bmp", (7, 40)), ("west", ".webp", (200, 10)),
        )
    }  # fmt: skip
    env = EpuckServoEnv(wall_images={side: str(path) for side, path in files.items()})
    try:
        for side, pose in FACING.items():
            above_floor = view(env, pose)[:70]
            nearest = max(
                colours,
                key=lambda s: unit_colour(above_floor) @ unit_colour(np.array(colours[s][::-1])),
            )
            assert nearest == side, f"facing the {side} wall"
    finally:
        env.close()


def test_a_floor_image_shows_on_the_floor(tmp_path, training_room):
    env = EpuckServoEnv(floor_image=solid_image(tmp_path / "floor.png", (0, 0, 255)))  # red
    try:
        floor = view(env, FACING["north"])[200:]
        assert unit_colour(floor)[0] > 0.95  # red
        assert unit_colour(view(training_room, FACING["north"])[200:])[0] < 0.7  # grey gravel
    finally:
        env.close()


def test_the_light_brightness_and_colour_change_the_image(training_room):
    pose = FACING["north"]
    base = view(training_room, pose)
    brightness = {}
    for factor in (0.5, 1.5):
        env = EpuckServoEnv(light_brightness=factor)
        brightness[factor] = view(env, pose).mean()
        env.close()
    assert brightness[0.5] < 0.6 * base.mean() and brightness[1.5] > 1.1 * base.mean()  # saturating
    warm = EpuckServoEnv(light_colour=(1.0, 0.6, 0.3))
    tinted = view(warm, pose)
    warm.close()
    red_to_blue = [image[..., 0].mean() / image[..., 2].mean() for image in (base, tinted)]
    assert red_to_blue[1] > 2 * red_to_blue[0]


def test_the_distractor_shows_but_is_neither_sensed_nor_hit(training_room):
    """Driving straight through it: the same poses and IR readings as in the training room,
    no episode end, no contact; the camera shows it before."""
    start = (-0.25, -0.12, math.pi / 2)
    box = {"rgb": (0.9, 0.1, 0.1), "size": (0.06, 0.06, 0.06), "position": (-0.25, 0.05)}
    rooms = {"training": training_room, "distractor": EpuckServoEnv(distractor=box)}
    try:
        seen = {
            name: env.reset(options={"pose": start})[0]["image"].astype(float)
            for name, env in rooms.items()
        }
        red = [((image[..., 0] > 120) & (image[..., 1] < 60)).mean() for image in seen.values()]
        assert red[1] > red[0] + 0.05
        for _ in range(5):  # 0.25 m: through the box and beyond
            steps = [env.step(FORWARD) for env in rooms.values()]
            (_, reward_a, end_a, _, info_a), (_, reward_b, end_b, _, info_b) = steps
            np.testing.assert_array_equal(info_a["pose"], info_b["pose"])
            np.testing.assert_array_equal(info_a["ir"], info_b["ir"])
            assert (reward_a, end_a, info_a["contacts"]) == (reward_b, end_b, info_b["contacts"])
            assert not end_b and all("distractor" not in pair for pair in info_b["contacts"])
        assert info_b["pose"][1] > box["position"][1] + 0.05  # it drove through the box
    finally:
        rooms["distractor"].close()


def drive_forward(env, pose, limit=20):
    env.reset(options={"pose": pose})
    for _ in range(limit):
        _, reward, terminated, _, info = env.step(FORWARD)
        if terminated:
            return info["event"], reward
    return None, None


def test_the_moved_goal_ends_episodes_with_success_at_its_corner(training_room):
    env = EpuckServoEnv(goal_corner="north-west", forward_distance=0.08)
    try:
        goal = env.model.geom("goal").pos
        np.testing.assert_allclose(goal[:2], (-(HALF - GOAL_SIZE[0] / 2), HALF - GOAL_SIZE[1] / 2))
        posters = {
            env.model.geom(name).pos[0] for name in ("goal_poster_north", "goal_poster_west")
        }
        assert max(posters) < 0  # both behind the goal, in the west half
        toward_goal = (-0.09, 0.12, 3 * math.pi / 4)
        assert drive_forward(env, toward_goal) == ("goal", 1.0)
        assert drive_forward(training_room, toward_goal)[0] == "wall"
        assert drive_forward(env, (0.12, 0.1, math.pi / 4))[0] == "wall"  # the old goal corner
        assert_starts_clear(env, "goal", GOAL_SIZE)
    finally:
        env.close()
    corner = ArenaVariation(goal_corner="south-west")  # the home corner: home moves opposite
    x, y, yaw = corner.home_pose
    assert (x, y) == (0.2, 0.2) and yaw == pytest.approx(-3 * math.pi / 4)


def test_the_moved_obstacle_is_hit_where_it_stands_and_starts_avoid_it(training_room):
    env = EpuckServoEnv(obstacle_position=(0.1, -0.1), forward_distance=0.08)
    try:
        np.testing.assert_allclose(env.model.geom("obstacle").pos[:2], (0.1, -0.1))
        assert drive_forward(env, (-0.15, -0.1, 0.0))[0] == "obstacle"
        through_the_old_place = (-0.2, 0.05, 0.0)
        assert drive_forward(env, through_the_old_place)[0] == "wall"
        assert drive_forward(training_room, through_the_old_place)[0] == "obstacle"
        assert_starts_clear(env, "obstacle", OBSTACLE_SIZE)
    finally:
        env.close()


def assert_starts_clear(env, name, size, seeds=30):
    centre = env.model.geom(name).pos
    for seed in range(seeds):
        x, y, _ = env.reset(seed=seed)[1]["pose"]
        assert footprint_gap(x, y, centre, size) >= ROBOT_BODY_RADIUS + START_CLEARANCE - 1e-3


@pytest.mark.parametrize(
    ("options", "words"),
    [
        ({"wall_images": {"up": "x.png"}}, "no side 'up'"),
        ({"wall_images": "north.png"}, "wall_images must map"),
        ({"wall_images": {"north": "/no/such/file.png"}}, "no file /no/such/file.png"),
        ({"floor_image": __file__}, "cannot be read as an image"),
        ({"light_brightness": 0.0}, "light_brightness must lie in (0, 2]"),
        ({"light_brightness": "bright"}, "light_brightness"),
        ({"light_colour": (1.0, 0.5)}, "light_colour must be 3 finite numbers"),
        ({"light_colour": (1.0, 1.5, 0.0)}, "RGB tint in [0, 1]^3"),
        (
            {"distractor": {"rgb": (1, 0, 0), "size": (0.1, 0.1, 0.1), "position": (0.33, 0)}},
            "out of the arena",
        ),
        (
            {"distractor": {"rgb": (2, 0, 0), "size": (0.1, 0.1, 0.1), "position": (0, 0)}},
            "rgb must lie in [0, 1]",
        ),
        (
            {"distractor": {"rgb": (1, 0, 0), "size": (0.1, 0.1, 0.5), "position": (0, 0)}},
            "size must lie in",
        ),
        ({"distractor": (1, 0, 0)}, "distractor must be a Distractor"),
        ({"goal_corner": "north"}, "goal_corner must be one of north-east"),
        ({"obstacle_position": (0.31, 0.0)}, "out of the arena"),
        ({"obstacle_position": (0.2, 0.2)}, "overlaps the goal in the north-east corner"),
        (
            {"goal_corner": "south-east", "obstacle_position": (0.2, -0.2)},
            "overlaps the goal in the south-east",
        ),
        ({"obstacle_position": (-0.15, -0.15)}, "overlaps the robot at its home pose"),
    ],
)
def test_bad_values_raise_one_line_errors_naming_them(options, words):
    with pytest.raises(ValueError) as raised:
        EpuckServoEnv(**options)
    assert words in str(raised.value) and "\n" not in str(raised.value)


def test_every_named_variation_passes_the_env_checker_and_changes_the_view(training_room):
    base = view(training_room, OVERVIEW)
    assert {row.group for row in VARIATIONS} == set(VARIATION_GROUPS)
    assert len({row.name for row in VARIATIONS}) == len(VARIATIONS)
    for row in VARIATIONS:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            env = gymnasium.make(row.env_id)
            check_env(env.unwrapped)  # with the spec: also builds the env in each render mode
        assert env.unwrapped.variation == ArenaVariation(**row.options), row.name
        assert env.spec.max_episode_steps == 40 and env.unwrapped.forward_distance == 0.08
        assert np.abs(view(env.unwrapped, OVERVIEW) - base).mean() > 1.0, row.name
        env.close()


# -- the command -------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def model(tmp_path_factory) -> Path:
    """A CI-sized model (2 phases of 4 episodes)."""
    out = tmp_path_factory.mktemp("variations") / "run"
    train_epuck.main([
        "--max-episodes", "4", "--max-iterations", "2", "--eval-starts", "3", "--phase-eval-starts", "3",
        "--no-log", "--quiet", "--out", str(out),
    ])  # fmt: skip
    return out / "model.json"


def assert_both_rooms_printed(printed: str, summary: dict) -> None:
    for room in ("training_room", "changed_room"):
        assert (
            f"{room.replace('_', ' ')}:".ljust(15) + f"success {summary[room]['success_rate']:.0%}"
            in printed
        )
        assert summary[room]["starts"] == 2
    assert f"drop: {100 * summary['success_drop']:.0f} points" in printed


def test_eval_prints_the_named_variations_success_beside_the_training_rooms(
    model, tmp_path, capsys
):
    summary_file = tmp_path / "eval.json"
    eval_epuck.main(
        [
            "--model",
            str(model),
            "--variant",
            "RedBox",
            "--starts",
            "2",
            "--summary",
            str(summary_file),
        ]
    )
    summary = json.loads(summary_file.read_text())
    assert summary["room"]["variant"] == "RedBox"
    assert_both_rooms_printed(capsys.readouterr().out, summary)


def test_eval_of_a_wall_image_made_on_the_spot(model, tmp_path):
    photo = tmp_path / "my photo.jpg"
    assert cv2.imwrite(
        str(photo), np.random.default_rng(0).integers(0, 256, (90, 160, 3), dtype=np.uint8)
    )
    summary_file = tmp_path / "eval.json"
    done = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "eval_epuck.py"), "--model", str(model), "--starts", "2",
         "--wall-image", f"north={photo}", "--summary", str(summary_file)],
        capture_output=True, text=True, timeout=240, check=True, cwd=ROOT,
    )  # fmt: skip
    summary = json.loads(summary_file.read_text())
    assert summary["room"]["options"] == {"wall_images": {"north": str(photo)}}
    assert_both_rooms_printed(done.stdout, summary)


@pytest.mark.parametrize(
    ("flags", "words"),
    [
        (["--light-brightness", "5"], "--light-brightness 5: light_brightness must lie in (0, 2]"),
        (["--wall-image", "north"], "--wall-image north: expected SIDE=FILE"),
        (["--variant", "Foggy"], "--variant: no variation 'Foggy'; the named variations are Dim"),
        (
            ["--goal-corner", "north-west", "--obstacle-position=-0.2,0.2"],
            "--obstacle-position -0.2,0.2: ",
        ),
        (["--distractor", "1,0,0"], "--distractor 1,0,0: expected 8 comma-separated numbers"),
    ],
)
def test_eval_refuses_a_bad_room_in_one_line_naming_the_flag(flags, words, capsys):
    with pytest.raises(SystemExit) as stopped:
        eval_epuck.main(["--model", "unused.json", *flags])
    error = capsys.readouterr().err
    assert stopped.value.code == 2 and words in error and error.count("\n") == 1


@pytest.mark.skipif(
    importlib.util.find_spec("stable_baselines3") is None, reason="needs the sb3 extra"
)
def test_eval_of_a_saved_ppo_model_in_a_variation(tmp_path, capsys):
    """An untrained PPO model saved as epuck_baselines.py --method ppo --save saves one."""
    import dataclasses

    from stable_baselines3 import PPO

    from experiments import ppo_baseline
    from experiments.epuck import EpuckTask

    settings = ppo_baseline.PpoSettings(width=36, height=36, frames=2)
    env = ppo_baseline.camera_env(EpuckTask(), settings)
    PPO("CnnPolicy", env, n_steps=8, batch_size=8, seed=0, device="cpu").save(
        tmp_path / "model.zip"
    )
    env.close()
    (tmp_path / "summary.json").write_text(json.dumps({"settings": dataclasses.asdict(settings)}))
    summary = eval_epuck.main(
        ["--ppo", str(tmp_path / "model.zip"), "--variant", "Dim", "--starts", "2"]
    )
    assert_both_rooms_printed(capsys.readouterr().out, summary)
