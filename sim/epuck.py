"""e-puck visual servoing in MuJoCo (paper section III.E, Fig. 8; SPEC.md section 4)."""

from __future__ import annotations

import math

import gymnasium
import numpy as np
from gymnasium import spaces

from sim.arena import (
    ARENA_SIZE,
    CAMERA_HEIGHT,
    CAMERA_WIDTH,
    OVERHEAD_CAMERA,
    ROBOT_CAMERA,
    ROBOT_PREFIX,
    arena_objects,
    load_arena_model,
)
from sim.rendering import import_mujoco

mujoco = import_mujoco()

ACTION_NAMES = ("turn-left", "turn-right", "forward")
TURN_LEFT, TURN_RIGHT, FORWARD = range(3)

WHEEL_RADIUS = 0.02
"""Wheel radius (m), Webots E-puck PROTO."""
AXLE_LENGTH = 0.052
"""Distance between the wheel centres (m), Webots E-puck PROTO."""
BODY_RADIUS = 0.037
"""Radius of the body cylinder (m)."""
MAX_WHEEL_SPEED = 6.28
"""Top wheel speed (rad/s), 1000 motor steps/s: 0.1256 m/s at the rim."""

MAIN_RING = tuple(f"ps{index}" for index in range(8))
"""The e-puck's eight IR proximity sensors, z = 0.033 m, tilted up 9.2 deg."""
TOP_RING = tuple(f"top{index}" for index in range(8))
"""The second ring on the top plate, z = 0.048 m, tilted up 30 deg, same directions."""
IR_SENSOR_NAMES = MAIN_RING + TOP_RING
"""Order of the readings in the ``"ir"`` observation."""
IR_RANGE = 0.07
"""Readings are distances (m) clipped to this useful range; a ray that hits nothing
within it reads ``IR_RANGE`` (the e-puck's IR range, NOTES.md)."""
CONTACT_SENSORS = ("ps0", "ps1", "ps2", "ps5", "ps6", "ps7")
"""Main-ring sensors that watch the front half, where driving forward makes contact."""
CONTACT_MARGIN = 0.004
"""A contact sensor "touches" when its ray meets something within this distance (m,
along the ray) of the body's surface."""
SETTLE_STEPS = 5
"""Physics steps with the wheels commanded to rest at the end of every macro-step."""
START_CLEARANCE = 0.03
"""Least gap (m) between the robot's body and any wall, the obstacle or the goal at
the start of an episode."""
RECOMMENDED_MAX_EPISODE_STEPS = 100


def _yaw_of(quaternion: np.ndarray) -> float:
    w, x, y, z = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def _box_gap(x: float, y: float, centre: tuple[float, ...], size: tuple[float, ...]) -> float:
    """Horizontal distance from (x, y) to an axis-aligned box footprint (0 inside)."""
    dx = max(abs(x - centre[0]) - size[0] / 2, 0.0)
    dy = max(abs(y - centre[1]) - size[1] / 2, 0.0)
    return math.hypot(dx, dy)


