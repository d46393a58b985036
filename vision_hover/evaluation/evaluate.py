"""``vision-hover evaluate``: score the observer estimates of a run, a recorded dataset or a
process output against ground truth, beside the PnP and gyro-only baselines.

Writes ``metrics.json`` (keys below), ``attitude_error.png``, ``attitude_axes.png``,
``gyro_bias.png``, ``report.md``, and ``tum/groundtruth.tum`` + ``tum/estimates.tum`` at the same
stamps for evo (``evo_ape tum tum/groundtruth.tum tum/estimates.tum -r angle_deg`` gives
``attitude_error_rms_deg_whole_run``). metrics.json (names and meanings as in a run's, docs/outputs.md):
``attitude_error_{rms,median,max}_deg`` (second half of the estimates' span, the steady state),
``attitude_error_{rms,median,max}_deg_whole_run``, ``attitude_error_after_convergence.*``,
``convergence_time_s``, ``bias_error_final_rad_s``, ``frames_without_full_set``, and the same
statistics for ``baselines.{pnp,gyro_only}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.datasets.estimates import tum_line
from vision_hover.episode.vision_metrics import second_half_start
from vision_hover.evaluation.baselines import gyro_only_track, pnp_track
from vision_hover.evaluation.inputs import EvaluationInput, load_evaluation_input
from vision_hover.evaluation.metrics import attitude_error_deg, convergence_time, window_stats
from vision_hover.evaluation.plots import plot_axes, plot_bias, plot_errors
from vision_hover.evaluation.report import write_report
from vision_hover.runner import ensure_empty_out_dir, write_metrics

Array = np.ndarray


@dataclass
class EvaluationResult:
    out_dir: Path
    metrics: dict[str, Any]
    figures: list[Path] = field(default_factory=list)
    lines: list[str] = field(default_factory=list)


TUM_DIR = "tum"


def write_tum_pair(out: Path, ev: EvaluationInput) -> tuple[Path, Path]:
    """``tum/groundtruth.tum`` and ``tum/estimates.tum``: the scored samples at the same stamps
    (translation 0: attitude only); returns (truth, estimates)."""
    folder = out / TUM_DIR
    folder.mkdir(exist_ok=True)
    paths = []
    for name, R in (("groundtruth.tum", ev.R_true), ("estimates.tum", ev.R_est)):
        text = "# t tx ty tz qx qy qz qw\n" + "".join(tum_line(int(n), r) + "\n" for n, r in zip(ev.ns, R, strict=True))
        (folder / name).write_text(text, encoding="utf-8")
        paths.append(folder / name)
    return paths[0], paths[1]


def evaluation_metrics(ev: EvaluationInput, threshold_deg: float = 1.0) -> tuple[dict[str, Any], dict]:
    """The metrics and the series behind the plots."""
    err = attitude_error_deg(ev.R_est, ev.R_true)
    t_conv = convergence_time(ev.t, err, threshold_deg)
    t_from = None if t_conv is None else ev.t[0] + t_conv
    t_half = second_half_start(ev.t)
    observer = window_stats(ev.t, err, t_half, t_from)
    pnp = pnp_track(ev.frame_t, ev.uv, ev.valid, ev.R_BC, ev.K, ev.X_W)
    pnp_err = attitude_error_deg(pnp.R_WB, ev.R_true_frames[pnp.index])
    gyro = gyro_only_track(ev.t, ev.omega_r, ev.R_est[0])
    gyro_err = attitude_error_deg(gyro.R_WB, ev.R_true)
    b_err = np.linalg.norm(ev.b_est - ev.b_true, axis=1)
    m: dict[str, Any] = {
        "source": ev.source,
        "samples": len(ev.t),
        "frames": len(ev.frame_t),
        "duration_s": float(ev.t[-1] - ev.t[0]),
        "frames_without_full_set": int((~ev.valid.all(axis=1)).sum()),
        "convergence_threshold_deg": threshold_deg,
        **observer,
        "attitude_error_final_deg": float(err[-1]),
        "convergence_time_s": t_conv,
        "bias_error_final_rad_s": float(b_err[-1]),
        "bias_error_initial_rad_s": float(b_err[0]),
        "baselines": {
            "pnp": {**window_stats(pnp.t, pnp_err, t_half, t_from), "frames_used": len(pnp.t),
                    "frames_with_full_set": int(ev.valid.all(axis=1).sum())},
            "gyro_only": {**window_stats(gyro.t, gyro_err, t_half, t_from),
                          "bias_error_final_rad_s": float(np.linalg.norm(ev.b_true[-1]))},
        },
        "notes": list(ev.notes),
    }
    series = {"t": ev.t, "err": err, "pnp": (pnp.t, pnp_err, pnp.R_WB), "gyro": (gyro.t, gyro_err)}
    return m, series


def evaluate_input(ev: EvaluationInput, out_dir: Path, threshold_deg: float = 1.0) -> EvaluationResult:
    """Score ``ev`` and write everything into ``out_dir`` (which must exist)."""
    m, s = evaluation_metrics(ev, threshold_deg)
    t0 = float(ev.t[0])
    figures = [
        plot_errors(out_dir, t0, {"observer": (ev.t, s["err"]), "PnP per frame": s["pnp"][:2],
                                  "gyro only": s["gyro"]}, m["convergence_time_s"], threshold_deg),
        plot_axes(out_dir, t0, ev.t, ev.R_est, ev.R_true, (s["pnp"][0], s["pnp"][2])),
        plot_bias(out_dir, t0, ev.t, ev.b_est, ev.b_true),
    ]
    write_tum_pair(out_dir, ev)
    write_metrics(out_dir / "metrics.json", m)
    write_report(out_dir / "report.md", m, figures)
    return EvaluationResult(out_dir, m, figures, summary_lines(m))


def summary_lines(m: dict[str, Any]) -> list[str]:
    def f(v, spec=".3f"):
        return "n/a" if v is None else format(v, spec)

    a = m["attitude_error_after_convergence"]
    p, g = m["baselines"]["pnp"], m["baselines"]["gyro_only"]
    return [
        f"attitude error (2nd half): RMS {f(m['attitude_error_rms_deg'])} deg, max {f(m['attitude_error_max_deg'])} "
        f"deg; whole run: RMS {f(m['attitude_error_rms_deg_whole_run'])} deg, max "
        f"{f(m['attitude_error_max_deg_whole_run'])} deg (after convergence at {f(m['convergence_time_s'], '.2f')} s: "
        f"RMS {f(a['rms_deg'])} deg)",
        f"baselines (2nd half): PnP per frame RMS {f(p['attitude_error_rms_deg'])} deg ({p['frames_used']} frames), "
        f"gyro only RMS {f(g['attitude_error_rms_deg'])} deg; final bias error "
        f"{f(m['bias_error_final_rad_s'], '.5f')} rad/s",
        f"frames without the full landmark set: {m['frames_without_full_set']} of {m['frames']}",
    ]


def evaluate_folder(path: Path, out_dir: Path, threshold_deg: float = 1.0) -> EvaluationResult:
    """Evaluate ``path`` into an existing ``out_dir`` (process writes next to its estimates)."""
    return evaluate_input(load_evaluation_input(path), out_dir, threshold_deg)


def evaluate_path(path: Path, out_dir: Path | None = None, threshold_deg: float = 1.0) -> EvaluationResult:
    """``vision-hover evaluate``: into ``out_dir`` (default ``path/evaluation``; empty or absent)."""
    ev = load_evaluation_input(path)
    out = ensure_empty_out_dir(out_dir if out_dir is not None else Path(path) / "evaluation")
    return evaluate_input(ev, out, threshold_deg)

