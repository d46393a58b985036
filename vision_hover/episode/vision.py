"""The vision-in-the-loop hover episode (kind ``vision``), thesis Sections 6.1-6.5.

Data flow (docs/architecture.md, "One runner"): the plant (:func:`build_plant`) steps at
``physics_hz``; each sensor samples at its own rate (gyro, altimeter, encoders, camera), as
blocks on the one multi-rate runner (:mod:`vision_hover.systems.runner`); the onboard estimator
fuses them; the controller (an :class:`~vision_hover.control.contract.OnboardController`) runs
on each gyro sample and its command is held until the next, the plant advanced from event to
event. Ground truth goes to the log and to the evaluator only.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from vision_hover.camera.gimbal import CAMERA_OFFSET_B
from vision_hover.camera.profile import CameraProfile, load_profile
from vision_hover.control.vision_controller import VisionController
from vision_hover.episode.base import EpisodeResult, Report, Simulation, run_stages
from vision_hover.episode.video import VideoSink
from vision_hover.episode.vision_channels import VISION_CHANNELS
from vision_hover.episode.vision_faults import CapturedFrame, FrameLink, build_loop_faults
from vision_hover.errors import ScenarioError
from vision_hover.geometry.small_products import blas_rounding
from vision_hover.messages import (
    AltimeterSample,
    AttitudeEstimate,
    CameraFrame,
    EncoderSample,
    FrameOutput,
    GyroSample,
    LandmarkBoard,
    OnboardEstimates,
    RigidBodyState,
    VisionCommand,
)
from vision_hover.randomness import rng_for
from vision_hover.scenarios.vision import (
    VisionScenario,
    aim_gimbal,
    initial_attitude,
    initial_observer_attitude,
    landmark_board,
)
from vision_hover.scenarios.vision_assembly import build_controller, build_onboard_pipeline, warm_up_once
from vision_hover.signal_log import SignalLog
from vision_hover.systems.runner import Block, run_blocks
from vision_hover.systems.vision_rows import GYRO_COLUMNS, GYRO_OFFSETS, frame_row_into, gyro_event, gyro_row_into
from vision_hover.world.analytic_camera import AnalyticCamera, AnalyticRenderer, disk_samples_W, hidden_landmarks
from vision_hover.world.gimbal_servo import GimbalSpec
from vision_hover.world.sensors import Altimeter, CameraSensor, GimbalEncoders, ImageNoise, RateGyro
from vision_hover.world.vehicle import vehicle_shape
from vision_hover.world.vision_plant import NumpyVisionPlant, VisionPlant, make_vision_plant

Array = np.ndarray


def make_renderer(kind: str, client: int | None, profile: CameraProfile, board: LandmarkBoard) -> Any:
    """The image source of ``camera.renderer`` (anything with ``render(p_WC, R_WC, R_BC) -> image``);
    ``client``: the PyBullet plant's (None on the numpy plant, which only the opencv renderer draws for)."""
    if kind == "opencv":
        return AnalyticRenderer(profile, board, vehicle=vehicle_shape())
    if client is None:
        raise ScenarioError(f"camera.renderer '{kind}' needs plant.engine = 'pybullet' (a scene to render)")
    from vision_hover.world.renderer import PyBulletCamera, load_egl  # PyBullet only where it renders
    from vision_hover.world.roi_render import RoiCamera

    if kind == "roi":
        return RoiCamera(client, profile, board)
    if kind == "egl":
        load_egl(client)
    return PyBulletCamera(client, profile, kind)


