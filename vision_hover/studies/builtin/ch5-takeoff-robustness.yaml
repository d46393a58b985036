description: "Ch. 5: robust take-off on a slope for true friction mu ~ U[0.44, 0.56] and slopes 0.1-0.25 rad with sensor noise seeds; the heuristic take-off beside it"
claim: "Props. 20-22, Sec. 5.4: for any mu in [mu_L, mu_U] = [0.44, 0.56] and bounded disturbances, each maneuver is tracked with an error below epsilon, so LL -> TL -> TLs -> FF happens as designed with no collision; the heuristic open-loop take-off slides into the obstacle"
needs: "cheap: each run plans its maneuvers with IPOPT (about 2.5 s) and flies them, about 6 s of one core; the heuristic 0.3 s"
scenario: takeoff-slope
seed: 5
samples: 200
axes:
  scenario: {values: [takeoff-slope, takeoff-heuristic]}
  terrain.beta: {linspace: [0.1, 0.25, 4]}
  terrain.mu: {uniform: [0.44, 0.56]}
metrics: [max_tracking_error_over_eps, tracking_error_over_eps_by_mode.LL, tracking_error_over_eps_by_mode.TL, tracking_error_over_eps_by_mode.TLs, tracking_error_over_eps_by_mode.FF, min_clearance_m, zero_dwell_excursions, force_bound_violations]
success:
  - {metric: sequence_as_designed, eq: true}
  - {metric: collided, eq: false}
  - {metric: max_tracking_error_over_eps, lt: 1.0}
timeout_s: 1800
keep_logs: 2
report:
  heatmap: [scenario, terrain.beta]
  scatter:
    - [param.terrain.mu, metric.max_tracking_error_over_eps]
  worst: {metric: max_tracking_error_over_eps, order: max, n: 5}
