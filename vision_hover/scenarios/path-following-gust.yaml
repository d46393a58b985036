kind: path-following
description: "Section 4.4.2: rate-actuated hover (V = 0 on a line) with a constant lateral force (fan) switched on at 10 s; the integral action returns the error to zero"
seed: 0
duration: 60.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [0.01, 0.01, 0.01]
initial:
  p_W: [0.0, 0.0, 1.0]
plant:
  engine: numpy
  physics_hz: 250.0
mocap:
  rate_hz: 125.0
path:
  shape: line
  line_start_T: [0.0, 0.0, -1.0]
  line_direction_T: [1.0, 0.0, 0.0]
thesis_disturbance:
  b: [0.0, 1.2, 0.0]
  start_s: 10.0
controller:
  actuation: rate
  rate_hz: 125.0
  sigma: {M: 2.0, r: 1.0}
  timing: {k1: 1.0, k3: 1.0, V: 0.0, gamma0: 0.0, gamma_dot0: 0.0}
metrics:
  steady_state_start_s: 50.0
  converged_position_m: 0.01
thesis_figures:
  position_error_peak_after_disturbance_m: 0.15
  pitch_windless_deg: -1.5
  pitch_with_fan_deg: 7.0
