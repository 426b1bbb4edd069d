<?xml version="1.0"?>
<!--
  diffbot: the paper's two-wheeled base, a 0.5 m x 0.5 m square.

  Frames: base_link's origin is on the floor, below the middle of the wheel axle (x forward, y left, z up),
  so the pose the simulation reports is the footprint centre. The base's inertial origin is the box centre
  (0.14 m up); gridnav_bullet.sim.robot converts pybullet's centre-of-mass frame back to this origin.
  Wheels: radius 0.08 m, centres 0.40 m apart (track), inside the square footprint. Positive joint velocity
  drives the robot forward (the joint axis is +y of base_link for both wheels).
  Casters: two frictionless spheres, front and back, 1 mm above the floor so that the wheels carry the
  weight and keep traction (the base tips onto one caster by at most 0.3 deg).
  Lidar: laser frame 0.30 m above the floor over the footprint centre.
  Units: metres, kilograms, kg m^2.
-->
<robot name="diffbot">
  <material name="body"><color rgba="0.15 0.35 0.75 1"/></material>
  <material name="rubber"><color rgba="0.1 0.1 0.1 1"/></material>
  <material name="steel"><color rgba="0.7 0.7 0.7 1"/></material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <mass value="15.0"/>
      <!-- solid box 0.5 x 0.5 x 0.2 m: m/12 (b^2 + c^2) -->
      <inertia ixx="0.3625" ixy="0" ixz="0" iyy="0.3625" iyz="0" izz="0.625"/>
    </inertial>
    <visual>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.2"/></geometry>
      <material name="body"/>
    </visual>
    <collision>
      <origin xyz="0 0 0.14" rpy="0 0 0"/>
      <geometry><box size="0.5 0.5 0.2"/></geometry>
    </collision>
  </link>

  <link name="left_wheel">
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <!-- solid cylinder r = 0.08, h = 0.04: axis m r^2 / 2, others m (3 r^2 + h^2) / 12 -->
      <inertia ixx="0.000867" ixy="0" ixz="0" iyy="0.000867" iyz="0" izz="0.0016"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="left_wheel"/>
    <!-- rotate the cylinder's axis (z) onto +y -->
    <origin xyz="0 0.2 0.08" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="right_wheel">
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.5"/>
      <inertia ixx="0.000867" ixy="0" ixz="0" iyy="0.000867" iyz="0" izz="0.0016"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.08" length="0.04"/></geometry>
    </collision>
  </link>
  <joint name="right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="right_wheel"/>
    <origin xyz="0 -0.2 0.08" rpy="-1.5707963267948966 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>

  <link name="front_caster">
    <contact>
      <lateral_friction value="0.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <!-- solid sphere r = 0.03: 2 m r^2 / 5 -->
      <inertia ixx="0.000036" ixy="0" ixz="0" iyy="0.000036" iyz="0" izz="0.000036"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="front_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="front_caster"/>
    <origin xyz="0.2 0 0.031" rpy="0 0 0"/>
  </joint>

  <link name="rear_caster">
    <contact>
      <lateral_friction value="0.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
    </contact>
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.1"/>
      <inertia ixx="0.000036" ixy="0" ixz="0" iyy="0.000036" iyz="0" izz="0.000036"/>
    </inertial>
    <visual>
      <geometry><sphere radius="0.03"/></geometry>
      <material name="steel"/>
    </visual>
    <collision>
      <geometry><sphere radius="0.03"/></geometry>
    </collision>
  </link>
  <joint name="rear_caster_joint" type="fixed">
    <parent link="base_link"/>
    <child link="rear_caster"/>
    <origin xyz="-0.2 0 0.031" rpy="0 0 0"/>
  </joint>

  <link name="lidar_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="0.2"/>
      <!-- solid cylinder r = 0.04, h = 0.06 -->
      <inertia ixx="0.00014" ixy="0" ixz="0" iyy="0.00014" iyz="0" izz="0.00016"/>
    </inertial>
    <visual>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
      <material name="rubber"/>
    </visual>
    <collision>
      <geometry><cylinder radius="0.04" length="0.06"/></geometry>
    </collision>
  </link>
  <joint name="lidar_joint" type="fixed">
    <parent link="base_link"/>
    <child link="lidar_link"/>
    <origin xyz="0 0 0.3" rpy="0 0 0"/>
  </joint>
</robot>
