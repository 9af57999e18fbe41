<!--
  Unitree Go2, the project's own MJCF (primitive collision geometry only, no meshes).

  Conventions (see docs/architecture.md, Conventions, and go2_common/constants.py):
  * Bodies appear in Unitree motor order FR, FL, RR, RL, each hip -> thigh -> calf,
    so qpos[7:19] / qvel[6:18] / actuators / joint sensors are in motor order.  Code
    should still use the name-based maps of go2_common.mujoco_indexing.
  * Base frame: x forward, y left, z up (REP-103).  Freejoint quaternion is w-x-y-z
    (MuJoCo convention).
  * No ground, light or payload here: go2_common.scene adds them.

  Sources of the numbers:
  [MEN] google-deepmind/mujoco_menagerie unitree_go2/go2.xml (BSD-3-Clause), itself
        derived from Unitree's go2_description URDF: body masses, CoM positions,
        principal inertias and their orientations, kinematic offsets, joint axes and
        ranges, joint armature/damping/frictionloss, actuator force ranges, the IMU
        site position and the approximate sizes of the collision primitives.
  [CON] go2_common/constants.py (which cites [MEN]): joint ranges, torque limits,
        link lengths 0.213 m, foot radius 0.022 m, default pose.
  [OWN] our own choices, explained where they are made.

  Total mass = 6.921 + 4 * (0.678 + 1.152 + 0.241352) = 15.206408 kg [MEN].
