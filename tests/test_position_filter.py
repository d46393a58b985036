"""The compiled thrust-driven landmark MEKF and Wahba kernel (vision_hover/estimation/position_filter.py) against
their references in position_aware.py (filterpy; numpy's SVD): every nominal state and the covariance within
1e-9 relative at every gyro sample and frame of a 40 s synthetic swaying hover (irregular gyro steps, frames
between samples, partial and invalid landmark sets, varying thrust and gimbal; d held and d estimated) and of a
logged hover run, and the measurement the observer reads on each; the same validation errors; the innovation's RMS
(``last_residual_px``) against a known pixel offset; Wahba's rotation and the position-aware attitude within
1e-12 of the reference on seeded draws, reflections and two-vector cases included, and exact on noise-free
pixels."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest

from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
from vision_hover.episode.vision import run_vision_episode
from vision_hover.estimation.mekf import MEKFNoise, MEKFPrior, landmark_pixels
from vision_hover.estimation.position_aware import ThrustLandmarkMEKF, attitude_from_position, wahba_rotation
from vision_hover.estimation.position_filter import (
    CompiledThrustMEKF,
    attitude_from_position_into,
    wahba_rotation_into,
)
from vision_hover.estimation.position_measurement import PositionFilterSettings
from vision_hover.evaluation.estimator_comparison import _events, run_position_aware, stream_from_log
from vision_hover.geometry.rotations import exp_so3
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario

K_CI = np.array([[86.025, 0.0, 91.775], [0.0, 86.025, 54.625], [0.0, 0.0, 1.0]])
"""The ci profile's calibration (188 x 120 px)."""
X_W = np.array([[2.0, 1.2, 0.0], [-1.6, 1.6, 0.0], [-2.0, -1.4, 0.0], [1.6, -1.4, 0.0]])
"""The hover scenario's landmarks."""
G = 9.81
BIAS = np.array([0.02, -0.015, 0.01])
NOISE = MEKFNoise(2e-4, 1e-5, 0.01, 0.3)
RTOL = 1e-9


def _assert_same(ref: ThrustLandmarkMEKF, com: CompiledThrustMEKF, where: str) -> None:
    """Every nominal state within RTOL of the reference's (in norm; a zero state exactly), and P within RTOL of
    sqrt(P_ii P_jj) per entry (a zero variance, the held d's, exactly)."""
    for name in ("R_hat", "b_hat", "p_hat", "v_hat", "d_hat"):
        r, c = getattr(ref, name), getattr(com, name)
        assert np.linalg.norm(c - r) <= RTOL * np.linalg.norm(r), (where, name, c, r)
    P_r, P_c = ref.ekf.P, com.P
    scale = np.sqrt(np.outer(np.diag(P_r), np.diag(P_r)))
    assert np.all(np.abs(P_c - P_r) <= RTOL * scale), (where, float(np.max(np.abs(P_c - P_r) / (scale + 1e-300))))
    assert com.updates == ref.updates and com.position_known == ref.position_known


def _swaying_hover(seed: int, duration: float = 40.0, d_W: tuple[float, float, float] = (0.0, 0.0, 0.0)):
    """A vehicle swaying over the board (tilt and yaw sinusoids), its position following p'' = f R e3 - g e3 + d
    with the thrust f = g / R_33 plus a slow variation, the acceleration held over each gyro interval. Gyro
    samples at 100 Hz with +-0.5 ms jitter and a 60 ms gap at 12 s (the interval's rate plus BIAS and white
    noise); frames at 30 Hz, 4 ms after each 1/30 s tick (between gyro samples; the first before any gyro
    sample), through a gimbal that moves, with 0.3 px white noise, two to four valid landmarks, sometimes one,
    and now and then a valid flag on a non-finite pixel."""
    rng = np.random.default_rng(seed)
    t = np.arange(0.0, duration, 0.01) + rng.uniform(-5e-4, 5e-4, round(duration / 0.01))
    t[0] = 0.0
    t = t[(t < 12.0) | (t >= 12.06)]
    n = len(t)

    def attitude(s: float) -> np.ndarray:
        tilt = np.array([0.02 * np.sin(0.8 * s), 0.015 * np.sin(0.6 * s + 0.5), 0.0])
        return exp_so3(tilt) @ exp_so3(np.array([0.0, 0.0, 0.4 + 0.1 * np.sin(0.3 * s)]))

    R = np.array([attitude(s) for s in t])
    f = G / R[:, 2, 2] + 0.2 * np.sin(1.3 * t)
    omega = np.zeros((n, 3))
    for k in range(1, n):  # the rate of the interval ending at sample k (small angles: the log's vee)
        E = R[k - 1].T @ R[k]
        omega[k] = np.array([E[2, 1] - E[1, 2], E[0, 2] - E[2, 0], E[1, 0] - E[0, 1]]) / (2.0 * (t[k] - t[k - 1]))
    omega_r = omega + BIAS + 0.002 * rng.standard_normal((n, 3))
    # position: the thrust commanded over interval k is f[k - 1]
    p = np.empty((n, 3))
    v = np.zeros(3)
    p[0] = np.array([0.3, -0.2, 5.0])
    for k in range(1, n):
        h = t[k] - t[k - 1]
        a = f[k - 1] * R[k - 1][:, 2] - G * np.array([0.0, 0.0, 1.0]) + np.asarray(d_W)
        p[k] = p[k - 1] + v * h + 0.5 * h * h * a
        v = v + h * a
    frame_t = np.concatenate([[-0.01], np.arange(1, round(duration * 30)) / 30.0 + 0.004])
    frames = []
    for tj in frame_t:
        k = max(int(np.searchsorted(t, tj)) - 1, 0)
        mount = R_BC(0.03 * np.sin(0.5 * tj), -0.02 * np.cos(0.4 * tj))
        uv = landmark_pixels(R[k], p[k], mount, CAMERA_OFFSET_B, K_CI, X_W) + 0.3 * rng.standard_normal((4, 2))
        valid = np.ones(4, dtype=bool)
        draw = rng.random()
        if draw < 0.3:  # a partial set: two or three landmarks, or one
            valid[rng.choice(4, size=rng.integers(1, 4), replace=False)] = False
        elif draw < 0.35:  # a valid flag on a pixel that is not finite
            uv[rng.integers(4), rng.integers(2)] = np.nan
        frames.append((tj, uv, valid, mount))
    return t, omega_r, f, frames


