"""The vision-in-the-loop hover episode (kind ``vision``), thesis Sections 6.1-6.5.

Data flow per physics step (docs/architecture.md): the PyBullet plant steps at
``physics_hz``; each sensor samples at its own rate (gyro, altimeter, encoders, camera);
the onboard estimator fuses them; the controller runs on each gyro sample and its
command is held until the next. Ground truth goes to the log and to the evaluator only.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from tqdm import tqdm

from vision_hover.camera.profile import CameraProfile, load_profile
from vision_hover.control.nested_saturation import NestedSaturationGains
from vision_hover.control.vertical import VerticalGains
from vision_hover.control.vision_controller import VisionController
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.schedule import RateSchedule
from vision_hover.episode.video import VideoSink
from vision_hover.episode.vision_channels import VISION_CHANNELS
from vision_hover.episode.vision_config import (
    VisionScenario,
    initial_attitude,
    initial_observer_attitude,
    landmark_board,
)
from vision_hover.episode.vision_faults import CapturedFrame, FrameLink, build_loop_faults
from vision_hover.errors import ScenarioError
from vision_hover.estimation.attitude_observer import AttitudeObserver
from vision_hover.estimation.onboard import OnboardEstimator
from vision_hover.estimation.onboard_pipeline import OnboardPipeline
from vision_hover.estimation.rate_filters import ConstantVelocityKF
from vision_hover.messages import (
    AltimeterSample,
    AttitudeEstimate,
    CameraFrame,
    EncoderSample,
    FrameOutput,
    GyroSample,
    LandmarkBoard,
    RigidBodyState,
)
from vision_hover.randomness import rng_for
from vision_hover.signal_log import SignalLog
from vision_hover.world.analytic_camera import AnalyticCamera, AnalyticRenderer, disk_samples_W, hidden_landmarks
from vision_hover.world.gimbal_servo import GimbalSpec
from vision_hover.world.rigid_body import RigidBodyParams
from vision_hover.world.sensors import Altimeter, CameraSensor, GimbalEncoders, ImageNoise, RateGyro
from vision_hover.world.vehicle import vehicle_shape
from vision_hover.world.vision_plant import make_vision_plant

Array = np.ndarray


def aim_gimbal(p_W: Array, R_WB: Array) -> tuple[float, float]:
    """Pan/tilt angles pointing the optical axis at the inertial origin (the landmarks'
    centroid) from pose (p_W, R_WB): solves R_x(alpha) R_y(beta) e3 = d for the thesis-body
    direction d. Scenario set-up only (the camera is aimed before the run starts)."""
    from vision_hover.camera.gimbal import CAMERA_OFFSET_B
    from vision_hover.geometry.frames import world_to_thesis_vector

    p_C = p_W + R_WB @ CAMERA_OFFSET_B
    d = world_to_thesis_vector(R_WB.T @ (-p_C))
    d = d / np.linalg.norm(d)
    beta = float(np.arcsin(np.clip(d[0], -1.0, 1.0)))
    alpha = float(np.arctan2(-d[1], d[2]))
    return alpha, beta


def build_onboard_pipeline(
    config: VisionScenario, profile: CameraProfile, board: LandmarkBoard, R0_WB: Array | None = None
) -> OnboardPipeline:
    """Perception + estimator as the scenario configures them; the observer starts at R0_WB
    (identity when None) with zero bias. Used online by the episode and offline by replays."""
    from vision_hover.perception.pipeline import LandmarkPerception

    c = config
    o = c.observer
    observer = AttitudeObserver(o.k_omega, o.k_b, R0_WB, np.zeros(3), o.max_measurement_age_s)
    rf = c.rate_filters
    estimator = OnboardEstimator(
        profile,
        board.points_W,
        observer,
        ConstantVelocityKF(8, rf.image_accel_var, rf.image_meas_sigma),
        ConstantVelocityKF(1, rf.altitude_accel_var, max(c.sensors.altimeter.noise_sigma, 1e-3)),
    )
    return OnboardPipeline(LandmarkPerception(profile, board), estimator)


def build_controller(config: VisionScenario, profile: CameraProfile) -> VisionController:
    """The Chapter 6 controllers, (6.14), (6.21), (6.27), (6.31), with the scenario's gains."""
    c, k = config, config.control
    return VisionController(
        profile.K, c.vehicle.mass, c.vehicle.gravity,
        VerticalGains(k.k1, k.k2, c.hover.height),
        NestedSaturationGains(k.lambda1, k.lambda2, k.K1, k.K2), k.K_P, k.K_D, k.k_c,
    )


