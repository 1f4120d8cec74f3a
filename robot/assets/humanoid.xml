<!-- mimetic 20-DOF small humanoid ("UT-mu class"), about 0.5 m tall, about 4.1 kg.
  Loaded by MuJoCo (directly or through scene.xml) and by placo (placo.Flags.mjcf).
  Conventions: robot faces +x, z up; all hinge axes are +x (roll), +y (pitch), +z (yaw) of the
  parent frame at the zero pose, identical on both sides (right-hand rule):
    hip/ankle/shoulder pitch < 0 swings the limb forward; knee > 0 flexes; elbow < 0 flexes;
    left hip/shoulder roll > 0 abducts (right side: < 0 abducts).
  Inertias are explicit (<inertial>) so that MuJoCo and pinocchio agree exactly; geoms carry no mass.
  Collisions: every robot collision geom has contype=2 conaffinity=1, the floor contype=1
  conaffinity=1 (scene.xml), so robot geoms touch the floor but never each other through the
  bitmasks; robot self-collisions are the explicit <contact><pair> list below
  (= mimetic_robot.model.SELF_COLLISION_PAIRS), so any robot-robot contact MuJoCo reports is a
  self-collision of a listed pair. The thigh capsules start 30 mm below the hip pitch axis and the
  pelvis capsule lies at the trunk origin so that no thigh meets the pelvis inside the hip joint
  limits (the self-contact metric checks every pair of non-adjacent bodies).
  Actuators: position servos named like their joints, kp/kv/forcerange per joint class;
  joint velocity limits are <custom><numeric name="velocity_limit.JOINT">.
  The trunk body sits at the origin here (pinocchio takes the free-joint placement from it, so
  MuJoCo qpos and placo q share the same base pose); scene.xml's keyframe "stand" (or
  mimetic_robot.model.load_mujoco) puts the robot on the floor. Geom group 0 = collision,
  1 = visual only. Sites left_hip_yaw/right_hip_yaw/head_base/head_pitch/camera exist only for
  placo.HumanoidRobot's measurements. -->
