kind: hybrid-slope
description: "Robust take-off on a 0.2 rad slope (Sec. 5.4): LL -> TL -> TLs -> FF by collocation maneuvers, true mu 0.45, nominal 0.5"
maneuver: takeoff
seed: 0
duration: 8.0
vehicle: {m: 1.0, J: 0.5, l_g: 0.3, gamma: 0.5235987756, r: 0.5, F_min: 0.0, F_max: 10.0}
terrain: {beta: 0.2, mu: 0.45, mu0: 0.5, mu_lo: 0.44, mu_hi: 0.56}
c_E: 0.5
noise: {position: 0.02, velocity: 0.02, angle: 0.0198967535, rate: 0.0198967535}
gains: {tl_Kp: 3.0, tl_Kd: 3.0, tls_Kp_alpha: 3.0, tls_Kd_alpha: 3.0, tls_Kp_theta: 3.0, tls_Kd_theta: 3.0, ff_Kp: 70.0, ff_Kd: 0.3,
        tls_contact_floor: 0.5}
# margins against the Sec. 5.4 noise (docs/chapter5.md, "Guard margins and noise")
takeoff: {margin_liftoff: 2.0, margin_actuator_ff: 2.0, solver: ipopt}
switch_dwell: 0.01
obstacle: {x_min: -1.6, x_max: -1.0, z_max: 1.0}