-->
<mujoco model="go2">
  <compiler angle="radian" autolimits="true"/>

  <!-- timestep 0.002 s (one 500 Hz control tick); the scene builder overrides it.
       implicitfast integrates the joint damping implicitly (stable at 2 ms) [OWN].
       Elliptic friction cones with impratio 100 as in [MEN]: they keep feet from
       creeping under load. -->
  <option timestep="0.002" integrator="implicitfast" cone="elliptic" impratio="100"/>

  <default>
    <default class="go2">
      <!-- Joint dynamics [MEN]: damping 2 N m s/rad, armature 0.01 kg m^2 (reflected
           rotor inertia), dry friction 0.2 N m.  Axis y for thigh/calf joints [MEN]. -->
      <joint axis="0 1 0" damping="2" armature="0.01" frictionloss="0.2"/>
      <!-- Collision: contype 1 / conaffinity 0 collides with the ground (conaffinity 1)
           but not with the robot itself.  Self-collision off as in the legged_gym Go2
           training setup; the legs sit laterally outside the trunk box [OWN].
           The ground geom has a higher priority, so the ground's friction and contact
           parameters govern every robot-ground contact (scene.set_ground_friction)
           [OWN].  condim 3 = point contact with sliding friction. -->
      <geom contype="1" conaffinity="0" condim="3" friction="0.8 0.02 0.01" rgba="0.35 0.35 0.38 1"/>
      <site group="4" rgba="1 0.3 0.3 0.3"/>
      <!-- Torque control, gear 1: ctrl is the joint torque in N m; the bridge computes
           the motor PD law itself.  Hip/thigh 23.7 N m [MEN][CON]. -->
      <motor gear="1" ctrlrange="-23.7 23.7"/>
      <default class="hip">
        <!-- Abduction about the body x axis, range +-1.0472 rad [MEN][CON]. -->
        <joint axis="1 0 0" range="-1.0472 1.0472"/>
      </default>
      <default class="front_thigh">
        <joint range="-1.5708 3.4907"/>
      </default>
      <default class="rear_thigh">
        <joint range="-0.5236 4.5379"/>
      </default>
      <default class="calf">
        <!-- Calf range and 45.43 N m force range [MEN][CON]. -->
        <joint range="-2.7227 -0.83776"/>
        <motor ctrlrange="-45.43 45.43"/>
      </default>
      <default class="foot">
        <geom type="sphere" size="0.022" rgba="0.1 0.1 0.1 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <!-- Spawn height 0.3333 m = standing at the default pose (see keyframe "home"). -->
    <body name="base" pos="0 0 0.3333" childclass="go2">
      <!-- Trunk inertia [MEN]. -->
      <inertial pos="0.021112 0 -0.005366" mass="6.921"
                quat="-0.000543471 0.713435 -0.00173769 0.700719"
                diaginertia="0.107027 0.0980771 0.0244531"/>
      <freejoint name="base_free"/>
      <!-- Trunk box, head cylinder and chin sphere, sizes after [MEN]'s primitives. -->
      <geom name="base_trunk" type="box" size="0.1881 0.04675 0.057"/>
      <geom name="base_head" type="cylinder" size="0.05 0.045" pos="0.285 0 0.01"/>
      <geom name="base_chin" type="sphere" size="0.047" pos="0.293 0 -0.06"/>
      <!-- IMU position [MEN]; axes aligned with the base frame. -->
      <site name="imu" pos="-0.02557 0 0.04232" size="0.01"/>

      <!-- ========================= FR (front right) ========================= -->
      <!-- Hip joint at (+0.1934, -0.0465, 0) [MEN][CON]. -->
      <body name="FR_hip" pos="0.1934 -0.0465 0">
        <inertial pos="-0.0054 -0.00194 -0.000105" mass="0.678"
                  quat="0.498237 0.505462 0.499245 0.497014"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FR_hip_joint" class="hip"/>
        <!-- Hip motor housing, a cylinder along y. -->
        <geom name="FR_hip_housing" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" quat="0.707107 0.707107 0 0"/>
        <!-- Thigh joint 0.0955 m outboard of the hip joint [MEN][CON]. -->
        <body name="FR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152"
                    quat="0.551623 -0.0200632 0.0847635 0.829533"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FR_thigh_joint" class="front_thigh"/>
          <!-- Thigh box along -z over the 0.213 m link (half extents of [MEN]'s box). -->
          <geom name="FR_thigh_link" type="box" size="0.017 0.01225 0.1065" pos="0 0 -0.1065"/>
          <!-- Calf joint 0.213 m below the thigh joint [MEN][CON]. -->
          <body name="FR_calf" pos="0 0 -0.213">
            <!-- Calf mass includes the foot [MEN]. -->
            <inertial pos="0.00629595 0.000622121 -0.141417" mass="0.241352"
                      quat="0.703508 -0.00450087 0.00154099 0.710672"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FR_calf_joint" class="calf"/>
            <!-- Shin: two capsules on the axes of [MEN]'s two tilted calf cylinders
                 (capsules instead of cylinders: smoother, cheaper contacts) [OWN]. -->
            <geom name="FR_calf_upper" type="capsule" size="0.013" fromto="-0.0019 0 -0.0012 0.0219 0 -0.1188"/>
            <geom name="FR_calf_lower" type="capsule" size="0.011" fromto="0.0216 0 -0.1155 0.0184 0 -0.1805"/>
            <!-- Foot sphere centre 0.213 m below the calf joint [CON]; [MEN] puts it at
                 x = -0.002, we use 0 so the link length is exactly 0.213 m, the model of
                 the kinematics code [OWN]. -->
            <geom name="FR_foot" class="foot" pos="0 0 -0.213"/>
            <!-- Touch zone around the foot (radius 0.032 > 0.022) for the contact-force
                 sensor; also the foot frame. -->
            <site name="FR_foot" type="sphere" size="0.032" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <!-- ========================= FL (front left) ========================== -->
      <body name="FL_hip" pos="0.1934 0.0465 0">
        <inertial pos="-0.0054 0.00194 -0.000105" mass="0.678"
                  quat="0.497014 0.499245 0.505462 0.498237"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="FL_hip_joint" class="hip"/>
        <geom name="FL_hip_housing" type="cylinder" size="0.046 0.02" pos="0 0.08 0" quat="0.707107 0.707107 0 0"/>
        <body name="FL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152"
                    quat="0.829533 0.0847635 -0.0200632 0.551623"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="FL_thigh_joint" class="front_thigh"/>
          <geom name="FL_thigh_link" type="box" size="0.017 0.01225 0.1065" pos="0 0 -0.1065"/>
          <body name="FL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" mass="0.241352"
                      quat="0.710672 0.00154099 -0.00450087 0.703508"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="FL_calf_joint" class="calf"/>
            <geom name="FL_calf_upper" type="capsule" size="0.013" fromto="-0.0019 0 -0.0012 0.0219 0 -0.1188"/>
            <geom name="FL_calf_lower" type="capsule" size="0.011" fromto="0.0216 0 -0.1155 0.0184 0 -0.1805"/>
            <geom name="FL_foot" class="foot" pos="0 0 -0.213"/>
            <site name="FL_foot" type="sphere" size="0.032" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <!-- ========================= RR (rear right) ========================== -->
      <body name="RR_hip" pos="-0.1934 -0.0465 0">
        <inertial pos="0.0054 -0.00194 -0.000105" mass="0.678"
                  quat="0.499245 0.497014 0.498237 0.505462"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RR_hip_joint" class="hip"/>
        <geom name="RR_hip_housing" type="cylinder" size="0.046 0.02" pos="0 -0.08 0" quat="0.707107 0.707107 0 0"/>
        <body name="RR_thigh" pos="0 -0.0955 0">
          <inertial pos="-0.00374 0.0223 -0.0327" mass="1.152"
                    quat="0.551623 -0.0200632 0.0847635 0.829533"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RR_thigh_joint" class="rear_thigh"/>
          <geom name="RR_thigh_link" type="box" size="0.017 0.01225 0.1065" pos="0 0 -0.1065"/>
          <body name="RR_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 0.000622121 -0.141417" mass="0.241352"
                      quat="0.703508 -0.00450087 0.00154099 0.710672"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RR_calf_joint" class="calf"/>
            <geom name="RR_calf_upper" type="capsule" size="0.013" fromto="-0.0019 0 -0.0012 0.0219 0 -0.1188"/>
            <geom name="RR_calf_lower" type="capsule" size="0.011" fromto="0.0216 0 -0.1155 0.0184 0 -0.1805"/>
            <geom name="RR_foot" class="foot" pos="0 0 -0.213"/>
            <site name="RR_foot" type="sphere" size="0.032" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>

      <!-- ========================= RL (rear left) =========================== -->
      <body name="RL_hip" pos="-0.1934 0.0465 0">
        <inertial pos="0.0054 0.00194 -0.000105" mass="0.678"
                  quat="0.505462 0.498237 0.497014 0.499245"
                  diaginertia="0.00088403 0.000596003 0.000479967"/>
        <joint name="RL_hip_joint" class="hip"/>
        <geom name="RL_hip_housing" type="cylinder" size="0.046 0.02" pos="0 0.08 0" quat="0.707107 0.707107 0 0"/>
        <body name="RL_thigh" pos="0 0.0955 0">
          <inertial pos="-0.00374 -0.0223 -0.0327" mass="1.152"
                    quat="0.829533 0.0847635 -0.0200632 0.551623"
                    diaginertia="0.00594973 0.00584149 0.000878787"/>
          <joint name="RL_thigh_joint" class="rear_thigh"/>
          <geom name="RL_thigh_link" type="box" size="0.017 0.01225 0.1065" pos="0 0 -0.1065"/>
          <body name="RL_calf" pos="0 0 -0.213">
            <inertial pos="0.00629595 -0.000622121 -0.141417" mass="0.241352"
                      quat="0.710672 0.00154099 -0.00450087 0.703508"
                      diaginertia="0.0014901 0.00146356 5.31397e-05"/>
            <joint name="RL_calf_joint" class="calf"/>
            <geom name="RL_calf_upper" type="capsule" size="0.013" fromto="-0.0019 0 -0.0012 0.0219 0 -0.1188"/>
            <geom name="RL_calf_lower" type="capsule" size="0.011" fromto="0.0216 0 -0.1155 0.0184 0 -0.1805"/>
            <geom name="RL_foot" class="foot" pos="0 0 -0.213"/>
            <site name="RL_foot" type="sphere" size="0.032" pos="0 0 -0.213"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>

  <!-- Motors in motor order FR, FL, RR, RL x (hip, thigh, calf). -->
  <actuator>
    <motor name="FR_hip_motor" joint="FR_hip_joint" class="go2"/>
    <motor name="FR_thigh_motor" joint="FR_thigh_joint" class="go2"/>
    <motor name="FR_calf_motor" joint="FR_calf_joint" class="calf"/>
    <motor name="FL_hip_motor" joint="FL_hip_joint" class="go2"/>
    <motor name="FL_thigh_motor" joint="FL_thigh_joint" class="go2"/>
    <motor name="FL_calf_motor" joint="FL_calf_joint" class="calf"/>
    <motor name="RR_hip_motor" joint="RR_hip_joint" class="go2"/>
    <motor name="RR_thigh_motor" joint="RR_thigh_joint" class="go2"/>
    <motor name="RR_calf_motor" joint="RR_calf_joint" class="calf"/>
    <motor name="RL_hip_motor" joint="RL_hip_joint" class="go2"/>
    <motor name="RL_thigh_motor" joint="RL_thigh_joint" class="go2"/>
    <motor name="RL_calf_motor" joint="RL_calf_joint" class="calf"/>
  </actuator>

  <sensor>
    <!-- Joint positions (rad), motor order. -->
    <jointpos name="FR_hip_joint_pos" joint="FR_hip_joint"/>
    <jointpos name="FR_thigh_joint_pos" joint="FR_thigh_joint"/>
    <jointpos name="FR_calf_joint_pos" joint="FR_calf_joint"/>
    <jointpos name="FL_hip_joint_pos" joint="FL_hip_joint"/>
    <jointpos name="FL_thigh_joint_pos" joint="FL_thigh_joint"/>
    <jointpos name="FL_calf_joint_pos" joint="FL_calf_joint"/>
    <jointpos name="RR_hip_joint_pos" joint="RR_hip_joint"/>
    <jointpos name="RR_thigh_joint_pos" joint="RR_thigh_joint"/>
    <jointpos name="RR_calf_joint_pos" joint="RR_calf_joint"/>
    <jointpos name="RL_hip_joint_pos" joint="RL_hip_joint"/>
    <jointpos name="RL_thigh_joint_pos" joint="RL_thigh_joint"/>
    <jointpos name="RL_calf_joint_pos" joint="RL_calf_joint"/>
    <!-- Joint velocities (rad/s), motor order. -->
    <jointvel name="FR_hip_joint_vel" joint="FR_hip_joint"/>
    <jointvel name="FR_thigh_joint_vel" joint="FR_thigh_joint"/>
    <jointvel name="FR_calf_joint_vel" joint="FR_calf_joint"/>
    <jointvel name="FL_hip_joint_vel" joint="FL_hip_joint"/>
    <jointvel name="FL_thigh_joint_vel" joint="FL_thigh_joint"/>
    <jointvel name="FL_calf_joint_vel" joint="FL_calf_joint"/>
    <jointvel name="RR_hip_joint_vel" joint="RR_hip_joint"/>
    <jointvel name="RR_thigh_joint_vel" joint="RR_thigh_joint"/>
    <jointvel name="RR_calf_joint_vel" joint="RR_calf_joint"/>
    <jointvel name="RL_hip_joint_vel" joint="RL_hip_joint"/>
    <jointvel name="RL_thigh_joint_vel" joint="RL_thigh_joint"/>
    <jointvel name="RL_calf_joint_vel" joint="RL_calf_joint"/>
    <!-- Actuator torque at each joint (N m), motor order: the motors' tau_est. -->
    <jointactuatorfrc name="FR_hip_joint_torque" joint="FR_hip_joint"/>
    <jointactuatorfrc name="FR_thigh_joint_torque" joint="FR_thigh_joint"/>
    <jointactuatorfrc name="FR_calf_joint_torque" joint="FR_calf_joint"/>
    <jointactuatorfrc name="FL_hip_joint_torque" joint="FL_hip_joint"/>
    <jointactuatorfrc name="FL_thigh_joint_torque" joint="FL_thigh_joint"/>
    <jointactuatorfrc name="FL_calf_joint_torque" joint="FL_calf_joint"/>
    <jointactuatorfrc name="RR_hip_joint_torque" joint="RR_hip_joint"/>
    <jointactuatorfrc name="RR_thigh_joint_torque" joint="RR_thigh_joint"/>
    <jointactuatorfrc name="RR_calf_joint_torque" joint="RR_calf_joint"/>
    <jointactuatorfrc name="RL_hip_joint_torque" joint="RL_hip_joint"/>
    <jointactuatorfrc name="RL_thigh_joint_torque" joint="RL_thigh_joint"/>
    <jointactuatorfrc name="RL_calf_joint_torque" joint="RL_calf_joint"/>
    <!-- IMU: orientation quaternion w-x-y-z (world <- imu), angular velocity (rad/s,
         imu frame), specific force (m/s^2, imu frame; +9.81 z at rest, like a real
         accelerometer). -->
    <framequat name="imu_quat" objtype="site" objname="imu"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_acc" site="imu"/>
    <!-- Foot contact: sum of contact normal forces (N) inside each foot's touch zone. -->
    <touch name="FR_foot_touch" site="FR_foot"/>
    <touch name="FL_foot_touch" site="FL_foot"/>
    <touch name="RR_foot_touch" site="RR_foot"/>
    <touch name="RL_foot_touch" site="RL_foot"/>
  </sensor>

  <keyframe>
    <!-- Standing at the default pose (hip 0, thigh 0.8, calf -1.5) [CON]: base height
         0.213 (cos 0.8 + cos 0.7) + 0.022 = 0.33331 m puts the foot spheres on z = 0. -->
    <key name="home"
         qpos="0 0 0.33331 1 0 0 0
               0 0.8 -1.5  0 0.8 -1.5  0 0.8 -1.5  0 0.8 -1.5"
         ctrl="0 0 0 0 0 0 0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
