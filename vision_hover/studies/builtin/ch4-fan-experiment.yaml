description: "Ch. 4 fan experiment modelled (Sec. 4.4.2): gust peak, return and tilt against the rate law's attitude gain k_a and k3, over the VICON noise and turbulence draws"
claim: "Sec. 4.4.2 (experiment): the fan's gust moves the vehicle about 15 cm and the error quickly returns to zero; the pitch goes from -1.5 to 7 deg (Fig. 4.8). Our model's peak scales as 1/k_a and its return is set by k3 (docs/chapter4.md, The experiments)"
needs: "cheap: a 40 s run takes 5-10 s on the numpy plant (the command link steps it one physics step at a time)"
scenario: path-following-fan-experiment
seed: 5
samples: 45
axes:
  controller.ka: {values: [0.25, 0.5, 1.0]}
  controller.k3: {values: [1.0, 3.0, 10.0]}
metrics: [experiment.gust_peak_m, experiment.gust_half_return_s, experiment.gust_error_10s_after_m, experiment.tilt_with_gust_deg, experiment.position_error_mean_m, experiment.link_saturated_fraction]
success:
  - {metric: experiment.gust_half_return_s, lt: 5.0}   # our reading of "quickly"
timeout_s: 600
keep_logs: 2
report:
  heatmap: [controller.ka, controller.k3]
  worst: {metric: experiment.gust_peak_m, order: max, n: 5}
