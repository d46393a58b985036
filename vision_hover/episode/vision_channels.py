"""The signals the vision episode logs, declared once (docs/log_format.md is generated from them).

Clocks: ``gyro`` (every gyro sample: the observer and the controller update there), ``physics`` (every
physics step: the wind), ``camera``
(every delivered frame, stamped with its exposure time), ``altimeter``, and ``event`` (a fault
marker, only when it happens). Rotations are stored row-major as 9 numbers; ``-1`` in a shape is
fixed by the scenario (twice the landmark count for pixels).
"""

from __future__ import annotations

from vision_hover.signal_log import Channel

_L = -1  # the landmark count (4 for the built-in boards); pixels: 2 per landmark

FRAME_CHANNELS = (
    Channel("truth.R_WB_frame", (9,), "1", "W<-B", "camera", "true attitude at the frame's exposure"),
    Channel("truth.hidden_by_vehicle", (_L,), "flag", "", "camera",
            "landmark i hidden from the camera by the vehicle's own frame (docs/rendering.md)"),
    Channel("truth.uv", (_L,), "px", "undistorted image", "camera",
            "true undistorted pixels of the landmark centres, (u, v) per landmark"),
    Channel("meas.uv", (_L,), "px", "undistorted image", "camera",
            "perceived undistorted pixels per landmark, NaN where not trusted"),
    Channel("meas.valid", (_L,), "flag", "", "camera", "landmark i identified and trusted in this frame"),
    Channel("meas.n_blobs", (2,), "1", "", "camera", "blobs found, blobs rejected"),
    Channel("meas.encoders", (2,), "rad", "", "camera", "pan and tilt encoders (alpha, beta) of (6.1) at the frame"),
    Channel("meas.R_WB_image", (9,), "1", "W<-B", "camera",
            "image-only attitude R_m of Sec. 6.2.1 (Lemma 24); frames with the full landmark set only"),
    Channel("est.y_bar_px", (2,), "px", "virtual camera", "camera", "centroid image of (6.18), full-set frames"),
    Channel("est.pos_over_height", (2,), "1", "T", "camera", "(x, y)/z of the vehicle over the centroid, (6.19)"),
    Channel("est.vel_over_height", (3,), "1/s", "T", "camera", "(v_x, v_y, v_z)/z from (6.19)"),
)

GYRO_CHANNELS = (
    Channel("meas.gyro_B", (3,), "rad/s", "B", "gyro", "rate gyro omega_r = omega_B + b + noise"),
    Channel("est.R_WB", (9,), "1", "W<-B", "gyro", "observer attitude estimate R_hat, (6.3)-(6.8)"),
    Channel("est.bias_B", (3,), "rad/s", "B", "gyro", "observer gyro-bias estimate b_hat"),
    Channel("est.corrected", (), "flag", "", "gyro", "a fresh image measurement steers the estimate"),
    Channel("est.height", (2,), "m, m/s", "", "gyro", "height above the landmark plane z and its rate"),
    Channel("est.zeta", (4,), "1", "T", "gyro", "nested-saturation states (zeta1, zeta2) of (6.28)-(6.31)"),
    Channel("truth.p_W", (3,), "m", "W", "gyro", "true position"),
    Channel("truth.v_W", (3,), "m/s", "W", "gyro", "true velocity"),
    Channel("truth.R_WB", (9,), "1", "W<-B", "gyro", "true attitude"),
    Channel("truth.omega_B", (3,), "rad/s", "B", "gyro", "true body rate"),
    Channel("truth.gimbal", (2,), "rad", "", "gyro", "true pan and tilt (alpha, beta)"),
    Channel("truth.bias_B", (3,), "rad/s", "B", "gyro", "true gyro bias"),
    Channel("cmd.thrust", (), "N", "B", "gyro", "thrust T along +z_B, (6.21)"),
    Channel("cmd.torque_B", (3,), "N m", "B", "gyro", "body torque of the attitude PD (6.27)"),
    Channel("cmd.gimbal_rates", (2,), "rad/s", "", "gyro", "pan and tilt rate commands (6.14)"),
    Channel("cmd.q_star", (3,), "1", "T", "gyro", "attitude reference q* (vector part) of (6.31)"),
)

WIND_CHANNELS = (
    Channel("truth.f_W_ext", (3,), "N", "W", "physics",
            "external world force on the centre of mass over the physics step from t (section wind); with wind only"),
)

ALTIMETER_CHANNELS = (
    Channel("meas.altitude", (), "m", "W", "altimeter", "absolute altitude (pressure-sensor-like)"),
)

FAULT_CHANNELS = (
    Channel("fault.altimeter_dropout", (), "flag", "", "event", "an altimeter sample was dropped (faults)"),
    Channel("fault.frame_dropped", (), "flag", "", "event", "a frame was dropped (faults)"),
    Channel("fault.frame_latency_s", (), "s", "", "camera", "delivery delay of a late frame (faults)"),
    Channel("fault.gyro_spike", (), "flag", "", "event", "a gyro sample carried a spike (faults)"),
    Channel("fault.blob_on_landmark", (_L,), "flag", "", "camera",
            "a spurious blob touches landmark i's disk in this frame (faults)"),
)

VISION_CHANNELS = FRAME_CHANNELS + GYRO_CHANNELS + WIND_CHANNELS + ALTIMETER_CHANNELS + FAULT_CHANNELS
"""Every signal a vision episode may log."""
