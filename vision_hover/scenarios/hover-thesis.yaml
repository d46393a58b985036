kind: vision
description: "Chapter 6 (Sec. 6.5) as printed: the thesis's gains (k_omega 0.01, k_b 0.001), unbiased gyros, hover at 8 m, analytic camera"
# The thesis's own simulation setting (Sec. 6.5, Fig. 6.3: the error is negligible after about 20 s):
# m = 1 kg, J = 0.5 I and every control gain are the product defaults (the printed ones); the observer
# runs at its printed gains and the gyros have no bias (the thesis gives none). Our choices, not printed:
# the hover height z* = 8 m (the lowest round height at which the printed vertical gains settle by 20 s:
# docs/deviations.md, "The hover scenario"), the analytic camera (the thesis simulates image
# measurements, not images), the product's gyro and altimeter noise.
seed: 0
duration: 40.0
initial:
  p_W: [8.0, 6.0, 11.0]       # hover point (0, 0, 8) + the thesis's error (8, -6, -3) m in its z-down frame
hover:
  height: 8.0
camera:
  profile: pelican
  renderer: analytic
sensors:
  gyro:
    bias_B: [0.0, 0.0, 0.0]
observer:
  k_omega: 0.01
  k_b: 0.001