@pytest.mark.parametrize("walk", [0.0, 1e-3], ids=["d_held", "d_estimated"])
def test_compiled_filter_is_the_reference_on_a_swaying_hover(walk):
    d_W = (0.05, -0.03, 0.0) if walk > 0 else (0.0, 0.0, 0.0)
    t, omega_r, f, frames = _swaying_hover(4, d_W=d_W)
    R0 = exp_so3(np.array([0.03, -0.02, 0.41]))
    args = (K_CI, X_W, CAMERA_OFFSET_B, NOISE, R0, MEKFPrior(0.05, 0.05, 1.0, 1.0), G)
    ref = ThrustLandmarkMEKF(*args, disturbance_walk=walk, disturbance_prior=0.2)
    com = CompiledThrustMEKF(*args, disturbance_walk=walk, disturbance_prior=0.2)
    assert np.isnan(ref.last_residual_px) and np.isnan(com.last_residual_px)
    _assert_same(ref, com, "prior")
    j = updated = 0
    sizes = set()
    for k in range(len(t)):
        while j < len(frames) and frames[j][0] <= t[k]:
            tj, uv, valid, mount = frames[j]
            done = ref.update_landmarks(tj, uv, valid, mount)
            assert com.update_landmarks(tj, uv, valid, mount) == done
            updated += done
            if done:
                sizes.add(int((valid & np.isfinite(uv).all(axis=1)).sum()))
            assert com.last_residual_px == pytest.approx(ref.last_residual_px, rel=RTOL, nan_ok=True)
            _assert_same(ref, com, f"frame {j}")
            j += 1
        ref.set_specific_thrust(f[max(k - 1, 0)])
        est_r = ref.update_gyro(t[k], omega_r[k])
        if k % 2:  # the loop's call, and the reference's pair of calls
            com.propagate(t[k], omega_r[k], f[max(k - 1, 0)])
            est_c = com.estimate()
        else:
            com.set_specific_thrust(f[max(k - 1, 0)])
            est_c = com.update_gyro(t[k], omega_r[k])
        assert est_c.t == est_r.t
        _assert_same(ref, com, f"gyro {k}")
    assert sizes == {2, 3, 4} and updated > 1000  # every kind of frame was used
    assert np.linalg.norm(com.b_hat - BIAS) < 0.2 * np.linalg.norm(BIAS)  # and the filter worked
    if walk > 0:
        assert np.linalg.norm(com.d_hat - np.array(d_W)) < 0.5 * np.linalg.norm(d_W)
    else:
        assert np.array_equal(com.d_hat, np.zeros(3))


@pytest.fixture(scope="module")
def logged_stream():
    """A 20 s hover run at ci, analytic camera, numpy plant (seed 3): its gyro intervals alternate (the
    simulation's step), and the commanded thrust is logged."""
    sets = ["camera.profile=ci", "camera.renderer=analytic", "plant.engine=numpy", "duration=20"]
    config = cast(VisionScenario, prepare_scenario("hover", sets, seed=3).config)
    log, _ = run_vision_episode(config, progress=False)
    return stream_from_log(log, config)


