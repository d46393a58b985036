"""numpy's small products in compiled code (geometry/small_products.py) and the compiled frame chains built on
them (the analytic camera's frame from the numpy plant's state, the estimator's frame step): each equal, bit for
bit, to the numpy steps it replaces, under the BLAS kernel in force and under the other one."""

from __future__ import annotations

import os
import subprocess
import sys
from typing import cast

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.camera.gimbal import CAMERA_OFFSET_B
from vision_hover.camera.profile import load_profile
from vision_hover.geometry.small_products import _matches, blas_rounding, mm3_into, mv3_into
from vision_hover.messages import AttitudeEstimate, EncoderSample, LandmarkObservation
from vision_hover.runner import prepare_scenario
from vision_hover.scenarios.vision import VisionScenario, landmark_board
from vision_hover.scenarios.vision_assembly import build_onboard_pipeline
from vision_hover.world.analytic_camera import AnalyticCamera
from vision_hover.world.vehicle import vehicle_shape
from vision_hover.world.vision_plant import camera_pose_of


def test_products_round_as_numpy_does():
    """The probe finds numpy's rounding here; the kernels then equal numpy on fresh random products of every
    shape (transposed factors of the matrix product too; the matrix-vector product for a C-ordered matrix, as the
    chains use it), and the other rounding does not (the probe tells them apart)."""
    rounding = blas_rounding()
    assert rounding in (0, 1)
    rng = np.random.default_rng(1)
    assert _matches(rng, 300, bool(rounding))
    assert not _matches(rng, 300, not rounding)
    A, B = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    C, y = np.empty((3, 3)), np.empty(3)
    mm3_into(A.T, B.T, C, bool(rounding))
    assert np.array_equal(C, A.T @ B.T)
    mv3_into(A, B[0], y, bool(rounding))
    assert np.array_equal(y, A @ B[0])


_PROBE = r"""
import numpy as np
from vision_hover.geometry.small_products import _matches, blas_rounding
r = blas_rounding()
print(r, _matches(np.random.default_rng(2), 300, bool(r)) if r >= 0 else None)
"""


@pytest.mark.parametrize("coretype", ["Prescott", "Haswell"])
def test_probe_follows_the_blas_kernel(coretype):
    """Under OpenBLAS's SSE kernel the products are plain sums, under its FMA kernel fused (a fresh process:
    the kernel is chosen when OpenBLAS loads)."""
    env = {**os.environ, "OPENBLAS_CORETYPE": coretype}
    out = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["0" if coretype == "Prescott" else "1", "True"]


def _poses(rng: np.random.Generator, n: int):
    for _ in range(n):
        x = np.empty(18)
        x[0:3] = [*rng.normal(0.0, 2.0, 2), rng.uniform(1.0, 9.0)]
        x[3:6] = rng.normal(size=3)
        x[6:15] = Rotation.from_rotvec(rng.normal(0.0, 0.3, 3)).as_matrix().reshape(9)
        x[15:18] = rng.normal(size=3)
        yield x, rng.uniform(-1.5, 1.5, 2)


def test_camera_frame_equals_the_numpy_observation():
    """AnalyticCamera.observe_plant (pose, masks and true pixels in one call) against observe at the pose
    camera_pose_of gives, with the mounting R_WB^T R_WC: the same observation, masks and true pixels."""
    cfg = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci"]).config)
    prof, board = load_profile("ci"), landmark_board(cfg)
    fused = bool(blas_rounding())
    ours, ref = (AnalyticCamera(prof, board, np.random.default_rng(4), vehicle=vehicle_shape()) for _ in range(2))
    hidden = valid = 0
    for k, (x, angles) in enumerate(_poses(np.random.default_rng(3), 400)):
        got = ours.observe_plant(0.1 * k, x, angles, CAMERA_OFFSET_B, fused)
        R_WB = x[6:15].reshape(3, 3)
        p_WC, R_WC = camera_pose_of(x[0:3], R_WB, float(angles[0]), float(angles[1]))
        want = ref.observe(0.1 * k, p_WC, R_WC, R_WB.T @ R_WC)
        assert np.array_equal(got.uv, want.uv, equal_nan=True) and np.array_equal(got.valid, want.valid)
        assert ours.last_true_uv is not None and ref.last_true_uv is not None
        assert np.array_equal(ours.last_true_uv, ref.last_true_uv)
        assert ours.last_hidden is not None and ref.last_hidden is not None
        assert np.array_equal(ours.last_hidden, ref.last_hidden)
        hidden += int(ours.last_hidden.any())
        valid += int(got.valid.all())
    assert hidden > 0 and valid > 20  # both masks take both values over these poses


def test_compiled_frame_step_equals_the_numpy_step():
    """OnboardEstimator.update_frame in its two compiled calls against its numpy steps (the same estimator with
    the probe's answer set to 'neither'), over a sequence of frames: R_m, the image state, the filter's state."""
    cfg = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci"]).config)
    prof, board = load_profile("ci"), landmark_board(cfg)
    ours, ref = (build_onboard_pipeline(cfg, prof, board).estimator for _ in range(2))
    ref._rounding = -1
    cam = AnalyticCamera(prof, board, np.random.default_rng(6), noise_px=0.3)
    rng = np.random.default_rng(7)
    fused, n = bool(blas_rounding()), 0
    for k, (x, angles) in enumerate(_poses(rng, 300)):
        t = k / 30.0
        R_WB = x[6:15].reshape(3, 3)
        obs = cam.observe(t, *camera_pose_of(x[0:3], R_WB, float(angles[0]), float(angles[1])))
        if k == 0:
            obs = LandmarkObservation(t, obs.uv, obs.valid)
        enc = EncoderSample(t, float(angles[0]), float(angles[1]))
        att = AttitudeEstimate(t, Rotation.from_rotvec(rng.normal(0.0, 0.3, 3)).as_matrix(), np.zeros(3),
                               np.zeros(3), True)
        for est in (ours, ref):
            est.attitude = None if k % 50 == 0 else att
        a, b = ours.update_frame(obs, enc), ref.update_frame(obs, enc)
        assert (a.R_meas_WB is None) == (b.R_meas_WB is None)
        if a.R_meas_WB is not None:
            assert b.R_meas_WB is not None
            assert np.array_equal(a.R_meas_WB, b.R_meas_WB)
            n += 1
        assert (a.image is None) == (b.image is None)
        if a.image is not None:
            for field in ("y_bar_px", "pos_over_height", "vel_over_height"):
                assert np.array_equal(getattr(a.image, field), getattr(b.image, field)), (k, field)
        assert np.array_equal(ours.image_filter.packed[0], ref.image_filter.packed[0])
        assert np.array_equal(ours.image_filter.packed[1], ref.image_filter.packed[1])
    assert fused == bool(blas_rounding()) and n > 20