def build_plant(
    config: VisionScenario, board: LandmarkBoard, initial: RigidBodyState, gimbal: tuple[float, float]
) -> VisionPlant:
    """The plant of a vision episode (``plant.engine``), starting at ``initial`` with the gimbal at
    (alpha, beta) [rad]: PyBullet with the ground and the landmarks in its scene (the renderers draw
    them), stepped from Python over a hold interval; or the numpy rigid body with its gimbal
    (:mod:`vision_hover.world.vision_plant`: no scene, no PyBullet), one compiled call per interval.
    The one place the vehicle, plant and wind sections are read: the wind's world force at every physics step of
    the run is drawn here (stream ``wind`` of the seed) and applied by the plant (``plant.world_force``)."""
    c = config
    dt = 1.0 / c.physics_hz
    wind = c.wind.forces(dt, round(c.duration / dt), rng_for(c.seed, "wind"))
    plant = make_vision_plant(c.plant.engine, c.vehicle.params(), initial, c.physics_hz,
                              GimbalSpec(c.gimbal.max_rate, *gimbal), wind)
    client = getattr(plant, "client", None)  # None: the numpy plant
    if client is not None:
        from vision_hover.world.scene import add_ground, add_landmarks

        add_ground(client)
        add_landmarks(client, board)
    return plant


class _System:
    """Everything one episode wires together."""

    def __init__(self, config: VisionScenario) -> None:
        c = config
        self.config = c
        self.profile = load_profile(c.camera.profile)
        self.board = landmark_board(c)
        R0 = initial_attitude(c)
        p0 = np.asarray(c.initial.p_W, dtype=float)
        alpha0, beta0 = aim_gimbal(p0, R0) if c.initial.aim_camera else c.initial.gimbal
        initial = RigidBodyState(p0, np.asarray(c.initial.v_W, dtype=float), R0,
                                 np.asarray(c.initial.omega_B, dtype=float))
        self.plant = build_plant(c, self.board, initial, (alpha0, beta0))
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
                make_renderer(c.camera.renderer, getattr(self.plant, "client", None), self.profile, self.board),
                ImageNoise(n.read_sigma, n.shot_gain, n.blur_sigma, n.exposure),
                rng_for(seed, "camera"),
                self.faults.image,
            )
        g = c.sensors.gyro
        # each sensor's own stream, its noise drawn a second ahead (the same numbers as one draw per sample)
        self.gyro = RateGyro(g.bias_B, g.noise_sigma_rad_s, rng_for(seed, "gyro"), draw_ahead=round(g.rate_hz))
        self.altimeter = Altimeter(c.sensors.altimeter.noise_sigma_m, rng_for(seed, "altimeter"),
                                   draw_ahead=round(c.sensors.altimeter.rate_hz))
        self.encoders = GimbalEncoders(c.gimbal.encoder_resolution, c.gimbal.encoder_offset_rad)
        mount = np.asarray(c.gimbal.camera_mount_error_rad, dtype=float)
        self.mount_error = None if not mount.any() else Rotation.from_rotvec(mount).as_matrix()
        self.onboard = build_onboard_pipeline(c, self.profile, self.board, initial_observer_attitude(c))
        self.controller = build_controller(c, self.profile)
        self.camera_rate = c.camera.rate_hz or self.profile.rate_hz
        self._disk_samples = disk_samples_W(self.board)
        # the analytic camera on the numpy plant: each frame one compiled call from the plant's packed state,
        # where numpy's products round in a way the kernel reproduces (small_products.blas_rounding)
        self._plant_frame: tuple[Array, Array, Array, bool] | None = None
        rounding = blas_rounding()
        if (self.analytic_camera is not None and isinstance(self.plant, NumpyVisionPlant)
                and self.mount_error is None and rounding >= 0):
            self._plant_frame = (*self.plant.packed, CAMERA_OFFSET_B, bool(rounding))

    def camera_pose(self) -> tuple[Array, Array]:
        """The true camera pose (p_WC, R_WC): the plant's, turned by the installation error
        ``gimbal.camera_mount_error_rad`` where there is one (the estimator does not know it)."""
        p_WC, R_WC = self.plant.camera_pose()
        return (p_WC, R_WC) if self.mount_error is None else (p_WC, R_WC @ self.mount_error)

    def true_landmark_pixels(self) -> Array:
        """Undistorted pixels of the true landmark centres (evaluation only)."""
        p_WC, R_WC = self.camera_pose()
        r_C = (self.board.points_W - p_WC) @ R_WC
        return self.profile.project(r_C, distort=False)

    def hidden_by_vehicle(self, p_WC: Array, R_WC: Array, R_BC: Array) -> Array:
        """(4,) bool: the vehicle hides part of landmark i's disk in the image (evaluation only)."""
        return hidden_landmarks(self.profile, self._disk_samples, vehicle_shape(), R_WC, p_WC, R_BC)

    def capture(self, t: float, R_WB: Array, alpha: float, beta: float, delay: float) -> tuple[CapturedFrame, float]:
        """Expose a frame at t (an image, or the analytic camera's observation) with the encoder
        sample and the truth of that instant (the attitude R_WB, the gimbal angles), due at t + delay; and
        the seconds spent rendering."""
        enc = self.encoders.sample(t, alpha, beta)
        cam = self.analytic_camera
        payload: Any  # the analytic camera's observation, or an image frame
        if self._plant_frame is not None and cam is not None:  # the numpy plant's pose, masks, true pixels in one call
            payload = cam.observe_plant(t, *self._plant_frame)
            if self.faults.image is not None:
                payload = self.faults.image.occlude(payload)
            contact = None if self.faults.image is None else self.faults.image.last_blob_contact.copy()
            assert cam.last_true_uv is not None and cam.last_hidden is not None  # set by each observation
            return CapturedFrame(t, t + delay, enc, payload, R_WB, cam.last_true_uv, cam.last_hidden, contact), 0.0
        p_WC, R_WC = self.camera_pose()
        R_BC = R_WB.T @ R_WC
        r0 = time.perf_counter()
        if cam is not None:
            payload = cam.observe(t, p_WC, R_WC, R_BC)
            true_uv, hidden = cam.last_true_uv, cam.last_hidden  # true_uv = true_landmark_pixels() at this pose
            assert true_uv is not None and hidden is not None  # set by each observation (with the vehicle and R_BC)
            if self.faults.image is not None:
                payload = self.faults.image.occlude(payload)
            render_s = 0.0
        else:
            assert self.camera is not None  # the image renderers' sensor
            payload = self.camera.capture(t, p_WC, R_WC, R_BC)
            render_s = time.perf_counter() - r0
            true_uv = self.true_landmark_pixels()
            hidden = self.hidden_by_vehicle(p_WC, R_WC, R_BC)
        contact = None if self.faults.image is None else self.faults.image.last_blob_contact.copy()
        captured = CapturedFrame(t, t + delay, enc, payload, R_WB, true_uv, hidden, contact)
        return captured, render_s


