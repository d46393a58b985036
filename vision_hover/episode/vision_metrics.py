"""Scoring a vision episode against ground truth (the evaluator may read truth)."""

from __future__ import annotations

from typing import Any

import numpy as np

from vision_hover.evaluation.metrics import attitude_error_summary, second_half_start, settling_time
from vision_hover.geometry.rotations import angle_between
from vision_hover.scenarios.vision import VisionScenario, landmark_board
from vision_hover.signal_log import SignalLog

Array = np.ndarray


def attitude_errors_deg(R_est: Array, R_true: Array) -> Array:
    """Geodesic angle between estimated and true attitude, per sample [deg]; inputs (N, 9)."""
    return np.rad2deg(angle_between(R_est.reshape(-1, 3, 3), R_true.reshape(-1, 3, 3)))


def landmark_id_metrics(log: SignalLog, swap_px: float = 3.0) -> dict[str, Any]:
    """Centroid error against the true projection of each landmark centre, and swapped ids
    (frames where an assigned id lies nearer another landmark's true image than its own)."""
    _, uv = log.get("meas.uv")
    _, true_uv = log.get("truth.uv")
    _, valid = log.get("meas.valid")
    uv, true_uv, valid = uv.reshape(len(uv), -1, 2), true_uv.reshape(len(uv), -1, 2), valid.astype(bool)
    err = np.linalg.norm(uv - true_uv, axis=2)
    swapped = 0
    for f in range(len(uv)):
        for i in np.nonzero(valid[f])[0]:
            d = np.linalg.norm(true_uv[f] - uv[f, i], axis=1)
            if np.argmin(d) != i and d[i] > swap_px:
                swapped += 1
                break
    full = valid.all(axis=1)
    hidden = log.get("truth.hidden_by_vehicle")[1].astype(bool) if "truth.hidden_by_vehicle" in log else None
    return {
        "centroid_error_rms_px": float(np.sqrt(np.mean(err[valid] ** 2))) if valid.any() else None,
        "swapped_ids": swapped,
        "frames": len(uv),
        "frames_without_full_set": int((~full).sum()),
        "landmarks_visible_fraction": float(full.mean()),
        "landmarks_hidden_by_vehicle": None if hidden is None else int(hidden.sum()),
        "frames_with_landmarks_hidden_by_vehicle": None if hidden is None else int(hidden.any(axis=1).sum()),
    }


def _count(log: SignalLog, name: str) -> int:
    return len(log.get(name)[0]) if name in log else 0


def reacquisitions(t: Array, full: Array) -> tuple[list[float], int]:
    """Losses of the full landmark set over camera instants t (sorted; ``full``: the frame there
    arrived with all landmarks identified): a loss starts at the first instant without the full
    set after one with it, and ends at the next instant with it. Returns each ended loss's time to
    reacquire [s] and the number of losses still open at the end (the first acquisition is not
    a loss)."""
    times, start, seen = [], None, False
    for tk, ok in zip(t, full, strict=True):
        if ok:
            if start is not None:
                times.append(float(tk - start))
            start, seen = None, True
        elif seen and start is None:
            start = tk
    return times, int(start is not None)


