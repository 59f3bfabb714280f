"""EpuckServoEnv (sim/epuck.py): its registration, the macro-steps and the IR hit rule.

The contract every registered env keeps is in tests/test_env_contract.py.
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import pytest

from sim.arena import ARENA_SIZE, GOAL_SIZE, OBSTACLE_SIZE
from sim.epuck import (
    ACTION_NAMES,
    CHECK_EVERY,
    CONTACT_SENSORS,
    FORWARD,
    HIT_DISTANCE,
    IR_RANGE,
    START_CLEARANCE,
    TURN_LEFT,
    TURN_RIGHT,
    EpuckServoEnv,
)
from sim.registration import EPUCK_ID
from sim.rendering import import_mujoco

mujoco = import_mujoco()

OBJECTS = ("wall_north", "wall_east", "wall_south", "wall_west", "obstacle", "goal")
HALF = ARENA_SIZE / 2
"""Walls' inner faces at +-HALF; the goal spans [GOAL_EDGE, HALF] in x and y."""
GOAL_EDGE = HALF - GOAL_SIZE[0]
OBSTACLE_HALF = OBSTACLE_SIZE[0] / 2


@pytest.fixture(scope="module")
def env():
    environment = EpuckServoEnv()
    yield environment
    environment.close()


def wrap(angle):
    return (angle + math.pi) % (2 * math.pi) - math.pi


def kind(object_name):
    return "goal" if object_name == "goal" else "tall"


def gaps_to_objects(env):
    """Distance (m) from the robot's body to every wall, the obstacle and the goal."""
    chassis = env.model.geom("epuck/chassis_collision").id
    return {
        name: mujoco.mj_geomDistance(
            env.model, env.data, chassis, env.model.geom(name).id, 0.5, None
        )
        for name in OBJECTS
    }


def touched_objects(env):
    geoms = {env.model.geom(name).id: name for name in OBJECTS}
    return {
        geoms[geom]
        for contact in env.data.contact[: env.data.ncon]
        for geom in (contact.geom1, contact.geom2)
        if geom in geoms
    }


def test_observation_info_and_render(env):
    observation, info = env.reset(seed=3)
    assert observation["image"].shape == (240, 320, 3) and observation["image"].dtype == np.uint8
    assert observation["image"].std() > 10  # textured walls and floor, not a blank frame
    assert set(info) == {"pose", "ir", "contacts", "time", "event"}
    np.testing.assert_array_equal(info["ir"], observation["ir"])
    assert info["pose"].shape == (3,) and info["event"] is None and info["time"] == 0.0
    floor_contacts = {pair for pair in info["contacts"] if pair[1] == "floor"}
    assert {robot for robot, _ in floor_contacts} == {
        "epuck/left_wheel_collision", "epuck/right_wheel_collision",
        "epuck/front_skid", "epuck/rear_skid",
    }  # fmt: skip
    overhead = EpuckServoEnv(render_mode="rgb_array")
    overhead.reset(seed=3)
    view = overhead.render()
    assert view.shape == (240, 320, 3) and view.dtype == np.uint8
    assert not np.array_equal(view, observation["image"])
    overhead.close()
    assert ACTION_NAMES == ("turn-left", "turn-right", "forward")
    turned, _, _, _, _ = env.step(TURN_LEFT)
    assert not np.array_equal(turned["image"], observation["image"])  # 30 deg changes the view


def test_registered_env_is_the_projects_task():
    """``gymnasium.make`` of the id gives the task of experiments/epuck.py (docs/epuck.md)."""
    from experiments.epuck import EpuckTask

    task = EpuckTask()
    registered = gymnasium.make(EPUCK_ID)
    world = registered.unwrapped
    assert registered.spec.max_episode_steps == task.max_episode_steps == 40
    assert world.turn_angle == math.radians(task.turn_angle_deg)
    assert (world.forward_distance, world.step_reward) == (task.forward_distance, task.step_reward)
    registered.close()


def test_starts_are_clear_and_spread(env):
    poses = []
    for seed in range(40):
        _, info = env.reset(seed=seed)
        assert min(gaps_to_objects(env).values()) >= START_CLEARANCE - 1e-3
        assert env.sensed_contact(info["ir"]) is None
        poses.append(info["pose"])
    poses = np.array(poses)
    spread = 0.2 * ARENA_SIZE
    assert poses[:, 0].std() > spread and poses[:, 1].std() > spread and poses[:, 2].std() > 1.0


