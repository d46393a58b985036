kind: path-following
description: "Section 4.4.1: torque-actuated global path following (4.12) of the unit-speed lemniscate at V = 1, printed gains, b = (0.3, -0.2, 0.1)"
seed: 0
duration: 30.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [0.01, 0.01, 0.01]
initial:
  p_W: [0.0, 0.0, 0.0]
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
  k2: 3.0
  k3: 1.0
  k4: 3.0
  ka: 20.0
  kb1: 1.0
  kb2: 0.05
  l1: 1.0
  l2: 1.0
  sigma: {M: 2.0, r: 1.0}
  timing: {k1: 1.0, k3: 1.0, V: 1.0, gamma0: 0.0, gamma_dot0: 1.0}
metrics:
  steady_state_start_s: 15.0
  converged_position_m: 0.05
thesis_figures:
  experiment_position_error_max_m: 0.08
  experiment_position_error_mean_m: 0.04