class EpisodeSink(Protocol):
    """Receives every sensor event of an episode with what the onboard pipeline made of it
    (a dataset recorder, a video writer). Methods are optional; missing ones are skipped."""

    def on_altimeter(self, sample: AltimeterSample, height: tuple[float, float]) -> None: ...
    def on_frame(self, frame: CameraFrame, encoders: EncoderSample, output: FrameOutput) -> None: ...
    def on_gyro(self, sample: GyroSample, encoders: EncoderSample, estimate: AttitudeEstimate) -> None: ...
    def on_command(self, t: float, thrust_N: float) -> None: ...
    def on_truth(self, t: float, state: RigidBodyState, gimbal: tuple[float, float]) -> None: ...


def _notify(sinks: list[Any], method: str, *args: Any) -> None:
    for sink in sinks:
        handler = getattr(sink, method, None)
        if handler is not None:
            handler(*args)


_FRAME_COLUMNS = ("truth.R_WB_frame", "truth.hidden_by_vehicle", "meas.uv", "meas.valid", "meas.n_blobs",
                  "truth.uv", "meas.encoders")
"""The channels logged at every delivered frame (:class:`_FrameLog`)."""
_IMAGE_COLUMNS = ("est.y_bar_px", "est.pos_over_height", "est.vel_over_height")


