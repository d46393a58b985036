kind: vision
description: "Chapter 6 (Sec. 6.5) hover at the ci camera in light wind: a constant 0.3 N lateral force and a 0.4 N gust at 25 s (0.5 s rise, 3 s hold, turbulence); no wind in the thesis's Chapter 6"
# The hover scenario (same gains, observer schedule and start) at the ci camera, in wind (section wind,
# docs/rendering.md "Wind"). The thesis flies Chapter 6 without wind; the magnitudes are our choices:
# - constant wind: 0.3 N along world x from t = 0, the drag of a light breeze (about 3 m/s, Beaufort 2) on a
#   1 kg-class quadrotor, F = rho C_D A v^2 / 2 with C_D A = 0.055 m^2 (rho = 1.2 kg/m^3); 0.3 m/s^2 on the
#   1 kg vehicle, a steady tilt of 1.75 deg.
# - gust: 0.4 N more along the same axis (the wind rising to about 4.6 m/s: drag grows with v^2), on at 25 s once
#   the hover has settled; its shape is the Sec. 4.4.2 fan's as modelled in path-following-fan-experiment (0.5 s
#   rise, turbulence 20 % of the mean force per world axis with 0.1 s correlation), held 3 s and falling over 1 s.
#   Total 0.7 m/s^2, half the fan's 1.46 m/s^2 on the 80 g Blade mQX (an 8.5 deg tilt change, Fig. 4.8): an
#   outdoor gust in light air, not a fan's slipstream.
seed: 0
duration: 40.0
initial:
  p_W: [8.0, 6.0, 8.0]         # hover point (0, 0, 5) + the thesis's error (8, -6, -3) m in its z-down frame
hover:
  height: 5.0
control:
  k2: 3.75                     # as hover (docs/deviations.md)
camera:
  profile: ci
observer:                      # as hover (docs/observer.md)
  t_switch: 10.0
  k_omega_after: 0.3
  k_b_after: 0.03
wind:
  force_W: [0.3, 0.0, 0.0]
  gust:
    force_W: [0.4, 0.0, 0.0]
    start_s: 25.0
    rise_s: 0.5
    duration_s: 3.0
    fall_s: 1.0
    turbulence_fraction: 0.2
    turbulence_time_s: 0.1