class EpuckServoEnv(gymnasium.Env):
    """Drive a simulated e-puck to the goal box, seeing the arena through its camera.

    The arena (``sim/arena.py``, paper Fig. 8) is a 1 m x 1 m room whose four walls
    and floor carry natural photos, with a tall blue obstacle (0.12 m) in the middle
    and a low yellow goal box (0.04 m) in the +x/+y corner. The robot is the e-puck of
    ``assets/epuck.xml`` (Webots E-puck PROTO dimensions), driven by two velocity-
    servoed wheels.

    Action Space
        ``Discrete(3)``; each action is one macro-step of the wheel controller
        followed by ``SETTLE_STEPS`` physics steps at rest:

        - 0 ``turn-left``: wheels at -w/+w for ``turn_angle`` (default 30 deg) of
          yaw, ideal yaw rate ``2 w r / axle``;
        - 1 ``turn-right``: the same, clockwise;
        - 2 ``forward``: both wheels at +w for ``forward_distance`` (default
          0.05 m), ideal speed ``w r``.

        w is the largest speed up to 6.28 rad/s that fits a whole number of 4 ms
        physics steps. Defaults: 27 steps per turn, 100 per forward move. The
        measured yaw change and distance are within 2 % of the nominal values.

    Observation Space
        ``Dict`` with
        ``"image"``: ``Box(0, 255, (240, 320, 3), uint8)``, the robot camera
        (``epuck/epuck_camera``, 0.038 m ahead of the axle, 0.028 m up, vertical
        field 37.05 deg, i.e. the e-puck's 0.84 rad horizontal field) after the
        macro-step;
        ``"ir"``: ``Box(0, IR_RANGE, (16,), float32)``, rangefinder distances (m,
        along each ray, from the sensor to the first surface; ``IR_RANGE`` when
        nothing is within 0.07 m) in the order ``ps0..ps7, top0..top7``.

    Rewards
        Decided from the IR readings alone (the paper's "the robot uses its infrared
        sensors to understand whether it hits the obstacle or the goal"), checked
        after every physics step of a ``forward`` move (0.5 mm of travel at most):
        a contact sensor (``ps0, ps1, ps2, ps5, ps6, ps7``) touches when its reading
        is within ``CONTACT_MARGIN`` (4 mm) of the body's surface along its ray.
        The touching sensor nearest to its surface decides: if the top-ring sensor
        of the same direction sees something within ``IR_RANGE``, the object is tall
        (the obstacle or a wall): reward -1; otherwise it is the low goal: +1.
        0 for every other step. See :meth:`sensed_contact`.

    Starting State
        Position uniform over the floor at least ``START_CLEARANCE`` (0.03 m) from
        every wall, the obstacle and the goal (rejection sampling), yaw uniform in
        [-pi, pi), wheels at rest; all drawn from ``self.np_random``.

    Episode End
        Terminated at the first sensed contact (goal, obstacle or wall): the robot
        stops there. Truncation is left to the ``TimeLimit`` wrapper
        (``max_episode_steps`` at registration; ``RECOMMENDED_MAX_EPISODE_STEPS``
        = 100).

    Info
        ``pose``: ``np.array([x, y, yaw])`` (m, m, rad); ``ir``: the IR readings;
        ``contacts``: sorted ``(robot_geom, other_geom)`` name pairs that MuJoCo has
        in contact now, floor contacts of the wheels and skids included; ``time``:
        simulated seconds; ``event``: ``"goal"``, ``"obstacle"``, ``"wall"`` or
        None. Goal against tall object comes from the sensors; which tall object
        (``"obstacle"`` or ``"wall"``, which look alike to IR) is named from the
        simulator's geometry, for evaluation only.

    Arguments
        render_mode : None or ``"rgb_array"``
            ``"rgb_array"``: :meth:`render` returns a 240x320 overhead view.
        turn_angle : float
            Yaw change of a turn macro-step (rad), in (0, pi]. Default 30 deg.
        forward_distance : float
            Travel of a forward macro-step (m), in (0, 0.25]. Default 0.05 m.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        render_mode: str | None = None,
        turn_angle: float = math.radians(30.0),
        forward_distance: float = 0.05,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not 0.0 < turn_angle <= math.pi:
            raise ValueError(f"turn_angle must lie in (0, pi] radians, got {turn_angle!r}")
        if not 0.0 < forward_distance <= 0.25:
            raise ValueError(
                f"forward_distance must lie in (0, 0.25] metres, got {forward_distance!r}"
            )
        self.render_mode = render_mode
        self.turn_angle = float(turn_angle)
        self.forward_distance = float(forward_distance)

        self.model = load_arena_model()
        self.data = mujoco.MjData(self.model)
        timestep = self.model.opt.timestep
        # Largest wheel speed <= MAX_WHEEL_SPEED that covers the move in whole steps.
        self._turn_steps = math.ceil(
            self.turn_angle * AXLE_LENGTH / (2 * MAX_WHEEL_SPEED * WHEEL_RADIUS * timestep)
        )
        self._turn_speed = (
            self.turn_angle * AXLE_LENGTH / (2 * WHEEL_RADIUS * self._turn_steps * timestep)
        )
        self._forward_steps = math.ceil(
            self.forward_distance / (MAX_WHEEL_SPEED * WHEEL_RADIUS * timestep)
        )
        self._forward_speed = self.forward_distance / (
            WHEEL_RADIUS * self._forward_steps * timestep
        )

        def sensor_address(name: str) -> int:
            return int(self.model.sensor_adr[self.model.sensor(f"{ROBOT_PREFIX}/{name}").id])

        self._ir_addresses = np.array([sensor_address(name) for name in IR_SENSOR_NAMES])
        self._contact_indices = np.array([IR_SENSOR_NAMES.index(n) for n in CONTACT_SENSORS])
        self._contact_addresses = self._ir_addresses[self._contact_indices]
        self._top_indices = self._contact_indices + len(MAIN_RING)
        self._surface_distances = self._distances_to_body_surface(CONTACT_SENSORS)
        self._touch_distances = self._surface_distances + CONTACT_MARGIN
        self._free_joint = self.model.joint(f"{ROBOT_PREFIX}/").id
        self._qpos_address = int(self.model.jnt_qposadr[self._free_joint])
        self._robot_root = self.model.body(f"{ROBOT_PREFIX}/").id
        self._chassis_geom = self.model.geom(f"{ROBOT_PREFIX}/chassis_collision").id
        self._tall_geoms = {
            item.name: self.model.geom(item.name).id
            for item in arena_objects()
            if item.name.startswith("wall_") or item.name == "obstacle"
        }

        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        self.observation_space = spaces.Dict(
            {
                "image": spaces.Box(0, 255, (CAMERA_HEIGHT, CAMERA_WIDTH, 3), np.uint8),
                "ir": spaces.Box(0.0, IR_RANGE, (len(IR_SENSOR_NAMES),), np.float32),
            }
        )
        self._renderer = None
        self._scene_option = mujoco.MjvOption()
        self._scene_option.flags[mujoco.mjtVisFlag.mjVIS_RANGEFINDER] = False
        self._has_reset = False

    # ----------------------------------------------------------------- geometry
    def _distances_to_body_surface(self, names: tuple[str, ...]) -> np.ndarray:
        """Distance along each sensor's ray from the sensor to the body cylinder."""
        data = mujoco.MjData(self.model)
        mujoco.mj_resetData(self.model, data)
        mujoco.mj_kinematics(self.model, data)
        chassis = self.model.body(f"{ROBOT_PREFIX}/chassis").id
        centre = data.xpos[chassis]
        distances = []
        for name in names:
            site = self.model.site(f"{ROBOT_PREFIX}/{name}").id
            origin = data.site_xpos[site] - centre
            direction = data.site_xmat[site].reshape(3, 3)[:, 2]
            # Solve |origin_xy + t direction_xy| = BODY_RADIUS for t > 0.
            a = direction[:2] @ direction[:2]
            b = 2 * origin[:2] @ direction[:2]
            c = origin[:2] @ origin[:2] - BODY_RADIUS**2
            distances.append((-b + math.sqrt(b * b - 4 * a * c)) / (2 * a))
        return np.array(distances)

    def sensed_contact(self, ir: np.ndarray) -> str | None:
        """Classify what the IR readings say the robot touches.

        Parameters
        ----------
        ir : array of shape (16,)
            Readings in the order of ``IR_SENSOR_NAMES`` (as in the observation).

        Returns
        -------
        ``"goal"`` (a low object: the top ring sees nothing there), ``"tall"`` (the
        obstacle or a wall) or None (no contact sensor within ``CONTACT_MARGIN`` of
        the body's surface).
        """
        ir = np.asarray(ir, dtype=float)
        if ir.shape != (len(IR_SENSOR_NAMES),):
            raise ValueError(f"ir must have shape ({len(IR_SENSOR_NAMES)},), got {ir.shape}")
        readings = ir[self._contact_indices]
        touching = readings <= self._touch_distances
        if not touching.any():
            return None
        gaps = np.where(touching, readings - self._surface_distances, np.inf)
        nearest = int(np.argmin(gaps))
        return "tall" if ir[self._top_indices[nearest]] < IR_RANGE else "goal"

    def _any_touching(self) -> bool:
        readings = self.data.sensordata[self._contact_addresses]
        return bool(((readings >= 0.0) & (readings <= self._touch_distances)).any())

    def _read_ir(self) -> np.ndarray:
        """Current readings (float64), clipped to ``IR_RANGE``; misses read ``IR_RANGE``."""
        readings = self.data.sensordata[self._ir_addresses]
        return np.where(readings < 0.0, IR_RANGE, np.minimum(readings, IR_RANGE))

    def _pose(self) -> np.ndarray:
        qpos = self.data.qpos[self._qpos_address : self._qpos_address + 7]
        return np.array([qpos[0], qpos[1], _yaw_of(qpos[3:7])])

    def _contacts(self) -> list[tuple[str, str]]:
        pairs = []
        for contact in self.data.contact[: self.data.ncon]:
            geoms = (int(contact.geom1), int(contact.geom2))
            robot_side = [
                self.model.body_rootid[self.model.geom_bodyid[geom]] == self._robot_root
                for geom in geoms
            ]
            if robot_side[0] == robot_side[1]:
                continue
            robot_geom, other_geom = geoms if robot_side[0] else geoms[::-1]
            pairs.append((self.model.geom(robot_geom).name, self.model.geom(other_geom).name))
        return sorted(pairs)

    def _nearest_tall_object(self) -> str:
        distances = {
            name: mujoco.mj_geomDistance(self.model, self.data, self._chassis_geom, geom, 0.5, None)
            for name, geom in self._tall_geoms.items()
        }
        nearest = min(distances, key=distances.get)
        return "obstacle" if nearest == "obstacle" else "wall"

    # ---------------------------------------------------------------- episodes
    def _sample_start(self) -> tuple[float, float, float]:
        keep_out = BODY_RADIUS + START_CLEARANCE
        low, high = -ARENA_SIZE / 2 + keep_out, ARENA_SIZE / 2 - keep_out
        boxes = [
            (item.position, item.size)
            for item in arena_objects()
            if item.name in ("obstacle", "goal")
        ]
        while True:
            x, y = self.np_random.uniform(low, high, size=2)
            if all(_box_gap(x, y, centre, size) >= keep_out for centre, size in boxes):
                return float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi))

    def place_robot(self, x: float, y: float, yaw: float) -> None:
        """Put the robot at rest at ``(x, y)`` (m) with heading ``yaw`` (rad).

        For tests and scripted evaluation; ``reset`` calls it with a random pose.
        """
        mujoco.mj_resetData(self.model, self.data)
        address = self._qpos_address
        self.data.qpos[address : address + 3] = (x, y, 0.0)
        self.data.qpos[address + 3 : address + 7] = (
            math.cos(yaw / 2),
            0.0,
            0.0,
            math.sin(yaw / 2),
        )
        mujoco.mj_forward(self.model, self.data)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.place_robot(*self._sample_start())
        self._has_reset = True
        ir = self._read_ir()
        return self._observation(ir), self._info(ir, None)

    def step(self, action):
        if not self._has_reset:
            raise RuntimeError("call reset() before step()")
        if not self.action_space.contains(action):
            raise ValueError(
                f"action must be 0 (turn-left), 1 (turn-right) or 2 (forward), got {action!r}"
            )
        action = int(action)
        if action == FORWARD:
            wheel_speeds, steps = (self._forward_speed, self._forward_speed), self._forward_steps
        else:
            sign = 1.0 if action == TURN_LEFT else -1.0
            wheel_speeds = (-sign * self._turn_speed, sign * self._turn_speed)
            steps = self._turn_steps

        sensed = None
        self.data.ctrl[:] = wheel_speeds  # (left, right)
        for _ in range(steps):
            mujoco.mj_step(self.model, self.data)
            # Only forward motion brings the round body to an object. sensordata holds
            # the readings taken during the step just made (at its start); the full
            # classification runs only when a contact sensor is close (cheap test).
            if action == FORWARD and self._any_touching():
                sensed = self.sensed_contact(self._read_ir())
                if sensed is not None:
                    break
        self.data.ctrl[:] = 0.0
        if sensed is None:
            mujoco.mj_step(self.model, self.data, nstep=SETTLE_STEPS)
        mujoco.mj_forward(self.model, self.data)  # sensors and contacts of the final state

        if sensed == "goal":
            event, reward = "goal", 1.0
        elif sensed == "tall":
            event, reward = self._nearest_tall_object(), -1.0
        else:
            event, reward = None, 0.0
        ir = self._read_ir()
        return self._observation(ir), reward, event is not None, False, self._info(ir, event)

    # ------------------------------------------------------------ observations
    def _render_camera(self, camera: str) -> np.ndarray:
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model, CAMERA_HEIGHT, CAMERA_WIDTH)
        self._renderer.update_scene(self.data, camera, scene_option=self._scene_option)
        return self._renderer.render().copy()  # the renderer reuses its buffer

    def _observation(self, ir: np.ndarray) -> dict[str, np.ndarray]:
        return {"image": self._render_camera(ROBOT_CAMERA), "ir": ir.astype(np.float32)}

    def _info(self, ir: np.ndarray, event: str | None) -> dict:
        return {
            "pose": self._pose(),
            "ir": ir.astype(np.float32),
            "contacts": self._contacts(),
            "time": float(self.data.time),
            "event": event,
        }

    def render(self):
        """Return a 240x320 RGB overhead view when ``render_mode="rgb_array"``."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called with render_mode=None; "
                "create the env with render_mode='rgb_array' to get images"
            )
            return None
        return self._render_camera(OVERHEAD_CAMERA)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        super().close()
