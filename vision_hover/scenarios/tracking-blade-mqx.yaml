kind: tracking
description: "Sections 3.5-3.6: our model of the rate-actuated Blade mQX experiment (law (3.19)): 80 g, VICON at 50 Hz, commands sent every 22.5 ms, thrust [0, 1] <-> 1.37 N, rates [-1, 1] <-> 200/200/300 deg/s, 1.5 Hz response lag on thrust and rates"
# Each value's source (thesis section) or "our choice" (docs/chapter3.md, "The Blade mQX experiment"):
#   vehicle.mass_kg          0.080 kg         Sec. 3.5 ("weighs 80 g with battery included")
#   vehicle.inertia          diag(4.5, 4.5, 9) 1e-4 Sec. 3.6.1 ("modeled to be identical to the physical quadrotors");
#                                             unused by the rate-actuated plant, which follows the rate commands
#   initial.p_W              landed at the origin: Sec. 3.6 ("initially in a landed state, located approximately at the origin")
#   mocap.rate_hz            50 Hz            Sec. 3.5 ("obtained at 50 Hz"; the OMCS runs up to 250 Hz)
#   mocap noise              0.5 mm, 0.005 rad (0.29 deg) per axis: our choice inside Sec. 3.5's "sub-millimeter and
#                                             sub-degree precision"; velocity by backward difference (Sec. 3.5)
#   controller.rate_hz       50 Hz            our choice: one update per VICON sample (the thesis gives no Simulink rate)
#   command_link.period_s    22.5 ms          Sec. 3.5 (the RF module sends "once every 22.5 ms")
#   command_link.thrust_max_n 1.37 N          Sec. 3.5, Fig. 3.5 (thrust command [0, 1], "approximately 1.37 N")
#   command_link.rate_max_deg_s 200/200/300   Sec. 3.5, Fig. 3.5 (rate commands [-1, 1])
#   command_link.thrust_pole_hz, rate_pole_hz  1.5 Hz   Sec. 3.5 ("the commands issued to the quadrotor are not
#                                             instantaneously followed ... first order dynamic systems with a pole at 1.5 Hz")
#   command_link.thrust_lag_start zero        our choice: the vehicle starts landed, motors off (Sec. 3.6); the plant has
#                                             no ground, so it sinks 0.30 m before the thrust catches up (docs/chapter3.md)
#   command resolution       continuous       the thesis gives none
#   thesis_disturbance.b     (0.3, 0.2, 0.1)  our choice: Sec. 3.6.1's simulated b (the experiment's is unknown)
#   gains                    k3 = 4, kb = 1, sigma M = 1.5, r = 3: Sec. 3.6; rho M = 1, r = 2: our choice (not printed, D4)
#   plant.physics_hz         2000 Hz          our choice: 22.5 ms and 20 ms fall on physics steps
seed: 0
duration: 30.0
vehicle:
  mass_kg: 0.080
  inertia_diag_kg_m2: [4.5e-4, 4.5e-4, 9.0e-4]
initial:
  p_W: [0.0, 0.0, 0.0]
plant:
  engine: numpy
  physics_hz: 2000.0
mocap:
  rate_hz: 50.0
  position_sigma_m: 0.0005
  attitude_sigma_rad: 0.005
reference:
  speed_m_s: 1.0
thesis_disturbance:
  b: [0.3, 0.2, 0.1]
command_link:
  period_s: 0.0225
  thrust_max_n: 1.37
  rate_max_deg_s: [200.0, 200.0, 300.0]
  thrust_pole_hz: 1.5
  rate_pole_hz: 1.5
  thrust_lag_start: zero
controller:
  actuation: rate
  rate_hz: 50.0
  k3: 4.0
  kb1: 1.0
  sigma: {M: 1.5, r: 3.0}
  rho: {M: 1.0, r: 2.0}
metrics:
  steady_state_start_s: 10.0
  converged_position_m: 0.1
thesis_figures:
  position_error_rms_m: 0.085
  position_error_max_m: 0.168
  convergence_time_s: 5.0
