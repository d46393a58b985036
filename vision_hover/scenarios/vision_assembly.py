"""The onboard side of a vision scenario, assembled from its sections: perception + estimator
(:func:`build_onboard_pipeline`) and the Chapter 6 controllers (:func:`build_controller`), as the
episode flies them online and a replay runs them offline over a recorded dataset; and the warm-up
that loads their compiled kernels before anything is timed."""

from __future__ import annotations

import time

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.control.nested_saturation import NestedSaturationGains
from vision_hover.control.vertical import VerticalGains
from vision_hover.control.vision_controller import VisionController
from vision_hover.estimation.attitude_observer import AttitudeObserver
from vision_hover.estimation.onboard import OnboardEstimator
from vision_hover.estimation.onboard_pipeline import OnboardPipeline
from vision_hover.estimation.rate_filters import ConstantVelocityKF
from vision_hover.messages import (
    AltimeterSample,
    CameraFrame,
    EncoderSample,
    FrameOutput,
    GyroSample,
    LandmarkBoard,
    OnboardEstimates,
    RigidBodyState,
)
from vision_hover.scenarios.vision import VisionScenario
from vision_hover.systems.vision_rows import load_kernel as load_row_kernel
from vision_hover.world.analytic_camera import AnalyticCamera
from vision_hover.world.gimbal_servo import GimbalSpec
from vision_hover.world.vehicle import vehicle_shape
from vision_hover.world.vision_plant import make_vision_plant

Array = np.ndarray


def build_onboard_pipeline(
    config: VisionScenario, profile: CameraProfile, board: LandmarkBoard, R0_WB: Array | None = None
) -> OnboardPipeline:
    """Perception + estimator as the scenario configures them; the observer starts at R0_WB
    (identity when None) with zero bias. Used online by the episode and offline by replays."""
    from vision_hover.perception.pipeline import LandmarkPerception

    c = config
    o = c.observer
    observer = AttitudeObserver(o.k_omega, o.k_b, R0_WB, np.zeros(3), o.max_measurement_age_s, o.schedule())
    rf = c.rate_filters
    position = None
    if c.observer_measurement() == "position_aware":
        from vision_hover.camera.gimbal import CAMERA_OFFSET_B
        from vision_hover.estimation.position_measurement import PositionAwareMeasurement

        position = PositionAwareMeasurement(profile.K, board.points_W, CAMERA_OFFSET_B, o.position_filter.settings(),
                                            c.vehicle.gravity_m_s2)
    estimator = OnboardEstimator(
        profile,
        board.points_W,
        observer,
        ConstantVelocityKF(8, rf.image_accel_var, rf.image_meas_sigma),
        ConstantVelocityKF(1, rf.altitude_accel_var, max(c.sensors.altimeter.noise_sigma_m, 1e-3)),
        position_measurement=position,
    )
    return OnboardPipeline(LandmarkPerception(profile, board), estimator)


def build_controller(config: VisionScenario, profile: CameraProfile) -> VisionController:
    """The Chapter 6 controllers, (6.14), (6.21), (6.27), (6.31), with the scenario's gains."""
    c, k = config, config.control
    return VisionController(
        profile.K, c.vehicle.mass_kg, c.vehicle.gravity_m_s2,
        VerticalGains(k.k1, k.k2, c.hover.height),
        NestedSaturationGains(k.lambda1, k.lambda2, k.K1, k.K2), k.K_P, k.K_D, k.k_c,
        rate_hz=c.sensors.gyro.rate_hz,
    )


