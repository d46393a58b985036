"""The compiled Chapter 6 controller (control/vision_kernel.py) against its readable reference,
VisionController.update_reference ((6.14), (6.21), (6.27), (6.31) with the laws' own functions), on
random inputs: saturated and linear nested saturations, thrust-axis floor, gimbal near its
singularity, no image yet, a non-rotation (the reference path) and z <= 0 (refused)."""

from __future__ import annotations

from typing import cast

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vision_hover.camera.profile import load_profile
from vision_hover.control.nested_saturation import NestedSaturationGains
from vision_hover.control.vertical import VerticalGains
from vision_hover.control.vision_controller import VisionController
from vision_hover.messages import AttitudeEstimate, ImageState, OnboardEstimates
from vision_hover.scenarios.vision import VisionScenario


def _controller() -> VisionController:
    return VisionController(load_profile("ci").K, 1.2, 9.81, VerticalGains(4.0, 3.0, 1.0),
                            NestedSaturationGains(0.3, 0.2, 0.8, 1.5), 2.0, 0.5, 1.2)


def _fields(cmd):
    return np.concatenate([cmd.actuation.f_B, cmd.actuation.n_B, cmd.gimbal_rates, cmd.q_star, cmd.zeta1, cmd.zeta2])


def _inputs(rng, scale: float, with_image: bool, tilt: float = 0.3) -> OnboardEstimates:
    R = Rotation.from_rotvec(rng.normal(0.0, tilt, 3)).as_matrix()
    att = AttitudeEstimate(0.0, R, rng.normal(0, 0.01, 3), rng.normal(0.0, 1.0, 3), True)
    image = None
    if with_image:
        image = ImageState(0.0, rng.uniform([0, 0], [320, 240]), rng.normal(0.0, scale, 2), rng.normal(0.0, scale, 3))
    height = (float(rng.uniform(0.05, 3.0)), float(rng.normal(0.0, 1.0)))
    gimbal = (float(rng.uniform(-1.5, 1.5)), float(rng.uniform(-1.55, 1.55)))
    return OnboardEstimates(att, image, height, gimbal)


@pytest.mark.parametrize("scale", [1e-3, 0.3, 30.0])  # linear, bending, deep in saturation (tanh = +-1)
def test_kernel_equals_reference_on_random_inputs(scale):
    ctl = _controller()
    rng = np.random.default_rng(int(scale * 1000))
    for k in range(3000):
        inputs = _inputs(rng, scale, with_image=k % 5 != 0, tilt=0.3 if k % 7 else 1.5)  # 1.5: axis below the floor
        got, ref = _fields(ctl.update(inputs)), _fields(ctl.update_reference(inputs))
        np.testing.assert_array_equal(got, ref)


def test_saturation_edges_are_reached():
    ctl = _controller()
    rng = np.random.default_rng(1)
    q = [ctl.update(_inputs(rng, 30.0, True)).q_star for _ in range(200)]
    assert np.max(np.abs(q)) == pytest.approx(ctl.lateral.lambda2, rel=1e-12)  # |q*_i| -> lambda2
    low = _inputs(rng, 0.1, True, tilt=0.0)
    tilted = OnboardEstimates(AttitudeEstimate(0.0, Rotation.from_rotvec([1.45, 0, 0]).as_matrix(), np.zeros(3),
                                               np.zeros(3), True), low.image, low.height, low.gimbal)
    assert tilted.attitude.R_WB[2, 2] < 0.2
    np.testing.assert_array_equal(_fields(ctl.update(tilted)), _fields(ctl.update_reference(tilted)))


def test_not_a_rotation_takes_the_reference_path_and_bad_height_is_refused():
    ctl = _controller()
    rng = np.random.default_rng(2)
    inputs = _inputs(rng, 0.3, True)
    skew = inputs.attitude.R_WB * 1.001
    bad = OnboardEstimates(AttitudeEstimate(0.0, skew, np.zeros(3), np.zeros(3), True), inputs.image,
                           inputs.height, inputs.gimbal)
    assert not ctl.update_flat(skew, np.zeros(3), inputs.image, inputs.height, inputs.gimbal, np.zeros(13))
    np.testing.assert_array_equal(_fields(ctl.update(bad)), _fields(ctl.update_reference(bad)))
    low = OnboardEstimates(inputs.attitude, inputs.image, (0.0, 0.0), inputs.gimbal)
    for method in (ctl.update, ctl.update_reference):
        with pytest.raises(ValueError, match="needs z > 0"):
            method(low)


def test_episode_with_a_contract_only_controller_logs_the_same(monkeypatch):
    """The loop drives any OnboardController (update only, no update_flat) through the same log row:
    a wrapper around the Chapter 6 controller that hides its flat interface flies the same episode."""
    from vision_hover.episode import vision
    from vision_hover.runner import prepare_scenario

    cfg = cast(VisionScenario, prepare_scenario("hover", ["camera.profile=ci", "camera.renderer=analytic",
                                                          "plant.engine=numpy", "duration=1.0"]).config)

    class ContractOnly:
        def __init__(self, inner: VisionController) -> None:
            self.inner, self.rate_hz = inner, inner.rate_hz

        def update(self, inputs: OnboardEstimates):
            return self.inner.update_reference(inputs)

    flat_log, _ = vision.run_vision_episode(cfg, progress=False)
    build = vision.build_controller
    monkeypatch.setattr(vision, "build_controller", lambda c, p: ContractOnly(build(c, p)))
    contract_log, _ = vision.run_vision_episode(cfg, progress=False)
    assert flat_log.names() == contract_log.names()
    for name in flat_log.names():
        (t0, v0), (t1, v1) = flat_log.get(name), contract_log.get(name)
        assert np.array_equal(t0, t1) and np.array_equal(v0, v1, equal_nan=True), name
