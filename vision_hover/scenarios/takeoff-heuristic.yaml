kind: hybrid-slope
description: "Heuristic open-loop take-off (large equal thrusts) on the same slope: slides down and hits the obstacle (Figs. 5.1, 5.5)"
maneuver: heuristic
seed: 0
duration: 3.0
vehicle: {m: 1.0, J: 0.5, l_g: 0.3, gamma: 0.5235987756, r: 0.5, F_min: 0.0, F_max: 10.0}
terrain: {beta: 0.2, mu: 0.45, mu0: 0.5, mu_lo: 0.44, mu_hi: 0.56}
c_E: 0.5
heuristic: {ramp_rate: 20.0, thrust_per_motor: 7.5}
obstacle: {x_min: -1.6, x_max: -1.0, z_max: 1.0}
