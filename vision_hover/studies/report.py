"""``DIR/report.md`` and its figures, drawn from the table alone (``vision-hover study-report DIR``).

Sections: counts by status; the success rate with its Wilson 95 % interval, overall and per grid
cell; a heatmap of the success rate over two grid dimensions (or a rate plot over one); quantiles
and histograms of the study's metrics; the scatter plots the study asks for; the worst runs and
the failed ones, each with the ``vision-hover run`` line that repeats it bit for bit.
"""

from __future__ import annotations

import math
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from vision_hover.evaluation.stats import QUANTILES, quantiles, wilson
from vision_hover.studies.engine import Study, load_study_dir
from vision_hover.studies.table import RESULTS, read_results

REPORT = "report.md"
MAX_FAILED_LISTED = 20


def _num(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, int | float) and math.isfinite(v):
        return float(v)
    return None


def _fmt(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, list):
        return "[" + ", ".join(_fmt(x) for x in v) + "]"
    return str(v)


def _succeeded(r: dict) -> bool:
    """A run counts as a success only if it finished ok and met the criterion; failed and timed-out
    runs count as unsuccessful."""
    return r["status"] == "ok" and r["success"] is True


def _rate_text(k: int, n: int) -> str:
    p, lo, hi = wilson(k, n)
    if p is None or lo is None or hi is None:
        return "n/a (no runs)"
    return f"{k}/{n} = {100 * p:.1f} % (95 % CI {100 * lo:.1f}–{100 * hi:.1f} %)"


def _figure(width: float = 6.0, height: float = 4.0):
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), dpi=100, layout="constrained")


def _heatmap(path: Path, rows: list[dict], dims: tuple[str, str], values: tuple[tuple, tuple], title: str) -> Path:
    xs, ys = values
    k = np.zeros((len(ys), len(xs)))
    n = np.zeros((len(ys), len(xs)))
    for r in rows:
        i, j = ys.index(r[f"param.{dims[1]}"]), xs.index(r[f"param.{dims[0]}"])
        n[i, j] += 1
        k[i, j] += _succeeded(r)
    rate = np.where(n > 0, k / np.maximum(n, 1), np.nan)
    fig = _figure(1.2 + 0.7 * len(xs) if len(xs) > 6 else 6.0, 4.5)
    ax = fig.add_subplot()
    im = ax.imshow(rate, origin="lower", vmin=0, vmax=1, cmap="RdYlGn", aspect="auto")
    ax.set_xticks(range(len(xs)), [_fmt(x) for x in xs], rotation=45 if len(xs) > 6 else 0)
    ax.set_yticks(range(len(ys)), [_fmt(y) for y in ys])
    ax.set_xlabel(dims[0])
    ax.set_ylabel(dims[1])
    if len(xs) * len(ys) <= 150:
        for i in range(len(ys)):
            for j in range(len(xs)):
                ax.text(j, i, f"{int(k[i, j])}/{int(n[i, j])}", ha="center", va="center", fontsize=7)
    fig.colorbar(im, ax=ax, label="success rate")
    ax.set_title(title)
    fig.savefig(path)
    return path


def _rate_plot(path: Path, dim: str, values: tuple, rows: list[dict], title: str) -> Path:
    fig = _figure()
    ax = fig.add_subplot()
    x, p, lo, hi = [], [], [], []
    numeric = all(_num(v) is not None for v in values)
    for idx, v in enumerate(values):
        sel = [r for r in rows if r[f"param.{dim}"] == v]
        rate, low, high = wilson(sum(_succeeded(r) for r in sel), len(sel))
        if rate is None or low is None or high is None:
            continue
        x.append(float(v) if numeric else idx)
        p.append(rate)
        lo.append(rate - low)
        hi.append(high - rate)
    ax.errorbar(x, p, yerr=[lo, hi], fmt="o-", capsize=3)
    if not numeric:
        ax.set_xticks(range(len(values)), [_fmt(v) for v in values])
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlabel(dim)
    ax.set_ylabel("success rate (Wilson 95 %)")
    ax.set_title(title)
    fig.savefig(path)
    return path


