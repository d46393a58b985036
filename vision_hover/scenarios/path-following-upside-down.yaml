kind: path-following
description: "Section 4.4.3: from rest upside down at p(0) = (10, -5, -3) m (thesis frame), r3(0) = (0, 0, -1); thrust starts negative, converges in about 15 s"
seed: 0
duration: 30.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [0.01, 0.01, 0.01]
initial:
  p_W: [10.0, 5.0, 3.0]
  rpy_deg: [180.0, 0.0, 0.0]
plant:
  engine: numpy
  physics_hz: 500.0
mocap:
  rate_hz: 250.0
path:
  shape: lemniscate
  lemniscate_offset_down_m: 1.0
thesis_disturbance:
  b: [0.3, -0.2, 0.1]
controller:
  actuation: torque
  rate_hz: 250.0
  sigma: {M: 2.0, r: 1.0}
  timing: {k1: 1.0, k3: 1.0, V: 1.0, gamma0: 0.0, gamma_dot0: 1.0}
metrics:
  steady_state_start_s: 20.0
  converged_position_m: 0.05
thesis_figures:
  convergence_time_s: 15.0
