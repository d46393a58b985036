description: "Ch. 2: landmark-based bounded SE(3) stabilization from 1,000 poses, attitude uniform on SO(3), positions in a 5 m ball"
claim: "Theorem 7 and Lemma 11 (Sec. 2.5): the target pose is almost globally asymptotically stable (all initial conditions but a closed set of measure zero converge); Prop. 6: the actuation stays within its bounds, ||u_f|| < M_f = 25 N and ||u_tau|| < M_tau = 5 N m (Sec. 2.7), at every step"
needs: "cheap: the compiled law on the numpy plant in lockstep batches of 16 (batch), well under 0.1 s of one core per 40 s run (docs/studies.md)"
scenario: se3-landmark
set:
  plant.engine: numpy
seed: 2
samples: 1000
axes:
  initial.rpy_deg: {so3: {as: rpy_deg}}
  initial.p_W: {direction: {magnitude: {uniform_ball: 5.0}, center: [0.5, -0.5, 1.0]}}   # a ball about the target
metrics: [convergence_time_s, position_error_final_m, attitude_error_final_deg, bound_violations, max_force_norm_n, max_torque_norm_nm]
success:
  - {metric: convergence_time_s, present: true}   # within 5 cm and 2 deg from then on (metrics.converged_*)
  - {metric: bound_violations, eq: 0}
timeout_s: 600
batch: 16                  # runs flown in lockstep per task: each row as its run alone (docs/studies.md, The engine)
keep_logs: 3
report:
  scatter:
    - [param.initial.rpy_deg.angle_deg, metric.convergence_time_s]
    - [param.initial.p_W.magnitude, metric.convergence_time_s]
  worst: {metric: convergence_time_s, order: max, n: 5}
