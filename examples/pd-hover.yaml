kind: pd-hover
description: "Worked example of docs/architecture.md (Adding a controller): PD hover (ours) of a fully actuated body at 1 m, 2 mm mocap position noise (numpy plant)"
seed: 0
duration: 30.0
vehicle:
  mass_kg: 1.0
  inertia_diag_kg_m2: [0.1, 0.1, 0.2]
initial:
  p_W: [0.5, -0.5, 0.5]
plant:
  engine: numpy
  physics_hz: 400.0
mocap:
  rate_hz: 100.0
  position_sigma_m: 0.002
controller:
  rate_hz: 100.0
  target_p_W: [0.0, 0.0, 1.0]
  kp: 4.0
  kd: 3.0
metrics:
  steady_state_start_s: 10.0
  converged_position_m: 0.01
