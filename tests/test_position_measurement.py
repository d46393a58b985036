"""The position-aware measurement as the loop runs it (vision_hover/estimation/position_measurement.py): the filter
starts from the first full-set frame's R_m (not from anything the observer holds), gives nothing before; a
misidentified pattern restarts it; its fading memory takes a gyro spike out where the filter alone, trusting its
gyro, swings for seconds; an unmodelled force, which tilts the filter while the image stays consistent, is caught
by the check against R_m, which is then fed instead. Synthetic: a vehicle holding still over the hover scenario's
board at the ci calibration, noise-free pixels."""

from __future__ import annotations

import numpy as np
import pytest

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.estimation.landmark_attitude import camera_attitude
from vision_hover.estimation.mekf import landmark_pixels
from vision_hover.estimation.position_aware import ThrustLandmarkMEKF
from vision_hover.estimation.position_measurement import PositionAwareMeasurement, PositionFilterSettings
from vision_hover.geometry.rotations import angle_between, exp_so3, project_to_so3

K_CI = np.array([[86.025, 0.0, 91.775], [0.0, 86.025, 54.625], [0.0, 0.0, 1.0]])
X_W = np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
G = 9.81
R_TRUE = exp_so3(np.array([0.0, 0.0, 0.3]))  # level (the thrust holds it still), yawed
P_TRUE = np.array([0.3, -0.2, 5.0])
MOUNT = R_BC(0.0, 0.0)
UV = landmark_pixels(R_TRUE, P_TRUE, MOUNT, CAMERA_OFFSET_B, K_CI, X_W)
R_M = camera_attitude(UV, K_CI, X_W) @ MOUNT.T
ALL = np.ones(4, dtype=bool)
GYRO_HZ, FRAME_EVERY = 100, 3


def _hold(m: PositionAwareMeasurement, t0: float, seconds: float, spike_at: float | None = None,
          uv: np.ndarray = UV) -> list[tuple[float, np.ndarray | None]]:
    """Gyro samples at 100 Hz (zero rate, no bias; one sample of 1.5 rad/s about x at ``spike_at``), a frame every
    third sample, the hover thrust; returns (t, measurement) per frame."""
    out = []
    for k in range(round(seconds * GYRO_HZ)):
        t = t0 + k / GYRO_HZ
        if k % FRAME_EVERY == 0:
            out.append((t, m.on_frame(t, uv, ALL, MOUNT, R_M)))
        spike = spike_at is not None and abs(t - spike_at) < 0.5 / GYRO_HZ
        m.on_gyro(t, np.array([1.5, 0.0, 0.0]) if spike else np.zeros(3), G)
    return out


@pytest.mark.parametrize("filter_class", [None, ThrustLandmarkMEKF], ids=["compiled", "reference"])
def test_the_filter_starts_at_the_first_full_set_frame_from_its_R_m(filter_class):
    m = PositionAwareMeasurement(K_CI, X_W, CAMERA_OFFSET_B, gravity=G, filter_class=filter_class)
    m.on_gyro(0.0, np.zeros(3), G)
    partial = ALL.copy()
    partial[2] = False
    assert m.on_frame(0.0, UV, partial, MOUNT, None) is None and m.filter is None  # no full set: nothing yet
    R = m.on_frame(0.01, UV, ALL, MOUNT, R_M)
    assert m.filter is not None and np.allclose(m.filter.R_hat, project_to_so3(R_M), atol=1e-12)
    assert R is not None and angle_between(R, R_TRUE) < 1e-9  # Wahba at the bearings' position: exact here
    assert m.on_frame(0.02, UV, partial, MOUNT, None) is None  # the filter reads it; the observer gets nothing


def test_a_misidentified_pattern_restarts_the_filter_from_the_image():
    """Landmarks 0 and 1 swapped (innovation of tens of px) on ``restart_frames`` frames in a row: the filter is
    dropped and no measurement is given; the next good frame starts it again, exact."""
    settings = PositionFilterSettings(restart_frames=3, consistency_gate_deg=1e9)  # the restart alone
    m = PositionAwareMeasurement(K_CI, X_W, CAMERA_OFFSET_B, settings, gravity=G)
    _hold(m, 0.0, 1.0)
    swapped = UV[[1, 0, 2, 3]]
    given = [m.on_frame(1.0 + 0.03 * k, swapped, ALL, MOUNT, R_M) for k in range(3)]
    assert m.restarts == 1 and m.filter is None and given[2] is None
    assert m.filter is None
    R = m.on_frame(1.1, UV, ALL, MOUNT, R_M)
    assert m.filter is not None and R is not None and angle_between(R, R_TRUE) < 1e-9
    frames = _hold(m, 1.11, 1.0)
    assert m.restarts == 1 and all(angle_between(R, R_TRUE) < 1e-3 for _, R in frames if R is not None)


