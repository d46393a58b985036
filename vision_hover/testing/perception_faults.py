"""The robustness fault matrix (issue 3): faulted frame sequences with ground truth, and a
runner that scores perception on them (ids and positions against truth).

Each fault kind is a short sequence from a smooth camera path over the board, drawn with
:mod:`vision_hover.testing.synthetic`; perception tracks through it with a prediction
from the true inter-frame camera rotation perturbed like a gyro propagation would be. Per
frame the truth says which landmarks are *eligible* (disk whole in the image, not occluded,
not touching a spurious blob); a reported landmark is a **wrong id** when it lies farther
than max(2 px, half the disk's image radius) from its true centre.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from vision_hover.camera.profile import CameraProfile
from vision_hover.messages import CameraFrame, LandmarkBoard
from vision_hover.perception.pipeline import LandmarkPerception, PerceptionConfig
from vision_hover.testing import synthetic as syn

Array = np.ndarray

FAULT_KINDS = (
    "spurious",
    "specular",
    "occlusion",
    "leave_fov",
    "border_cut",
    "merge",
    "exposure",
    "dropped",
    "noise",
)
"""spurious: extra bright disks anywhere; specular: many tiny saturated spots; occlusion: a
dark object sweeping across one landmark; leave_fov: the view swings until landmarks leave
and return; border_cut: landmarks hover across the image edge; merge: a bright disk touching
or overlapping a landmark (blobs merging); exposure: random gain 0.3-2 and offset per frame;
dropped: bursts of 1-6 lost frames (prediction bridges the gap) with faster rotation;
noise: read + shot noise and blur."""


@dataclass(frozen=True)
class FaultFrame:
    """One frame of a fault sequence: the image (None: dropped), its time and index, the true
    camera pose (R_WC, p_WC), true undistorted centres (N, 2) [px], eligible landmarks (N,)
    each disk's image radius [px], and whether the fault is on in this frame."""

    t: float
    index: int
    image: Array | None
    R_WC: Array
    p_WC: Array
    truth_uv: Array
    eligible: Array
    radius_px: Array
    faulted: bool = True


def _path(kind: str, k: int, phase: float, height: float, ramp: float) -> tuple[Array, Array]:
    """Camera pose (R_WC, p_WC) at frame k (30 Hz) of a smooth path; ``ramp`` in [0, 1] scales
    the swing of the view-direction faults (0 outside the faulted part, so the path stays smooth)."""
    t = k / 30.0
    spin = 3.0 if kind == "dropped" else 1.0
    p = np.array([1.5 * np.sin(0.3 * t + phase), 1.5 * np.cos(0.4 * t + phase), height + 0.8 * np.sin(0.2 * t)])
    target = np.array([0.5 * np.sin(0.7 * t), 0.5 * np.cos(0.5 * t), 0.0])
    if kind == "leave_fov":
        target[0] += 9.0 * ramp * np.sign(np.sin(phase) + 1e-9)
    elif kind == "border_cut":
        target[0] += ramp * (5.5 + 1.0 * np.sin(0.6 * t + phase))
    return syn.look_at(p, target, roll=0.4 * np.sin(0.25 * spin * t + phase) * spin), p


def _disk_polys(profile: CameraProfile, board: LandmarkBoard, R: Array, p: Array) -> list[Array | None]:
    polys = []
    for x_W, radius in zip(np.asarray(board.points_W, dtype=float), board.radii, strict=True):
        r_C = syn.to_camera(syn.circle_points_W(x_W, radius, 64), R, p)
        polys.append(None if np.any(r_C[:, 2] <= 1e-3) else profile.project(r_C, distort=True))
    return polys