def loop_fault_metrics(log: SignalLog, config: VisionScenario) -> dict[str, Any]:
    """What the faults of the loop did (docs/faults.md): frames lost and late, gyro spikes and
    saturated samples, altimeter dropouts, blobs on landmarks, time coasting on gyros, the first
    full landmark set, its losses and the time to reacquire it."""
    _, corrected = log.get("est.corrected")
    coasting = ~corrected.astype(bool)
    t_f, valid = log.get("meas.valid")
    ticks = [(float(tk), bool(v.all())) for tk, v in zip(t_f, valid.astype(bool), strict=True)]
    if "fault.frame_dropped" in log:
        ticks += [(float(tk), False) for tk in log.get("fault.frame_dropped")[0]]
    ticks.sort()
    times, open_losses = reacquisitions(np.array([tk for tk, _ in ticks]), np.array([ok for _, ok in ticks]))
    first_full = next((tk for tk, ok in ticks if ok), None)
    limit = config.faults.gyro.saturation_rad_s
    saturated = None
    if limit is not None:
        saturated = int(np.sum(np.any(np.abs(log.get("meas.gyro_B")[1]) >= limit, axis=1)))
    return {
        "frames_dropped": _count(log, "fault.frame_dropped"),
        "frame_latency_max_s": float(log.get("fault.frame_latency_s")[1].max())
        if _count(log, "fault.frame_latency_s") else None,
        "gyro_spikes": _count(log, "fault.gyro_spike"),
        "gyro_saturated_samples": saturated,
        "altimeter_dropouts": _count(log, "fault.altimeter_dropout"),
        "frames_with_blob_on_landmark": int(log.get("fault.blob_on_landmark")[1].any(axis=1).sum())
        if "fault.blob_on_landmark" in log else None,
        "coasting_time_s": float(coasting.sum() / config.sensors.gyro.rate_hz),
        "coasting_fraction": float(coasting.mean()),
        "first_full_set_s": first_full,
        "full_set_losses": len(times) + open_losses,
        "full_set_losses_unrecovered": open_losses,
        "reacquire_time_median_s": float(np.median(times)) if times else None,
        "reacquire_time_max_s": float(np.max(times)) if times else None,
    }


def image_baselines(log: SignalLog, config: VisionScenario, t_half: float) -> dict[str, Any]:
    """What the image alone says, frame by frame, against truth at the frame times: per-frame PnP
    (IPPE, the ambiguity resolved by the previous frame's solution) and the unfiltered Lemma 24
    attitude R_m, summarised like the observer (:func:`attitude_error_summary`) with the
    episode's own second half (from ``t_half``): without a full-set frame there, n/a. The gap to
    the observer is what fusing the gyros buys."""
    from vision_hover.camera.gimbal import R_BC
    from vision_hover.camera.profile import load_profile
    from vision_hover.estimation.pnp_baseline import pnp_camera_attitude

    K = load_profile(config.camera.profile).K
    X = landmark_board(config).points_W
    t, uv = log.get("meas.uv")
    _, enc = log.get("meas.encoders")
    _, R_true = log.get("truth.R_WB_frame")
    R_true = R_true.reshape(-1, 3, 3)
    prior, times, errs = None, [], []
    for k in range(len(t)):
        R_WC = pnp_camera_attitude(uv[k].reshape(-1, 2), K, X, prior)
        if R_WC is None:
            continue
        prior = R_WC
        times.append(t[k])
        errs.append(np.rad2deg(angle_between(R_WC @ R_BC(*enc[k]).T, R_true[k])))
    out = {"pnp": attitude_error_summary(np.asarray(times), np.asarray(errs), t_half)}
    if "meas.R_WB_image" in log:
        from vision_hover.geometry.rotations import project_to_so3

        ti, R_img = log.get("meas.R_WB_image")
        idx = np.searchsorted(t, ti)
        R_img = np.array([project_to_so3(R.reshape(3, 3)) for R in R_img])
        out["image_only"] = attitude_error_summary(ti, np.rad2deg(angle_between(R_img, R_true[idx])), t_half)
    return out