@pytest.mark.parametrize(
    ("action", "expected_yaw"), [(TURN_LEFT, 29.9), (TURN_RIGHT, -29.9), (FORWARD, 0.0)]
)
def test_actions_do_what_they_say(env, action, expected_yaw):
    _, info = env.reset(options={"pose": (0.1 - HALF, 0.1 - HALF, 0.4)})
    start = info["pose"]
    _, reward, terminated, _, info = env.step(action)
    assert (reward, terminated, info["event"]) == (0.0, False, None)
    moved = info["pose"][:2] - start[:2]
    assert math.degrees(wrap(info["pose"][2] - start[2])) == pytest.approx(expected_yaw, abs=0.3)
    heading = np.array([math.cos(start[2]), math.sin(start[2])])
    along = moved @ heading
    across = moved @ np.array([-heading[1], heading[0]])
    expected_distance = 0.0498 if action == FORWARD else 0.0
    assert along == pytest.approx(expected_distance, abs=5e-4)
    assert abs(across) < 5e-4
    assert info["time"] > 0.0


@pytest.mark.parametrize(
    ("pose", "event", "reward"),
    [
        ((GOAL_EDGE - 0.06, GOAL_EDGE - 0.06, math.pi / 4), "goal", 1.0),  # its corner edge
        ((GOAL_EDGE - 0.1, HALF - 0.08, 0.0), "goal", 1.0),  # its west face, by the north wall
        ((-0.25, 0.0, 0.0), "obstacle", -1.0),
        ((0.0, -0.25, math.pi / 2), "obstacle", -1.0),
        ((-0.25, -0.3, math.pi), "wall", -1.0),
        ((0.3, -0.3, -math.pi / 2), "wall", -1.0),
    ],
)
def test_sensors_tell_goal_from_obstacle_as_contacts_do(env, pose, event, reward):
    _, info = env.reset(options={"pose": pose})
    for _ in range(20):
        _, step_reward, terminated, truncated, info = env.step(FORWARD)
        if terminated:
            break
    assert terminated and not truncated
    assert (info["event"], step_reward) == (event, reward)
    assert not touched_objects(env)  # sensed before the body touches anything
    gaps = gaps_to_objects(env)
    nearest = min(gaps, key=gaps.get)
    assert kind(nearest) == kind(event) and gaps[nearest] < HIT_DISTANCE
    # Drive on through the sensed hit: the body then touches the kind the IR named.
    env.data.ctrl[:] = 6.0
    for _ in range(200):
        mujoco.mj_step(env.model, env.data)
        if touched_objects(env):
            break
    assert {kind(name) for name in touched_objects(env)} == {kind(event)}


def grazing_starts(count, rng):
    """Poses 7 cm before a convex box corner, heading past it at a random side offset:
    the contacts single IR rays see last."""
    corners = [
        (sign_x * OBSTACLE_HALF, sign_y * OBSTACLE_HALF) for sign_x in (1, -1) for sign_y in (1, -1)
    ] + [(GOAL_EDGE, GOAL_EDGE)]
    starts = []
    while len(starts) < count:
        corner = np.array(corners[len(starts) % len(corners)])
        heading = rng.uniform(-math.pi, math.pi)
        direction = np.array([math.cos(heading), math.sin(heading)])
        side = np.array([-direction[1], direction[0]])
        x, y = corner - 0.07 * direction + rng.uniform(-0.037, 0.037) * side
        inside_obstacle = max(abs(x), abs(y)) < OBSTACLE_HALF + 0.04
        inside_goal = min(x, y) > GOAL_EDGE - 0.04
        if not (inside_obstacle or inside_goal or max(abs(x), abs(y)) > HALF - 0.04):
            starts.append((x, y, heading))
    return starts


def test_no_contact_goes_unsensed(env):
    """Driving straight, the IR rule fires before any contact, and names the kind of
    an object within its hit distance of the body: from random starts and from starts
    that graze the obstacle's and the goal's corners."""
    rng = np.random.default_rng(5)
    starts = [env.reset(seed=seed)[1]["pose"] for seed in range(10)] + grazing_starts(30, rng)
    assert_sensed_before_contact(env, starts)


def test_the_four_front_sensors_sense_every_graze_first(env):
    """The default rule has no side sensors ps2/ps5 (docs/epuck.md, "Sensing"): it still
    fires before the body touches, from 1000 corner grazes."""
    assert CONTACT_SENSORS == ("ps0", "ps1", "ps6", "ps7")
    assert_sensed_before_contact(env, grazing_starts(1000, np.random.default_rng(11)))


def test_the_two_straight_ahead_sensors_alone_miss_grazes():
    """ps0/ps7 alone are not enough: some corner graze touches before they fire, so the
    1000-graze test above can fail."""
    narrow = EpuckServoEnv(contact_sensors=("ps0", "ps7"))
    try:
        with pytest.raises(AssertionError, match="unsensed"):
            assert_sensed_before_contact(narrow, grazing_starts(1000, np.random.default_rng(11)))
    finally:
        narrow.close()