def fault_sequence(
    kind: str,
    profile: CameraProfile,
    board: LandmarkBoard,
    rng: np.random.Generator,
    n_frames: int,
    clean_before: int = 0,
    clean_after: int = 0,
) -> Iterator[FaultFrame]:
    """``clean_before`` clean frames (the first lock), ``n_frames`` faulted frames of ``kind``
    (one of :data:`FAULT_KINDS`), then ``clean_after`` clean frames (recovery), on one path."""
    if kind not in FAULT_KINDS:
        raise ValueError(f"fault kind '{kind}' unknown; allowed: {', '.join(FAULT_KINDS)}")
    phase = rng.uniform(0, 2 * np.pi)
    height = rng.uniform(5.0, 11.0)
    victim = int(rng.integers(len(board.radii)))
    drop_left = 0
    w, h = profile.width, profile.height
    for k in range(clean_before + n_frames + clean_after):
        on = clean_before <= k < clean_before + n_frames
        fault = kind if on else "clean"
        ramp = np.sin(np.pi * (k - clean_before + 0.5) / n_frames) ** 2 if on else 0.0
        R, p = _path(kind, k, phase, height, ramp)
        polys = _disk_polys(profile, board, R, p)
        truth = syn.true_centres_px(profile, board, R, p)
        centre_d = profile.project(syn.to_camera(board.points_W, R, p), distort=True)
        radius_px = np.array([np.inf if q is None else 0.5 * np.mean(np.ptp(q, axis=0)) for q in polys], dtype=float)
        eligible = np.array(
            [q is not None and q.min() >= 1.0 and q[:, 0].max() <= w - 2 and q[:, 1].max() <= h - 2 for q in polys]
        )
        extras: list[syn.ImageDisk] = []
        r_small = float(np.min(radius_px))
        if fault == "spurious":
            for _ in range(rng.integers(1, 5)):
                extras.append(
                    syn.ImageDisk(
                        rng.uniform(0, w), rng.uniform(0, h), r_small * rng.uniform(0.5, 2.0), rng.uniform(180, 255)
                    )
                )
        elif fault == "specular":
            for _ in range(rng.integers(2, 11)):
                extras.append(syn.ImageDisk(rng.uniform(0, w), rng.uniform(0, h), rng.uniform(0.6, 2.0), 255))
        elif fault == "occlusion":
            s = 2.0 * ((k - clean_before) / max(n_frames - 1, 1)) - 1.0  # sweeps across the victim disk
            r_v = radius_px[victim]
            ang = phase
            extras.append(
                syn.ImageDisk(
                    centre_d[victim, 0] + 2.2 * r_v * s * np.cos(ang),
                    centre_d[victim, 1] + 2.2 * r_v * s * np.sin(ang),
                    1.2 * r_v,
                    rng.uniform(10, 60),
                )
            )
        elif fault == "merge":
            r_v = radius_px[victim]
            r_s = r_v * rng.uniform(0.4, 1.0)
            ang = rng.uniform(0, 2 * np.pi)
            d = (r_v + r_s) * rng.uniform(0.7, 1.15)
            extras.append(
                syn.ImageDisk(centre_d[victim, 0] + d * np.cos(ang), centre_d[victim, 1] + d * np.sin(ang), r_s, 255)
            )
        for e in extras:  # a landmark touched by an extra disk is not eligible
            gap = np.hypot(centre_d[:, 0] - e.u, centre_d[:, 1] - e.v) - radius_px - e.radius
            eligible &= gap > 1.0
        image = syn.render_board(profile, board, R, p, supersample=2, extras=tuple(extras))
        if fault == "exposure":
            gain, offset = rng.uniform(0.3, 2.0), rng.uniform(-20, 20)
            image = np.clip(image.astype(np.float32) * gain + offset, 0, 255).astype(np.uint8)
        elif fault == "noise":
            image = noisy_image(image, rng, read=rng.uniform(1, 6), shot=0.5, blur=rng.uniform(0, 1.0))
        dropped = False
        if fault == "dropped":
            if drop_left == 0 and rng.random() < 0.25:
                drop_left = int(rng.integers(1, 7))
            if drop_left > 0:
                drop_left -= 1
                dropped = True
        yield FaultFrame(k / 30.0, k, None if dropped else image, R, p, truth, eligible, radius_px, on)


def noisy_image(image: Array, rng: np.random.Generator, read: float, shot: float, blur: float) -> Array:
    """The image blurred (Gaussian, sigma ``blur`` px), with read noise ``read`` and shot noise
    ``shot`` * sqrt(grey) [grey levels] drawn from ``rng``, rounded and clipped to 8 bits."""
    import cv2

    img: Array = image.astype(np.float32)
    if blur > 0.05:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    img = img + rng.standard_normal(img.shape, dtype=np.float32) * np.sqrt(read**2 + shot**2 * img)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


