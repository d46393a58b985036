kind: tracking
description: "Section 3.6.1: torque-actuated adaptive backstepping (3.23) on the inclined lemniscate at 1 m/s, 1.5 Hz motor lag (thrust and torque) unknown to the controller, b = (0.3, 0.2, 0.1)"
seed: 0
duration: 30.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [4.5e-4, 4.5e-4, 9.0e-4]
initial:
  p_W: [0.0, 0.0, 0.0]
plant:
  engine: numpy
  physics_hz: 1000.0
mocap:
  rate_hz: 200.0
reference:
  speed_m_s: 1.0
thesis_disturbance:
  b: [0.3, 0.2, 0.1]
actuators:
  lag_pole_hz: 1.5
  channels: all        # "motors with a pole at 1.5 Hz": every motor lags, so thrust and torque do (docs/chapter3.md, D7)
controller:
  actuation: torque
  rate_hz: 200.0
  k3: 4.0
  k4: 5.0
  kb1: 1.0
  kb2: 1.0
  sigma: {M: 1.0, r: 1.0}
  rho: {M: 1.0, r: 2.0}
metrics:
  steady_state_start_s: 10.0
  converged_position_m: 0.1
thesis_figures:
  position_error_rms_m: 0.034
  position_error_max_m: 0.070
  convergence_time_s: 7.0
