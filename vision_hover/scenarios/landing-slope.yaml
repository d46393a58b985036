kind: hybrid-slope
description: "Landing on a 20 deg slope (Sec. 5.5): FF -> TLs -> TL -> LL, l_g = r = 0.09 m, gamma 15.5 deg, mu0 = 1, theta0 = 7.5 deg"
maneuver: landing
seed: 0
duration: 14.0
vehicle: {m: 1.0, J: 0.5, l_g: 0.09, gamma: 0.2705260340, r: 0.09, F_min: 0.0, F_max: 10.0}
terrain: {beta: 0.3490658504, mu: 1.0, mu0: 1.0, mu_lo: 0.9, mu_hi: 1.1}
c_E: 0.5
noise: {position: 0.002, velocity: 0.002, angle: 0.0034906585, rate: 0.0034906585}
gains: {tl_Kp: 3.0, tl_Kd: 0.2, tls_Kp_alpha: 0.2, tls_Kd_alpha: 0.15, tls_Kp_theta: 3.0, tls_Kd_theta: 0.2, ff_Kp: 70.0, ff_Kd: 0.3}
landing: {x0: -0.135, z0: 0.3, speed: 0.1, alpha_stop: 0.92, theta0: 0.1308996939, v_theta: 0.7, rate_blend: 1.0, level_past: 0.05, touchdown_decel: 0.2, F2_end: 0.1, tilt_time: 1.0}