def warm_up(config: VisionScenario, profile: CameraProfile, board: LandmarkBoard) -> list[FrameOutput]:
    """Load the pipeline's compiled kernels (numba: compiled on the first call after installing,
    seconds; loaded from the on-disk cache in about 0.2 s after that) by running a throwaway
    pipeline over synthetic frames of the board seen from above, so that no timed figure (an
    episode's per-frame perception time and real-time factor, a replay's wall time) counts
    compilation; the controller is run on the result (it has compiled kernels too), and the loop's
    own kernels are loaded (the gyro log row, the analytic camera's masks, the numpy plant's step).
    Returns the throwaway pipeline's frame outputs (a full landmark set in each, tracked after
    the first)."""
    from vision_hover.camera.gimbal import R_BC
    from vision_hover.world.analytic_camera import render_board

    pipeline = build_onboard_pipeline(config, profile, board)
    pipeline.perception.load_kernels()
    X = np.abs(board.points_W)
    height = 1.5 * max(X[:, 0].max() * profile.fx / profile.cx, X[:, 1].max() * profile.fy / profile.cy)
    image = render_board(profile, board, R_BC(0.0, 0.0), np.array([0.0, 0.0, height]), supersample=2)
    outputs = []
    for k in range(3):  # a cold start, then tracked frames
        t = 0.01 * k
        encoders = EncoderSample(t, 0.0, 0.0)
        pipeline.on_altimeter(AltimeterSample(t, height))
        pipeline.on_gyro(GyroSample(t, np.zeros(3)), encoders)
        outputs.append(pipeline.on_frame(CameraFrame(t, k, image), encoders))
    warm_position_filter(config, profile, board, outputs)
    attitude = pipeline.on_gyro(GyroSample(0.03, np.zeros(3)), EncoderSample(0.03, 0.0, 0.0))
    height_estimate = pipeline.on_altimeter(AltimeterSample(0.03, height))
    controller = build_controller(config, profile)
    controller.update(OnboardEstimates(attitude, pipeline.estimator.image, height_estimate, (0.0, 0.0)))
    controller.update(OnboardEstimates(attitude, None, height_estimate, (0.0, 0.0)))
    # the loop's own kernels: the gyro log row, the analytic camera's masks (no noise drawn)
    load_row_kernel()
    AnalyticCamera(profile, board, np.random.default_rng(0), vehicle=vehicle_shape()).load_kernels()
    if config.plant.engine == "numpy":  # the numpy plant's step kernel, one step of a throwaway plant
        state = RigidBodyState(np.array([0.0, 0.0, 1.0]), np.zeros(3), np.eye(3), np.zeros(3))
        plant = make_vision_plant("numpy", config.vehicle.params(), state, config.physics_hz,
                                  GimbalSpec(config.gimbal.max_rate, 0.0, 0.0))
        plant.set_gimbal_rates(0.0, 0.0)
        plant.advance(0, 1, np.zeros(3), np.zeros(3))
        plant.close()
    return outputs


def warm_position_filter(config: VisionScenario, profile: CameraProfile, board: LandmarkBoard,
                         outputs: list[FrameOutput]) -> None:
    """Load the position-aware measurement's kernels (start, update, Wahba, propagate) over the warm-up's frame
    outputs (their stamps 0.01 s apart), whatever the scenario's measurement."""
    from vision_hover.camera.gimbal import CAMERA_OFFSET_B, R_BC
    from vision_hover.estimation.position_measurement import PositionAwareMeasurement

    g = config.vehicle.gravity_m_s2
    aware = PositionAwareMeasurement(profile.K, board.points_W, CAMERA_OFFSET_B, gravity=g)
    mount = R_BC(0.0, 0.0)
    for out in outputs:
        obs = out.observation
        aware.on_frame(obs.t, obs.uv, obs.valid, mount, out.result.R_meas_WB)
        aware.on_gyro(obs.t + 0.005, np.zeros(3), g)


_warm = False
"""Whether :func:`warm_up_once` has run in this process."""


def warm_up_once(config: VisionScenario, profile: CameraProfile, board: LandmarkBoard) -> float:
    """:func:`warm_up`, the first time in this process only (the kernels are compiled per argument
    type, not per profile or board); returns the seconds it took (0 when already warm)."""
    global _warm
    if _warm:
        return 0.0
    t0 = time.perf_counter()
    warm_up(config, profile, board)
    _warm = True
    return time.perf_counter() - t0
