kind: vision
description: "Chapter 6 (Sec. 6.6) experiment modelled: Asctec Pelican, onboard attitude loop on q* of (6.31), 0.3 rad/s servos, encoder and camera installation errors of 0.02-0.03 rad (the thesis: of the order of 0.05 rad), 30 Hz frames sent to a ground station"
# Our model of the Asctec Pelican experiment (Sec. 6.6; thesis results: attitude estimation error at
# most about 0.05 rad after the transient, Fig. 6.13; hover error always below 20 cm once hovering,
# Fig. 6.15). Sources, from the thesis (Sec. 6.6):
# - gyros at 100 Hz (sensors.gyro.rate_hz, the schema default), frames at 30 Hz (camera profile pelican)
# - camera: f = 344.1 px, (cx, cy) = (368.6, 220.0) px, 752 x 480 (camera profile pelican)
# - the observer and (6.31) run on a ground station; the low-level Asctec autopilot receives attitude
#   commands instead of the torque of (6.27) (control.attitude_loop = autopilot)
# - servo input within [-0.3, 0.3] rad/s (gimbal.max_rate, the schema default)
# - pan/tilt encoder errors and camera installation errors "of the order of" 0.05 rad (Figs. 6.11, 6.13)
# Our choices (the thesis prints none of them): the autopilot's response (w_n = 5 rad/s, zeta = 1, on the
# vehicle's exact attitude); the transmission latency, 50 ms from exposure to the ground station's fusion
# (faults.frames.latency_s; the gyros and the commands sent back are not delayed in our model); the encoder
# offsets (+0.03, -0.03) rad and the installation error (0.03, -0.03, 0.02) rad (rotation vector in the
# camera frame), each under 0.05 rad per axis; the hover height 3 m with the initial error (0.8, -0.6, -0.3) m
# (the Sec. 6.5 direction at a tenth: an indoor arena; at 2 m and below the 50 ms latency makes the loop of
# (6.31) unstable, docs/deviations.md "The Asctec Pelican experiment"); the landmark pattern at 0.4 of the default
# (it fills the image at 3 m as the default does at 7.5 m); k2 = 2.25 so that k2 / z* = 0.75 1/s as hover and
# hover-thesis have (docs/deviations.md); m = 1 kg, J = 0.5 I (Sec. 6.5's,
# not the Pelican's; the autopilot's response does not depend on J); the product's gyro bias and noise and
# observer gain schedule (as hover); the analytic camera (a fast model of image measurements).
seed: 0
duration: 30.0
initial:
  p_W: [0.8, 0.6, 3.3]        # hover point (0, 0, 3) + (0.8, -0.6, -0.3) m in the thesis's z-down frame
hover:
  height: 3.0
world:
  landmarks: [[0.8, 0.48], [-0.64, 0.64], [-0.8, -0.56], [0.64, -0.56]]
  landmark_radii: [0.28, 0.18, 0.18, 0.18]
control:
  k2: 2.25
  attitude_loop: autopilot
  autopilot:
    bandwidth_rad_s: 5.0
    damping: 1.0
camera:
  profile: pelican
  renderer: analytic
gimbal:
  max_rate: 0.3
  encoder_offset_rad: [0.03, -0.03]
  camera_mount_error_rad: [0.03, -0.03, 0.02]
observer:
  t_switch: 10.0
  k_omega_after: 0.3
  k_b_after: 0.03
faults:
  frames:
    latency_s: 0.05
