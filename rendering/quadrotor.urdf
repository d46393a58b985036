<?xml version="1.0"?>
<!-- Quadrotor with a pan-tilt camera (thesis (6.1)).
     Base frame B: x forward, y left, z up, origin at the centre of mass; thrust acts along +z.
     Mass and inertia of the base are set from the scenario at load time (changeDynamics).
     pan_joint: origin 8 cm below the CoM, rotated by pi about x so that its frame is the
     thesis's z-down body frame; rotates by alpha about its x axis (R_pan = R_x(alpha)).
     tilt_joint: rotates by beta about the pan frame's y axis (R_tilt = R_y(beta)).
     The tilt link's frame is the camera frame C: z optical axis, x image right, y image down.
     Gimbal links weigh 0.1 g each so the rigid-body model (3.1)-(3.4) of the base holds.

     What the camera sees of the vehicle (docs/rendering.md): the base's visuals are an
     Asctec-Pelican-like open frame (thesis Section 6.6, Fig. 6.7: the pan-tilt camera hangs
     below the body): a centre plate with the electronics stack on top, four arms of 0.21 m
     to the motors ("+" configuration), and four landing-gear legs under the arms reaching 7 cm
     below the camera. The camera sees the legs, and the arm tips and motors, when it looks far enough
     sideways; vision_hover/world/vehicle.py reads these visuals (boxes and cylinders only)
     to say which landmarks the vehicle hides. Spinning propellers are not drawn (a blur that
     a camera sees through). The collision shape stays the 0.5 m plate (no scenario touches
     anything with it). -->
<robot name="vision_hover_quadrotor">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <!-- centre plate and electronics stack -->
    <visual><origin xyz="0 0 0"/><geometry><box size="0.16 0.16 0.02"/></geometry><material name="frame"><color rgba="0.25 0.25 0.25 1"/></material></visual>
    <visual><origin xyz="0 0 0.035"/><geometry><box size="0.1 0.1 0.05"/></geometry><material name="frame"/></visual>
    <!-- arms to the motors, 0.21 m from the centre -->
    <visual><origin xyz="0.105 0 0"/><geometry><box size="0.21 0.016 0.016"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="-0.105 0 0"/><geometry><box size="0.21 0.016 0.016"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 0.105 0"/><geometry><box size="0.016 0.21 0.016"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 -0.105 0"/><geometry><box size="0.016 0.21 0.016"/></geometry><material name="frame"/></visual>
    <!-- motors -->
    <visual><origin xyz="0.21 0 0.01"/><geometry><cylinder radius="0.014" length="0.036"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="-0.21 0 0.01"/><geometry><cylinder radius="0.014" length="0.036"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 0.21 0.01"/><geometry><cylinder radius="0.014" length="0.036"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 -0.21 0.01"/><geometry><cylinder radius="0.014" length="0.036"/></geometry><material name="frame"/></visual>
    <!-- landing gear: four legs under the arms, 0.16 m out, to 0.15 m below the centre of mass -->
    <visual><origin xyz="0.16 0 -0.079"/><geometry><cylinder radius="0.006" length="0.142"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="-0.16 0 -0.079"/><geometry><cylinder radius="0.006" length="0.142"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 0.16 -0.079"/><geometry><cylinder radius="0.006" length="0.142"/></geometry><material name="frame"/></visual>
    <visual><origin xyz="0 -0.16 -0.079"/><geometry><cylinder radius="0.006" length="0.142"/></geometry><material name="frame"/></visual>
    <collision>
      <geometry><box size="0.5 0.5 0.06"/></geometry>
    </collision>
  </link>
  <link name="pan_link">
    <inertial>
      <mass value="0.0001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
  </link>
  <link name="camera_link">
    <inertial>
      <mass value="0.0001"/>
      <inertia ixx="1e-8" ixy="0" ixz="0" iyy="1e-8" iyz="0" izz="1e-8"/>
    </inertial>
  </link>
  <joint name="pan_joint" type="revolute">
    <parent link="base"/>
    <child link="pan_link"/>
    <origin xyz="0 0 -0.08" rpy="3.141592653589793 0 0"/>
    <axis xyz="1 0 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
  <joint name="tilt_joint" type="revolute">
    <parent link="pan_link"/>
    <child link="camera_link"/>
    <origin xyz="0 0 0" rpy="0 0 0"/>
    <axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="10"/>
  </joint>
</robot>
