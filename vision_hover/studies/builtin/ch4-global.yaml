description: "Ch. 4: torque-actuated path following of the lemniscate from random positions and attitudes (upside down included) under random constant disturbances"
claim: "Lemma 17 (Sec. 4.3, torque law (4.12) with the timing law): global convergence of the path-following error z1, z2 to zero for any initial condition, with constant disturbances b rejected by the integral term sigma(z0); the desired equilibrium is reached from every initial attitude but a set of measure zero"
needs: "cheap: about 3 s of one core per 30 s run on the numpy plant; a run whose 250 Hz loop diverges ends early as a diverged row (docs/chapter4.md, Sampling)"
scenario: path-following
set:
  plant.engine: numpy
seed: 4
samples: 400
axes:
  initial.p_W: {direction: {magnitude: {uniform_ball: 10.0}}}
  initial.rpy_deg: {so3: {as: rpy_deg}}
  # |b| within 1.5 m/s^2 < M = 2 of sigma (the integral term sigma(z0) must be able to equal b, (4.3)-(4.6))
  thesis_disturbance.b: {direction: {magnitude: {uniform: [0.0, 1.5]}}}
metrics: [convergence_time_s, position_error_final_m, attitude_error_final_deg, disturbance_estimate_error, bound_violations, gamma_dot_error_final]
success:
  - {metric: convergence_time_s, present: true}   # within 5 cm of the path from then on
  - {metric: bound_violations, eq: 0}
timeout_s: 1800
keep_logs: 3
report:
  scatter:
    - [param.initial.rpy_deg.angle_deg, metric.convergence_time_s]
    - [param.thesis_disturbance.b.magnitude, metric.convergence_time_s]
  worst: {metric: convergence_time_s, order: max, n: 5}
