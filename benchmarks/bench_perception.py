"""Perception benchmark (issue 3): speed and error beside OpenCV baselines, accuracy over
random views, error against sensor noise, and the fault matrix.

Run: ``.venv/bin/python benchmarks/bench_perception.py [--quick] [--sections speed,hard_images]
[--out runs/bench_perception.json]``

Sections (per profile, `ci` and `pelican`):
- speed: per frame, image in memory, on tracked sequences (each frame predicted from the
  last by the true rotation) and from cold starts, on clean frames and (hard images, issue 12)
  with 20 lookalike spurious blobs or heavy noise (read sigma 25, shot gain 2): this pipeline (extraction + undistortion
  + identification + bias correction) beside threshold + findContours + moments,
  threshold + connectedComponentsWithStats and cv2.SimpleBlobDetector (bright blobs, one
  threshold), all single-threaded. The baselines give raw blob centres only (no ids, no bias correction): their
  error is taken after undistortion against the nearest true centre. Times are CPU time
  (process_time), the median over frames of the best of 5 repeats; compare ratios within
  one run (2 shared cores).
- accuracy: RMS error over random views (range 4-13 m, up to 55 deg off the normal) of
  synthetic aliased / anti-aliased frames and of PyBullet TinyRenderer frames.
- noise: RMS error against read noise (grey levels), with shot noise and blur.
- faults: detection rate, wrong ids, flagged frames per fault kind.
- render modes: render ms/frame and perception ms/frame for full-frame TinyRenderer, ROI
  rendering, the OpenCV analytic renderer and the image-free analytic camera.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from vision_hover.camera.profile import load_profile
from vision_hover.messages import CameraFrame
from vision_hover.perception.pipeline import LandmarkPerception
from vision_hover.testing import synthetic as syn
from vision_hover.testing.perception_faults import noisy_image, run_fault_matrix

BOARD = syn.example_board()


def _best_time(fn, repeats: int = 5) -> float:
    """Best CPU time [s] of ``fn`` over ``repeats`` runs (process time: less sensitive to other
    jobs on a shared machine than wall time)."""
    best = np.inf
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def _baselines(profile):
    thr = 38 + 0.25 * (255 - 38)
    params = cv2.SimpleBlobDetector.Params()
    params.blobColor = 255
    params.minThreshold, params.maxThreshold, params.thresholdStep = thr, thr + 1, 10
    params.minRepeatability = 1
    params.filterByArea, params.minArea, params.maxArea = True, 2, 0.05 * profile.width * profile.height
    params.filterByCircularity = params.filterByConvexity = params.filterByInertia = False
    detector = cv2.SimpleBlobDetector.create(params)

    def contours(img):
        _, b = cv2.threshold(img, thr, 255, cv2.THRESH_BINARY)
        cs, _ = cv2.findContours(b, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        out = []
        for c in cs:
            m = cv2.moments(c)
            if m["m00"] > 0:
                out.append((m["m10"] / m["m00"], m["m01"] / m["m00"]))
        return np.array(out).reshape(-1, 2)

    def components(img):
        _, b = cv2.threshold(img, thr, 255, cv2.THRESH_BINARY)
        _, _, _, cent = cv2.connectedComponentsWithStats(b)
        return cent[1:]

    def simple_blob(img):
        return np.array([k.pt for k in detector.detect(img)]).reshape(-1, 2)

    return {
        "findContours+moments": contours,
        "connectedComponentsWithStats": components,
        "SimpleBlobDetector": simple_blob,
    }


def _nearest_err(profile, pts_d, truth):
    if len(pts_d) == 0:
        return np.full(len(truth), np.nan)
    uv = profile.undistort_pixels(pts_d)
    return np.array([np.min(np.linalg.norm(uv - t, axis=1)) for t in truth])


def _time_tracked(per: LandmarkPerception, frame: CameraFrame, R_rel: np.ndarray) -> float:
    """Best time of one tracked update, the pipeline's state restored before each repeat."""
    state = {k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in per.__dict__.items()}

    def restore() -> None:
        per.__dict__.update({k: (v.copy() if isinstance(v, np.ndarray) else v) for k, v in state.items()})

    def run() -> None:
        restore()
        per.update(frame, per.predict(R_rel))

    t = _best_time(run) - _best_time(restore)
    per.__dict__.update(state)
    return t


