description: "Ch. 6: the observer (6.3)-(6.8) against per-frame PnP, gyro-only, a landmark MEKF and Mahony filters on the same measurements (rendered ci camera, ROI renderer)"
claim: "Sec. 6.2 / Theorem 25: the observer fuses the biased gyro with an image attitude (R_m; at ci the position-aware measurement); target (issue 14): with its shipped gains at least as accurate at steady state as every tuned baseline, and >= 2x more accurate than per-frame PnP"
needs: "moderate: a 40 s rendered hover (ROI renderer) plus the offline comparison over its log, about 9 s of one core per run at ci, about a minute at pelican; pelican: --set camera.profile=pelican"
scenario: hover
set:
  camera.profile: ci
  camera.renderer: roi
seed: 14
samples: 100
evaluate:
  estimators: {train_fraction: 0.3}
metrics:
  - estimators.observer_default.rms_deg
  - estimators.pnp.rms_deg
  - estimators.pnp_over_observer_default
  - attitude_error_rms_deg
success:
  - {metric: estimators.pnp_over_observer_default, ge: 2.0}
timeout_s: 900
keep_logs: 2
report:
  scatter:
    - [metric.estimators.pnp.rms_deg, metric.estimators.observer_default.rms_deg]
  worst: {metric: estimators.observer_default.rms_deg, order: max, n: 5}