def test_the_fading_memory_takes_a_gyro_spike_out():
    """A 1.5 rad/s spike for one 10 ms sample turns the filter's attitude by 0.86 deg. With the fading memory the two
    frames after it absorb the spike (the covariance inflated), and from 0.1 s after it the measurement errs by less
    than a third of the spike and is within 0.05 deg of the truth 1.5 s later. With it off (gate at infinity) the
    spike goes into a slow tilt-position swing through the thrust model: more than twice the spike, and still more
    than 1 deg off 1.5 s later (the filter trusts its gyro model, which has no spikes)."""
    spike_deg = np.rad2deg(1.5 / GYRO_HZ)
    worst, late = {}, {}
    for gate in (3.0, np.inf):
        settings = PositionFilterSettings(fading_gate=gate, consistency_gate_deg=1e9)  # the fading memory alone
        m = PositionAwareMeasurement(K_CI, X_W, CAMERA_OFFSET_B, settings, gravity=G)
        frames = [(t, np.rad2deg(angle_between(R, R_TRUE))) for t, R in _hold(m, 0.0, 4.0, spike_at=2.0)
                  if R is not None]
        assert max(e for t, e in frames if 1.5 <= t < 2.0) < 1e-3
        worst[gate] = max(e for t, e in frames if t >= 2.1)
        late[gate] = max(e for t, e in frames if 3.5 <= t < 3.6)
    assert worst[3.0] < spike_deg / 3 < 2 * spike_deg < worst[np.inf]
    assert late[3.0] < 0.05 < 1.0 < late[np.inf]


def test_an_unmodelled_force_is_caught_by_the_image_and_R_m_fed_meanwhile():
    """At 10 s the vehicle tilts by 1.5 deg within one gyro interval and an external force (unknown to the filter)
    holds it still: the commanded thrust g / cos(1.5 deg) now has a lateral part the force cancels. The filter's
    d is a slow random walk, so its tilt drifts off the truth while its position keeps the image consistent. Without
    the check against R_m the measurement errs by more than half the tilt and is still over 0.5 deg off 19 s later;
    with it (the shipped gate) it never errs by half the tilt, and from 5 s after the step on R_m (exact here) is fed
    while the filter learns the force."""
    tilt = np.deg2rad(1.5)
    R1 = exp_so3(np.array([tilt, 0.0, 0.0])) @ R_TRUE
    uv1 = landmark_pixels(R1, P_TRUE, MOUNT, CAMERA_OFFSET_B, K_CI, X_W)
    R_m1 = camera_attitude(uv1, K_CI, X_W) @ MOUNT.T
    step_rate = R_TRUE.T @ np.array([tilt, 0.0, 0.0]) * GYRO_HZ  # the body rate that turns R_TRUE into R1 in 10 ms
    errors = {}
    for gate in (PositionFilterSettings().consistency_gate_deg, 1e9):
        m = PositionAwareMeasurement(K_CI, X_W, CAMERA_OFFSET_B, PositionFilterSettings(consistency_gate_deg=gate),
                                     gravity=G)
        out = []
        for k in range(30 * GYRO_HZ):
            t = k / GYRO_HZ
            after = k >= 10 * GYRO_HZ
            R, uv, R_m, f = (R1, uv1, R_m1, G / np.cos(tilt)) if after else (R_TRUE, UV, R_M, G)
            if k % FRAME_EVERY == 0:
                fed = m.on_frame(t, uv, ALL, MOUNT, R_m)
                if fed is not None:
                    out.append((t, np.rad2deg(angle_between(fed, R))))
            m.on_gyro(t, step_rate if k == 10 * GYRO_HZ else np.zeros(3), f)
        errors[gate] = out
    shipped = errors[PositionFilterSettings().consistency_gate_deg]
    assert max(e for _, e in shipped) < 0.75 < max(e for _, e in errors[1e9])
    assert max(e for t, e in shipped if t >= 15.0) < 0.05
    assert min(e for t, e in errors[1e9] if t >= 29.0) > 0.5


def test_the_scenario_section_and_the_settings_have_the_same_defaults_and_keys():
    """``observer.position_filter`` (scenarios/vision.py, validated) builds PositionFilterSettings key by key: the
    two lists of defaults are one setting, so they must stay equal."""
    from dataclasses import fields

    from vision_hover.scenarios.vision import PositionFilterConfig

    assert set(PositionFilterConfig.model_fields) == {f.name for f in fields(PositionFilterSettings)}
    assert PositionFilterConfig().settings() == PositionFilterSettings()
