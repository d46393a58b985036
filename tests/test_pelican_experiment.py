"""Our model of the Asctec Pelican experiment (Sec. 6.6, scenario ``hover-pelican-experiment``) against the
thesis's two figures: the attitude estimation error is at most about 0.05 rad after the initial transient
(Fig. 6.13) and, once hovering, the position error is always below 20 cm (Fig. 6.15).

Closed-loop figures over five seeds and a 1e-9 perturbation of the initial state (docs/testing.md), on the
numpy plant (the scenario's camera is the analytic one already). The onboard attitude loop the experiment
flew instead of (6.27) (``control.attitude_loop = autopilot``, vision_hover/control/autopilot.py) is checked
on its own first: its linearised response has the stated natural frequency and damping."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover import api
from vision_hover.control.autopilot import autopilot_gains, autopilot_torque
from vision_hover.episode.vision_metrics import attitude_errors_deg
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.world.sensors import GimbalEncoders

NAME = "hover-pelican-experiment"
RUNS = [(seed, 0.0) for seed in range(5)] + [(0, 1e-9)]
TRANSIENT_S = 5.0
"""Our reading of "after the initial transient" (Fig. 6.13)."""


def test_the_autopilot_is_a_second_order_attitude_response_of_the_stated_bandwidth():
    """One axis, J theta'' = n from the law, from rest to a 0.01 rad step: the response matches
    1 - (1 + w t) exp(-w t) (critically damped, w = w_n) to 2 % of the step, whatever J."""
    for J in (0.5, 0.02):
        w_n = 5.0
        K_P, K_D = autopilot_gains(np.array([J, J, J]), w_n, 1.0)
        theta_star, dt = 0.01, 1e-4
        theta = omega = 0.0
        t = np.arange(0.0, 2.0, dt)
        response = np.empty_like(t)
        q_star = np.array([np.sin(theta_star / 2), 0.0, 0.0])
        for i in range(len(t)):
            response[i] = theta
            n = autopilot_torque(q_star, np.array([np.sin(theta / 2), 0.0, 0.0]), np.array([omega, 0.0, 0.0]),
                                 K_P, K_D)[0]
            omega += dt * n / J
            theta += dt * omega
        expected = theta_star * (1.0 - (1.0 + w_n * t) * np.exp(-w_n * t))
        assert np.max(np.abs(response - expected)) < 0.02 * theta_star


def test_the_experiment_options_default_off_in_the_other_vision_scenarios():
    for name in ("hover", "hover-thesis"):
        config = cast(VisionScenario, api.load_scenario(name).config)
        assert config.control.attitude_loop == "pd"
        assert config.gimbal.encoder_offset_rad == (0.0, 0.0)
        assert config.gimbal.camera_mount_error_rad == (0.0, 0.0, 0.0)
    config = cast(VisionScenario, api.load_scenario(NAME).config)
    assert config.control.attitude_loop == "autopilot"
    assert config.gimbal.max_rate == 0.3 and config.sensors.gyro.rate_hz == 100.0
    assert config.camera.profile == "pelican" and config.faults.frames.latency_s > 0
    assert max(map(abs, (*config.gimbal.encoder_offset_rad, *config.gimbal.camera_mount_error_rad))) <= 0.05


def test_encoder_offset_is_added_to_the_true_angles():
    sample = GimbalEncoders(0.0, (0.03, -0.03)).sample(1.0, 0.2, -0.1)
    assert (sample.alpha, sample.beta) == pytest.approx((0.23, -0.13), abs=1e-15)


def test_the_episode_flies_the_autopilot_torque_and_the_mounted_camera():
    """With control.attitude_loop = autopilot the logged (and applied) torque is the autopilot's on the true
    attitude and rates and the q* of (6.31); the encoders log true angle + offset; the installation error
    turns the camera the analytic camera sees (its true pixels differ from the unturned camera's)."""
    from vision_hover.geometry.frames import world_to_thesis_rotation, world_to_thesis_vector
    from vision_hover.geometry.rotations import quat_from_rotation

    prepared = api.load_scenario(NAME, ["plant.engine=numpy", "duration=1"])
    config = cast(VisionScenario, prepared.config)
    log = api.simulate(prepared).log
    _, n_B = log.get("cmd.torque_B")
    _, q_star = log.get("cmd.q_star")
    _, R = log.get("truth.R_WB")
    _, omega = log.get("truth.omega_B")
    a = config.control.autopilot
    K_P, K_D = autopilot_gains(np.asarray(config.vehicle.inertia_diag_kg_m2), a.bandwidth_rad_s, a.damping)
    for k in range(0, len(n_B), 7):
        q = quat_from_rotation(world_to_thesis_rotation(R[k].reshape(3, 3)))[1:]
        expected = world_to_thesis_vector(autopilot_torque(q_star[k], q, world_to_thesis_vector(omega[k]), K_P, K_D))
        np.testing.assert_allclose(n_B[k], expected, rtol=1e-12, atol=1e-15)
    t_f, encoders = log.get("meas.encoders")
    t_g, gimbal = log.get("truth.gimbal")
    i = np.searchsorted(t_g, t_f[1])
    assert t_g[i] == pytest.approx(t_f[1], abs=1e-9)
    np.testing.assert_allclose(encoders[1] - gimbal[i], config.gimbal.encoder_offset_rad, atol=1e-12)
    _, true_uv = log.get("truth.uv")
    unturned = api.simulate(api.load_scenario(NAME, ["plant.engine=numpy", "duration=1",
                                                     "gimbal.camera_mount_error_rad=[0,0,0]"])).log
    assert np.abs(true_uv[0] - unturned.get("truth.uv")[1][0]).max() > 1.0  # px, at the same first pose


@pytest.mark.closed_loop
@pytest.mark.parametrize("seed, dx", RUNS)
def test_attitude_error_and_hover_error_meet_the_experiments_figures(seed, dx):
    """Fig. 6.13: the attitude estimation error at most 0.05 rad after the transient (t >= 5 s);
    Fig. 6.15: once the position error has come below 20 cm (by 15 s: "converges rapidly"), it stays below."""
    config = cast(VisionScenario, api.load_scenario(NAME, ["plant.engine=numpy"], seed=seed).config)
    p0 = np.asarray(config.initial.p_W) + np.array([dx, -dx, dx])
    prepared = api.load_scenario(NAME, ["plant.engine=numpy", f"initial.p_W={p0.tolist()}"], seed=seed)
    simulation = api.simulate(prepared)
    log = simulation.log
    t, p = log.get("truth.p_W")
    error = np.linalg.norm(p - np.array([0.0, 0.0, config.hover.height]), axis=1)
    _, R_est = log.get("est.R_WB")
    _, R_true = log.get("truth.R_WB")
    attitude = np.deg2rad(attitude_errors_deg(R_est, R_true))
    assert attitude[t >= TRANSIENT_S].max() <= 0.05
    inside = np.flatnonzero(error < 0.2)
    assert inside.size and t[inside[0]] <= 15.0
    assert error[inside[0]:].max() < 0.2
