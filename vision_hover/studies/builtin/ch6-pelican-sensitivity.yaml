description: "Ch. 6 (Sec. 6.6): the Asctec Pelican experiment model (hover-pelican-experiment) over the frame latency and the sizes of the pan encoder offset and the camera installation error"
claim: "Sec. 6.6 (experiment), Figs. 6.13 and 6.15: attitude estimation error at most about 0.05 rad after the transient, hover error always below 20 cm; the thesis puts the attitude error on encoder and installation errors 'of the order of 0.05 rad', and prints no latency"
needs: "cheap: the analytic pelican camera on the numpy vision plant, a few seconds of one core per 30 s episode"
scenario: hover-pelican-experiment
set:
  plant.engine: numpy
seed: 66
samples: 54
axes:
  faults.frames.latency_s: {values: [0.0, 0.05, 0.1]}
  gimbal.encoder_offset_rad: {components: [{values: [0.0, 0.03, 0.06]}, -0.03]}
  gimbal.camera_mount_error_rad: {components: [{values: [0.0, 0.03, 0.06]}, -0.03, 0.02]}
metrics: [attitude_error_max_deg, attitude_error_rms_deg, position_error_final_m, position_settling_time_s, full_set_losses, height_min_m]
success:
  - {metric: attitude_error_max_deg, lt: 2.865}   # 0.05 rad, over the second half (t >= 15 s)
  - {metric: position_error_final_m, lt: 0.2}
timeout_s: 600
keep_logs: 2
report:
  heatmap: [faults.frames.latency_s, gimbal.encoder_offset_rad.0]
  scatter:
    - [param.gimbal.camera_mount_error_rad.0, metric.attitude_error_max_deg]
  worst: {metric: attitude_error_max_deg, order: max, n: 5}