def warm_up(config: VisionScenario, profile: CameraProfile, board: LandmarkBoard) -> list[FrameOutput]:
    """Load the pipeline's compiled kernels (numba: compiled on the first call after installing,
    seconds; loaded from the on-disk cache in about 0.2 s after that) by running a throwaway
    pipeline over synthetic frames of the board seen from above, so that no timed figure (an
    episode's per-frame perception time and real-time factor, a replay's wall time) counts
    compilation; the controller is run once on the result (it has compiled kernels too).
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
    attitude = pipeline.on_gyro(GyroSample(0.03, np.zeros(3)), EncoderSample(0.03, 0.0, 0.0))
    height_estimate = pipeline.on_altimeter(AltimeterSample(0.03, height))
    build_controller(config, profile).update(attitude, pipeline.estimator.image, height_estimate, (0.0, 0.0))
    return outputs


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


def make_renderer(kind: str, client: int, profile: CameraProfile, board: LandmarkBoard) -> Any:
    """The image source of ``camera.renderer`` (anything with ``render(p_WC, R_WC, R_BC) -> image``)."""
    if kind == "opencv":
        return AnalyticRenderer(profile, board, vehicle=vehicle_shape())
    from vision_hover.world.renderer import PyBulletCamera, load_egl  # PyBullet only where it renders
    from vision_hover.world.roi_render import RoiCamera

    if kind == "roi":
        return RoiCamera(client, profile, board)
    if kind == "egl":
        load_egl(client)
    return PyBulletCamera(client, profile, kind)


class _System:
    """Everything one episode wires together."""

    def __init__(self, config: VisionScenario) -> None:
        c = config
        self.config = c
        self.profile = load_profile(c.camera.profile)
        self.board = landmark_board(c)
        R0 = initial_attitude(c)
        p0 = np.asarray(c.initial.position, dtype=float)
        alpha0, beta0 = aim_gimbal(p0, R0) if c.initial.aim_camera else c.initial.gimbal
        params = RigidBodyParams(c.vehicle.mass, np.diag(c.vehicle.inertia), c.vehicle.gravity)
        initial = RigidBodyState(p0, np.asarray(c.initial.velocity, dtype=float), R0, np.zeros(3))
        self.plant = make_vision_plant(c.plant.engine, params, initial, c.physics_hz,
                                       GimbalSpec(c.gimbal.max_rate, alpha0, beta0))
        client = getattr(self.plant, "client", None)  # None: the numpy plant (no scene, no PyBullet)
        if client is not None:
            from vision_hover.world.scene import add_ground, add_landmarks

            add_ground(client)
            add_landmarks(client, self.board)
        seed = c.seed
        self.faults = build_loop_faults(c, self.profile, self.board)
        self.analytic_camera = None
        self.camera = None
        if c.camera.renderer == "analytic":
            self.analytic_camera = AnalyticCamera(
                self.profile, self.board, rng_for(seed, "camera"), noise_px=c.camera.analytic_noise_px,
                vehicle=vehicle_shape(),
            )
        else:
            n = c.camera.noise
            self.camera = CameraSensor(
                make_renderer(c.camera.renderer, client, self.profile, self.board),
                ImageNoise(n.read_sigma, n.shot_gain, n.blur_sigma, n.exposure),
                rng_for(seed, "camera"),
                self.faults.image,
            )
        g = c.sensors.gyro
        self.gyro = RateGyro(g.bias, g.noise_sigma, rng_for(seed, "gyro"))
        self.altimeter = Altimeter(c.sensors.altimeter.noise_sigma, rng_for(seed, "altimeter"))
        self.encoders = GimbalEncoders(c.gimbal.encoder_resolution)
        self.onboard = build_onboard_pipeline(c, self.profile, self.board, initial_observer_attitude(c))
        self.controller = build_controller(c, self.profile)
        self.camera_rate = c.camera.rate_hz or self.profile.rate_hz
        self._disk_samples = disk_samples_W(self.board)

    def true_landmark_pixels(self) -> Array:
        """Undistorted pixels of the true landmark centres (evaluation only)."""
        p_WC, R_WC = self.plant.camera_pose()
        r_C = (self.board.points_W - p_WC) @ R_WC
        return self.profile.project(r_C, distort=False)

    def hidden_by_vehicle(self, p_WC: Array, R_WC: Array, R_BC: Array) -> Array:
        """(4,) bool: the vehicle hides part of landmark i's disk in the image (evaluation only)."""
        return hidden_landmarks(self.profile, self._disk_samples, vehicle_shape(), R_WC, p_WC, R_BC)

    def capture(
        self, t: float, truth: RigidBodyState, alpha: float, beta: float, delay: float
    ) -> tuple[CapturedFrame, float]:
        """Expose a frame at t (an image, or the analytic camera's observation) with the encoder
        sample and the truth of that instant, due at t + delay; and the seconds spent rendering."""
        enc = self.encoders.sample(t, alpha, beta)
        p_WC, R_WC = self.plant.camera_pose()
        R_BC = truth.R_WB.T @ R_WC
        r0 = time.perf_counter()
        if self.analytic_camera is not None:
            payload = self.analytic_camera.observe(t, p_WC, R_WC, R_BC)
            if self.faults.image is not None:
                payload = self.faults.image.occlude(payload)
            render_s = 0.0
        else:
            payload = self.camera.capture(t, p_WC, R_WC, R_BC)
            render_s = time.perf_counter() - r0
        contact = None if self.faults.image is None else self.faults.image.last_blob_contact.copy()
        captured = CapturedFrame(t, t + delay, enc, payload, truth.R_WB, self.true_landmark_pixels(),
                                 self.analytic_camera.last_hidden if self.analytic_camera is not None
                                 else self.hidden_by_vehicle(p_WC, R_WC, R_BC), contact)
        return captured, render_s