def _time_cold(profile, frame: CameraFrame) -> float:
    cold = LandmarkPerception(profile, BOARD)

    def run() -> None:
        cold.reset()
        cold.update(frame)

    return _best_time(run, repeats=3)


def _clean_frame(profile, R, p, rng):
    return syn.render_board(profile, BOARD, R, p, supersample=2)


def _spurious_frame(n: int):
    """``n`` bright disks (radius 0.5-2x the smallest landmark's image, grey 180-255, drawn like the
    fault matrix's spurious kind) anywhere they do not touch a landmark: every landmark stays
    identifiable, the blobs look like landmarks."""

    def make(profile, R, p, rng):
        polys = [
            profile.project(syn.to_camera(syn.circle_points_W(x, r, 32), R, p), distort=True)
            for x, r in zip(np.asarray(BOARD.points_W, dtype=float), BOARD.radii, strict=True)
        ]
        centres = np.array([q.mean(axis=0) for q in polys])
        radii = np.array([0.5 * np.mean(np.ptp(q, axis=0)) for q in polys])
        extras: list[syn.ImageDisk] = []
        while len(extras) < n:
            e = syn.ImageDisk(
                rng.uniform(0, profile.width),
                rng.uniform(0, profile.height),
                radii.min() * rng.uniform(0.5, 2.0),
                rng.uniform(180, 255),
            )
            if np.all(np.hypot(centres[:, 0] - e.u, centres[:, 1] - e.v) - radii - e.radius > 1.0):
                extras.append(e)
        return syn.render_board(profile, BOARD, R, p, supersample=2, extras=tuple(extras))

    return make


def _noisy_frame(read: float, shot: float):
    def make(profile, R, p, rng):
        return noisy_image(syn.render_board(profile, BOARD, R, p, supersample=2), rng, read, shot, 0.0)

    return make


HARD_IMAGES = {
    "20 spurious blobs": _spurious_frame(20),
    "read_sigma=25, shot_gain=2": _noisy_frame(25.0, 2.0),
}
"""The hard-image cases of issue 12 (the clean case is :func:`_clean_frame`)."""


def bench_speed(profile, n_seq: int, seq_len: int, rng, make_frame=_clean_frame) -> dict:
    """Tracked sequences along random smooth paths; every method on the same frames (drawn by
    ``make_frame(profile, R, p, rng)``). "this pipeline, per frame" times every frame as it comes
    (the first of each sequence a cold start, a lost track its re-acquisition): what ``process``
    sees; "frames with the full set" and "wrong ids" (a reported landmark > 2 px from its true
    centre) are over every frame."""
    base = _baselines(profile)
    t_track, t_cold, t_any, e_ours = [], [], [], []
    full = wrong = frames = 0
    t_base: dict[str, list[float]] = {k: [] for k in base}
    e_base: dict[str, list[Any]] = {k: [] for k in base}
    for _ in range(n_seq):
        R0, p0 = syn.random_view(rng, profile, BOARD, range_m=(5.0, 11.0), max_tilt_deg=35)
        per = LandmarkPerception(profile, BOARD)
        R_last = None
        for k in range(seq_len):
            R = R0 @ cv2.Rodrigues(np.array([0.01, -0.008, 0.012]) * k)[0]
            p = p0 + np.array([0.02, -0.01, 0.01]) * k
            img = make_frame(profile, R, p, rng)
            truth = syn.true_centres_px(profile, BOARD, R, p)
            frame = CameraFrame(k / 30, k, img)
            if R_last is None:
                t_any.append(_time_cold(profile, frame))
                obs = per.update(frame)
            else:
                R_rel = R.T @ R_last
                t_track.append(_time_tracked(per, frame, R_rel))
                t_any.append(t_track[-1])
                obs = per.update(frame, per.predict(R_rel))
                t_cold.append(_time_cold(profile, frame))
            R_last = R
            frames += 1
            full += int(obs.full_set)
            err = np.linalg.norm(obs.uv - truth, axis=1)
            wrong += int((obs.valid & ~(err <= 2.0)).sum())
            if obs.full_set:
                e_ours.append(err)
            for name, fn in base.items():
                t_base[name].append(_best_time(lambda fn=fn, img=img: fn(img)))
                e_base[name].append(_nearest_err(profile, fn(img), truth))
    rms = lambda e: float(np.sqrt(np.nanmean(np.concatenate(e) ** 2))) if e else float("nan")  # noqa: E731
    out: dict[str, dict[str, Any]] = {
        "this pipeline, tracked": {"ms_per_frame": 1e3 * float(np.median(t_track)), "rms_err_px": rms(e_ours)},
        "this pipeline, cold start": {"ms_per_frame": 1e3 * float(np.median(t_cold))},
        "this pipeline, per frame": {
            "ms_per_frame": 1e3 * float(np.median(t_any)),
            "mean_ms_per_frame": 1e3 * float(np.mean(t_any)),
            "max_ms_per_frame": 1e3 * float(np.max(t_any)),
            "frames_with_full_set": round(full / frames, 4),
            "wrong_ids": wrong,
        },
    }
    for name in base:
        out[name] = {
            "ms_per_frame": 1e3 * float(np.median(t_base[name])),
            "rms_err_px": rms(e_base[name]),
            "note": "raw centres, no ids, no bias correction",
        }
    ref = out["findContours+moments"]["ms_per_frame"]
    for v in out.values():
        v["x_findContours"] = round(v["ms_per_frame"] / ref, 2)
    return out


