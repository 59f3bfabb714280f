<!--
  GCtronic / EPFL e-puck (version 1) for MuJoCo, Menagerie style.

  Dimensions, masses, camera and the eight IR proximity sensors follow the Webots
  E-puck PROTO (cyberbotics/webots, projects/robots/gctronic/e-puck/protos/) and
  GCtronic's e-puck data; see assets/README.md for every number and its source.

  Frame: x forward (camera side), y left, z up; origin on the floor, under the axle
  centre. The robot file holds no <compiler>, <option> or <visual> element and no
  free joint, so that dm_control.mjcf can attach it to an arena at a free-joint
  attachment frame (sim/arena.py does this and owns the `home` keyframe).

  Rangefinders cast a ray along their site's +z axis. Sites are oriented with
  `zaxis` = (cos t cos yaw, cos t sin yaw, sin t) for the yaw and up-tilt t listed
  in the comment beside each site.
-->
<mujoco model="epuck">
  <default>
    <default class="epuck">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" mass="0"/>
      </default>
      <default class="collision">
        <geom group="3"/>
        <default class="wheel">
          <!-- Ellipsoid, not cylinder: a cylinder's rim scrubs badly when turning. -->
          <geom type="ellipsoid" size="0.02 0.0025 0.02" condim="3" friction="1 0.005 0.0001"
            mass="0.005"/>
        </default>
        <default class="skid">
          <!-- Frictionless ball casters that keep the body level. priority="1" makes
               their condim 1 win over the floor's condim 3 (MuJoCo otherwise takes
               the larger condim of the two geoms and the skids would drag). -->
          <geom type="sphere" size="0.0025" condim="1" priority="1" mass="0"/>
        </default>
      </default>
      <default class="wheel_joint">
        <!-- Armature stands for the geared motor's reflected rotor inertia (a
             modelling choice, not a measured e-puck value): without it the 5 g
             wheel's tiny inertia makes the torque-limited servo overshoot, the
             wheels slip and the body rocks. -->
        <joint type="hinge" axis="0 1 0" armature="5e-5"/>
      </default>
      <default class="wheel_motor">
        <!-- Velocity servo; 6.28 rad/s is the e-puck's top wheel speed. A larger
             torque limit than 0.02 N m makes the robot hop at start-up. -->
        <velocity kv="0.05" ctrlrange="-6.28 6.28" forcerange="-0.02 0.02"/>
      </default>
      <default class="ir_sensor">
        <site type="sphere" size="0.0015" group="4" rgba="1 0.2 0.2 1"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="body_shell" rgba="0.78 0.8 0.82 1" specular="0.2"/>
    <material name="top_plate" rgba="0.184 0.635 0.184 1" specular="0.2"/>
    <material name="wheel_tire" rgba="0.12 0.12 0.12 1" specular="0.1"/>
    <material name="camera_lens" rgba="0.02 0.02 0.02 1"/>
    <material name="front_marker" rgba="1 0.65 0 1"/>
  </asset>

  <worldbody>
    <body name="chassis" childclass="epuck">
      <!-- Webots E-puck: body mass 0.15 kg, centre of mass 15 mm up, inertia diagonal. -->
      <inertial pos="0 0 0.015" mass="0.15" diaginertia="9.78585e-05 8.64333e-05 8.74869e-05"/>
      <geom name="chassis_collision" class="collision" type="cylinder" size="0.037 0.0225"
        pos="0 0 0.025"/>
      <geom name="front_skid" class="skid" pos="0.025 0 0.0025"/>
      <geom name="rear_skid" class="skid" pos="-0.025 0 0.0025"/>
      <geom name="chassis_visual" class="visual" type="cylinder" size="0.037 0.0225"
        pos="0 0 0.025" material="body_shell"/>
      <geom name="top_plate_visual" class="visual" type="cylinder" size="0.035 0.0008"
        pos="0 0 0.0483" material="top_plate"/>
      <geom name="front_marker_visual" class="visual" type="box" size="0.008 0.004 0.0006"
        pos="0.024 0 0.0497" material="front_marker"/>
      <geom name="camera_visual" class="visual" type="box" size="0.0015 0.004 0.003"
        pos="0.0360 0 0.028" material="camera_lens"/>

      <!-- Webots camera: x = 0.03 inside its mesh; here just outside the 0.037 m
           cylinder so the body never enters the view. Horizontal FOV 0.84 rad gives
           fovy = 2 atan(0.75 tan 0.42) = 37.05 deg for a 4:3 image. Looks along +x,
           image up is +z. -->
      <camera name="epuck_camera" pos="0.038 0 0.028" xyaxes="0 -1 0 0 0 1" fovy="37.05"/>

      <!-- Eight IR proximity sensors ps0..ps7 (Webots E-puck PROTO), tilted up by
           0.16 rad = 9.17 deg (E-puckDistanceSensor.proto). -->
      <site name="ps0" class="ir_sensor" pos="0.030 -0.010 0.033" zaxis="0.9441 -0.2886 0.1593"/>  <!-- yaw  -17 -->
      <site name="ps1" class="ir_sensor" pos="0.022 -0.025 0.033" zaxis="0.6858 -0.7102 0.1593"/>  <!-- yaw  -46 -->
      <site name="ps2" class="ir_sensor" pos="0 -0.031 0.033" zaxis="0 -0.9872 0.1593"/>           <!-- yaw  -90 -->
      <site name="ps3" class="ir_sensor" pos="-0.030 -0.015 0.033" zaxis="-0.8717 -0.4635 0.1593"/> <!-- yaw -152 -->
      <site name="ps4" class="ir_sensor" pos="-0.030 0.015 0.033" zaxis="-0.8717 0.4635 0.1593"/>  <!-- yaw  152 -->
      <site name="ps5" class="ir_sensor" pos="0 0.031 0.033" zaxis="0 0.9872 0.1593"/>             <!-- yaw   90 -->
      <site name="ps6" class="ir_sensor" pos="0.022 0.025 0.033" zaxis="0.6858 0.7102 0.1593"/>    <!-- yaw   46 -->
      <site name="ps7" class="ir_sensor" pos="0.030 0.010 0.033" zaxis="0.9441 0.2886 0.1593"/>    <!-- yaw   17 -->

      <!-- Second ring (not on the real e-puck; an extension board on its top):
           the same eight directions, at the top plate (z = 0.048), tilted up 30 deg.
           Its rays pass above any object lower than the robot (the goal, 0.045 m)
           and hit the tall ones (obstacle 0.12 m, walls 0.25 m), which is how the
           robot tells the goal from the obstacle (paper, section III.E). -->
      <site name="top0" class="ir_sensor" pos="0.030 -0.010 0.048" zaxis="0.8282 -0.2532 0.5"/>  <!-- yaw  -17 -->
      <site name="top1" class="ir_sensor" pos="0.022 -0.025 0.048" zaxis="0.6016 -0.6230 0.5"/>  <!-- yaw  -46 -->
      <site name="top2" class="ir_sensor" pos="0 -0.031 0.048" zaxis="0 -0.8660 0.5"/>           <!-- yaw  -90 -->
      <site name="top3" class="ir_sensor" pos="-0.030 -0.015 0.048" zaxis="-0.7647 -0.4066 0.5"/> <!-- yaw -152 -->
      <site name="top4" class="ir_sensor" pos="-0.030 0.015 0.048" zaxis="-0.7647 0.4066 0.5"/>  <!-- yaw  152 -->
      <site name="top5" class="ir_sensor" pos="0 0.031 0.048" zaxis="0 0.8660 0.5"/>             <!-- yaw   90 -->
      <site name="top6" class="ir_sensor" pos="0.022 0.025 0.048" zaxis="0.6016 0.6230 0.5"/>    <!-- yaw   46 -->
      <site name="top7" class="ir_sensor" pos="0.030 0.010 0.048" zaxis="0.8282 0.2532 0.5"/>    <!-- yaw   17 -->

      <!-- Wheels: radius 0.02 m, axle 0.052 m (y = +-0.026), axis height 0.02 m. -->
      <body name="left_wheel" pos="0 0.026 0.02">
        <joint name="left_wheel_joint" class="wheel_joint"/>
        <geom name="left_wheel_collision" class="wheel"/>
        <geom name="left_wheel_visual" class="visual" type="cylinder" size="0.02 0.0015"
          zaxis="0 1 0" material="wheel_tire"/>
      </body>
      <body name="right_wheel" pos="0 -0.026 0.02">
        <joint name="right_wheel_joint" class="wheel_joint"/>
        <geom name="right_wheel_collision" class="wheel"/>
        <geom name="right_wheel_visual" class="visual" type="cylinder" size="0.02 0.0015"
          zaxis="0 1 0" material="wheel_tire"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <velocity name="left_wheel_motor" class="wheel_motor" joint="left_wheel_joint"/>
    <velocity name="right_wheel_motor" class="wheel_motor" joint="right_wheel_joint"/>
  </actuator>

  <sensor>
    <rangefinder name="ps0" site="ps0"/>
    <rangefinder name="ps1" site="ps1"/>
    <rangefinder name="ps2" site="ps2"/>
    <rangefinder name="ps3" site="ps3"/>
    <rangefinder name="ps4" site="ps4"/>
    <rangefinder name="ps5" site="ps5"/>
    <rangefinder name="ps6" site="ps6"/>
    <rangefinder name="ps7" site="ps7"/>
    <rangefinder name="top0" site="top0"/>
    <rangefinder name="top1" site="top1"/>
    <rangefinder name="top2" site="top2"/>
    <rangefinder name="top3" site="top3"/>
    <rangefinder name="top4" site="top4"/>
    <rangefinder name="top5" site="top5"/>
    <rangefinder name="top6" site="top6"/>
    <rangefinder name="top7" site="top7"/>
  </sensor>
</mujoco>
