<?xml version="1.0"?>
<!--
  A four-wheeled skid-steer robot with the Clearpath Husky A200's figures (docs/rules.md §4):
  envelope 0.990 x 0.670 x 0.390 m, 50 kg, wheel radius 0.165 m, track 0.555 m,
  wheelbase 0.512 m, top speed 1.0 m/s. This file is the one source of the robot's physical
  figures; robots/description.py reads them back by element name. The measurements behind
  the choices below are in docs/physics.md (scripts/measure_physics.py).

  Frames: base_link sits at axle height, x forward, y left, z up. Its inertial origin is the
  link origin, so PyBullet's base pose (the centre of mass) is the robot's centre.

  Chassis: one box, the robot's envelope, at the Husky's 0.13 m ground clearance (bottom
  0.13 m, top 0.52 m above the floor): the only part that touches walls or the other robot;
  the wheels touch only the floor (collision filters set at load time). 40 kg, box inertia.

  Wheels: 2.5 kg each (4 x 2.5 + 40 = 50 kg). Collision: a sphere of the wheel radius, chosen
  over a cylinder by measurement: one contact point per wheel, a steady straight run and
  a third less time per physics step; the cylinder's rim contact chatters.
  Inertia about the axle 3.0 kg m^2 (ixx = izz = 1.5, the least the triangle inequality
  allows): the bare wheel has 0.034, the rest stands for the motor and gearbox inertia seen
  at the wheel. It is needed for Bullet's friction: its solver projects each contact's
  friction impulse radially, which only opposes the sliding direction when the contact's
  effective mass is about the same along and across the wheel. With a bare wheel the tyres
  hardly slide sideways and the robot turns at a fraction of the commanded rate, erratically;
  at 3.0 the steady turn rate is what Coulomb friction predicts to within a few percent.
  Contact stiffness 2.5e5 N/m, damping 1e4 N s/m: a stiff tyre's compliance (0.5 mm static
  deflection, less than a wet patch's 1 mm film), so the four wheels share the load on
  uneven support, such as a patch's edge, instead of rocking on two of them.

  Limits: velocity 6.0606 rad/s = 1.0 m/s / 0.165 m, the top speed. effort 60 N m per wheel:
  with the 3 kg m^2 above, an unloaded wheel accelerates at 20 rad/s^2 (3.3 m/s^2 at the rim),
  about Clearpath's 3 m/s^2 controller limit; the floor's traction (mu = 0.8: 98 N, 16 N m
  per wheel) is far below, so on a grippy floor the tyres slip before the motors stall, as a
  skid-steer robot's do. (Husky's drive is 400 W continuous: 16.5 N m per wheel at 1 m/s.)

  Friction (PyBullet <contact> extension): Bullet multiplies the two bodies' coefficients, so
  the tyres carry 1.0 and the floor's own coefficient is the tyre-floor friction.
-->
<robot name="husky">
  <material name="chassis_paint">
    <color rgba="0.95 0.75 0.05 1.0"/>
  </material>
  <material name="tyre_black">
    <color rgba="0.08 0.08 0.08 1.0"/>
  </material>

  <link name="base_link">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="40.0"/>
      <inertia ixx="2.0033" ixy="0" ixz="0" iyy="3.7740" iyz="0" izz="4.7633"/>
    </inertial>
    <visual name="chassis_visual">
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry>
        <box size="0.990 0.670 0.390"/>
      </geometry>
      <material name="chassis_paint"/>
    </visual>
    <!-- A dark stripe on the front half of the lid: the heading is visible from above. -->
    <visual name="heading_marker">
      <origin xyz="0.25 0 0.356" rpy="0 0 0"/>
      <geometry>
        <box size="0.45 0.12 0.01"/>
      </geometry>
      <material name="tyre_black"/>
    </visual>
    <collision name="chassis">
      <origin xyz="0 0 0.16" rpy="0 0 0"/>
      <geometry>
        <box size="0.990 0.670 0.390"/>
      </geometry>
    </collision>
    <contact>
      <lateral_friction value="0.5"/>
    </contact>
  </link>

  <link name="front_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="1.5" ixy="0" ixz="0" iyy="3.0" iyz="0" izz="1.5"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.114"/>
      </geometry>
      <material name="tyre_black"/>
    </visual>
    <collision name="tyre">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.165"/>
      </geometry>
    </collision>
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
      <stiffness value="250000.0"/>
      <damping value="10000.0"/>
    </contact>
  </link>

  <link name="rear_left_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="1.5" ixy="0" ixz="0" iyy="3.0" iyz="0" izz="1.5"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.114"/>
      </geometry>
      <material name="tyre_black"/>
    </visual>
    <collision name="tyre">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.165"/>
      </geometry>
    </collision>
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
      <stiffness value="250000.0"/>
      <damping value="10000.0"/>
    </contact>
  </link>

  <link name="front_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="1.5" ixy="0" ixz="0" iyy="3.0" iyz="0" izz="1.5"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.114"/>
      </geometry>
      <material name="tyre_black"/>
    </visual>
    <collision name="tyre">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.165"/>
      </geometry>
    </collision>
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
      <stiffness value="250000.0"/>
      <damping value="10000.0"/>
    </contact>
  </link>

  <link name="rear_right_wheel">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="2.5"/>
      <inertia ixx="1.5" ixy="0" ixz="0" iyy="3.0" iyz="0" izz="1.5"/>
    </inertial>
    <visual name="tyre">
      <origin xyz="0 0 0" rpy="1.5707963267948966 0 0"/>
      <geometry>
        <cylinder radius="0.165" length="0.114"/>
      </geometry>
      <material name="tyre_black"/>
    </visual>
    <collision name="tyre">
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <geometry>
        <sphere radius="0.165"/>
      </geometry>
    </collision>
    <contact>
      <lateral_friction value="1.0"/>
      <rolling_friction value="0.0"/>
      <spinning_friction value="0.0"/>
      <stiffness value="250000.0"/>
      <damping value="10000.0"/>
    </contact>
  </link>

  <!-- Wheel joints: x = +-wheelbase/2 = +-0.256 m, y = +-track/2 = +-0.2775 m. -->
  <joint name="front_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_left_wheel"/>
    <origin xyz="0.256 0.2775 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" velocity="6.0606"/>
  </joint>
  <joint name="rear_left_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_left_wheel"/>
    <origin xyz="-0.256 0.2775 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" velocity="6.0606"/>
  </joint>
  <joint name="front_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="front_right_wheel"/>
    <origin xyz="0.256 -0.2775 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" velocity="6.0606"/>
  </joint>
  <joint name="rear_right_wheel_joint" type="continuous">
    <parent link="base_link"/>
    <child link="rear_right_wheel"/>
    <origin xyz="-0.256 -0.2775 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit effort="60.0" velocity="6.0606"/>
  </joint>
</robot>
