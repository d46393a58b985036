"""The scenario schema of the vision-in-the-loop hover (kind ``vision``), Chapter 6.

Every key is validated; an unknown key or a bad value is refused with one line.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator
from scipy.spatial.transform import Rotation

from vision_hover.config import ConfigModel
from vision_hover.errors import ScenarioError
from vision_hover.messages import LandmarkBoard
from vision_hover.scenarios.base import ScenarioBase
from vision_hover.scenarios.sections import GyroNoiseConfig, InitialStateConfig, VehicleConfig, WindConfig

if TYPE_CHECKING:
    from vision_hover.estimation.attitude_observer import GainSchedule
    from vision_hover.estimation.position_measurement import PositionFilterSettings

Array = np.ndarray

Vec3 = tuple[float, float, float]


class VisionVehicleConfig(VehicleConfig):
    """The vehicle of the vision scenarios (section ``vehicle``, :class:`VehicleConfig` with defaults)."""

    mass_kg: float = Field(1.0, gt=0, description="vehicle mass, kg")
    inertia_diag_kg_m2: Vec3 = Field((0.5, 0.5, 0.5), description="principal moments of inertia diag(J) in B, kg m^2")
    gravity_m_s2: float = Field(9.81, gt=0, description="gravitational acceleration along -z of W, m/s^2")


class InitialConfig(InitialStateConfig):
    """The state at t = 0 (section ``initial``, :class:`InitialStateConfig`), and where the camera
    and the observer start."""

    p_W: Vec3 = Field((8.0, 6.0, 8.0), description="position in W at t = 0, m (world z up)")
    aim_camera: bool = Field(True, description="point the camera at the landmarks' centroid at t = 0")
    gimbal: tuple[float, float] = Field((0.0, 0.0), description="(alpha, beta) rad, when aim_camera is false")
    observer_attitude_error_deg: Vec3 = Field((0.0, 0.0, 0.0), description="R_hat(0) = R(0) exp(this), rotvec deg")

    @model_validator(mode="after")
    def _above_the_landmark_plane(self) -> InitialConfig:
        """The vehicle (its collision box) and its camera start above the landmark plane z = 0."""
        from vision_hover.scenarios.vision_limits import lowest_point_of_vehicle

        what, z = lowest_point_of_vehicle(self.p_W, self.rpy_deg)
        if z <= 0.0:
            raise ScenarioError(
                f"scenario key 'initial.p_W' = {list(self.p_W)} is not allowed: it puts the vehicle's "
                f"{what} at z = {z:.3f} m; the vehicle and its camera must start above the landmark plane z = 0 "
                "(the ground: the camera looks down at the landmarks and the height law (6.21) needs z > 0)"
            )
        return self


class HoverConfig(ConfigModel):
    height: float = Field(5.0, gt=0, description="z*, height of the hover point over the landmarks, m")


class WorldConfig(ConfigModel):
    landmarks: list[tuple[float, float]] = Field(
        [(2.0, 1.2), (-1.6, 1.6), (-2.0, -1.4), (1.6, -1.4)],
        description="landmark centres (x, y) in the z = 0 plane, m; centroid must be the origin",
    )
    landmark_radii: list[float] = Field(
        [0.70, 0.45, 0.45, 0.45], description="disk radius per landmark, m (0 is the anchor)"
    )

    @model_validator(mode="after")
    def _check_pattern(self) -> WorldConfig:
        import numpy as np

        X = np.asarray(self.landmarks, dtype=float)
        if X.shape != (4, 2):
            raise ValueError("world.landmarks must list exactly four (x, y) points (Assumption 23)")
        if len(self.landmark_radii) != 4 or min(self.landmark_radii) <= 0:
            raise ValueError("world.landmark_radii must be four positive radii")
        if np.linalg.norm(X.mean(axis=0)) > 1e-6:
            raise ValueError("world.landmarks must have their centroid at the origin (Section 6.1)")
        for i in range(4):
            for j in range(i + 1, 4):
                for k in range(j + 1, 4):
                    a, b = X[j] - X[i], X[k] - X[i]
                    if abs(a[0] * b[1] - a[1] * b[0]) < 1e-3 * (np.linalg.norm(a) * np.linalg.norm(b) + 1e-12):
                        raise ValueError("world.landmarks: no three landmarks may be collinear (Assumption 23)")
        return self


class ImageNoiseConfig(ConfigModel):
    read_sigma: float = Field(2.0, ge=0, description="Gaussian read noise, grey levels")
    shot_gain: float = Field(0.0, ge=0, description="shot noise, grey levels per sqrt(grey level)")
    blur_sigma: float = Field(0.0, ge=0, description="Gaussian blur, px")
    exposure: float = Field(1.0, gt=0, description="exposure gain")


class CameraConfig(ConfigModel):
    profile: str = Field("pelican", description="built-in profile name (camera/) or a profile YAML file")
    rate_hz: float | None = Field(None, gt=0, description="frame rate; default: the profile's")
    renderer: Literal["tiny", "egl", "roi", "opencv", "analytic"] = Field(
        "tiny",
        description="tiny: full-frame PyBullet TinyRenderer; egl: PyBullet EGL; roi: TinyRenderer windows around "
        "the landmarks only (same centroids, much faster); opencv: exact disk images drawn by OpenCV; analytic: "
        "no image, exact projections of the landmark centres plus analytic_noise_px",
    )
    analytic_noise_px: float = Field(0.1, ge=0, description="pixel noise of the analytic camera, px")
    noise: ImageNoiseConfig = ImageNoiseConfig()

    @field_validator("profile")
    @classmethod
    def _known_profile(cls, v: str) -> str:
        from pathlib import Path

        from vision_hover.camera.profile import builtin_profile_names

        if v not in builtin_profile_names() and not Path(v).is_file():
            raise ValueError(f"built-in profiles: {', '.join(builtin_profile_names())} (or a profile .yaml file)")
        return v


class GimbalConfig(ConfigModel):
    max_rate: float = Field(0.3, gt=0, description="servo rate limit, rad/s (thesis Section 6.6)")
    encoder_resolution: float = Field(0.0, ge=0, description="rad")
    encoder_offset_rad: tuple[float, float] = Field(
        (0.0, 0.0), description="constant error of the pan/tilt encoders (measured - true) (alpha, beta), rad "
        "(Sec. 6.6, Fig. 6.11: of the order of 0.05 rad)")
    camera_mount_error_rad: Vec3 = Field(
        (0.0, 0.0, 0.0), description="camera installation error, unknown to the estimator: the true camera is "
        "R_WC = R_WB R_BC(alpha, beta) exp(S(this)), a rotation vector in the camera frame, rad (Sec. 6.6)")


class GyroConfig(GyroNoiseConfig):
    """The onboard rate gyros (:class:`GyroNoiseConfig` at their own rate)."""

    rate_hz: float = Field(100.0, gt=0)
    bias_B: Vec3 = Field((0.02, -0.015, 0.01), description="constant unknown bias b in B, rad/s")
    noise_sigma_rad_s: float = Field(0.002, ge=0, description="white noise per axis and sample (std), rad/s")


class AltimeterConfig(ConfigModel):
    rate_hz: float = Field(50.0, gt=0)
    noise_sigma_m: float = Field(0.02, ge=0, description="white-noise standard deviation per sample, m")


class SensorsConfig(ConfigModel):
    gyro: GyroConfig = GyroConfig()
    altimeter: AltimeterConfig = AltimeterConfig()


POSITION_AWARE_PROFILES = ("ci",)
"""The built-in camera profiles whose observer reads the position-aware measurement under ``observer.measurement =
auto`` (except with the ``opencv`` renderer): where the estimators study found R_m's tilt-translation ambiguity to be
the floor. At pelican the floor is the renderer's aliasing and R_m is the better measurement; with the anti-aliased
``opencv`` disks at ci, R_m's error (about 0.045 deg per frame) is below the filter's own floor and R_m is better too
(docs/estimators.md, "The position-aware measurement in the loop")."""


class PositionFilterConfig(ConfigModel):
    """The position filter behind ``observer.measurement = position_aware``
    (:class:`~vision_hover.estimation.position_measurement.PositionFilterSettings`: noise densities, fading, the check
    against R_m, restart gate)."""

    pixel_sigma: float = Field(0.3, gt=0, description="pixel noise per coordinate, px")
    gyro_noise: float = Field(2e-4, gt=0, description="gyro white noise, rad/s/sqrt(Hz)")
    bias_walk: float = Field(1e-5, gt=0, description="gyro bias random walk, rad/s/sqrt(s)")
    accel_noise: float = Field(0.01, gt=0, description="what the thrust model leaves out, m/s^2/sqrt(Hz)")
    disturbance_walk: float = Field(
        3e-4, ge=0, description="random walk of the external acceleration d (the b of (3.5)), m/s^2/sqrt(s); 0: "
        "d held at 0 (an unmodelled constant force then tilts the estimate by |b|/g)")
    bias_prior: float = Field(0.5, gt=0, description="the gyro bias's prior standard deviation per axis when the "
                              "filter starts, rad/s")
    fading_gate: float = Field(3.0, gt=0, description="after an update whose pixel innovation (RMS) exceeds this "
                               "many pixel_sigma, the covariance is scaled by (innovation / pixel_sigma)^2")
    consistency_gate_deg: float = Field(
        0.5, gt=0, description="feed R_m instead while the measurement's time-averaged rotation from R_m exceeds this "
        "(an unmodelled force: the thrust model's tilt errs), deg")
    consistency_time_s: float = Field(0.5, gt=0, description="time constant of that average, s")
    disturbance_burst: float = Field(0.1, ge=0, description="the external acceleration's random walk while the "
                                     "gate is open, m/s^2/sqrt(s)")
    restart_px: float = Field(20.0, gt=0, description="restart the filter after restart_frames frames in a row "
                              "with a pixel innovation (RMS) above this, px")
    restart_frames: int = Field(3, ge=1)

    def settings(self) -> PositionFilterSettings:
        from vision_hover.estimation.position_measurement import PositionFilterSettings

        return PositionFilterSettings(**self.model_dump())


class ObserverConfig(ConfigModel):
    k_omega: float = Field(1.0, gt=0, description="(6.7); the thesis prints 0.01, see docs/deviations.md")
    k_b: float = Field(0.3, gt=0, description="(6.8); the thesis prints 0.001, see docs/deviations.md")
    max_measurement_age_s: float = Field(0.5, gt=0, description="coast on gyros beyond this image age")
    t_switch: float | None = Field(
        None, gt=0, allow_inf_nan=False,
        description="gain schedule: from this time [s] on the observer runs k_omega_after, k_b_after (None: "
        "constant gains); estimation/attitude_observer.py GainSchedule, docs/observer.md")
    k_omega_after: float = Field(0.3, gt=0, description="(6.7) after t_switch")
    k_b_after: float = Field(0.03, gt=0, description="(6.8) after t_switch")
    measurement: Literal["auto", "lemma24", "position_aware"] = Field(
        "auto", description="what the observer reads per full-set frame: lemma24: R_m of Sec. 6.2.1 (Lemma 24); "
        "position_aware: the bearings' attitude against a thrust-driven landmark filter's position "
        "(estimation/position_measurement.py, docs/estimators.md); auto: position_aware for the camera profiles in "
        "POSITION_AWARE_PROFILES (ci) unless camera.renderer is opencv, lemma24 otherwise")
    position_filter: PositionFilterConfig = PositionFilterConfig()

    def schedule(self) -> GainSchedule | None:
        """The :class:`~vision_hover.estimation.attitude_observer.GainSchedule` (None: constant gains)."""
        from vision_hover.estimation.attitude_observer import GainSchedule

        return None if self.t_switch is None else GainSchedule(self.t_switch, self.k_omega_after, self.k_b_after)


class RateFilterConfig(ConfigModel):
    image_accel_var: float = Field(0.05, gt=0, description="process noise of s_i rates, 1/s^4")
    image_meas_sigma: float = Field(0.002, gt=0, description="noise of s_i")
    altitude_accel_var: float = Field(1.0, gt=0, description="process noise of the height rate, m^2/s^4")


class AutopilotConfig(ConfigModel):
    """The low-level attitude loop of the Asctec autopilot (Sec. 6.6), ``control.attitude_loop = autopilot``:
    it tracks the attitude reference q* of (6.31) from the vehicle's own attitude and rates (modelled as exact)
    with a linearised second-order response of this natural frequency and damping (our choice: the thesis prints
    none), updated at the gyro rate (:mod:`vision_hover.control.autopilot`)."""

    bandwidth_rad_s: float = Field(5.0, gt=0, description="natural frequency of the attitude response, rad/s")
    damping: float = Field(1.0, gt=0, description="damping ratio of the attitude response")


class ControlConfig(ConfigModel):
    lambda1: float = Field(10.0, gt=0)
    lambda2: float = Field(0.3, gt=0, lt=1)
    K1: float = Field(0.3, gt=0)
    K2: float = Field(0.3, gt=0)
    K_P: float = Field(10.0, gt=0)
    K_D: float = Field(0.5, gt=0)
    k1: float = Field(0.1, gt=0)
    k2: float = Field(6.0, gt=0)
    k_c: float = Field(1.0, gt=0, description="pan-tilt gain of (6.14); the thesis gives none")
    attitude_loop: Literal["pd", "autopilot"] = Field(
        "pd", description="pd: the torque of (6.27) from the observer's estimates (Sec. 6.4); autopilot: an "
        "onboard attitude loop tracks q* of (6.31) instead, as in the experiment (Sec. 6.6; control.autopilot)")
    autopilot: AutopilotConfig = AutopilotConfig()


class VisionPlantConfig(ConfigModel):
    engine: Literal["pybullet", "numpy"] = Field(
        "pybullet",
        description="pybullet: the PyBullet multibody (any renderer); numpy: the compiled rigid body (3.1)-(3.4) "
        "with a massless gimbal, no PyBullet (camera.renderer analytic or opencv); vision_hover/world/vision_plant.py",
    )


NUMPY_PLANT_RENDERERS = ("analytic", "opencv")
"""The renderers that need no PyBullet client (plant.engine = numpy)."""


class MetricsConfig(ConfigModel):
    convergence_radius_m: float = Field(0.2, gt=0)


FaultFloat = Annotated[float, Field(allow_inf_nan=False)]
TimeWindow = tuple[FaultFloat, FaultFloat]
"""A fault window [start, end) on the simulation clock [s]."""


def _check_windows(windows: list[TimeWindow], what: str) -> list[TimeWindow]:
    for start, end in windows:
        if not 0.0 <= start < end:
            raise ValueError(f"{what}: each window is [start, end] s with 0 <= start < end, not [{start}, {end}]")
    return windows


class OcclusionConfig(ConfigModel):
    """Chosen landmarks hidden over time windows (a dark object over each disk in the image; the
    analytic camera drops them)."""

    landmarks: list[int] = Field(..., min_length=1, description="landmark ids 0-3 to hide")
    windows: list[TimeWindow] = Field(..., min_length=1, description="[[start, end], ...] s")
    level: FaultFloat = Field(20.0, ge=0, le=255, description="grey level of the occluder")

    @field_validator("landmarks")
    @classmethod
    def _ids(cls, v: list[int]) -> list[int]:
        if any(not 0 <= i <= 3 for i in v) or len(set(v)) != len(v):
            raise ValueError("landmark ids are distinct numbers among 0, 1, 2, 3")
        return v

    @field_validator("windows")
    @classmethod
    def _windows(cls, v: list[TimeWindow]) -> list[TimeWindow]:
        return _check_windows(v, "faults.occlusions windows")


class SpuriousBlobsConfig(ConfigModel):
    """Bright disks drawn into the image (reflections, other objects), moving in straight lines
    and bouncing off the image edges; positions, directions and radii drawn from the seed."""

    count: int = Field(0, ge=0, le=200, description="number of blobs")
    radius_px: tuple[FaultFloat, FaultFloat] = Field((2.0, 5.0), description="radius range [min, max], px")
    speed_px_s: FaultFloat = Field(0.0, ge=0, le=1e5, description="speed of each blob across the image, px/s")
    level: FaultFloat = Field(255.0, ge=0, le=255, description="grey level of the blobs")
    windows: list[TimeWindow] = Field([], description="[[start, end], ...] s when they are there; empty: always")

    @field_validator("radius_px")
    @classmethod
    def _radii(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not 0 < v[0] <= v[1] <= 1000:
            raise ValueError("radius_px is [min, max] with 0 < min <= max <= 1000")
        return v

    @field_validator("windows")
    @classmethod
    def _windows(cls, v: list[TimeWindow]) -> list[TimeWindow]:
        return _check_windows(v, "faults.spurious_blobs.windows")


class FrameFaultsConfig(ConfigModel):
    """Frames lost before perception, and frames delivered late (in order) to perception and the
    observer, which then fuse them under their exposure time stamps."""

    drop_probability: FaultFloat = Field(0.0, ge=0, lt=1, description="chance that a frame is lost")
    drop_windows: list[TimeWindow] = Field([], description="[[start, end], ...] s in which every frame is lost")
    latency_s: FaultFloat = Field(0.0, ge=0, le=10, description="delay of every frame from exposure to delivery, s")
    late_probability: FaultFloat = Field(0.0, ge=0, le=1, description="chance that a frame is delayed late_by_s more")
    late_by_s: FaultFloat = Field(0.0, ge=0, le=10, description="extra delay of a late frame, s")

    @field_validator("drop_windows")
    @classmethod
    def _windows(cls, v: list[TimeWindow]) -> list[TimeWindow]:
        return _check_windows(v, "faults.frames.drop_windows")


class GyroFaultsConfig(ConfigModel):
    """Spikes (one sample off by a fixed magnitude in a random direction) and saturation."""

    spike_rate_hz: FaultFloat = Field(0.0, ge=0, description="mean spikes per second (at most one per sample)")
    spike_magnitude_rad_s: FaultFloat = Field(1.0, gt=0, le=1e3, description="size of a spike, rad/s")
    saturation_rad_s: FaultFloat | None = Field(None, gt=0, description="each axis clipped to +-this, rad/s")


class AltimeterFaultsConfig(ConfigModel):
    """Altimeter samples that never arrive (the height estimate holds its last value)."""

    dropout_probability: FaultFloat = Field(0.0, ge=0, le=1, description="chance that a sample is lost")
    dropout_windows: list[TimeWindow] = Field([], description="[[start, end], ...] s in which every sample is lost")

    @field_validator("dropout_windows")
    @classmethod
    def _windows(cls, v: list[TimeWindow]) -> list[TimeWindow]:
        return _check_windows(v, "faults.altimeter.dropout_windows")


class FaultsConfig(ConfigModel):
    """Faults injected while flying (docs/faults.md); all off by default, every draw from the seed."""

    occlusions: list[OcclusionConfig] = Field([], description="[{landmarks: [ids], windows: [[t0, t1]]}, ...]")
    spurious_blobs: SpuriousBlobsConfig = SpuriousBlobsConfig()
    frames: FrameFaultsConfig = FrameFaultsConfig()
    gyro: GyroFaultsConfig = GyroFaultsConfig()
    altimeter: AltimeterFaultsConfig = AltimeterFaultsConfig()


def faults_help() -> str:
    """The ``faults`` keys, for ``vision-hover run --help``."""
    lines = ["fault injection while flying (vision scenarios; all off by default; docs/faults.md):"]
    for name, field in FaultsConfig.model_fields.items():
        sub = field.annotation
        if name == "occlusions":
            keys = ", ".join(OcclusionConfig.model_fields)
            lines.append(f"  faults.occlusions=[{{{keys}}}, ...]  e.g. --set "
                         "'faults.occlusions=[{landmarks: [2], windows: [[5, 6.5]]}]'")
        elif isinstance(sub, type) and issubclass(sub, ConfigModel):  # every other section is a model
            lines.append(f"  faults.{name}.{{{', '.join(sub.model_fields)}}}")
    return "\n".join(lines)


class VisionScenario(ScenarioBase):
    """Scenario of kind ``vision``: the Chapter 6 system, end to end."""

    def observer_measurement(self) -> Literal["lemma24", "position_aware"]:
        """What the observer reads: ``observer.measurement``, with ``auto`` resolved by the camera profile and
        renderer (:data:`POSITION_AWARE_PROFILES`)."""
        m = self.observer.measurement
        if m == "auto":
            aware = self.camera.profile in POSITION_AWARE_PROFILES and self.camera.renderer != "opencv"
            return "position_aware" if aware else "lemma24"
        return m

    def clock_rates(self) -> tuple[tuple[str, float], list[tuple[str, float]]]:
        """Physics rate; camera (default: the profile's), gyro and altimeter rates (event rates)."""
        from vision_hover.camera.profile import load_profile

        camera_hz = self.camera.rate_hz or load_profile(self.camera.profile).rate_hz
        return ("physics_hz", self.physics_hz), [
            ("camera.rate_hz", camera_hz), ("sensors.gyro.rate_hz", self.sensors.gyro.rate_hz),
            ("sensors.altimeter.rate_hz", self.sensors.altimeter.rate_hz)]

    kind: Literal["vision"]
    duration: float = Field(40.0, gt=0)
    physics_hz: float = Field(240.0, ge=240.0)
    plant: VisionPlantConfig = VisionPlantConfig()
    vehicle: VisionVehicleConfig = VisionVehicleConfig()
    initial: InitialConfig = InitialConfig()
    hover: HoverConfig = HoverConfig()
    world: WorldConfig = WorldConfig()
    camera: CameraConfig = CameraConfig()
    gimbal: GimbalConfig = GimbalConfig()
    sensors: SensorsConfig = SensorsConfig()
    observer: ObserverConfig = ObserverConfig()
    rate_filters: RateFilterConfig = RateFilterConfig()
    control: ControlConfig = ControlConfig()
    metrics: MetricsConfig = MetricsConfig()
    faults: FaultsConfig = FaultsConfig()
    wind: WindConfig = Field(WindConfig(), description="world force on the vehicle [N]: constant part and gust "
                             "(docs/rendering.md, \"Wind\"); none by default")

    @model_validator(mode="after")
    def _faults_need_images(self) -> VisionScenario:
        if self.camera.renderer == "analytic" and self.faults.spurious_blobs.count > 0:
            from vision_hover.errors import ScenarioError

            raise ScenarioError("scenario key 'faults.spurious_blobs.count' is not allowed with camera.renderer = "
                                "'analytic': it draws blobs into images and the analytic camera renders none "
                                "(use tiny, egl, roi or opencv)")
        return self

    @model_validator(mode="after")
    def _numpy_plant_renders_without_pybullet(self) -> VisionScenario:
        if self.plant.engine == "numpy" and self.camera.renderer not in NUMPY_PLANT_RENDERERS:
            raise ScenarioError(f"scenario key 'camera.renderer' = '{self.camera.renderer}' is not allowed with "
                                f"plant.engine = 'numpy' (no PyBullet scene to render): use "
                                f"{' or '.join(NUMPY_PLANT_RENDERERS)}")
        return self


def landmark_board(config: VisionScenario) -> LandmarkBoard:
    """The scenario's landmarks in W (z = 0) and radii."""
    X = np.column_stack([np.asarray(config.world.landmarks, dtype=float), np.zeros(4)])
    return LandmarkBoard(X, tuple(config.world.landmark_radii))


def initial_attitude(config: VisionScenario) -> Array:
    """R(0) of the vehicle, from ``initial.rpy_deg`` (:func:`rotation_from_rpy_deg`)."""
    return config.initial.R_WB()


def initial_observer_attitude(config: VisionScenario) -> Array:
    """R_hat(0) of the observer: R(0) exp(S(initial.observer_attitude_error_deg))."""
    error = Rotation.from_rotvec(np.deg2rad(config.initial.observer_attitude_error_deg)).as_matrix()
    return initial_attitude(config) @ error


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
