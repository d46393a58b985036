"""The one-page Markdown report of an evaluation: the numbers side by side and the figures."""

from __future__ import annotations

from pathlib import Path
from typing import Any


def _f(v: Any, spec: str = ".3f") -> str:
    return "n/a" if v is None else format(v, spec)


def write_report(path: Path, m: dict[str, Any], figures: list[Path]) -> Path:
    """Write ``report.md`` from the metrics ``m`` (see :func:`evaluate.evaluate_input`)."""
    rows = [("observer", m), ("PnP per frame", m["baselines"]["pnp"]),
            ("gyro only", m["baselines"]["gyro_only"])]
    lines = [
        "# Attitude observer vs ground truth",
        "",
        f"Source: `{m['source']}` -- {m['samples']} estimates over {_f(m['duration_s'], '.2f')} s, "
        f"{m['frames']} frames, {m['frames_without_full_set']} of them without the full landmark set.",
        "",
        f"- convergence (error stays below {m['convergence_threshold_deg']:g} deg): "
        f"**{_f(m['convergence_time_s'], '.2f')} s**",
        f"- gyro-bias error at the end: **{_f(m['bias_error_final_rad_s'], '.5f')} rad/s** "
        f"(at the start {_f(m['bias_error_initial_rad_s'], '.5f')} rad/s)",
        "",
        "| attitude error [deg] | RMS 2nd half | median 2nd half | max 2nd half | RMS whole run | max whole run "
        "| RMS after conv. | max after conv. | samples |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for name, s in rows:
        a = s["attitude_error_after_convergence"]
        lines.append(f"| {name} | {_f(s['attitude_error_rms_deg'])} | {_f(s['attitude_error_median_deg'])} | "
                     f"{_f(s['attitude_error_max_deg'])} | {_f(s['attitude_error_rms_deg_whole_run'])} | "
                     f"{_f(s['attitude_error_max_deg_whole_run'])} | {_f(a['rms_deg'])} | {_f(a['max_deg'])} | "
                     f"{s['samples']} |")
    lines += ["", "The whole-run RMS equals `evo_ape tum tum/groundtruth.tum tum/estimates.tum -r angle_deg` "
              "(no `-a`: attitude only); the second half is the steady state, as in a run's metrics.json.", ""]
    for fig in figures:
        lines.append(f"![{fig.stem}]({fig.name})")
        lines.append("")
    if m.get("notes"):
        lines += ["Notes:", ""] + [f"- {n}" for n in m["notes"]] + [""]
    path.write_text("\n".join(lines), encoding="utf-8")
    return path