def test_step_reward_is_paid_on_steps_that_hit_nothing():
    timed = EpuckServoEnv(step_reward=-0.02)
    try:
        timed.reset(options={"pose": (-0.2, -0.25, 0.0)})
        assert timed.step(TURN_LEFT)[1] == -0.02
        timed.reset(options={"pose": (-0.25, -0.3, math.pi)})  # 6 cm from the west wall
        _, reward, terminated, _, _ = timed.step(FORWARD)
        assert (reward, terminated) == (-1.0, True)  # a hit pays its own reward only
    finally:
        timed.close()
    with pytest.raises(ValueError, match="step_reward"):
        EpuckServoEnv(step_reward=0.5)


def test_contact_sensors_must_be_main_ring_sensors():
    with pytest.raises(ValueError, match="contact_sensors"):
        EpuckServoEnv(contact_sensors=("ps0", "top0"))


def assert_sensed_before_contact(env, starts):
    object_geoms = [env.model.geom(name).id for name in OBJECTS]
    for start in starts:
        env.reset(options={"pose": start})
        env.data.ctrl[:] = 6.25
        sensed, steps = None, 0
        while sensed is None:
            mujoco.mj_step(env.model, env.data)
            steps += 1
            contact_geoms = env.data.contact.geom[: env.data.ncon]
            assert not np.isin(contact_geoms, object_geoms).any(), f"unsensed from {start}"
            if steps % CHECK_EVERY == 0:  # as often as EpuckServoEnv.simulate looks
                sensed = env.sensed_contact(env.read_ir())
        gaps = gaps_to_objects(env)
        assert any(kind(name) == sensed and gap <= HIT_DISTANCE for name, gap in gaps.items())


def test_ir_rule_on_handmade_readings(env):
    far = np.full(16, IR_RANGE)
    assert env.sensed_contact(far) is None
    goal = far.copy()
    goal[0] = 0.02  # ps0 close, top0 sees nothing
    assert env.sensed_contact(goal) == "goal"
    tall = goal.copy()
    tall[8] = 0.025  # top0 sees it too
    assert env.sensed_contact(tall) == "tall"
    behind = far.copy()
    behind[3] = behind[11] = 0.005  # ps3/top3 look backwards: not a hit while driving forward
    assert env.sensed_contact(behind) is None
    nearest_decides = tall.copy()
    nearest_decides[7] = 0.01  # ps7 nearer than ps0, and top7 sees nothing
    assert env.sensed_contact(nearest_decides) == "goal"


def test_goal_is_reached_within_the_registered_episode_length():
    """A pose-aware scripted driver reaches the goal from starts all over the arena, in the
    registered task's 40 steps of 0.08 m."""

    def drive_to(pose, target):
        error = wrap(math.atan2(target[1] - pose[1], target[0] - pose[0]) - pose[2])
        if abs(error) > math.radians(15):
            return TURN_LEFT if error > 0 else TURN_RIGHT
        return FORWARD

    task = gymnasium.make(EPUCK_ID)
    far = HALF - 0.1
    starts = [(-far, -far, 0.0), (far, -far, 3.0), (-far, far, -1.5), (0.1, -far, 2.0)]
    for start in starts:
        _, info = task.reset(options={"pose": start})
        # Round the obstacle by the nearer free corner, then head for the goal.
        corner = HALF - 0.15
        via = (corner, -corner) if start[0] - start[1] > 0 else (-corner, corner)
        middle = HALF - GOAL_SIZE[0] / 2
        targets = [via, (middle, middle)]
        terminated = truncated = False
        while not (terminated or truncated):
            if len(targets) > 1 and math.dist(info["pose"][:2], targets[0]) < 0.06:
                targets.pop(0)
            _, reward, terminated, truncated, info = task.step(drive_to(info["pose"], targets[0]))
        assert (info["event"], reward, truncated) == ("goal", 1.0, False), f"start {start}"
    task.close()


def test_bad_arguments_raise_clear_errors(env):
    with pytest.raises(ValueError, match="render_mode"):
        EpuckServoEnv(render_mode="human")
    with pytest.raises(ValueError, match="turn_angle"):
        EpuckServoEnv(turn_angle=0.0)
    with pytest.raises(ValueError, match="forward_distance"):
        EpuckServoEnv(forward_distance=-0.05)
    fresh = EpuckServoEnv()
    with pytest.raises(RuntimeError, match="reset"):
        fresh.step(FORWARD)
    fresh.close()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="action"):
        env.step(3)
    with pytest.raises(ValueError, match="shape"):
        env.sensed_contact(np.zeros(8))
    with pytest.raises(ValueError, match="pose"):
        env.reset(options={"pose": (0.0, 0.0, 0.0)})  # inside the obstacle
    with pytest.raises(ValueError, match="pose"):
        env.reset(options={"pose": (HALF - 0.01, 0.0, 0.0)})  # through the east wall
    with pytest.raises(ValueError, match="pose"):
        env.reset(options={"pose": (0.2, -0.3)})
    with pytest.raises(ValueError, match="options"):
        env.reset(options={"start": (0.0, 0.0, 0.0)})
