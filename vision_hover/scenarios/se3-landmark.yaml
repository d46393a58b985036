kind: se3-landmark
description: "Chapter 2, Section 2.7: landmark-based bounded SE(3) stabilization of a fully actuated rigid body from rest (PyBullet)"
seed: 0
duration: 40.0
vehicle:
  mass_kg: 2.0                          # Section 2.7
  inertia_diag_kg_m2: [1.0, 2.0, 3.0]   # J = diag(1, 2, 3) kg m^2
  gravity_m_s2: 9.81
initial:                                # at rest, 4.7 m and 120 deg from the target (the thesis does not print it)
  p_W: [-3.0, 2.0, -1.0]
  rpy_deg: [60.0, -30.0, 120.0]
plant:
  engine: pybullet
  physics_hz: 480.0
mocap:
  rate_hz: 240.0
drag:                             # F_drag = (-0.01 w ||w||, -0.01 v ||v||), Section 2.7
  linear: 0.01
  angular: 0.01
# X of Section 2.7 (symmetric under diag(1,-1,-1): the same set in the z-up world and the thesis frame)
landmarks_W: [[5, 0, 0], [0, 2, 0], [0, 0, 3], [-5, 0, 0], [0, -2, 0], [0, 0, -3]]
landmark_noise_sigma_m: 0.0
target:
  p_W: [0.5, -0.5, 1.0]
  rpy_deg: [0.0, 0.0, 30.0]
controller:
  rate_hz: 240.0
  max_force_n: 25.0               # M_f
  max_torque_nm: 5.0              # M_tau
  k_tau: 0.5
  k_f: 0.5
  kd_tau: [1.0, 1.0, 1.0]
  kd_f: [1.0, 1.0, 1.0]
metrics:
  steady_state_start_s: 30.0
  converged_position_m: 0.05
  converged_attitude_deg: 2.0
