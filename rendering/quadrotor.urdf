<?xml version="1.0"?>
<!-- Quadrotor with a pan-tilt camera (thesis (6.1)).
     Base frame B: x forward, y left, z up, origin at the centre of mass; thrust acts along +z.
     Mass and inertia of the base are set from the scenario at load time (changeDynamics).
     pan_joint: origin 8 cm below the CoM, rotated by pi about x so that its frame is the
     thesis's z-down body frame; rotates by alpha about its x axis (R_pan = R_x(alpha)).
     tilt_joint: rotates by beta about the pan frame's y axis (R_tilt = R_y(beta)).
     The tilt link's frame is the camera frame C: z optical axis, x image right, y image down.
     Gimbal links weigh 0.1 g each so the rigid-body model (3.1)-(3.4) of the base holds. -->
<robot name="vision_hover_quadrotor">
  <link name="base">
    <inertial>
      <origin xyz="0 0 0" rpy="0 0 0"/>
      <mass value="1.0"/>
      <inertia ixx="0.5" ixy="0" ixz="0" iyy="0.5" iyz="0" izz="0.5"/>
    </inertial>
    <visual>
      <geometry><box size="0.5 0.5 0.06"/></geometry>
      <material name="body"><color rgba="0.2 0.2 0.8 1"/></material>
    </visual>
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