def _histogram(path: Path, metric: str, rows: list[dict]) -> Path | None:
    ok = [r for r in rows if r["status"] == "ok"]
    groups = {"success": [r for r in ok if r["success"] is True],
              "no success": [r for r in ok if r["success"] is False],
              "ok": [r for r in ok if r["success"] is None]}
    data = {g: [_num(r.get(f"metric.{metric}")) for r in rs] for g, rs in groups.items()}
    data = {g: [v for v in vs if v is not None] for g, vs in data.items()}
    if not any(data.values()):
        return None
    everything = np.concatenate([np.asarray(v) for v in data.values() if v])
    bins = np.histogram_bin_edges(everything, bins=min(40, max(5, int(np.sqrt(everything.size)))))
    fig = _figure()
    ax = fig.add_subplot()
    for g, vs in data.items():
        if vs:
            ax.hist(vs, bins=bins, alpha=0.6, label=f"{g} ({len(vs)})")
    ax.set_xlabel(metric)
    ax.set_ylabel("runs")
    ax.legend()
    ax.set_title(f"{metric} (n/a in {len(ok) - everything.size} ok runs)")
    fig.savefig(path)
    return path


def _scatter(path: Path, x: str, y: str, rows: list[dict]) -> Path | None:
    fig = _figure()
    ax = fig.add_subplot()
    drawn = 0
    for label, want, colour in (("success", True, "tab:green"), ("no success", False, "tab:red"),
                                ("ok", None, "tab:blue")):
        pts = [(_num(r.get(x)), _num(r.get(y))) for r in rows if r["status"] == "ok" and r["success"] is want]
        pts = [p for p in pts if p[0] is not None and p[1] is not None]
        if pts:
            a = np.asarray(pts)
            ax.scatter(a[:, 0], a[:, 1], s=10, c=colour, label=f"{label} ({len(pts)})", alpha=0.7)
            drawn += len(pts)
    if not drawn:
        return None
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.legend()
    fig.savefig(path)
    return path


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text)


def _worst(study: Study, rows: list[dict]) -> tuple[str | None, list[dict]]:
    cfg = study.config.report.worst
    ok = [r for r in rows if r["status"] == "ok"]
    metric = cfg.metric or next((m for m in study.config.metrics if any(_num(r.get(f"metric.{m}")) is not None
                                                                        for r in ok)), None)
    sign = 1.0 if cfg.order == "max" else -1.0

    def badness(r: dict) -> tuple:
        v = _num(r.get(f"metric.{metric}")) if metric else None
        return (r["success"] is False, math.inf if v is None else sign * v, -r["run"])

    return metric, sorted(ok, key=badness, reverse=True)[: cfg.n]


def write_report(out_dir: Path, study: Study | None = None) -> Path:
    """Write ``DIR/report.md`` and its PNGs from ``DIR/results.parquet``; returns the report's path."""
    out_dir = Path(out_dir)
    study = study or load_study_dir(out_dir)
    cfg, plan = study.config, study.plan
    rows = read_results(out_dir).to_pylist()
    for old in out_dir.glob("report-*.png"):
        old.unlink()
    status: defaultdict[str, int] = defaultdict(int)
    for r in rows:
        status[r["status"]] += 1
    ok = [r for r in rows if r["status"] == "ok"]
    lines = [f"# Study `{study.name}`", ""]
    if cfg.description:
        lines += [cfg.description, ""]
    if cfg.claim:
        lines += [f"**Thesis:** {cfg.claim}", ""]
    lines += [f"Scenario `{study.scenario}`, study seed {cfg.seed}; {len(rows)} of {cfg.samples} runs in "
              f"`{RESULTS}`: {status['ok']} ok, {status['failed']} failed, {status['timed out']} timed out "
              f"(timeout {cfg.timeout_s:g} s).", ""]
    if study.cli_overrides:
        lines += ["Command-line overrides: " + ", ".join(f"`{o}`" for o in study.cli_overrides), ""]
    if cfg.success:
        criterion = " and ".join(c.text() for c in cfg.success)
        lines += ["## Success", "", f"Criterion: {criterion}. Failed and timed-out runs count as unsuccessful.", "",
                  f"**Success rate: {_rate_text(sum(_succeeded(r) for r in rows), len(rows))}**", "",
                  f"Among the ok runs only: {_rate_text(sum(_succeeded(r) for r in ok), len(ok))}.", ""]
        if plan.dims:
            lines += _cell_table(plan, rows)
    lines += _figures_section(study, rows, out_dir)
    lines += _metrics_section(cfg.metrics, ok, out_dir)
    lines += _worst_section(study, rows)
    if cfg.evaluate:
        from vision_hover.studies.evaluators import report_sections

        lines += report_sections(cfg.evaluate, ok)
    failed = [r for r in rows if r["status"] != "ok"]
    if failed:
        lines += ["## Failed and timed-out runs", ""]
        for r in failed[:MAX_FAILED_LISTED]:
            lines += [f"- run {r['run']} ({r['status']}): {r['error']}", "", "  ```", f"  {r['command']}", "  ```"]
        if len(failed) > MAX_FAILED_LISTED:
            lines += [f"- … and {len(failed) - MAX_FAILED_LISTED} more (column `status` of the table)"]
        lines += [""]
    path = out_dir / REPORT
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