<mujoco model="mimetic_humanoid">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>
  <default>
    <geom contype="0" conaffinity="0" rgba="0.75 0.75 0.8 1"/>
    <default class="visual">
      <geom contype="0" conaffinity="0" group="1" rgba="0.25 0.25 0.3 1"/>
    </default>
    <default class="collision">
      <geom contype="2" conaffinity="1" condim="3" group="0" friction="0.8 0.02 0.001" rgba="0.85 0.85 0.9 1"/>
    </default>
    <default class="sole">
      <geom contype="2" conaffinity="1" condim="3" group="0" friction="1.0 0.02 0.001" rgba="0.2 0.2 0.25 1"/>
    </default>
    <default class="hip_yaw">
      <joint armature="0.003" damping="0.05" frictionloss="0.01"/>
      <position kp="60" kv="1" forcerange="-3 3" inheritrange="1"/>
    </default>
    <default class="hip_roll">
      <joint armature="0.004" damping="0.05" frictionloss="0.01"/>
      <position kp="100" kv="1.6" forcerange="-5 5" inheritrange="1"/>
    </default>
    <default class="hip_pitch">
      <joint armature="0.004" damping="0.05" frictionloss="0.01"/>
      <position kp="100" kv="1.6" forcerange="-5 5" inheritrange="1"/>
    </default>
    <default class="knee">
      <joint armature="0.004" damping="0.05" frictionloss="0.01"/>
      <position kp="120" kv="1.8" forcerange="-6 6" inheritrange="1"/>
    </default>
    <default class="ankle_pitch">
      <joint armature="0.004" damping="0.05" frictionloss="0.01"/>
      <position kp="100" kv="1.6" forcerange="-5 5" inheritrange="1"/>
    </default>
    <default class="ankle_roll">
      <joint armature="0.003" damping="0.05" frictionloss="0.01"/>
      <position kp="80" kv="1.2" forcerange="-4 4" inheritrange="1"/>
    </default>
    <default class="shoulder_pitch">
      <joint armature="0.002" damping="0.03" frictionloss="0.01"/>
      <position kp="20" kv="0.3" forcerange="-2.5 2.5" inheritrange="1"/>
    </default>
    <default class="shoulder_roll">
      <joint armature="0.002" damping="0.03" frictionloss="0.01"/>
      <position kp="20" kv="0.3" forcerange="-2.5 2.5" inheritrange="1"/>
    </default>
    <default class="shoulder_yaw">
      <joint armature="0.0015" damping="0.03" frictionloss="0.01"/>
      <position kp="12" kv="0.2" forcerange="-1.5 1.5" inheritrange="1"/>
    </default>
    <default class="elbow">
      <joint armature="0.0015" damping="0.03" frictionloss="0.01"/>
      <position kp="15" kv="0.25" forcerange="-2 2" inheritrange="1"/>
    </default>
  </default>
  <worldbody>
    <body name="trunk" pos="0 0 0">
      <freejoint name="root"/>
      <inertial pos="0 0 0.06" mass="1.8" diaginertia="6.8700e-03 5.4188e-03 3.6188e-03"/>
      <geom name="pelvis" class="collision" type="capsule" size="0.025" fromto="0 -0.035 0 0 0.035 0"/>
      <geom name="torso" class="collision" type="box" size="0.042 0.062 0.06" pos="0 0 0.07"/>
      <geom class="visual" type="capsule" size="0.012" fromto="0 0 0.13 0 0 0.16"/>
      <geom name="head" class="collision" type="sphere" size="0.042" pos="0 0 0.195"/>
      <geom class="visual" type="box" size="0.006 0.028 0.008" pos="0.04 0 0.2" rgba="0.1 0.5 0.9 1"/>
      <!-- frames placo.HumanoidRobot looks for (head_base/head_pitch/camera: camera_look_at) -->
      <site name="head_base" pos="0 0 0.16" size="0.004"/>
      <site name="head_pitch" pos="0 0 0.18" size="0.004"/>
      <site name="camera" pos="0.042 0 0.2" size="0.004"/>
      <body name="l_hip_yaw_link" pos="0 0.045 -0.035">
        <inertial pos="0 0 -0.012" mass="0.06" diaginertia="7.6250e-06 7.6250e-06 9.0000e-06"/>
        <joint name="l_hip_yaw" class="hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom class="visual" type="cylinder" size="0.014 0.008" pos="0 0 -0.008"/>
        <site name="left_hip_yaw" size="0.005"/>
        <body name="l_hip_roll_link" pos="0 0 -0.025">
          <inertial pos="0 0 0" mass="0.12" diaginertia="2.0480e-05 3.5240e-05 3.5240e-05"/>
          <joint name="l_hip_roll" class="hip_roll" axis="1 0 0" range="-0.5 0.9"/>
          <geom class="visual" type="box" size="0.024 0.016 0.016"/>
          <body name="l_thigh_link" pos="0 0 0">
            <inertial pos="0 0 -0.05" mass="0.22" diaginertia="2.1267e-04 2.1267e-04 5.8667e-05"/>
            <joint name="l_hip_pitch" class="hip_pitch" axis="0 1 0" range="-2.0 0.7"/>
            <geom name="l_thigh" class="collision" type="capsule" size="0.022" fromto="0 0 -0.03 0 0 -0.075"/>
            <body name="l_shank_link" pos="0 0 -0.1">
              <inertial pos="0 0 -0.045" mass="0.18" diaginertia="1.6944e-04 1.6944e-04 3.8880e-05"/>
              <joint name="l_knee" class="knee" axis="0 1 0" range="0 2.3"/>
              <geom name="l_shank" class="collision" type="capsule" size="0.02" fromto="0 0 -0.025 0 0 -0.085"/>
              <body name="l_ankle_pitch_link" pos="0 0 -0.1">
                <inertial pos="0 0 0" mass="0.06" diaginertia="7.6250e-06 7.6250e-06 9.0000e-06"/>
                <joint name="l_ankle_pitch" class="ankle_pitch" axis="0 1 0" range="-1.1 1.0"/>
                <geom class="visual" type="cylinder" size="0.012 0.014" zaxis="0 1 0"/>
                <body name="l_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0 0 -0.012" mass="0.1" diaginertia="1.5000e-05 2.4375e-05 2.4375e-05"/>
                  <joint name="l_ankle_roll" class="ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom class="visual" type="box" size="0.022 0.015 0.012" pos="0 0 -0.012"/>
                  <body name="left_foot" pos="0.01 0 -0.03">
                    <inertial pos="0 0 0.004" mass="0.08" diaginertia="2.4427e-05 6.7093e-05 9.0667e-05"/>
                    <geom name="l_sole" class="sole" type="box" size="0.05 0.03 0.004" pos="0 0 0.004"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip_yaw_link" pos="0 -0.045 -0.035">
        <inertial pos="0 0 -0.012" mass="0.06" diaginertia="7.6250e-06 7.6250e-06 9.0000e-06"/>
        <joint name="r_hip_yaw" class="hip_yaw" axis="0 0 1" range="-0.8 0.8"/>
        <geom class="visual" type="cylinder" size="0.014 0.008" pos="0 0 -0.008"/>
        <site name="right_hip_yaw" size="0.005"/>
        <body name="r_hip_roll_link" pos="0 0 -0.025">
          <inertial pos="0 0 0" mass="0.12" diaginertia="2.0480e-05 3.5240e-05 3.5240e-05"/>
          <joint name="r_hip_roll" class="hip_roll" axis="1 0 0" range="-0.9 0.5"/>
          <geom class="visual" type="box" size="0.024 0.016 0.016"/>
          <body name="r_thigh_link" pos="0 0 0">
            <inertial pos="0 0 -0.05" mass="0.22" diaginertia="2.1267e-04 2.1267e-04 5.8667e-05"/>
            <joint name="r_hip_pitch" class="hip_pitch" axis="0 1 0" range="-2.0 0.7"/>
            <geom name="r_thigh" class="collision" type="capsule" size="0.022" fromto="0 0 -0.03 0 0 -0.075"/>
            <body name="r_shank_link" pos="0 0 -0.1">
              <inertial pos="0 0 -0.045" mass="0.18" diaginertia="1.6944e-04 1.6944e-04 3.8880e-05"/>
              <joint name="r_knee" class="knee" axis="0 1 0" range="0 2.3"/>
              <geom name="r_shank" class="collision" type="capsule" size="0.02" fromto="0 0 -0.025 0 0 -0.085"/>
              <body name="r_ankle_pitch_link" pos="0 0 -0.1">
                <inertial pos="0 0 0" mass="0.06" diaginertia="7.6250e-06 7.6250e-06 9.0000e-06"/>
                <joint name="r_ankle_pitch" class="ankle_pitch" axis="0 1 0" range="-1.1 1.0"/>
                <geom class="visual" type="cylinder" size="0.012 0.014" zaxis="0 1 0"/>
                <body name="r_ankle_roll_link" pos="0 0 0">
                  <inertial pos="0 0 -0.012" mass="0.1" diaginertia="1.5000e-05 2.4375e-05 2.4375e-05"/>
                  <joint name="r_ankle_roll" class="ankle_roll" axis="1 0 0" range="-0.5 0.5"/>
                  <geom class="visual" type="box" size="0.022 0.015 0.012" pos="0 0 -0.012"/>
                  <body name="right_foot" pos="0.01 0 -0.03">
                    <inertial pos="0 0 0.004" mass="0.08" diaginertia="2.4427e-05 6.7093e-05 9.0667e-05"/>
                    <geom name="r_sole" class="sole" type="box" size="0.05 0.03 0.004" pos="0 0 0.004"/>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="l_shoulder_pitch_link" pos="0 0.075 0.115">
        <inertial pos="0 0 0" mass="0.06" diaginertia="7.6250e-06 9.0000e-06 7.6250e-06"/>
        <joint name="l_shoulder_pitch" class="shoulder_pitch" axis="0 1 0" range="-3.1 1.2"/>
        <geom class="visual" type="cylinder" size="0.015 0.01" zaxis="0 1 0"/>
        <body name="l_shoulder_roll_link" pos="0 0.02 0">
          <inertial pos="0 0 -0.008" mass="0.06" diaginertia="9.0000e-06 9.0000e-06 9.0000e-06"/>
          <joint name="l_shoulder_roll" class="shoulder_roll" axis="1 0 0" range="-0.4 2.0"/>
          <geom class="visual" type="box" size="0.015 0.015 0.015" pos="0 0 -0.008"/>
          <body name="l_upper_arm_link" pos="0 0 -0.015">
            <inertial pos="0 0 -0.03" mass="0.1" diaginertia="4.3742e-05 4.3742e-05 1.7067e-05"/>
            <joint name="l_shoulder_yaw" class="shoulder_yaw" axis="0 0 1" range="-1.6 1.6"/>
            <geom name="l_upper_arm" class="collision" type="capsule" size="0.017" fromto="0 0 -0.008 0 0 -0.045"/>
            <body name="l_forearm_link" pos="0 0 -0.065">
              <inertial pos="0 0 -0.035" mass="0.09" diaginertia="4.3500e-05 4.3500e-05 1.3500e-05"/>
              <joint name="l_elbow" class="elbow" axis="0 1 0" range="-2.5 0"/>
              <geom name="l_forearm" class="collision" type="capsule" size="0.015" fromto="0 0 -0.016 0 0 -0.05"/>
              <body name="left_hand" pos="0 0 -0.075">
                <inertial pos="0 0 0" mass="0.03" diaginertia="6.1250e-06 6.1250e-06 6.1250e-06"/>
                <geom name="l_fist" class="collision" type="sphere" size="0.02"/>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_shoulder_pitch_link" pos="0 -0.075 0.115">
        <inertial pos="0 0 0" mass="0.06" diaginertia="7.6250e-06 9.0000e-06 7.6250e-06"/>
        <joint name="r_shoulder_pitch" class="shoulder_pitch" axis="0 1 0" range="-3.1 1.2"/>
        <geom class="visual" type="cylinder" size="0.015 0.01" zaxis="0 1 0"/>
        <body name="r_shoulder_roll_link" pos="0 -0.02 0">
          <inertial pos="0 0 -0.008" mass="0.06" diaginertia="9.0000e-06 9.0000e-06 9.0000e-06"/>
          <joint name="r_shoulder_roll" class="shoulder_roll" axis="1 0 0" range="-2.0 0.4"/>
          <geom class="visual" type="box" size="0.015 0.015 0.015" pos="0 0 -0.008"/>
          <body name="r_upper_arm_link" pos="0 0 -0.015">
            <inertial pos="0 0 -0.03" mass="0.1" diaginertia="4.3742e-05 4.3742e-05 1.7067e-05"/>
            <joint name="r_shoulder_yaw" class="shoulder_yaw" axis="0 0 1" range="-1.6 1.6"/>
            <geom name="r_upper_arm" class="collision" type="capsule" size="0.017" fromto="0 0 -0.008 0 0 -0.045"/>
            <body name="r_forearm_link" pos="0 0 -0.065">
              <inertial pos="0 0 -0.035" mass="0.09" diaginertia="4.3500e-05 4.3500e-05 1.3500e-05"/>
              <joint name="r_elbow" class="elbow" axis="0 1 0" range="-2.5 0"/>
              <geom name="r_forearm" class="collision" type="capsule" size="0.015" fromto="0 0 -0.016 0 0 -0.05"/>
              <body name="right_hand" pos="0 0 -0.075">
                <inertial pos="0 0 0" mass="0.03" diaginertia="6.1250e-06 6.1250e-06 6.1250e-06"/>
                <geom name="r_fist" class="collision" type="sphere" size="0.02"/>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <contact>
    <pair geom1="l_upper_arm" geom2="torso"/>
    <pair geom1="l_forearm" geom2="torso"/>
    <pair geom1="l_fist" geom2="torso"/>
    <pair geom1="l_forearm" geom2="head"/>
    <pair geom1="l_forearm" geom2="pelvis"/>
    <pair geom1="l_forearm" geom2="l_thigh"/>
    <pair geom1="l_fist" geom2="head"/>
    <pair geom1="l_fist" geom2="pelvis"/>
    <pair geom1="l_fist" geom2="l_thigh"/>
    <pair geom1="l_upper_arm" geom2="head"/>
    <pair geom1="r_upper_arm" geom2="torso"/>
    <pair geom1="r_forearm" geom2="torso"/>
    <pair geom1="r_fist" geom2="torso"/>
    <pair geom1="r_forearm" geom2="head"/>
    <pair geom1="r_forearm" geom2="pelvis"/>
    <pair geom1="r_forearm" geom2="r_thigh"/>
    <pair geom1="r_fist" geom2="head"/>
    <pair geom1="r_fist" geom2="pelvis"/>
    <pair geom1="r_fist" geom2="r_thigh"/>
    <pair geom1="r_upper_arm" geom2="head"/>
    <pair geom1="l_forearm" geom2="r_forearm"/>
    <pair geom1="l_forearm" geom2="r_fist"/>
    <pair geom1="l_fist" geom2="r_forearm"/>
    <pair geom1="l_fist" geom2="r_fist"/>
    <pair geom1="l_thigh" geom2="r_thigh"/>
    <pair geom1="l_thigh" geom2="r_shank"/>
    <pair geom1="l_thigh" geom2="r_sole"/>
    <pair geom1="l_shank" geom2="r_thigh"/>
    <pair geom1="l_shank" geom2="r_shank"/>
    <pair geom1="l_shank" geom2="r_sole"/>
    <pair geom1="l_sole" geom2="r_thigh"/>
    <pair geom1="l_sole" geom2="r_shank"/>
    <pair geom1="l_sole" geom2="r_sole"/>
    <pair geom1="l_sole" geom2="pelvis"/>
    <pair geom1="l_shank" geom2="pelvis"/>
    <pair geom1="l_sole" geom2="torso"/>
    <pair geom1="r_sole" geom2="pelvis"/>
    <pair geom1="r_shank" geom2="pelvis"/>
    <pair geom1="r_sole" geom2="torso"/>
  </contact>
  <actuator>
    <position name="l_hip_yaw" joint="l_hip_yaw" class="hip_yaw"/>
    <position name="l_hip_roll" joint="l_hip_roll" class="hip_roll"/>
    <position name="l_hip_pitch" joint="l_hip_pitch" class="hip_pitch"/>
    <position name="l_knee" joint="l_knee" class="knee"/>
    <position name="l_ankle_pitch" joint="l_ankle_pitch" class="ankle_pitch"/>
    <position name="l_ankle_roll" joint="l_ankle_roll" class="ankle_roll"/>
    <position name="r_hip_yaw" joint="r_hip_yaw" class="hip_yaw"/>
    <position name="r_hip_roll" joint="r_hip_roll" class="hip_roll"/>
    <position name="r_hip_pitch" joint="r_hip_pitch" class="hip_pitch"/>
    <position name="r_knee" joint="r_knee" class="knee"/>
    <position name="r_ankle_pitch" joint="r_ankle_pitch" class="ankle_pitch"/>
    <position name="r_ankle_roll" joint="r_ankle_roll" class="ankle_roll"/>
    <position name="l_shoulder_pitch" joint="l_shoulder_pitch" class="shoulder_pitch"/>
    <position name="l_shoulder_roll" joint="l_shoulder_roll" class="shoulder_roll"/>
    <position name="l_shoulder_yaw" joint="l_shoulder_yaw" class="shoulder_yaw"/>
    <position name="l_elbow" joint="l_elbow" class="elbow"/>
    <position name="r_shoulder_pitch" joint="r_shoulder_pitch" class="shoulder_pitch"/>
    <position name="r_shoulder_roll" joint="r_shoulder_roll" class="shoulder_roll"/>
    <position name="r_shoulder_yaw" joint="r_shoulder_yaw" class="shoulder_yaw"/>
    <position name="r_elbow" joint="r_elbow" class="elbow"/>
  </actuator>
  <custom>
    <!-- joint velocity limits [rad/s] (fast small digital servos, about 0.13 s/60 deg legs, 0.09 s/60 deg arms); read by mimetic_robot.model -->
    <numeric name="velocity_limit.l_hip_yaw" data="8"/>
    <numeric name="velocity_limit.l_hip_roll" data="8"/>
    <numeric name="velocity_limit.l_hip_pitch" data="8"/>
    <numeric name="velocity_limit.l_knee" data="8"/>
    <numeric name="velocity_limit.l_ankle_pitch" data="8"/>
    <numeric name="velocity_limit.l_ankle_roll" data="8"/>
    <numeric name="velocity_limit.r_hip_yaw" data="8"/>
    <numeric name="velocity_limit.r_hip_roll" data="8"/>
    <numeric name="velocity_limit.r_hip_pitch" data="8"/>
    <numeric name="velocity_limit.r_knee" data="8"/>
    <numeric name="velocity_limit.r_ankle_pitch" data="8"/>
    <numeric name="velocity_limit.r_ankle_roll" data="8"/>
    <numeric name="velocity_limit.l_shoulder_pitch" data="12"/>
    <numeric name="velocity_limit.l_shoulder_roll" data="12"/>
    <numeric name="velocity_limit.l_shoulder_yaw" data="12"/>
    <numeric name="velocity_limit.l_elbow" data="12"/>
    <numeric name="velocity_limit.r_shoulder_pitch" data="12"/>
    <numeric name="velocity_limit.r_shoulder_roll" data="12"/>
    <numeric name="velocity_limit.r_shoulder_yaw" data="12"/>
    <numeric name="velocity_limit.r_elbow" data="12"/>
  </custom>
</mujoco>
