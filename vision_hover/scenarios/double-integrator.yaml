kind: double-integrator
description: "Appendix A / Proposition 13: bounded double-integrator law (3.8) per axis flies the fully actuated vehicle to a point (PyBullet)"
seed: 0
duration: 40.0
vehicle:
  mass_kg: 1.0
  inertia_diag_kg_m2: [0.1, 0.1, 0.2]
  gravity_m_s2: 9.81
initial:
  p_W: [4.0, -3.0, 3.0]
  rpy_deg: [0.0, 0.0, 0.0]
plant:
  engine: pybullet
  physics_hz: 240.0
mocap:
  rate_hz: 100.0                # position and attitude; velocity by backward difference (Section 3.5)
controller:
  rate_hz: 100.0
  law: prop13                   # or appendix-a: u = -sigma(k1 x1 + k2 x2) (A.1, sign corrected)
  target_p_W: [0.0, 0.0, 1.0]
  prop13:                       # sigma of Section 3.6 (M = 1.5, r = 3); rho with M = 1, r = 2
    sigma_max: 1.5
    sigma_slope: 3.0
    rho_max: 1.0
    rho_slope: 2.0
    omega_k: 1.0
  appendix_a:
    k1: 1.0
    k2: 2.0
    sigma_max: 2.0
    sigma_slope: 1.0
  attitude_kp: 1.0
  attitude_kd: 0.5
metrics:
  steady_state_start_s: 30.0
  converged_position_m: 0.02