class _FrameLog:
    """Logs one delivered frame under its exposure time: what it showed, the truth of that instant,
    and what the estimator made of it, into preallocated tables (:meth:`SignalLog.table`)."""

    def __init__(self, log: SignalLog, n_landmarks: int, capacity: int) -> None:
        n = n_landmarks
        self.log = log
        self.frames = log.table(_FRAME_COLUMNS, capacity, {
            "truth.hidden_by_vehicle": (n,), "meas.uv": (2 * n,), "meas.valid": (n,), "truth.uv": (2 * n,)})
        self.attitude = log.table(("meas.R_WB_image",), capacity)
        self.image = log.table(_IMAGE_COLUMNS, capacity)
        col = self.frames.columns
        self.offsets = np.array([col[name].start for name in _FRAME_COLUMNS])  # systems.vision_rows.frame_row_into
        assert self.offsets[-1] + 2 == self.frames.width and len(self.offsets) == 7
        self.ci = [self.image.columns[name] for name in _IMAGE_COLUMNS]

    def record(self, captured: CapturedFrame, out: FrameOutput) -> None:
        t, enc = captured.t, captured.encoders
        obs, result = out.observation, out.result
        contiguous = np.ascontiguousarray
        frame_row_into(self.frames.append(t), self.offsets, contiguous(captured.R_WB, dtype=float),
                       contiguous(captured.hidden_by_vehicle, dtype=np.bool_), contiguous(obs.uv, dtype=float),
                       contiguous(obs.valid, dtype=np.bool_), float(obs.n_blobs), float(obs.n_rejected),
                       contiguous(captured.true_uv, dtype=float), float(enc.alpha), float(enc.beta))
        if captured.blob_contact is not None:
            self.log.record("fault.blob_on_landmark", t, captured.blob_contact.astype(float))
        if result.R_meas_WB is not None:
            self.attitude.append(t)[:] = result.R_meas_WB.reshape(-1)
        if result.image is not None:
            row, ci = self.image.append(t), self.ci
            row[ci[0]] = result.image.y_bar_px
            row[ci[1]] = result.image.pos_over_height
            row[ci[2]] = result.image.vel_over_height


