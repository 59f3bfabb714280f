"""The e-puck model (assets/epuck.xml) and its arena (sim/arena.py), in real MuJoCo.

Numbers checked against the Webots E-puck PROTO and GCtronic data, as listed with their
sources in assets/README.md.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree

import numpy as np
import pytest

from sim import arena
from sim.rendering import import_mujoco

mujoco = import_mujoco()

WHEEL_RADIUS = 0.02
AXLE_LENGTH = 0.052
# assets/README.md: IR sensor (x, y, ray yaw in degrees); all at z = 0.033, tilted up ~9 deg.
IR_LAYOUT = {
    "ps0": (0.030, -0.010, -17),
    "ps1": (0.022, -0.025, -46),
    "ps2": (0.0, -0.031, -90),
    "ps3": (-0.030, -0.015, -152),
    "ps4": (-0.030, 0.015, 152),
    "ps5": (0.0, 0.031, 90),
    "ps6": (0.022, 0.025, 46),
    "ps7": (0.030, 0.010, 17),
}
MAIN_TILT = 0.16  # rad, E-puckDistanceSensor.proto
TOP_TILT = math.radians(30)
TOP_HEIGHT = 0.048


@pytest.fixture(scope="module")
def robot():
    return mujoco.MjModel.from_xml_path(str(arena.ROBOT_XML))


@pytest.fixture(scope="module")
def model():
    return arena.load_arena_model()


def names(model, kind, count):
    return [mujoco.mj_id2name(model, kind, index) for index in range(count)]


def place(model, data, x, y, yaw):
    mujoco.mj_resetData(model, data)
    data.qpos[:3] = (x, y, 0.0)
    data.qpos[3:7] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    mujoco.mj_forward(model, data)


def yaw_of(data):
    w, x, y, z = data.qpos[3:7]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def test_robot_file_keeps_global_settings_out():
    root = ElementTree.parse(arena.ROBOT_XML).getroot()
    for tag in ("compiler", "option", "visual", "keyframe", "statistic"):
        assert root.find(tag) is None, f"<{tag}> belongs in the arena: dm_control attach conflicts"
    assert not root.findall(".//freejoint"), "the arena adds the free joint"


def test_robot_compiles_with_every_element_named(robot):
    obj = mujoco.mjtObj
    for kind, count in (
        (obj.mjOBJ_BODY, robot.nbody),
        (obj.mjOBJ_GEOM, robot.ngeom),
        (obj.mjOBJ_SITE, robot.nsite),
        (obj.mjOBJ_JOINT, robot.njnt),
        (obj.mjOBJ_SENSOR, robot.nsensor),
        (obj.mjOBJ_ACTUATOR, robot.nu),
        (obj.mjOBJ_CAMERA, robot.ncam),
    ):
        found = names(robot, kind, count)[1 if kind == obj.mjOBJ_BODY else 0 :]
        assert all(found), f"unnamed {kind}: {found}"
    sensors = names(robot, obj.mjOBJ_SENSOR, robot.nsensor)
    assert sensors == [f"ps{i}" for i in range(8)] + [f"top{i}" for i in range(8)]
    assert all(kind == mujoco.mjtSensor.mjSENS_RANGEFINDER for kind in robot.sensor_type)
    assert names(robot, obj.mjOBJ_ACTUATOR, robot.nu) == ["left_wheel_motor", "right_wheel_motor"]


def test_robot_dimensions_follow_the_webots_proto(robot):
    chassis = robot.geom("chassis_collision")
    assert chassis.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    np.testing.assert_allclose(chassis.size[:2], [0.037, 0.0225])
    np.testing.assert_allclose(robot.body("chassis").mass, 0.15)
    np.testing.assert_allclose(robot.body_subtreemass[0], 0.16)  # + two 5 g wheels
    for side, sign in (("left", 1), ("right", -1)):
        np.testing.assert_allclose(robot.body(f"{side}_wheel").pos, [0, sign * 0.026, 0.02])
        wheel = robot.geom(f"{side}_wheel_collision")
        assert wheel.type[0] == mujoco.mjtGeom.mjGEOM_ELLIPSOID
        assert wheel.condim[0] == 3
        np.testing.assert_allclose(wheel.size[[0, 2]], [WHEEL_RADIUS, WHEEL_RADIUS])
    camera = robot.camera("epuck_camera")
    np.testing.assert_allclose(camera.pos, [0.038, 0.0, 0.028])
    np.testing.assert_allclose(camera.fovy, 37.05)
    horizontal = 2 * math.atan(math.tan(math.radians(37.05) / 2) * 4 / 3)
    assert horizontal == pytest.approx(0.84, abs=1e-3)
    view = np.empty(9)
    mujoco.mju_quat2Mat(view, camera.quat)
    np.testing.assert_allclose(-view.reshape(3, 3)[:, 2], [1, 0, 0], atol=1e-9)  # looks +x


def test_ir_sites_follow_the_proto_table(robot):
    for name, (x, y, yaw_degrees) in IR_LAYOUT.items():
        for site_name, z, tilt in (
            (name, 0.033, MAIN_TILT),
            (f"top{name[2]}", TOP_HEIGHT, TOP_TILT),
        ):
            site = robot.site(site_name)
            np.testing.assert_allclose(site.pos, [x, y, z], atol=1e-9)
            rotation = np.empty(9)
            mujoco.mju_quat2Mat(rotation, site.quat)
            ray = rotation.reshape(3, 3)[:, 2]
            assert math.degrees(math.atan2(ray[1], ray[0])) == pytest.approx(yaw_degrees, abs=0.1)
            assert math.asin(ray[2]) == pytest.approx(tilt, abs=2e-3)


def test_visual_and_collision_classes(robot):
    for index in range(robot.ngeom):
        geom = robot.geom(index)
        if geom.name.endswith("_visual"):
            assert (geom.contype[0], geom.conaffinity[0], geom.group[0]) == (0, 0, 2)
        else:
            assert geom.group[0] == 3 and geom.contype[0] == 1
    for name in ("front_skid", "rear_skid"):
        skid = robot.geom(name)
        assert skid.type[0] == mujoco.mjtGeom.mjGEOM_SPHERE
        assert skid.condim[0] == 1 and skid.priority[0] == 1  # frictionless against the floor
    np.testing.assert_allclose(robot.actuator_gainprm[:, 0], 0.05)  # kv
    np.testing.assert_allclose(robot.actuator_forcerange, [[-0.02, 0.02]] * 2)


def test_arena_compiles_with_settings_and_scoped_robot(model):
    assert model.opt.timestep == pytest.approx(arena.TIMESTEP)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert (model.vis.global_.offwidth, model.vis.global_.offheight) == (320, 240)
    assert model.vis.quality.shadowsize == 0 and model.vis.quality.offsamples == 0
    assert model.vis.map.znear * model.stat.extent == pytest.approx(0.002)
    obj = mujoco.mjtObj
    sensors = names(model, obj.mjOBJ_SENSOR, model.nsensor)
    assert sensors == [f"epuck/ps{i}" for i in range(8)] + [f"epuck/top{i}" for i in range(8)]
    for index, name in enumerate(sensors):  # as epuck.xml says: a rangefinder on its own site
        assert model.sensor_type[index] == mujoco.mjtSensor.mjSENS_RANGEFINDER, name
        assert model.sensor_objtype[index] == obj.mjOBJ_SITE, name
        assert mujoco.mj_id2name(model, obj.mjOBJ_SITE, model.sensor_objid[index]) == name
        assert model.sensor_cutoff[index] == 0.0, name  # no cutoff: a miss reads -1
    cameras = names(model, obj.mjOBJ_CAMERA, model.ncam)
    assert sorted(cameras) == sorted([arena.ROBOT_CAMERA, arena.OVERHEAD_CAMERA])
    robot_camera = model.camera(arena.ROBOT_CAMERA)
    assert model.body(robot_camera.bodyid[0]).name == "epuck/chassis"
    overhead = model.camera(arena.OVERHEAD_CAMERA)
    np.testing.assert_allclose(model.cam_fovy[[robot_camera.id, overhead.id]], [37.05, 50])
    textured = [model.geom(item.name).matid[0] for item in arena.arena_objects() if item.texture]
    assert len(textured) == 8 and min(textured) >= 0  # floor, 4 walls, goal, 2 posters


def test_home_keyframe_rests_on_the_floor(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    mujoco.mj_step(model, data, nstep=100)
    x, y, yaw = arena.HOME_POSE
    np.testing.assert_allclose(data.qpos[:2], [x, y], atol=1e-3)
    assert abs(data.qpos[2]) < 1e-3 and yaw_of(data) == pytest.approx(yaw, abs=1e-3)


def test_arena_description_matches_the_compiled_model(model):
    description = arena.arena_description()[:-1]  # the robot's body comes last
    assert {item["name"] for item in description} == {
        "floor", "wall_north", "wall_east", "wall_south", "wall_west", "obstacle", "goal",
        "goal_poster_north", "goal_poster_east",
    }  # fmt: skip
    for item in description:
        assert item["frame"] == "world"
        geom = model.geom(item["name"])
        np.testing.assert_allclose(geom.pos, item["position"], atol=1e-9)
        half = np.array(item["size"]) / 2
        if item["shape"] == "plane":
            assert geom.type[0] == mujoco.mjtGeom.mjGEOM_PLANE
            np.testing.assert_allclose(geom.size[:2], half[:2])
        else:
            assert geom.type[0] == mujoco.mjtGeom.mjGEOM_BOX
            np.testing.assert_allclose(geom.size, half)
        expected = [math.cos(item["yaw"] / 2), 0, 0, math.sin(item["yaw"] / 2)]
        assert abs(np.dot(geom.quat, expected)) == pytest.approx(1.0)
        assert all(isinstance(value, float) for value in item["position"] + item["size"])
    heights = {item["name"]: item["size"][2] for item in description}
    # The second IR ring (z = 0.048) must pass over the goal and hit the obstacle.
    assert heights["goal"] < TOP_HEIGHT < heights["obstacle"] < heights["wall_north"]
    for side in ("north", "east"):  # the posters only show; nothing collides with them
        poster = model.geom(f"goal_poster_{side}")
        assert poster.contype[0] == 0 and poster.conaffinity[0] == 0


def test_robot_description_is_the_model_body(model):
    """The robot entry of the description (what run logs draw) is the chassis cylinder."""
    robot = arena.arena_description()[-1]
    assert (robot["name"], robot["shape"], robot["frame"]) == ("epuck", "cylinder", "epuck")
    chassis = model.geom("epuck/chassis_collision")
    assert chassis.type[0] == mujoco.mjtGeom.mjGEOM_CYLINDER
    radius, half_height = chassis.size[:2]
    expected = (radius, 2 * half_height)
    assert (arena.ROBOT_BODY_RADIUS, arena.ROBOT_BODY_HEIGHT) == pytest.approx(expected)
    np.testing.assert_allclose(robot["size"], [2 * radius, 2 * radius, 2 * half_height])
    assert robot["position"] == [0.0, 0.0, robot["size"][2] / 2]  # standing on the floor
    np.testing.assert_allclose(robot["rgba"], model.mat_rgba[model.material("epuck/body_shell").id])


def test_one_second_of_random_control_raises_no_warning(model):
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("home").id)
    rng = np.random.default_rng(0)
    for _ in range(10):  # a new random command every 0.1 s
        data.ctrl[:] = rng.uniform(-6.28, 6.28, size=2)
        mujoco.mj_step(model, data, nstep=25)
    assert data.time == pytest.approx(1.0)
    assert [warning.number for warning in data.warning] == [0] * len(data.warning)
    assert abs(data.qpos[2]) < 2e-3  # still on the floor: no hopping


@pytest.mark.parametrize("wheel_speed", [3.0, 6.0])
def test_straight_and_spin_speeds_match_wheel_kinematics(model, wheel_speed):
    data = mujoco.MjData(model)
    timing = 0.2  # s, after 0.1 s of speed-up
    place(model, data, -0.3, -0.3, math.pi / 4)
    data.ctrl[:] = wheel_speed
    mujoco.mj_step(model, data, nstep=25)
    start = data.qpos[:2].copy()
    mujoco.mj_step(model, data, nstep=round(timing / model.opt.timestep))
    speed = np.linalg.norm(data.qpos[:2] - start) / timing
    assert speed == pytest.approx(wheel_speed * WHEEL_RADIUS, rel=0.05)

    place(model, data, -0.3, -0.3, 0.0)
    data.ctrl[:] = (-wheel_speed, wheel_speed)
    mujoco.mj_step(model, data, nstep=25)
    start_yaw = yaw_of(data)
    mujoco.mj_step(model, data, nstep=round(timing / model.opt.timestep))
    turned = (yaw_of(data) - start_yaw) % (2 * math.pi)
    ideal_rate = 2 * wheel_speed * WHEEL_RADIUS / AXLE_LENGTH
    assert turned / timing == pytest.approx(ideal_rate, rel=0.05)
    assert np.linalg.norm(data.qpos[:2] - [-0.3, -0.3]) < 2e-3  # spins in place


@pytest.mark.parametrize("gap", [0.01, 0.03, 0.05])
def test_each_ir_sensor_reads_its_distance_to_a_wall(model, gap):
    """Turn each sensor's ray onto the west wall (x = -ARENA_SIZE / 2) from ``gap`` metres away."""
    data = mujoco.MjData(model)
    for name, (x, y, yaw_degrees) in IR_LAYOUT.items():
        robot_yaw = math.pi - math.radians(yaw_degrees)  # the ray then points along -x
        world_x = x * math.cos(robot_yaw) - y * math.sin(robot_yaw)
        place(model, data, gap - world_x - arena.ARENA_SIZE / 2, 0.2, robot_yaw)
        for sensor, tilt in ((name, MAIN_TILT), (f"top{name[2]}", TOP_TILT)):
            reading = data.sensor(f"epuck/{sensor}").data[0]
            assert reading == pytest.approx(gap / math.cos(tilt), abs=1e-6), sensor


def test_textures_are_modest_and_attributed():
    files = sorted(arena.TEXTURE_DIR.glob("*.png"))
    assert {path.name for path in files} == {item.texture for item in arena.arena_objects()} - {
        None,
        arena.CHECKER,
    }
    assert sum(path.stat().st_size for path in files) < 3_000_000
    attribution = (arena.TEXTURE_DIR / "ATTRIBUTION.md").read_text()
    assert all(path.name in attribution for path in files)
