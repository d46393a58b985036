kind: vision
description: "Chapter 6 (Sec. 6.5): hover over four landmarks from an (8, -6, -3) m offset, from camera, biased gyros and altimeter"
seed: 0
duration: 40.0
initial:
  p_W: [8.0, 6.0, 8.0]         # hover point (0, 0, 5) + the thesis's error (8, -6, -3) m in its z-down frame
hover:
  height: 5.0
control:
  k2: 3.75                     # printed 6; k2 / z* = 0.75 1/s as the printed gains have at 8 m, so (6.22) settles by 20 s at 5 m (docs/deviations.md)
camera:
  profile: pelican
observer:                      # k_omega 1, k_b 0.3 (schema defaults) until 10 s, then 0.3, 0.03: docs/observer.md, docs/estimators.md
  t_switch: 10.0
  k_omega_after: 0.3
  k_b_after: 0.03