def run_vision_episode(
    config: VisionScenario, progress: bool = True, sinks: list[Any] | None = None
) -> tuple[SignalLog, dict]:
    """Run the closed loop; returns the signal log and timing figures. ``sinks`` (optional,
    see :class:`EpisodeSink`) receive every sensor event (datasets, video).

    The loop is four blocks on the runner (:func:`vision_hover.systems.runner.run_blocks`), fired
    in this order at a step where they are due: altimeter, camera capture, frame delivery, gyro
    (observer and controller, then the gimbal rates); the plant then advances to the next event
    step with the command held. Frame delivery runs with the camera, or at every step when frame
    faults give frames random latencies."""
    # compiled kernels loaded before anything is timed: compilation is never per-frame cost
    warm_up_s = warm_up_once(config, load_profile(config.camera.profile), landmark_board(config))
    sys_ = _System(config)
    sinks = sinks or []
    c, log, plant = config, SignalLog(VISION_CHANNELS), sys_.plant
    onboard = sys_.onboard
    dt = plant.dt
    n_steps = round(c.duration / dt)
    faults, link = sys_.faults, FrameLink()
    b_true = np.asarray(c.sensors.gyro.bias_B, dtype=float)
    loop = _LoopState()
    frame_log = _FrameLog(log, len(sys_.board.points_W), int(c.duration * sys_.camera_rate) + 4)
    altitude = log.table(("meas.altitude",), int(c.duration * c.sensors.altimeter.rate_hz) + 4)

    def read(k: int) -> tuple[RigidBodyState, float, float]:
        """The truth and gimbal angles at the start of step k (read once per step)."""
        if loop.k != k:
            loop.k, loop.truth = k, plant.state()
            loop.alpha, loop.beta = plant.gimbal_angles()
        assert loop.truth is not None
        return loop.truth, loop.alpha, loop.beta

    # the numpy plant: the blocks read its packed state in place (no copy of the truth per step), the gyro
    # event sets its gimbal rates itself
    np_plant = plant if isinstance(plant, NumpyVisionPlant) else None
    numpy_plant = np_plant is not None
    plant_x, plant_angles = np_plant.packed if np_plant is not None else (np.empty(0), np.empty(0))  # numpy's only

    def altimeter(k: int) -> None:
        t = k * dt
        a = sys_.altimeter.sample(t, plant_x[2] if numpy_plant else read(k)[0].p_W[2])
        # the first sample always arrives: the height law (6.21) needs a height to start from
        if faults.altimeter is not None and loop.height is not None and faults.altimeter.dropped(t):
            log.record("fault.altimeter_dropout", t, 1.0)
        else:
            loop.height = onboard.on_altimeter(a)
            altitude.append(t)[0] = a.altitude
            if sinks:
                _notify(sinks, "on_altimeter", a, loop.height)

    def camera(k: int) -> None:
        t = k * dt
        if numpy_plant:
            R_WB, alpha, beta = plant_x[6:15].reshape(3, 3).copy(), float(plant_angles[0]), float(plant_angles[1])
        else:
            truth, alpha, beta = read(k)
            R_WB = truth.R_WB
        delay = 0.0 if faults.frames is None else faults.frames.draw(t)
        if delay is None:
            log.record("fault.frame_dropped", t, 1.0)
        else:
            captured, seconds = sys_.capture(t, R_WB, alpha, beta, delay)
            link.push(captured)
            loop.render_s += seconds

    def deliver(k: int) -> None:
        t = k * dt
        for captured in link.ready(t + 1e-9):
            tf, enc = captured.t, captured.encoders
            if sys_.analytic_camera is not None:
                out = onboard.on_observation(captured.payload, enc)
            else:
                out = onboard.on_frame(captured.payload, enc)
                _notify(sinks, "on_frame", captured.payload, enc, out)
            loop.perception_s += onboard.last_perception_s
            loop.n_frames += 1
            frame_log.record(captured, out)
            if faults.frames is not None:
                log.record("fault.frame_latency_s", tf, t - tf)

    # the gyro-rate channels: one preallocated row per gyro update (SignalLog.table), the controller
    # kernel writing its outputs straight into its columns (vision_kernel.OUT order)
    table = log.table(GYRO_COLUMNS, capacity=int(c.duration * sys_.controller.rate_hz) + 4)
    col = table.columns
    c_cmd = slice(col["cmd.thrust"].start, col["est.zeta"].stop)
    assert [col[name].start for name in GYRO_COLUMNS[5:]] + [table.width] == list(GYRO_OFFSETS)
    controller = sys_.controller
    update_flat = getattr(controller, "update_flat", None)
    f_B, n_B = np.zeros(3), np.zeros(3)
    autopilot = _autopilot(c)

    # the gyro event in one compiled call (systems.vision_rows.gyro_event) where nothing needs its messages: no
    # sink, no gyro fault, the Chapter 6 controller; else step by step through the messages
    fused = isinstance(controller, VisionController) and faults.gyro is None and not sinks
    assert (c_cmd.start, c_cmd.stop) == (0, 13)  # gyro_event writes the controller's outputs into row[:13]
    observer_state, observer_schedule = onboard.estimator.observer.packed

    plant_rates = np_plant.rates if np_plant is not None else np.zeros(2)
    applies = autopilot is None and numpy_plant  # the kernel's command is the plant's (no attitude loop on top)
    max_rate = float(c.gimbal.max_rate)
    gyro_B = np.empty(3)
    # what the fused gyro event calls, looked up once (the controller's kernel inputs: the Chapter 6 controller's)
    sample_encoders, append_row, estimator = sys_.encoders.sample, table.append, onboard.estimator
    gyro_bias, gyro_noise, on_gyro_stepped = sys_.gyro.bias_B, sys_.gyro.noise, onboard.on_gyro_stepped
    # the position-aware measurement's filter is told each gyro sample and the thrust then commanded (cmd.thrust)
    # (OnboardPipeline.on_command; the fused event calls the measurement itself: no message built per sample)
    position, mass = estimator.position_measurement, float(c.vehicle.mass_kg)
    kernel_inputs = ((controller.image_terms, controller.params)
                     if fused and isinstance(controller, VisionController) else None)

    def gyro(k: int) -> None:
        t = k * dt
        height = loop.height
        assert height is not None  # the altimeter fires first at step 0
        if kernel_inputs is not None:  # fused
            image_terms, params = kernel_inputs
            if numpy_plant:
                x, alpha, beta = plant_x, float(plant_angles[0]), float(plant_angles[1])
            else:
                truth, alpha, beta = read(k)
                x = truth.vector()
            enc = sample_encoders(t, alpha, beta)
            row = append_row(t)
            image = estimator.image
            R_hat, b_hat, w = np.empty((3, 3)), np.empty(3), np.empty(3)
            status, corrected = gyro_event(
                t, x, gyro_bias, gyro_noise(), b_true, observer_state, observer_schedule, image is not None,
                image_terms(image), height[0], height[1], enc.alpha, enc.beta, alpha, beta, params, max_rate, applies,
                R_hat, b_hat, w, gyro_B, row, f_B, n_B, plant_rates)
            att = AttitudeEstimate(t, R_hat, b_hat, w, bool(corrected))
            on_gyro_stepped(att, enc)
            flat = controller.accept(status, height[0])
            if flat and applies:  # the kernel has set the command: thrust, torque, gimbal rates
                if position is not None:
                    position.on_gyro(t, gyro_B, float(row[0]) / mass)
                loop.commanded = True
                return
            out = row[c_cmd]
            truth = read(k)[0]
        else:
            truth, alpha, beta = read(k)
            g = sys_.gyro.sample(t, truth.omega_B)
            if faults.gyro is not None:
                g, spiked = faults.gyro.apply(g)
                if spiked:
                    log.record("fault.gyro_spike", t, 1.0)
            enc = sys_.encoders.sample(t, alpha, beta)
            row = table.append(t)
            out = row[c_cmd]
            att = onboard.on_gyro(g, enc)
            image = onboard.estimator.image
            flat = update_flat is not None and update_flat(att.R_WB, att.omega_B, image, height,
                                                           (enc.alpha, enc.beta), out)
        if not flat:
            estimates = OnboardEstimates(att, image, height, (enc.alpha, enc.beta))
            command = (controller.update if update_flat is None else controller.update_reference)(estimates)
            _command_into(command, out)
            f_B[:] = command.actuation.f_B  # a controller of the contract may command any body force
        else:
            f_B[2] = out[0]
        if autopilot is not None:  # the onboard attitude loop tracks q* (out[6:9]) instead of (6.27)
            out[1:4] = autopilot(truth, out[6:9])
        n_B[:] = out[1:4]
        plant.set_gimbal_rates(out[4], out[5])
        if sinks:
            _notify(sinks, "on_gyro", g, enc, att)
            _notify(sinks, "on_command", t, float(out[0]))
            _notify(sinks, "on_truth", t, truth, (alpha, beta))
        if not fused:
            gyro_row_into(row, truth.p_W, truth.v_W, truth.R_WB, truth.omega_B, g.omega_B, att.R_WB, att.bias_B,
                          float(att.corrected), height[0], height[1], alpha, beta, b_true)
        if position is not None:
            if fused:
                position.on_gyro(t, gyro_B, float(out[0]) / mass)
            else:
                onboard.on_command(g, float(out[0]), mass)
        loop.commanded = True

    def advance(i: int, j: int) -> None:
        assert loop.commanded  # the gyro fires at step 0
        plant.advance(i, j, f_B, n_B)

    blocks = [
        Block("altimeter", c.sensors.altimeter.rate_hz, altimeter),
        Block("camera", sys_.camera_rate, camera),
        Block("frames", None if faults.frames is not None else sys_.camera_rate, deliver),
        Block("gyro", sys_.controller.rate_hz, gyro),
    ]
    bar = tqdm(total=round(c.duration, 2), unit="sim s", disable=not progress, desc="vision episode",
               bar_format="{l_bar}{bar}| {n:.1f}/{total:.1f} sim s [{elapsed}<{remaining}]")
    wall0 = time.perf_counter()
    try:
        run_blocks(blocks, n_steps, dt, advance, final_events=True,
                   on_advanced=(lambda j: bar.update(round(j * dt, 2) - bar.n)) if progress else None)
    finally:
        bar.n = round(c.duration, 2)
        bar.close()
        plant.close()
    wall = time.perf_counter() - wall0
    if plant.world_force is not None:  # the wind, at the physics steps it acted over
        log.extend("truth.f_W_ext", np.arange(len(plant.world_force)) * dt, plant.world_force)
    n_frames = loop.n_frames
    timing = {
        "wall_s": wall,
        "real_time_factor": c.duration / wall,
        "render_ms_per_frame": 1e3 * loop.render_s / max(n_frames, 1),
        "perception_ms_per_frame": 1e3 * loop.perception_s / max(n_frames, 1),
        "render_share_of_wall": loop.render_s / wall,
        "frames": n_frames,
        "warm_up_s": warm_up_s,
    }
    return log, timing


