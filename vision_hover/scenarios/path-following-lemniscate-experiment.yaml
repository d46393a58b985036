kind: path-following
description: "Section 4.4.1 experiment modelled: the rate-actuated Blade mQX follows the lemniscate at V = 1 behind 50 Hz VICON, its 22.5 ms radio and 1.5 Hz motors"
# Our model of the lemniscate experiment (Sec. 4.4.1, Figs. 4.3-4.5): the vehicle, VICON, radio, saturation, motor
# lag and k_a = 0.5 of path-following-fan-experiment (each value's source is listed there); the printed path
# (4.4.1), V = 1, gamma(0) = 0, gamma'(0) = 1 and the other printed gains. The experiment ran "on a closed division,
# without much wind" (Sec. 4.4.1): no disturbance (the thesis's b = (0.3, -0.2, 0.1) is its simulation's).
# Our choices: the start, hovering at p_d(0) (the thesis starts its plotted segment from the vehicle's state, Fig.
# 4.3, and does not print it); the figures are the mean and max error over 20-40 s, after the start transient
# (metrics.json "experiment"; the thesis's 4 / 8 cm are "for the path shown in Figure 4.3", a segment of the run).
seed: 0
duration: 40.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [0.00045, 0.00045, 0.0009]
initial:
  p_W: [0.70710678, -0.70710678, -1.0]
plant:
  engine: numpy
  physics_hz: 400.0
mocap:
  rate_hz: 50.0
  position_sigma_m: 0.0005
  attitude_sigma_rad: 0.005
path:
  shape: lemniscate
  lemniscate_offset_down_m: 1.0
command_link:
  period_s: 0.0225
  thrust_max_n: 1.37
  rate_max_deg_s: [200.0, 200.0, 300.0]
  thrust_pole_hz: 1.5
  thrust_lag_start: hover
controller:
  actuation: rate
  rate_hz: 50.0
  ka: 0.5
  sigma: {M: 2.0, r: 1.0}
  timing: {k1: 1.0, k3: 1.0, V: 1.0, gamma0: 0.0, gamma_dot0: 1.0}
metrics:
  steady_state_start_s: 20.0
  converged_position_m: 0.05
thesis_figures:
  experiment_position_error_max_m: 0.08
  experiment_position_error_mean_m: 0.04