@dataclass
class FaultScore:
    """Per fault kind, over its faulted frames: frames processed (not dropped), eligible
    landmark-frames, detected eligible landmark-frames, reported landmarks that were not
    eligible (accepted despite a fault) and their largest error [px], largest error of an
    eligible detection [px], frames flagged (no full set); over every frame: wrong ids; and
    the most clean frames any sequence needed after the fault to report the full set again."""

    frames: int = 0
    eligible: int = 0
    detected: int = 0
    wrong_ids: int = 0
    accepted_faulted: int = 0
    accepted_faulted_max_err_px: float = 0.0
    max_err_eligible_px: float = 0.0
    flagged_frames: int = 0
    recovery_frames: int = 0

    @property
    def detection_rate(self) -> float:
        return self.detected / self.eligible if self.eligible else float("nan")

    def as_dict(self) -> dict:
        return {
            "faulted_frames": self.frames,
            "detection_rate": round(self.detection_rate, 4),
            "wrong_ids": self.wrong_ids,
            "flagged_frames": self.flagged_frames,
            "accepted_faulted": self.accepted_faulted,
            "accepted_faulted_max_err_px": round(self.accepted_faulted_max_err_px, 3),
            "max_err_eligible_px": round(self.max_err_eligible_px, 3),
            "recovery_frames": self.recovery_frames,
        }


def _gyro_error(rng: np.random.Generator, sigma_rad: float) -> Array:
    from vision_hover.geometry.rotations import Rx, Ry, Rz

    a = rng.normal(0.0, sigma_rad, 3)
    return Rx(a[0]) @ Ry(a[1]) @ Rz(a[2])


def score_sequence(
    frames: Iterator[FaultFrame],
    perception: LandmarkPerception,
    rng: np.random.Generator,
    gyro_sigma_rad: float = 0.002,
    score: FaultScore | None = None,
) -> FaultScore:
    """Run ``perception`` over a fault sequence, predicting each frame from the true rotation
    since the last processed frame times a small random error (gyro propagation), and score it."""
    s = score or FaultScore()
    R_last = None
    seen_fault, recovering, waited = False, False, 0
    for f in frames:
        if f.image is None:
            continue
        pred = None if R_last is None else perception.predict(_gyro_error(rng, gyro_sigma_rad) @ f.R_WC.T @ R_last)
        obs = perception.update(CameraFrame(f.t, f.index, f.image), pred)
        R_last = f.R_WC
        err = np.linalg.norm(obs.uv - f.truth_uv, axis=1)
        wrong = obs.valid & ~(err <= np.maximum(2.0, 0.5 * f.radius_px))
        s.wrong_ids += int(wrong.sum())
        if f.faulted:
            seen_fault = True
            s.frames += 1
            s.eligible += int(f.eligible.sum())
            s.detected += int((obs.valid & f.eligible).sum())
            good = obs.valid & f.eligible
            if good.any():
                s.max_err_eligible_px = max(s.max_err_eligible_px, float(err[good].max()))
            faulted_ok = obs.valid & ~f.eligible & ~wrong
            s.accepted_faulted += int(faulted_ok.sum())
            if faulted_ok.any():
                s.accepted_faulted_max_err_px = max(s.accepted_faulted_max_err_px, float(err[faulted_ok].max()))
            s.flagged_frames += int(not obs.full_set)
        elif seen_fault and f.eligible.all():
            recovering = recovering or not obs.full_set
            if recovering and not obs.full_set:
                waited += 1
            elif recovering:
                recovering = False
    if recovering:  # never recovered within the clean tail
        waited = 10**6
    s.recovery_frames = max(s.recovery_frames, waited)
    return s


def run_fault_matrix(
    profile: CameraProfile,
    board: LandmarkBoard,
    seed: int,
    sequences: int = 4,
    frames_per_sequence: int = 30,
    kinds: tuple[str, ...] = FAULT_KINDS,
    config: PerceptionConfig | None = None,
    clean_before: int = 3,
    clean_after: int = 5,
) -> dict[str, FaultScore]:
    """Score every fault kind over ``sequences`` sequences of ``frames_per_sequence`` faulted
    frames, each between clean frames (the first lock, then recovery); each sequence starts
    cold (fresh pipeline)."""
    rng = np.random.default_rng(seed)
    out = {}
    for kind in kinds:
        s = FaultScore()
        for _ in range(sequences):
            per = LandmarkPerception(profile, board, config)
            seq = fault_sequence(kind, profile, board, rng, frames_per_sequence, clean_before, clean_after)
            score_sequence(seq, per, rng, score=s)
        out[kind] = s
    return out