class EpisodeSink(Protocol):
    """Receives every sensor event of an episode with what the onboard pipeline made of it
    (a dataset recorder, a video writer). Methods are optional; missing ones are skipped."""

    def on_altimeter(self, sample: AltimeterSample, height: tuple[float, float]) -> None: ...
    def on_frame(self, frame: CameraFrame, encoders: EncoderSample, output: FrameOutput) -> None: ...
    def on_gyro(self, sample: GyroSample, encoders: EncoderSample, estimate: AttitudeEstimate) -> None: ...
    def on_truth(self, t: float, state: RigidBodyState, gimbal: tuple[float, float]) -> None: ...


def _notify(sinks: list[Any], method: str, *args: Any) -> None:
    for sink in sinks:
        handler = getattr(sink, method, None)
        if handler is not None:
            handler(*args)


def _record_frame(log: SignalLog, captured: CapturedFrame, out: FrameOutput) -> None:
    """Log one delivered frame under its exposure time: what it showed, the truth of that instant,
    and what the estimator made of it."""
    t, enc = captured.t, captured.encoders
    obs, result = out.observation, out.result
    log.record("truth.R_WB_frame", t, captured.R_WB.reshape(-1))
    log.record("truth.hidden_by_vehicle", t, captured.hidden_by_vehicle.astype(float))
    if captured.blob_contact is not None:
        log.record("fault.blob_on_landmark", t, captured.blob_contact.astype(float))
    log.record("meas.uv", t, obs.uv.reshape(-1))
    log.record("meas.valid", t, obs.valid.astype(float))
    log.record("meas.n_blobs", t, [obs.n_blobs, obs.n_rejected])
    log.record("truth.uv", t, captured.true_uv.reshape(-1))
    log.record("meas.encoders", t, [enc.alpha, enc.beta])
    if result.R_meas_WB is not None:
        log.record("meas.R_WB_image", t, result.R_meas_WB.reshape(-1))
    if result.image is not None:
        log.record("est.y_bar_px", t, result.image.y_bar_px)
        log.record("est.pos_over_height", t, result.image.pos_over_height)
        log.record("est.vel_over_height", t, result.image.vel_over_height)


