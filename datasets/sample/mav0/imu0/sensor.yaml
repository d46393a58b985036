sensor_type: imu
comment: vision_hover rate gyros (constant bias, white noise) and accelerometer (specific force)
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0]
rate_hz: 100.0
gyroscope_noise_density: 0.0002  # [rad s^-1 Hz^-1/2]
gyroscope_random_walk: 0.0  # constant bias
accelerometer_noise_density: 0.002  # [m s^-2 Hz^-1/2]
accelerometer_random_walk: 0.0
