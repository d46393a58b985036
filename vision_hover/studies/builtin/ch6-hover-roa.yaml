description: "Ch. 6: vision hover from a grid of lateral offsets and initial heights (analytic camera): the region of attraction"
claim: "Theorem 34: with the observer (6.7)-(6.8) and the controllers (6.14), (6.21), (6.27), (6.31), the vehicle converges to the hover point (0, 0, z*) for any initial condition with z(0) > 0 from which the landmarks are visible (and observer estimates in the compact sets of Prop. 30)"
needs: "cheap: the analytic camera on the numpy vision plant (docs/rendering.md, Plant engines), a few seconds of one core per 40 s episode"
scenario: hover
set:
  camera.profile: ci
  camera.renderer: analytic
  plant.engine: numpy
seed: 7
samples: 180
axes:
  initial.p_W: {components: [{linspace: [-16.0, 16.0, 9]}, 0.0, {values: [2.0, 5.0, 8.0, 12.0, 16.0]}]}
metrics: [position_error_final_m, position_settling_time_s, attitude_error_rms_deg, landmarks_visible_fraction, height_min_m]
success:
  - {metric: converged, eq: true}
timeout_s: 900
keep_logs: 2
report:
  heatmap: [initial.p_W.0, initial.p_W.2]
  worst: {metric: position_error_final_m, order: max, n: 5}
