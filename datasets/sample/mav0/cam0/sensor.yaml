sensor_type: camera
comment: vision_hover camera (profile ci) on the pan-tilt gimbal; T_BS at alpha = beta = 0
T_BS:
  cols: 4
  rows: 4
  data: [1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, -0.08, 0.0, 0.0, 0.0, 1.0]
rate_hz: 30.0
resolution: [188, 120]
camera_model: pinhole
intrinsics: [86.025, 86.025, 91.775, 54.625]  # fu, fv, cu, cv [px]
distortion_model: radial-tangential
distortion_coefficients: [-0.3, 0.09, 0.00019, 0.000018]  # k1, k2, p1, p2[, k3]
profile_name: ci