def _autopilot(config: VisionScenario) -> Any:
    """None for ``control.attitude_loop = pd`` ((6.27) flies); else the onboard attitude loop of the experiment
    (Sec. 6.6, :mod:`vision_hover.control.autopilot`): (truth, q*) -> the body torque in simulator frames, from
    the vehicle's true attitude and rates."""
    if config.control.attitude_loop == "pd":
        return None
    from vision_hover.control.autopilot import autopilot_gains, autopilot_torque
    from vision_hover.geometry.frames import world_to_thesis_rotation, world_to_thesis_vector
    from vision_hover.geometry.rotations import quat_from_rotation

    a = config.control.autopilot
    K_P, K_D = autopilot_gains(np.asarray(config.vehicle.inertia_diag_kg_m2, dtype=float), a.bandwidth_rad_s,
                               a.damping)

    def torque(truth: RigidBodyState, q_star: Array) -> Array:
        q = quat_from_rotation(world_to_thesis_rotation(truth.R_WB))[1:]
        n_T = autopilot_torque(q_star, q, world_to_thesis_vector(truth.omega_B), K_P, K_D)
        return world_to_thesis_vector(n_T)

    return torque


def _command_into(command: VisionCommand, out: Array) -> None:
    """A controller's command in the kernel's output layout (13,)."""
    out[0] = command.actuation.f_B[2]
    out[1:4] = command.actuation.n_B
    out[4:6] = command.gimbal_rates
    out[6:9] = command.q_star
    out[9:11] = command.zeta1
    out[11:13] = command.zeta2


@dataclass
class _LoopState:
    """What the vision loop's blocks share between events: the step whose truth was read last,
    that truth, the latest height estimate and command, and the timing sums."""

    k: int = -1
    truth: RigidBodyState | None = None
    alpha: float = 0.0
    beta: float = 0.0
    height: tuple[float, float] | None = None
    commanded: bool = False
    render_s: float = 0.0
    perception_s: float = 0.0
    n_frames: int = 0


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
        """The three stages; ``video=True`` also writes ``camera.mp4`` into ``out_dir``; ``sinks``:
        more :class:`EpisodeSink` (the runner's exports)."""
        sinks = list(options.get("sinks") or [])
        if options.get("video"):
            if config.camera.renderer == "analytic":
                raise ScenarioError("--video needs images: camera.renderer = 'analytic' renders none")
            sinks.append(VideoSink(out_dir / "camera.mp4", load_profile(config.camera.profile)))
        try:
            return run_stages(VisionEpisode, config, out_dir, progress, sinks=sinks)
        finally:
            for sink in sinks:
                if hasattr(sink, "close"):
                    sink.close()
