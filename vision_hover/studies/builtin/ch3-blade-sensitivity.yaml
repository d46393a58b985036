description: "Ch. 3: the Blade mQX experiment model (tracking-blade-mqx) over the thrust and rate response poles and the command period"
claim: "Sec. 3.6 (experiment): converges to the lemniscate in about 5 s, steady-state RMS 8.5 cm and max 16.8 cm, thrust well above zero, commands within their limits; our model (docs/chapter3.md, 'The Blade mQX experiment') reaches it only where the response lag leaves the printed gains' loop stable"
needs: "cheap: the numpy plant flies 30 s at 50 Hz in about 3 s of one core (the command link's lags step the plant from Python)"
scenario: tracking-blade-mqx
seed: 3
samples: 36
axes:
  command_link.thrust_pole_hz: {values: [1.5, 3.0, 6.0]}
  command_link.rate_pole_hz: {values: [1.5, 3.0, 6.0]}
  command_link.period_s: {values: [0.0225, 0.01]}
metrics: [position_error_rms_m, position_error_max_m, convergence_time_s, max_b1_hat_norm, min_thrust_n, command_link.rate_clipped_fraction]
success:
  - {metric: convergence_time_s, lt: 6.25}              # the thesis's 5 s + 25 %
  - {metric: position_error_max_m, lt: 0.21}            # the thesis's 16.8 cm + 25 %
  - {metric: min_thrust_n, gt: 0.39}                    # well above zero: half of hover
timeout_s: 300
keep_logs: 2
report:
  heatmap: [command_link.thrust_pole_hz, command_link.rate_pole_hz]
  scatter:
    - [param.command_link.rate_pole_hz, metric.position_error_rms_m]
  worst: {metric: position_error_rms_m, order: max, n: 5}
