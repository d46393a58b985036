description: "Ch. 6: the attitude observer from initial attitude errors 0-179 deg about random axes and gyro biases up to 1.5 rad/s, against condition (6.10)"
claim: "Theorem 25: for any initial condition satisfying (6.10), ||b~(t0)||^2 / (8 - ||R~(t0) - I||_F^2) < k_b, the attitude and bias errors converge exponentially to (I, 0)"
needs: "cheap: the analytic camera (no images) on the numpy vision plant, about a second of one core per 15 s episode"
scenario: hover
set:
  camera.profile: ci
  camera.renderer: analytic
  plant.engine: numpy
  duration: 15.0
seed: 6
samples: 210
axes:
  initial.observer_attitude_error_deg: {direction: {magnitude: {values: [0.0, 30.0, 60.0, 90.0, 120.0, 150.0, 179.0]}}}
  sensors.gyro.bias_B: {direction: {magnitude: {values: [0.0, 0.02, 0.1, 0.5, 1.0, 1.5]}}}
derived: [observer_condition_6_10, observer_schedule_condition]
metrics: [attitude_error_final_deg, bias_error_final_rad_s, attitude_error_rms_deg, position_error_final_m]
success:
  - {metric: attitude_error_final_deg, lt: 1.0}
  - {metric: bias_error_final_rad_s, lt: 0.01}
timeout_s: 600
keep_logs: 2
report:
  heatmap: [initial.observer_attitude_error_deg.magnitude, sensors.gyro.bias_B.magnitude]
  scatter:
    - [derived.observer_condition_6_10, metric.attitude_error_final_deg]
  worst: {metric: attitude_error_final_deg, order: max, n: 5}