def _cell_table(plan: Any, rows: list[dict]) -> list[str]:
    by_cell: dict[int, list[dict]] = defaultdict(list)
    for r in rows:
        by_cell[r["cell"]].append(r)
    names = [d.name for d in plan.dims]
    out = ["| " + " | ".join(names) + " | runs | failed / timed out | successes | success rate | 95 % CI |",
           "|" + "---|" * (len(names) + 5)]
    for cell in sorted(by_cell):
        rs = by_cell[cell]
        k = sum(_succeeded(r) for r in rs)
        p, lo, hi = wilson(k, len(rs))
        ci = "n/a" if p is None or lo is None or hi is None else f"{100 * lo:.1f}–{100 * hi:.1f} %"
        rate = "n/a" if p is None else f"{100 * p:.1f} %"
        vals = [_fmt(v) for v in plan.cell_values(cell).values()]
        bad = f"{sum(r['status'] == 'failed' for r in rs)} / {sum(r['status'] == 'timed out' for r in rs)}"
        out.append(f"| {' | '.join(vals)} | {len(rs)} | {bad} | {k} | {rate} | {ci} |")
    return [*out, ""]


def _figures_section(study: Study, rows: list[dict], out_dir: Path) -> list[str]:
    cfg, plan = study.config, study.plan
    out: list[str] = []
    if cfg.success and plan.dims:
        dims = [d for d in plan.dims if d.name != "scenario"] or plan.dims
        chosen = cfg.report.heatmap or ((dims[0].name, dims[1].name) if len(dims) >= 2 else None)
        by_name = {d.name: d for d in plan.dims}
        if chosen:
            path = _heatmap(out_dir / "report-heatmap.png", rows, chosen,
                            (by_name[chosen[0]].values, by_name[chosen[1]].values), f"{study.name}: success rate")
            out += ["## Success over the grid", "", f"![success rate]({path.name})", ""]
        else:
            path = _rate_plot(out_dir / "report-rate.png", dims[0].name, dims[0].values, rows,
                              f"{study.name}: success rate")
            out += ["## Success over the grid", "", f"![success rate]({path.name})", ""]
    for x, y in cfg.report.scatter:
        scatter = _scatter(out_dir / f"report-scatter-{_slug(x)}-{_slug(y)}.png", x, y, rows)
        if scatter is not None:
            out += [f"![{y} against {x}]({scatter.name})", ""]
    return out


def _metrics_section(metrics: list[str], ok: list[dict], out_dir: Path) -> list[str]:
    if not metrics:
        return []
    head = " | ".join("min" if q == 0 else "max" if q == 1 else f"{100 * q:g} %" for q in QUANTILES)
    out = ["## Metrics (ok runs)", "", f"| metric | n | n/a | {head} |", "|---|---|---|" + "---|" * len(QUANTILES)]
    figures = []
    for m in metrics:
        values = [_num(r.get(f"metric.{m}")) for r in ok]
        present = [v for v in values if v is not None]
        qs = quantiles(present)
        out.append(f"| `{m}` | {len(present)} | {len(values) - len(present)} | "
                   + " | ".join(_fmt(q) for q in qs) + " |")
        path = _histogram(out_dir / f"report-hist-{_slug(m)}.png", m, ok)
        if path is not None:
            figures.append(f"![{m}]({path.name})")
    return [*out, "", *figures, ""]


def _worst_section(study: Study, rows: list[dict]) -> list[str]:
    metric, worst = _worst(study, rows)
    if not worst:
        return []
    order = study.config.report.worst.order
    by = f"unsuccessful first, then by {'largest' if order == 'max' else 'smallest'} `{metric}`" if metric else ""
    out = ["## Worst runs", "", f"{by} (n/a counts as worst). Each line repeats its run bit for bit.", ""]
    for r in worst:
        value = _fmt(r.get(f"metric.{metric}")) if metric else ""
        params = ", ".join(f"{k[6:]} = {_fmt(v)}" for k, v in r.items() if k.startswith("param.") and v is not None)
        out += [f"- run {r['run']}: success {_fmt(r['success'])}" + (f", {metric} = {value}" if metric else "")
                + f"; {params}", "", "  ```", f"  {r['command']}", "  ```"]
    return [*out, ""]