def run_vision_episode(
    config: VisionScenario, progress: bool = True, sinks: list[Any] | None = None
) -> tuple[SignalLog, dict]:
    """Run the closed loop; returns the signal log and timing figures. ``sinks`` (optional,
    see :class:`EpisodeSink`) receive every sensor event (datasets, video)."""
    # compiled kernels loaded before anything is timed: compilation is never per-frame cost
    warm_up_s = warm_up_once(config, load_profile(config.camera.profile), landmark_board(config))
    sys_ = _System(config)
    sinks = sinks or []
    c, log, plant = config, SignalLog(VISION_CHANNELS), sys_.plant
    onboard = sys_.onboard
    dt = plant.dt
    n_steps = round(c.duration / dt)
    gyro_s = RateSchedule(c.sensors.gyro.rate_hz)
    alt_s = RateSchedule(c.sensors.altimeter.rate_hz)
    cam_s = RateSchedule(sys_.camera_rate)
    faults, link = sys_.faults, FrameLink()
    command = None
    height = None
    render_s = perception_s = 0.0
    n_frames = 0
    b_true = np.asarray(c.sensors.gyro.bias, dtype=float)
    bar = tqdm(total=round(c.duration, 2), unit="sim s", disable=not progress, desc="vision episode",
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    wall0 = time.perf_counter()
    try:
        for k in range(n_steps + 1):
            t = k * dt
            truth = plant.state()
            alpha, beta = plant.gimbal_angles()
            if alt_s.due(t):
                a = sys_.altimeter.sample(t, truth.p_W[2])
                # the first sample always arrives: the height law (6.21) needs a height to start from
                if faults.altimeter is not None and height is not None and faults.altimeter.dropped(t):
                    log.record("fault.altimeter_dropout", t, 1.0)
                else:
                    height = onboard.on_altimeter(a)
                    log.record("meas.altitude", t, a.altitude)
                    _notify(sinks, "on_altimeter", a, height)
            if cam_s.due(t):
                delay = 0.0 if faults.frames is None else faults.frames.draw(t)
                if delay is None:
                    log.record("fault.frame_dropped", t, 1.0)
                else:
                    captured, seconds = sys_.capture(t, truth, alpha, beta, delay)
                    link.push(captured)
                    render_s += seconds
            for captured in link.ready(t + 1e-9):
                tf, enc = captured.t, captured.encoders
                if sys_.analytic_camera is not None:
                    out = onboard.on_observation(captured.payload, enc)
                else:
                    out = onboard.on_frame(captured.payload, enc)
                    _notify(sinks, "on_frame", captured.payload, enc, out)
                perception_s += onboard.last_perception_s
                n_frames += 1
                _record_frame(log, captured, out)
                if faults.frames is not None:
                    log.record("fault.frame_latency_s", tf, t - tf)
            if gyro_s.due(t):
                g = sys_.gyro.sample(t, truth.omega_B)
                if faults.gyro is not None:
                    g, spiked = faults.gyro.apply(g)
                    if spiked:
                        log.record("fault.gyro_spike", t, 1.0)
                enc = sys_.encoders.sample(t, alpha, beta)
                att = onboard.on_gyro(g, enc)
                command = sys_.controller.update(att, onboard.estimator.image, height, (enc.alpha, enc.beta))
                plant.set_gimbal_rates(*command.gimbal_rates)
                _notify(sinks, "on_gyro", g, enc, att)
                _notify(sinks, "on_truth", t, truth, (alpha, beta))
                log.record("meas.gyro_B", t, g.omega_B)
                log.record("est.R_WB", t, att.R_WB.reshape(-1))
                log.record("est.bias_B", t, att.bias_B)
                log.record("est.corrected", t, float(att.corrected))
                log.record("est.height", t, list(height))
                log.record("truth.p_W", t, truth.p_W)
                log.record("truth.v_W", t, truth.v_W)
                log.record("truth.R_WB", t, truth.R_WB.reshape(-1))
                log.record("truth.omega_B", t, truth.omega_B)
                log.record("truth.gimbal", t, [alpha, beta])
                log.record("truth.bias_B", t, b_true)
                log.record("cmd.thrust", t, command.actuation.f_B[2])
                log.record("cmd.torque_B", t, command.actuation.n_B)
                log.record("cmd.gimbal_rates", t, list(command.gimbal_rates))
                log.record("cmd.q_star", t, command.q_star)
                log.record("est.zeta", t, np.concatenate([command.zeta1, command.zeta2]))
            if k == n_steps:
                break
            plant.step(command.actuation.f_B, command.actuation.n_B)
            if progress and k % round(0.1 / dt) == 0:
                bar.update(round(t, 2) - bar.n)  # tqdm throttles the redraws
    finally:
        bar.n = round(c.duration, 2)
        bar.close()
        plant.close()
    wall = time.perf_counter() - wall0
    timing = {
        "wall_s": wall,
        "real_time_factor": c.duration / wall,
        "render_ms_per_frame": 1e3 * render_s / max(n_frames, 1),
        "perception_ms_per_frame": 1e3 * perception_s / max(n_frames, 1),
        "render_share_of_wall": render_s / wall,
        "frames": n_frames,
        "warm_up_s": warm_up_s,
    }
    return log, timing


class VisionEpisode:
    """Episode kind ``vision``: :func:`run_vision_episode`, :func:`vision_metrics`, the plots."""

    Config = VisionScenario

    @staticmethod
    def simulate(config: VisionScenario, progress: bool = False, sinks: list[Any] | None = None) -> Simulation:
        """The closed loop (``sinks``: see :class:`EpisodeSink`)."""
        log, timing = run_vision_episode(config, progress, sinks)
        return Simulation(log, timing)

    @staticmethod
    def score(config: VisionScenario, simulation: Simulation) -> dict[str, Any]:
        """metrics.json (docs/outputs.md)."""
        from vision_hover.episode.vision_metrics import vision_metrics

        return vision_metrics(simulation.log, config, simulation.timing)

    @staticmethod
    def report(config: VisionScenario, simulation: Simulation, metrics: dict[str, Any],
               out_dir: Path | None) -> Report:
        """The figures of docs/outputs.md into ``out_dir`` (None: none) and the summary lines."""
        from vision_hover.episode.vision_metrics import summarize
        from vision_hover.episode.vision_plots import plot_vision_run

        figures = [] if out_dir is None else plot_vision_run(simulation.log, config, out_dir)
        return Report(summarize(metrics), figures)

    @staticmethod
    def run(config: VisionScenario, out_dir: Path, progress: bool = True, **options: Any) -> EpisodeResult:
        """The three stages; ``video=True`` also writes ``camera.mp4`` into ``out_dir``."""
        sinks = []
        if options.get("video"):
            if config.camera.renderer == "analytic":
                raise ScenarioError("--video needs images: camera.renderer = 'analytic' renders none")
            sinks.append(VideoSink(out_dir / "camera.mp4", load_profile(config.camera.profile)))
        try:
            return run_stages(VisionEpisode, config, out_dir, progress, sinks=sinks)
        finally:
            for sink in sinks:
                sink.close()
