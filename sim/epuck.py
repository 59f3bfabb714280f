"""e-puck visual servoing in MuJoCo (paper section III.E, Fig. 8; docs/epuck.md)."""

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
    ROBOT_BODY_RADIUS,
    ROBOT_CAMERA,
    ROBOT_PREFIX,
    ArenaVariation,
    arena_objects,
    check_walls,
    footprint_gap,
    load_arena_model,
)
from sim.rendering import import_mujoco, new_renderer

mujoco = import_mujoco()

ACTION_NAMES = ("turn-left", "turn-right", "forward")
TURN_LEFT, TURN_RIGHT, FORWARD = range(3)

WHEEL_RADIUS = 0.02
"""Wheel radius (m), Webots E-puck PROTO."""
AXLE_LENGTH = 0.052
"""Distance between the wheel centres (m), Webots E-puck PROTO."""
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
within it reads ``IR_RANGE`` (the e-puck's IR range: the Webots lookup table ends at
0.07 m, assets/README.md)."""
CONTACT_SENSORS = ("ps0", "ps1", "ps6", "ps7")
"""Main-ring sensors that end a forward move: the four that look ahead (17 and 46 deg either
side). A hit is what lies ahead; they sense every graze of a corner before the body touches
(tests/test_epuck_env.py), and the side sensors ps2/ps5 would end a drive that merely passes
beside an object."""
SIX_CONTACT_SENSORS = ("ps0", "ps1", "ps2", "ps5", "ps6", "ps7")
"""The earlier rule with the side sensors too, kept for the measurements made with it."""
HIT_DISTANCE = 0.04
"""A contact sensor reports a hit when it reads at most this distance (m; Webots value
~160; the sensors sit 4-6 mm inside the body). Single rays 17-44 deg apart see a box
corner between them only late: over 22 662 measured drives grazing the obstacle's and
the goal's corners, the nearest contact sensor read at most 33.3 mm when the body
first touched. 40 mm leaves 7 mm to spare, so no contact happens unseen; the robot
stops 10-35 mm short of the nearest object (1000 measured drives)."""
CHECK_EVERY = 2
"""Physics steps between IR checks during a forward move (8 ms, at most 1 mm)."""
SETTLE_STEPS = 15
"""Physics steps (60 ms) with the wheels commanded to rest at the end of every
macro-step, and after placing the robot at reset: the robot is at rest (residual
speeds below 0.03 rad/s) whenever it is observed."""
START_CLEARANCE = 0.05
"""Least gap (m) between the robot's body and any wall, the obstacle or the goal at
the start of an episode."""


def _yaw_of(quaternion: np.ndarray) -> float:
    w, x, y, z = quaternion
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


class EpuckServoEnv(gymnasium.Env):
    """Drive a simulated e-puck to the goal box, seeing the arena through its camera.

    The arena (``sim/arena.py``, paper section III.E and Fig. 8) is a 0.7 m x 0.7 m
    room whose four walls and floor carry natural photos (or, ``walls="mosaic"``,
    walls of 12 x 4 distinct natural-image tiles), with a tall blue obstacle
    (0.1 m x 0.1 m x 0.12 m) in the middle and a low goal box (0.2 m x 0.2 m x
    0.045 m, yellow/amber checkerboard, with checkered posters on the two walls
    behind it) flush in the +x/+y corner: the training room, which the arguments
    ``wall_images`` ... ``obstacle_position`` change. The robot is ``assets/epuck.xml``
    (Webots E-puck PROTO dimensions) on two velocity-servoed wheels.

    Action Space
        ``Discrete(3)`` (``ACTION_NAMES``); each action is one macro-step of the wheel
        controller, then ``SETTLE_STEPS`` (15) physics steps with the wheels told to
        stop, so every observation is taken at rest:

        - 0 ``turn-left``: wheels at -w/+w for as long as wheel odometry needs for
          ``turn_angle`` (default 30 deg): 28 steps of 4 ms. The body turns
          29.90 +- 0.004 deg (measured; the rest is wheel slip while speeding up);
        - 1 ``turn-right``: the same, clockwise;
        - 2 ``forward``: both wheels at +w for ``forward_distance`` (default
          0.05 m): 100 steps. The body moves 49.83 mm (measured), unless a hit is
          sensed on the way.

        w is the largest wheel speed up to the e-puck's 6.28 rad/s that covers the
        move in whole 4 ms physics steps (6.08 rad/s turning, 6.25 rad/s forward).

    Observation Space
        ``Dict`` with

        - ``"image"``: ``Box(0, 255, (240, 320, 3), uint8)``, the robot camera
          (``epuck/epuck_camera``: 0.038 m ahead of the axle, 0.028 m up, looking
          along the heading, vertical field 37.05 deg = the e-puck's 0.84 rad
          horizontal field at 4:3);
        - ``"ir"``: ``Box(0, IR_RANGE, (16,), float32)``, rangefinder distances in
          metres along each ray from the sensor to the first surface, ``IR_RANGE``
          (0.07 m, the e-puck's useful range) when nothing is nearer; order
          ``IR_SENSOR_NAMES`` = ``ps0..ps7`` (the e-puck ring, z = 0.033 m, 9.2 deg
          up) then ``top0..top7`` (a second ring on the top plate, z = 0.048 m,
          30 deg up, same directions).

    Rewards
        From the IR readings only (paper: "the robot uses its infrared sensors to
        understand whether it hits the obstacle or the goal"), checked every
        ``CHECK_EVERY`` (2) physics steps of a ``forward`` move (8 ms, at most 1 mm
        of travel); turning in place cannot bring the round body closer. A hit is
        sensed when a front sensor (``CONTACT_SENSORS`` = ps0, ps1, ps6, ps7) reads
        at most ``HIT_DISTANCE`` (0.04 m). The nearest of them
        decides what was hit: if the top-ring sensor of the same direction sees
        something within ``IR_RANGE`` the object is tall, the obstacle or a wall,
        reward -1; if the top ring sees nothing there, the object is lower than the
        robot, the goal, reward +1. Any other step: ``step_reward`` (default 0), the
        reward for time. See :meth:`sensed_contact`.

    Starting State
        Position uniform over the floor at least ``START_CLEARANCE`` (0.05 m) from
        every wall, the obstacle and the goal (rejection sampling), yaw uniform in
        [-pi, pi), at rest; drawn from ``self.np_random``. ``reset(options={"pose":
        (x, y, yaw)})`` starts at a given pose instead (for tests and evaluation).

    Episode End
        Terminated when a hit is sensed (goal, obstacle or wall); the robot stops
        where it sensed it, 10-35 mm from the object. Truncation is left to the
        ``TimeLimit`` wrapper: ``SaccadeTree/EpuckServo-v0`` is registered with
        ``max_episode_steps=40`` and the project's task settings (0.08 m forward steps,
        ``step_reward=-0.01``; sim/registration.py).

    Info
        ``pose``: ``np.array([x, y, yaw])`` (m, m, rad); ``ir``: the readings of the
        observation; ``contacts``: sorted ``(robot_geom, other_geom)`` name pairs
        MuJoCo has in contact now (the wheels' and skids' floor contacts included);
        ``time``: simulated seconds; ``event``: ``"goal"``, ``"obstacle"``,
        ``"wall"`` or None. Goal against tall object is what the sensors said; which
        tall object (the IR rings cannot tell the obstacle from a wall) is named
        from the simulator's geometry, for evaluation only.

    Arguments
        render_mode : None or ``"rgb_array"``
            With ``"rgb_array"``, :meth:`render` returns a 240x320 overhead view.
        turn_angle : float
            Odometry yaw of a turn macro-step (rad), in (0, pi]. Default 30 deg.
        forward_distance : float
            Odometry travel of a forward macro-step (m), in (0, 0.25]. Default 0.05.
        contact_sensors : tuple of str
            Main-ring sensors whose readings end a forward move (default
            ``CONTACT_SENSORS``, the four front ones; ``SIX_CONTACT_SENSORS`` adds the
            side sensors ps2/ps5); docs/epuck.md, "Sensing".
        step_reward : float
            Reward of a step that senses no hit, in [-1, 0]: a cost of time (default 0).
        walls : str
            What the walls show, of ``sim.arena.WALL_STYLES``: ``"photos"`` (default, one
            photo per wall) or ``"mosaic"`` (12 x 4 distinct tiles per wall).
        wall_images, floor_image, light_brightness, light_colour, distractor, goal_corner, obstacle_position
            A room changed from the training room's (``sim.arena.ArenaVariation``, which
            checks them; docs/variations.md): ``wall_images={"north": path, ...}`` and
            ``floor_image=path`` show any image file there (stretched over the face);
            ``light_brightness`` (default 1) scales and ``light_colour`` (an RGB tint,
            default white) tints the light; ``distractor`` (a ``sim.arena.Distractor`` or
            ``{"rgb", "size", "position"}``) adds a box only the camera sees;
            ``goal_corner`` (default ``"north-east"``) moves the goal and its posters;
            ``obstacle_position`` (default (0, 0)) moves the obstacle. Starts and the
            ``pose`` option keep clear of the obstacle and the goal wherever they are;
            the IR rule needs no change (the goal is the low box wherever it stands).
            The named rooms of ``sim.registration.VARIATIONS`` are registered ids.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}
    ACTION_NAMES = ACTION_NAMES

    def __init__(
        self,
        render_mode: str | None = None,
        turn_angle: float = math.radians(30.0),
        forward_distance: float = 0.05,
        contact_sensors: tuple[str, ...] = CONTACT_SENSORS,
        step_reward: float = 0.0,
        walls: str = "photos",
        wall_images: dict | None = None,
        floor_image=None,
        light_brightness: float = 1.0,
        light_colour: tuple[float, float, float] = (1.0, 1.0, 1.0),
        distractor=None,
        goal_corner: str = "north-east",
        obstacle_position: tuple[float, float] = (0.0, 0.0),
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if not 0.0 < turn_angle <= math.pi:
            raise ValueError(f"turn_angle must lie in (0, pi] radians, got {turn_angle!r}")
        if not 0.0 < forward_distance <= 0.25:
            raise ValueError(
                f"forward_distance must lie in (0, 0.25] metres, got {forward_distance!r}"
            )
        unknown = sorted(set(contact_sensors) - set(MAIN_RING))
        if unknown or not contact_sensors:
            raise ValueError(
                f"contact_sensors must be a non-empty choice of {MAIN_RING}, got {contact_sensors!r}"
            )
        if not -1.0 <= step_reward <= 0.0:
            raise ValueError(f"step_reward must lie in [-1, 0], got {step_reward!r}")
        self.walls = check_walls(walls)
        self.variation = ArenaVariation(
            wall_images=wall_images or {},
            floor_image=floor_image,
            light_brightness=light_brightness,
            light_colour=light_colour,
            distractor=distractor,
            goal_corner=goal_corner,
            obstacle_position=obstacle_position,
        )
        self.render_mode = render_mode
        self.step_reward = float(step_reward)
        self.turn_angle = float(turn_angle)
        self.forward_distance = float(forward_distance)

        self.model = load_arena_model(self.walls, self.variation)
        self.data = mujoco.MjData(self.model)
        timestep = self.model.opt.timestep
        # Largest wheel speed <= MAX_WHEEL_SPEED that covers the move in whole steps.
        self._turn_steps = math.ceil(
            self.turn_angle * AXLE_LENGTH / (2 * MAX_WHEEL_SPEED * WHEEL_RADIUS * timestep)
        )
        self._turn_speed = (
            self.turn_angle * AXLE_LENGTH / (2 * WHEEL_RADIUS * self._turn_steps * timestep)
        )
        self._forward_steps = CHECK_EVERY * math.ceil(
            self.forward_distance / (MAX_WHEEL_SPEED * WHEEL_RADIUS * timestep * CHECK_EVERY)
        )
        self._forward_speed = self.forward_distance / (
            WHEEL_RADIUS * self._forward_steps * timestep
        )

        def sensor_address(name: str) -> int:
            return int(self.model.sensor_adr[self.model.sensor(f"{ROBOT_PREFIX}/{name}").id])

        self._ir_addresses = np.array([sensor_address(name) for name in IR_SENSOR_NAMES])
        self._contact_indices = np.array([IR_SENSOR_NAMES.index(n) for n in contact_sensors])
        self._contact_addresses = self._ir_addresses[self._contact_indices]
        self._top_indices = self._contact_indices + len(MAIN_RING)
        free_joint = self.model.joint(f"{ROBOT_PREFIX}/").id
        self._qpos_address = int(self.model.jnt_qposadr[free_joint])
        robot_root = self.model.body(f"{ROBOT_PREFIX}/").id
        self._is_robot_geom = self.model.body_rootid[self.model.geom_bodyid] == robot_root
        self._geom_names = [self.model.geom(index).name for index in range(self.model.ngeom)]
        self._chassis_geom = self.model.geom(f"{ROBOT_PREFIX}/chassis_collision").id
        objects = arena_objects(self.walls, self.variation)
        self._boxes = [
            (item.position, item.size) for item in objects if item.name in ("obstacle", "goal")
        ]
        self._tall_geoms = {
            item.name: self.model.geom(item.name).id
            for item in objects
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

    # ----------------------------------------------------------------- sensing
    def sensed_contact(self, ir: np.ndarray) -> str | None:
        """Classify what the IR readings say the robot touches.

        Parameters
        ----------
        ir : array of shape (16,)
            Readings in the order of ``IR_SENSOR_NAMES`` (as in the observation).

        Returns
        -------
        str or None
            None when no sensor of ``CONTACT_SENSORS`` reads at most
            ``HIT_DISTANCE``. Otherwise the nearest such sensor decides: ``"tall"``
            (the obstacle or a wall) when the top-ring sensor of its direction reads
            less than ``IR_RANGE``, else ``"goal"`` (lower than the robot).
        """
        ir = np.asarray(ir, dtype=float)
        if ir.shape != (len(IR_SENSOR_NAMES),):
            raise ValueError(f"ir must have shape ({len(IR_SENSOR_NAMES)},), got {ir.shape}")
        readings = ir[self._contact_indices]
        nearest = int(np.argmin(readings))
        if readings[nearest] > HIT_DISTANCE:
            return None
        return "tall" if ir[self._top_indices[nearest]] < IR_RANGE else "goal"

    def _step_without_sensors(self, steps: int) -> None:
        """Advance ``steps`` physics steps skipping the 16 rangefinder rays: turns and
        settling cannot bring the round body to an object, and the final
        ``mj_forward`` of every macro-step computes the readings that are observed."""
        flags = self.model.opt.disableflags
        self.model.opt.disableflags = flags | mujoco.mjtDisableBit.mjDSBL_SENSOR
        try:
            mujoco.mj_step(self.model, self.data, nstep=steps)
        finally:
            self.model.opt.disableflags = flags

    def _any_touching(self) -> bool:
        # Runs every CHECK_EVERY physics steps: plain floats beat numpy at this size.
        readings = self.data.sensordata[self._contact_addresses].tolist()
        return any(0.0 <= reading <= HIT_DISTANCE for reading in readings)

    def read_ir(self) -> np.ndarray:
        """The current IR readings, as in the observation but float64 (m).

        MuJoCo's rangefinders read -1 when their ray hits nothing; that and anything
        beyond ``IR_RANGE`` reads ``IR_RANGE``.
        """
        readings = self.data.sensordata[self._ir_addresses]
        return np.where(readings < 0.0, IR_RANGE, np.minimum(readings, IR_RANGE))

    def _pose(self) -> np.ndarray:
        qpos = self.data.qpos[self._qpos_address : self._qpos_address + 7]
        return np.array([qpos[0], qpos[1], _yaw_of(qpos[3:7])])

    def _contacts(self) -> list[tuple[str, str]]:
        geoms = self.data.contact.geom[: self.data.ncon]
        on_robot = self._is_robot_geom[geoms]
        pairs = []
        for (first, second), (first_on_robot, second_on_robot) in zip(
            geoms.tolist(), on_robot.tolist(), strict=True
        ):
            if first_on_robot != second_on_robot:
                robot_geom, other_geom = (first, second) if first_on_robot else (second, first)
                pairs.append((self._geom_names[robot_geom], self._geom_names[other_geom]))
        return sorted(pairs)

    def _nearest_tall_object(self) -> str:
        distances = {
            name: mujoco.mj_geomDistance(self.model, self.data, self._chassis_geom, geom, 0.5, None)
            for name, geom in self._tall_geoms.items()
        }
        nearest = min(distances, key=distances.get)
        return "obstacle" if nearest == "obstacle" else "wall"

    # ---------------------------------------------------------------- episodes
    def _clearance(self, x: float, y: float) -> float:
        """Gap (m) between the body at (x, y) and the nearest wall, obstacle or goal."""
        to_walls = ARENA_SIZE / 2 - max(abs(x), abs(y))
        to_boxes = min(footprint_gap(x, y, centre, size) for centre, size in self._boxes)
        return min(to_walls, to_boxes) - ROBOT_BODY_RADIUS

    def _sample_start(self) -> tuple[float, float, float]:
        half = ARENA_SIZE / 2 - ROBOT_BODY_RADIUS - START_CLEARANCE
        while True:
            x, y = self.np_random.uniform(-half, half, size=2)
            if self._clearance(x, y) >= START_CLEARANCE:
                return float(x), float(y), float(self.np_random.uniform(-math.pi, math.pi))

    def _place_robot(self, x: float, y: float, yaw: float) -> None:
        mujoco.mj_resetData(self.model, self.data)
        address = self._qpos_address
        self.data.qpos[address : address + 3] = (x, y, 0.0)
        self.data.qpos[address + 3 : address + 7] = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
        # Let the wheels and skids settle into their contacts, then restart the clock.
        self._step_without_sensors(SETTLE_STEPS)
        self.data.time = 0.0
        mujoco.mj_forward(self.model, self.data)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode at a random free pose, or at ``options["pose"]``.

        Parameters
        ----------
        seed : int, optional
            Seeds ``self.np_random`` (Gymnasium convention).
        options : dict, optional
            ``{"pose": (x, y, yaw)}`` (m, m, rad) places the robot there, at rest;
            the body must lie inside the arena without overlapping the obstacle or
            the goal.
        """
        super().reset(seed=seed)
        unknown = set(options or {}) - {"pose"}
        if unknown:
            raise ValueError(f"unknown reset options {sorted(unknown)}; the only one is 'pose'")
        if options and "pose" in options:
            if len(options["pose"]) != 3:
                raise ValueError(f"pose must be (x, y, yaw), got {options['pose']!r}")
            x, y, yaw = (float(value) for value in options["pose"])
            if not all(math.isfinite(value) for value in (x, y, yaw)):
                raise ValueError(f"pose must be finite, got {options['pose']!r}")
            if self._clearance(x, y) < 0.0:
                raise ValueError(
                    f"pose {options['pose']!r} puts the body outside the arena or into the "
                    f"obstacle or the goal; choose (x, y) at least {ROBOT_BODY_RADIUS} m "
                    "clear of them"
                )
        else:
            x, y, yaw = self._sample_start()
        self._place_robot(x, y, yaw)
        self._has_reset = True
        ir = self.read_ir()
        return self._observation(ir), self._info(ir, None)

    def simulate(self, action) -> str | None:
        """Run the physics of one macro-step, without rendering or episode bookkeeping.

        :meth:`step` is this plus the observation; call it directly for image-free
        rollouts (e.g. a baseline on the true pose, or timing the physics).

        Returns
        -------
        str or None
            What the IR rule sensed during the move: ``"goal"``, ``"tall"`` or None
            (see :meth:`sensed_contact`).
        """
        if not self._has_reset:
            raise RuntimeError("call reset() before step() or simulate()")
        if not self.action_space.contains(action):
            raise ValueError(
                f"action must be 0 (turn-left), 1 (turn-right) or 2 (forward), got {action!r}"
            )
        sensed = None
        if int(action) == FORWARD:
            self.data.ctrl[:] = self._forward_speed  # (left, right)
            for _ in range(self._forward_steps // CHECK_EVERY):
                mujoco.mj_step(self.model, self.data, nstep=CHECK_EVERY)
                # Only forward motion brings the round body to an object. sensordata
                # holds the readings taken during the last step (at its start); the
                # full rule runs only when a contact sensor is close.
                if self._any_touching():
                    sensed = self.sensed_contact(self.read_ir())
                    break
        else:
            sign = 1.0 if int(action) == TURN_LEFT else -1.0
            self.data.ctrl[:] = (-sign * self._turn_speed, sign * self._turn_speed)
            self._step_without_sensors(self._turn_steps)
        self.data.ctrl[:] = 0.0
        if sensed is None:
            self._step_without_sensors(SETTLE_STEPS)
        mujoco.mj_forward(self.model, self.data)  # sensors and contacts of the final state
        return sensed

    def step(self, action):
        sensed = self.simulate(action)
        if sensed == "goal":
            event, reward = "goal", 1.0
        elif sensed == "tall":
            event, reward = self._nearest_tall_object(), -1.0
        else:
            event, reward = None, self.step_reward
        ir = self.read_ir()
        return self._observation(ir), reward, event is not None, False, self._info(ir, event)

    # ------------------------------------------------------------ observations
    def _render_camera(self, camera: str) -> np.ndarray:
        if self._renderer is None:
            self._renderer = new_renderer(self.model, CAMERA_HEIGHT, CAMERA_WIDTH)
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
