kind: vision
description: 'Chapter 6 (Sec. 6.5): hover over four landmarks from an (8, -6, -3)
  m offset, from camera, biased gyros and altimeter'
seed: 0
duration: 3.0
physics_hz: 240.0
vehicle:
  mass_kg: 1.0
  inertia_diag_kg_m2:
  - 0.5
  - 0.5
  - 0.5
  gravity_m_s2: 9.81
initial:
  p_W:
  - 8.0
  - 6.0
  - 8.0
  v_W:
  - 0.0
  - 0.0
  - 0.0
  rpy_deg:
  - 0.0
  - 0.0
  - 0.0
  omega_B:
  - 0.0
  - 0.0
  - 0.0
  aim_camera: true
  gimbal:
  - 0.0
  - 0.0
  observer_attitude_error_deg:
  - 4.0
  - -3.0
  - 6.0
hover:
  height: 5.0
world:
  landmarks:
  - - 2.0
    - 1.2
  - - -1.6
    - 1.6
  - - -2.0
    - -1.4
  - - 1.6
    - -1.4
  landmark_radii:
  - 0.7
  - 0.45
  - 0.45
  - 0.45
camera:
  profile: ci
  rate_hz: null
  renderer: tiny
  analytic_noise_px: 0.1
  noise:
    read_sigma: 2.0
    shot_gain: 0.0
    blur_sigma: 0.0
    exposure: 1.0
gimbal:
  max_rate: 0.3
  encoder_resolution: 0.0
sensors:
  gyro:
    rate_hz: 100.0
    bias_B:
    - 0.02
    - -0.015
    - 0.01
    noise_sigma_rad_s: 0.002
  altimeter:
    rate_hz: 50.0
    noise_sigma_m: 0.02
observer:
  k_omega: 1.0
  k_b: 0.3
  max_measurement_age_s: 0.5
rate_filters:
  image_accel_var: 0.05
  image_meas_sigma: 0.002
  altitude_accel_var: 1.0
control:
  lambda1: 10.0
  lambda2: 0.3
  K1: 0.3
  K2: 0.3
  K_P: 10.0
  K_D: 0.5
  k1: 0.1
  k2: 6.0
  k_c: 1.0
metrics:
  convergence_radius_m: 0.2