def bench_hard_images(profile, n_seq: int, seq_len: int, seed: int) -> dict:
    """:func:`bench_speed` on the hard images (:data:`HARD_IMAGES`) beside the clean ones, same views."""
    out = {"clean": bench_speed(profile, n_seq, seq_len, np.random.default_rng(seed))}
    for name, make in HARD_IMAGES.items():
        out[name] = bench_speed(profile, n_seq, seq_len, np.random.default_rng(seed), make)
    return out


def _accuracy(profile, render, n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    per = LandmarkPerception(profile, BOARD)
    errs, misses, wrong = [], 0, 0
    for k in range(n):
        R, p = syn.random_view(rng, profile, BOARD)
        per.reset()
        obs = per.update(CameraFrame(k / 30, k, render(R, p, rng)))
        e = np.linalg.norm(obs.uv - syn.true_centres_px(profile, BOARD, R, p), axis=1)
        misses += int((~obs.valid).sum())
        wrong += int((obs.valid & (e > 2.0)).sum())
        errs.append(e[obs.valid & (e <= 2.0)])
    e = np.concatenate(errs)
    return {
        "views": n,
        "rms_err_px": float(np.sqrt(np.mean(e**2))),
        "max_err_px": float(e.max()),
        "missed": misses,
        "wrong_ids": wrong,
    }


def bench_accuracy(profile, n: int, n_pybullet: int, seed: int) -> dict:
    out = {
        "synthetic aliased": _accuracy(
            profile, lambda R, p, r: syn.render_board(profile, BOARD, R, p, supersample=1), n, seed
        ),
        "synthetic anti-aliased": _accuracy(profile, lambda R, p, r: syn.render_board(profile, BOARD, R, p), n, seed),
    }
    if n_pybullet:
        import pybullet as pb

        from vision_hover.world.renderer import PyBulletCamera
        from vision_hover.world.scene import add_ground, add_landmarks

        client = pb.connect(pb.DIRECT)
        add_ground(client)
        add_landmarks(client, BOARD)
        cam = PyBulletCamera(client, profile)
        out["pybullet tiny"] = _accuracy(profile, lambda R, p, r: cam.render(p, R), n_pybullet, seed)
        pb.disconnect(client)
    return out


def bench_noise(profile, n: int, seed: int) -> dict:
    out = {}
    for read in (0.0, 1.0, 2.0, 4.0, 8.0):
        for blur in (0.0, 0.7):
            res = _accuracy(
                profile,
                lambda R, p, r, read=read, blur=blur: noisy_image(
                    syn.render_board(profile, BOARD, R, p, supersample=1), r, read, 0.5 if read else 0.0, blur
                ),
                n,
                seed,
            )
            out[f"read_sigma={read:g}, shot_gain={0.5 if read else 0:g}, blur={blur:g}"] = res
    return out


def bench_render_modes(profile, n: int, seed: int) -> dict:
    """Render ms/frame (wall) and perception ms/frame (CPU) for each camera mode on the same
    random views: PyBullet TinyRenderer full frame, ROI windows, the OpenCV-drawn analytic
    renderer, and the analytic camera (no image; its 'perception' is the projection)."""
    import pybullet as pb

    from vision_hover.world.analytic_camera import AnalyticCamera, AnalyticRenderer
    from vision_hover.world.renderer import PyBulletCamera
    from vision_hover.world.roi_render import RoiCamera
    from vision_hover.world.scene import add_ground, add_landmarks

    client = pb.connect(pb.DIRECT)
    add_ground(client)
    add_landmarks(client, BOARD)
    roi = RoiCamera(client, profile, BOARD)
    modes: dict[str, Any] = {  # each with render(p_WC, R_WC)
        "tiny full frame": PyBulletCamera(client, profile),
        "tiny ROI": roi,
        "analytic renderer (cv2)": AnalyticRenderer(profile, BOARD),
    }
    rng = np.random.default_rng(seed)
    views = [syn.random_view(rng, profile, BOARD) for _ in range(n)]
    out = {}
    for name, cam in modes.items():
        per = LandmarkPerception(profile, BOARD)
        t_render, t_per, errs = [], [], []
        for k, (R, p) in enumerate(views):
            t0 = time.perf_counter()
            img = cam.render(p, R)
            t_render.append(time.perf_counter() - t0)
            per.reset()
            c0 = time.process_time()
            obs = per.update(CameraFrame(k / 30, k, img))
            t_per.append(time.process_time() - c0)
            errs.append(np.linalg.norm(obs.uv - syn.true_centres_px(profile, BOARD, R, p), axis=1))
        out[name] = {
            "render_ms_per_frame": 1e3 * float(np.median(t_render)),
            "perception_ms_per_frame (cold start)": 1e3 * float(np.median(t_per)),
            "rms_err_px": float(np.sqrt(np.nanmean(np.concatenate(errs) ** 2))),
        }
    pb.disconnect(client)
    ana = AnalyticCamera(profile, BOARD, np.random.default_rng(seed), noise_px=0.0)
    t = [_best_time(lambda R=R, p=p: ana.observe(0.0, p, R), repeats=3) for R, p in views]
    out["analytic camera (no image)"] = {
        "render_ms_per_frame": 0.0,
        "perception_ms_per_frame": 1e3 * float(np.median(t)),
        "rms_err_px": 0.0,
    }
    return out


SECTIONS = ("speed", "hard_images", "render_modes", "accuracy", "noise", "faults")


def _sections(prof, q: bool) -> dict:
    """Each section of the benchmark for one profile, as a call (``q``: the quick sizes)."""
    pel = prof.name == "pelican"
    n_pb = (5 if q else 100) if pel else (20 if q else 500)
    n_seq, seq_len = (2, 6) if q else (6, 15)

    def faults() -> dict:
        fm = run_fault_matrix(prof, BOARD, seed=4, sequences=1 if q else (2 if pel else 5), frames_per_sequence=30)
        return {k: v.as_dict() for k, v in fm.items()}

    return {
        "speed": lambda: bench_speed(prof, n_seq, seq_len, np.random.default_rng(1)),
        "hard_images": lambda: bench_hard_images(prof, n_seq, seq_len, seed=6),
        "render_modes": lambda: bench_render_modes(prof, 3 if q else (10 if pel else 30), seed=5),
        "accuracy": lambda: bench_accuracy(prof, 50 if q else 500, n_pb, seed=2),
        "noise": lambda: bench_noise(prof, 20 if q else 100, seed=3),
        "faults": faults,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer frames (a smoke run)")
    ap.add_argument("--out", default="runs/bench_perception.json")
    ap.add_argument("--profiles", default="ci,pelican")
    ap.add_argument("--sections", default=",".join(SECTIONS), help="comma-separated subset of: " + ", ".join(SECTIONS))
    args = ap.parse_args()
    q = args.quick
    cv2.setNumThreads(1)  # one thread for every method: CPU times comparable (also the pipeline's smoothing)
    results = {"cv2": cv2.__version__, "numpy": np.__version__, "cv2_threads": 1, "timer": "process_time"}
    sections = set(args.sections.split(","))
    unknown = sections - set(SECTIONS)
    if unknown:
        ap.error(f"unknown sections {sorted(unknown)}; allowed: {', '.join(SECTIONS)}")
    for name in args.profiles.split(","):
        r = {}
        for key, run in _sections(load_profile(name), q).items():
            if key in sections:
                print(f"[{name}] {key} ...", flush=True)
                r[key] = run()
                print(json.dumps(r[key], indent=1), flush=True)
        results[name] = r
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=2))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