def vision_metrics(log: SignalLog, config: VisionScenario, timing: dict[str, Any]) -> dict[str, Any]:
    """The metrics.json figures of a vision episode (docs/outputs.md)."""
    t, p = log.get("truth.p_W")
    p_star = np.array([0.0, 0.0, config.hover.height])
    pos_err = np.linalg.norm(p - p_star, axis=1)
    _, R_est = log.get("est.R_WB")
    _, R_true = log.get("truth.R_WB")
    att_err = attitude_errors_deg(R_est, R_true)
    t_half = second_half_start(t)
    _, b_est = log.get("est.bias_B")
    _, b_true = log.get("truth.bias_B")
    radius = config.metrics.convergence_radius_m
    metrics: dict[str, Any] = {
        "position_error_final_m": float(pos_err[-1]),
        "position_error_initial_m": float(pos_err[0]),
        "position_settling_time_s": settling_time(t, pos_err, radius),
        "height_min_m": float(p[:, 2].min()),
        **attitude_error_summary(t, att_err, t_half),
        "attitude_error_final_deg": float(att_err[-1]),
        "bias_error_final_rad_s": float(np.linalg.norm(b_est[-1] - b_true[-1])),
        "centroid_image_error_final_px": None,
    }
    if "est.y_bar_px" in log:
        _, y_bar = log.get("est.y_bar_px")
        profile_c = np.array([_principal_point(config)])
        metrics["centroid_image_error_final_px"] = float(np.linalg.norm(y_bar[-1] - profile_c))
    metrics.update(landmark_id_metrics(log))
    metrics.update(loop_fault_metrics(log, config))
    metrics["baselines"] = image_baselines(log, config, t_half)
    metrics.update({k: timing[k] for k in ("real_time_factor", "render_ms_per_frame", "perception_ms_per_frame",
                                            "render_share_of_wall", "warm_up_s")})
    metrics["converged"] = bool(pos_err[-1] < radius and metrics["attitude_error_rms_deg"] < 1.0)
    metrics["convergence_criterion"] = f"position error < {radius} m at the end and attitude RMS < 1 deg"
    return metrics


def _principal_point(config: VisionScenario) -> tuple[float, float]:
    from vision_hover.camera.profile import load_profile

    p = load_profile(config.camera.profile)
    return p.cx, p.cy


def _baseline(m: dict[str, Any], name: str) -> str:
    value = m.get("baselines", {}).get(name, {}).get("attitude_error_rms_deg")
    return "n/a" if value is None else f"{value:.3f}"


def summarize(m: dict[str, Any]) -> list[str]:
    """A few lines for the terminal."""
    def f(key: str, fmt: str) -> str:
        v = m.get(key)
        return "n/a" if v is None else format(v, fmt)

    return [
        f"position error: {f('position_error_initial_m', '.2f')} m -> {f('position_error_final_m', '.3f')} m "
        f"(settled at {f('position_settling_time_s', '.1f')} s)",
        f"observer attitude error (2nd half): RMS {f('attitude_error_rms_deg', '.3f')} deg, "
        f"max {f('attitude_error_max_deg', '.3f')} deg; final bias error {f('bias_error_final_rad_s', '.4f')} rad/s",
        f"centroid image error (final): {f('centroid_image_error_final_px', '.2f')} px; landmarks visible in "
        f"{100 * m.get('landmarks_visible_fraction', 0):.1f} % of frames; swapped ids: {m.get('swapped_ids')}",
        f"per-frame PnP baseline (2nd half): RMS {_baseline(m, 'pnp')} deg; image-only (Lemma 24): RMS "
        f"{_baseline(m, 'image_only')} deg",
        f"full set lost {m.get('full_set_losses')} times (reacquired in median "
        f"{f('reacquire_time_median_s', '.2f')} s, max {f('reacquire_time_max_s', '.2f')} s; "
        f"{m.get('full_set_losses_unrecovered')} not by the end); coasting on gyros {f('coasting_time_s', '.2f')} s; "
        f"frames dropped {m.get('frames_dropped')}; landmarks hidden by the vehicle "
        f"{m.get('landmarks_hidden_by_vehicle')}",
        f"real-time factor {f('real_time_factor', '.2f')} (render {f('render_ms_per_frame', '.1f')} ms/frame, "
        f"perception {f('perception_ms_per_frame', '.2f')} ms/frame); converged: {m.get('converged')}",
    ]
