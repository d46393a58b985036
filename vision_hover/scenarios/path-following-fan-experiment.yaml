kind: path-following
description: "Section 4.4.2 experiment modelled: the rate-actuated Blade mQX hovers at 50 Hz VICON behind its 22.5 ms radio and 1.5 Hz motors; a fan's gust (on at 10 s) tilts it from -1.5 to 7 deg"
# Our model of the fan experiment (Sec. 4.4.2, Figs. 4.6-4.8), each value's source:
# - vehicle: the Blade mQX, 80 g (Sec. 3.5); J = diag(4.5, 4.5, 9)e-4 kg m^2 (Sec. 3.6.1, the thesis's model of
#   the same vehicle; the rate-actuated plant does not use it).
# - VICON: 50 Hz in the experiments (Sec. 3.5); velocity by backward Euler difference (Sec. 3.5, the mocap model);
#   noise 0.5 mm / 0.005 rad (0.29 deg) per axis: our choice for the printed "sub-millimeter and sub-degree precision".
# - controller: rate law (4.13) (the vehicle takes thrust and body-rate commands, Sec. 3.5), printed gains
#   (Sec. 4.4.1) except k_a = 0.5 (printed: 20), hover on a line with V = 0 (the path of path-following-gust);
#   updated at every VICON sample (our choice: the thesis does not give the Simulink rate). k_a is our choice: with
#   the printed 20 the rate law's attitude-position mode (about g sqrt(k_a) = 44 rad/s, damping ratio 0.23) is not
#   stable at this 50 Hz hold and the radio's 22.5 ms resampling (it rings and diverges at 17 s with no radio;
#   with it the link saturates 99.9 % of the steps); 0.5 is the largest of 20, 5, 2, 1, 0.5 with which both
#   experiment scenarios fly (docs/chapter4.md, "The experiments"; --set controller.ka=20 shows the printed one).
# - command_link: the radio resends the latest command every 22.5 ms (Sec. 3.5); thrust command [0, 1] <-> up to
#   1.37 N, rates [-1, 1] <-> 200/200/300 deg/s (Sec. 3.5, Fig. 3.5); the commands follow a first-order lag with a
#   pole at 1.5 Hz (Sec. 3.5), on the thrust only: on the body rates too (the sentence's other reading,
#   --set command_link.rate_pole_hz=1.5) no k_a of those tried flies (docs/chapter4.md, "The experiments"); the
#   vehicle hovers when the run starts (Sec. 4.4.2: "we initially
#   hover the vehicle").
# - windless tilt -1.5 deg (Fig. 4.8): a constant force of m g tan(-1.5 deg) along the fan's axis (b = -0.257 m/s^2,
#   our choice of its cause; the thesis names mass asymmetry and an inexact thrust ratio, Sec. 4.4.1).
# - fan: on at 10 s (Sec. 4.4.2, "around the 10s time instant"), mean force m g (tan 7 deg - tan(-1.5 deg)) so that the
#   steady tilt goes from -1.5 to 7 deg (Fig. 4.8): b = 1.461 m/s^2 = 0.117 N; the rise over 0.5 s and the
#   turbulence (20 % of the mean force per axis, correlation 0.1 s: the "turbulent and narrow airflow" of Sec. 4.4.2)
#   are our choices, not printed.
seed: 0
duration: 40.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [0.00045, 0.00045, 0.0009]
initial:
  p_W: [0.0, 0.0, 1.0]
plant:
  engine: numpy
  physics_hz: 400.0
mocap:
  rate_hz: 50.0
  position_sigma_m: 0.0005
  attitude_sigma_rad: 0.005
path:
  shape: line
  line_start_T: [0.0, 0.0, -1.0]
  line_direction_T: [1.0, 0.0, 0.0]
thesis_disturbance:
  b: [0.0, -0.2569, 0.0]
gust:
  b: [0.0, 1.4614, 0.0]
  start_s: 10.0
  rise_s: 0.5
  turbulence_fraction: 0.2
  turbulence_time_s: 0.1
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
  timing: {k1: 1.0, k3: 1.0, V: 0.0, gamma0: 0.0, gamma_dot0: 0.0}
metrics:
  steady_state_start_s: 30.0
  converged_position_m: 0.05
thesis_figures:
  position_error_peak_after_disturbance_m: 0.15
  pitch_windless_deg: -1.5
  pitch_with_fan_deg: 7.0