@pytest.mark.parametrize("walk", [0.0, 3e-4], ids=["d_held", "d_estimated"])
def test_compiled_filter_is_the_reference_on_a_logged_run(logged_stream, walk):
    """Both filters fed the logged stream in the episode's event order (frames before the gyro sample of their
    stamp), told the thrust commanded over each gyro interval."""
    s = logged_stream
    assert s.specific_thrust is not None and len(np.unique(np.round(np.diff(s.t), 9))) > 1
    thrust = s.specific_thrust
    args = (s.K, s.X_W, s.o_B, MEKFNoise(2e-4, 1e-5, 0.01, 0.3), s.R0)
    ref = ThrustLandmarkMEKF(*args, gravity=s.gravity, disturbance_walk=walk)
    com = CompiledThrustMEKF(*args, gravity=s.gravity, disturbance_walk=walk)
    R_ref = np.empty((len(s.t), 3, 3))
    for kind, i in _events(s, np.arange(len(s.frame_t))):
        if kind == "frame":
            done = ref.update_landmarks(s.frame_t[i], s.uv[i], s.valid[i], s.R_BC[i])
            assert com.update_landmarks(s.frame_t[i], s.uv[i], s.valid[i], s.R_BC[i]) == done
            assert com.last_residual_px == pytest.approx(ref.last_residual_px, rel=RTOL, nan_ok=True)
            _assert_same(ref, com, f"frame {i}")
        else:
            ref.set_specific_thrust(thrust[max(i - 1, 0)])
            R_ref[i] = ref.update_gyro(s.t[i], s.omega_r[i]).R_WB
            com.propagate(s.t[i], s.omega_r[i], thrust[max(i - 1, 0)])
            _assert_same(ref, com, f"gyro {i}")
    assert ref.updates == len(s.frame_t) - 1


@pytest.mark.parametrize("walk", [0.0, 3e-4], ids=["d_held", "d_estimated"])
def test_the_measurement_on_the_compiled_filter_is_the_measurement_on_the_reference(logged_stream, walk):
    """The position-aware measurement as the loop and the study's replay run it (PositionAwareMeasurement on the
    compiled filter: run_position_aware) against the same class on the filterpy reference, over a logged run: the
    filter's attitude at every gyro sample and the attitude fed to the observer at every full-set frame within
    1e-9, the same frames fed."""
    s = logged_stream
    assert s.specific_thrust is not None
    settings = PositionFilterSettings(disturbance_walk=walk)
    R_filter, (idx, R_fed) = run_position_aware(s, settings)
    R_filter_ref, (idx_ref, R_fed_ref) = run_position_aware(s, settings, filter_class=ThrustLandmarkMEKF)
    assert idx_ref.tolist() == idx.tolist() and len(idx) > 0.9 * len(s.frame_t)
    assert np.max(np.abs(R_fed_ref - R_fed)) < 1e-9
    assert np.max(np.abs(R_filter_ref - R_filter)) < 1e-9


@pytest.mark.parametrize("cls", [ThrustLandmarkMEKF, CompiledThrustMEKF])
def test_last_residual_is_the_rms_of_the_innovation(cls):
    """nan before any update; at a second frame with the same stamp (no propagation) whose pixels are the
    predicted ones shifted by (0.5, -0.2) px, sqrt((0.5^2 + 0.2^2) / 2); a frame of one landmark leaves it."""
    R = exp_so3(np.array([0.02, -0.01, 0.3]))
    p, mount = np.array([0.3, -0.2, 5.0]), R_BC(0.02, -0.01)
    filt = cls(K_CI, X_W, CAMERA_OFFSET_B, NOISE, R, gravity=G)
    valid = np.ones(4, dtype=bool)
    assert not filt.update_landmarks(0.0, landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W), valid, mount)
    assert filt.position_known and np.isnan(filt.last_residual_px)
    predicted = landmark_pixels(filt.R_hat, filt.p_hat, mount, CAMERA_OFFSET_B, K_CI, X_W)
    assert filt.update_landmarks(0.0, predicted + np.array([0.5, -0.2]), valid, mount)
    assert filt.last_residual_px == pytest.approx(np.sqrt((0.25 + 0.04) / 2.0), rel=1e-12)
    one = np.array([True, False, False, False])
    assert not filt.update_landmarks(0.0, predicted, one, mount)
    assert filt.last_residual_px == pytest.approx(np.sqrt((0.25 + 0.04) / 2.0), rel=1e-12)


@pytest.mark.parametrize("kw", [
    {"noise": MEKFNoise(gyro_noise=0.0)}, {"noise": MEKFNoise(pixel_sigma=-1.0)}, {"gravity": 0.0},
    {"disturbance_walk": -1e-3}, {"disturbance_prior": -0.1}, {"gravity": -1.0, "noise": MEKFNoise(bias_walk=0.0)},
])
def test_validation_errors_are_the_reference_s(kw):
    with pytest.raises(ValueError) as ref_err:
        ThrustLandmarkMEKF(K_CI, X_W, CAMERA_OFFSET_B, **kw)
    with pytest.raises(ValueError) as com_err:
        CompiledThrustMEKF(K_CI, X_W, CAMERA_OFFSET_B, **kw)
    assert str(com_err.value) == str(ref_err.value)


def test_a_frame_of_the_wrong_shape_is_one_line():
    filt = CompiledThrustMEKF(K_CI, X_W, CAMERA_OFFSET_B)
    with pytest.raises(ValueError, match=r"uv must be \(4, 2\), valid \(4,\)") as err:
        filt.update_landmarks(0.0, np.zeros((3, 2)), np.ones(3, dtype=bool), np.eye(3))
    assert "\n" not in str(err.value)


def _wahba_gap(b: np.ndarray, a: np.ndarray, w: np.ndarray) -> float:
    """The eigenvalue gap of Davenport's matrix over its scale, 2 (s_2 + d s_3) / s_1: the conditioning of the
    optimal rotation (both methods' error grows as eps over it)."""
    s = np.linalg.svd((a * w[:, None]).T @ b, compute_uv=False)
    d = np.sign(np.linalg.det((a * w[:, None]).T @ b))
    return float(2.0 * (s[1] + d * s[2]) / s[0])


def test_wahba_kernel_is_the_reference():
    """Seeded draws: a rotated set with noise and weights (N = 2..8), unrelated vector sets (a profile matrix
    with either sign of determinant, the reflection case among them) and two vectors (B of rank 2): within
    1e-12 of the SVD solution where the problem is not degenerate (gap > 1e-3), and exact for a rotated set."""
    rng = np.random.default_rng(11)
    out = np.empty((3, 3))
    negative = checked = 0
    for case in range(600):
        n = 2 if case % 5 == 0 else int(rng.integers(3, 9))
        b = rng.normal(size=(n, 3))
        R = exp_so3(rng.normal(size=3) * 2.0)
        w = rng.uniform(0.2, 3.0, n)
        if case % 3 == 0:
            a = rng.normal(size=(n, 3))
        else:
            a = b @ R.T + (0.0 if case % 3 == 1 else 0.05) * rng.normal(size=(n, 3))
        wahba_rotation_into(b, a, w, out)
        assert np.allclose(out @ out.T, np.eye(3), rtol=0, atol=1e-14) and np.linalg.det(out) > 0
        if case % 3 == 1:
            assert np.allclose(out, R, rtol=0, atol=1e-13)
        if _wahba_gap(b, a, w) > 1e-3:
            assert np.allclose(out, wahba_rotation(b, a, w), rtol=0, atol=1e-12), case
            checked += 1
            negative += n > 2 and np.linalg.det((a * w[:, None]).T @ b) < 0
    assert checked > 550 and negative > 50


@pytest.mark.parametrize("seed", range(6))
def test_position_aware_attitude_kernel_is_the_reference(seed):
    """At a random pose and gimbal: noise-free pixels at the true position give the attitude exactly; noisy
    pixels against a position 0.1 m off give the reference's rotation to 1e-12 (with four landmarks and with two)."""
    rng = np.random.default_rng(seed)
    R = exp_so3(np.array([0.05, -0.04, 0.0]) + 0.1 * rng.normal(size=3)) @ exp_so3(np.array([0, 0, rng.uniform(-3, 3)]))
    p = np.array([0.3, -0.2, 5.0]) + np.array([1.0, 1.0, 2.0]) * rng.normal(size=3)
    mount = R_BC(0.1 * rng.normal(), 0.1 * rng.normal())
    uv = landmark_pixels(R, p, mount, CAMERA_OFFSET_B, K_CI, X_W)
    out = np.empty((3, 3))
    attitude_from_position_into(uv, K_CI, mount, X_W, p, CAMERA_OFFSET_B, R, out)
    assert np.allclose(out, R, rtol=0, atol=1e-12)
    assert np.allclose(out, attitude_from_position(uv, K_CI, mount, X_W, p, CAMERA_OFFSET_B, R), rtol=0, atol=1e-12)
    noisy, off = uv + 0.5 * rng.normal(size=uv.shape), p + 0.1 * rng.normal(size=3)
    R_off = R @ exp_so3(0.01 * rng.normal(size=3))
    for rows in (slice(None), slice(1, 3)):
        attitude_from_position_into(noisy[rows], K_CI, mount, X_W[rows], off, CAMERA_OFFSET_B, R_off, out)
        ref = attitude_from_position(noisy[rows], K_CI, mount, X_W[rows], off, CAMERA_OFFSET_B, R_off)
        assert np.allclose(out, ref, rtol=0, atol=1e-12)
