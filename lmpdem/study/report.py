"""Reports of studies: plain-text tables, CSV, JSON and figures.

Error against run time: :func:`write_errortime` (``errortime.{json,csv,png}``),
:func:`errortime_table` (with the noise floor, each deviation over it, and the zero limit),
:func:`plot_errortime` (deviation against wall time per ladder, tolerance and noise bands).
Sweeps and studies over specimens: :func:`write_sweep` (``sweep.{json,csv,png}``),
:func:`sweep_table`, :func:`plot_sweep` (mean and 95 % CI per setting).
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import Any

from ..runfolder import COMPLETE, save_figure_atomic, write_atomic
from .convergence import NOISE_STEP
from .errortime import ErrorTimeStudy, default_metrics
from .points import Point, fmt_value
from .sweep import SweepStudy, reached_stop

# ----------------------------------------------------------------------------- errortime

def write_errortime(st: ErrorTimeStudy, out: str | Path,
                    stem: str = "errortime") -> dict[str, Path]:
    """Write ``<stem>.json``, ``<stem>.csv`` and ``<stem>.png`` into ``out``."""
    out = Path(out)
    data = st.to_dict()
    paths = {"json": out / f"{stem}.json", "csv": out / f"{stem}.csv", "png": out / f"{stem}.png"}
    write_atomic(paths["json"], json.dumps(data, indent=2, default=_json_default) + "\n")
    write_atomic(paths["csv"], _csv(data["rows"], st.metrics))
    plot_errortime(st, paths["png"])
    return paths


def _json_default(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    try:
        return float(o)
    except (TypeError, ValueError):
        return str(o)


def _csv(rows: list[dict[str, Any]], metrics: Sequence[str]) -> str:
    cols = ["ladder", "value", "folder", "status", "reference", "wall_s", "atom_steps",
            "atom_steps_per_s", "steps", "n_atoms", "timestep_s", *metrics,
            *[f"deviation_{m}" for m in metrics], *[f"noise_floor_{m}" for m in metrics],
            *[f"deviation_over_noise_{m}" for m in metrics],
            *[f"within_noise_{m}" for m in metrics], "inertial_number", "quasi_static"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        flat = dict(r)
        for m in metrics:
            for k in ("deviation", "noise_floor", "deviation_over_noise", "within_noise"):
                flat[f"{k}_{m}"] = (r.get(k) or {}).get(m)
        w.writerow(["" if flat.get(c) is None else (f"{flat[c]:.6g}" if isinstance(flat[c], float)
                                                     else flat[c]) for c in cols])
    return buf.getvalue()


def plot_errortime(st: ErrorTimeStudy, path: Path) -> None:
    """Deviation (%) against LAMMPS wall time, one panel per ladder, the tolerance band shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(st.ladders))
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, n, figsize=(max(6.0, 4.2 * n), 4.0), squeeze=False)
    for ax, lad in zip(axes[0], st.ladders, strict=False):
        xs, ys, labels = [], [], []
        for p, v in zip(st.ladder_points(lad.key), lad.values, strict=False):
            dev = st.deviations.get(f"{lad.key}:{p.name}", {}).get(st.metrics[0])
            if p.status != COMPLETE or dev is None:
                continue
            xs.append(p.wall_s)
            ys.append(100 * dev)
            labels.append(fmt_value(v))
        ax.axhspan(-100 * st.tolerance, 100 * st.tolerance, color="0.9", zorder=0,
                   label=f"tolerance +/-{100 * st.tolerance:g} %")
        floor = st.floor_of(lad.key, st.metrics[0])
        if floor is not None:
            nf = st.noise[lad.key]
            ax.axhspan(-100 * floor, 100 * floor, color="tab:orange", alpha=0.35, zorder=1,
                       label=f"noise floor +/-{100 * floor:.2g} % ({len(nf.deviations)} runs)")
        ax.plot(xs, ys, "o-", color="k", zorder=3)
        for x, y, lab in zip(xs, ys, labels, strict=False):
            mark = " *" if fmt_value(st.recommended.get(lad.key)) == lab else ""
            ax.annotate(lab + mark, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        if xs and min(xs) > 0:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels overlap on short spans
            ax.set_xticks(xs, [f"{x:.3g}" for x in xs])  # ticks at the measured run times
        ax.set_title(lad.key, fontsize=10)
        ax.set_xlabel("LAMMPS wall time (s)")
        ax.set_ylabel(f"deviation of {st.metrics[0]} (%)")
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{st.scene}: error against run time\n(grey band: +/-{100 * st.tolerance:g} %, "
                 "orange: noise floor, * recommended)", fontsize=10)
    fig.tight_layout()
    save_figure_atomic(fig, path)


def errortime_table(st: ErrorTimeStudy) -> str:
    """A plain-text table of the study (one line per ladder point; ``/noise`` is
    ``|deviation| / noise floor``, <= 1: indistinguishable from the reference), then per
    ladder its noise floor and zero limit."""
    m0 = st.metrics
    head = f"{'ladder':<16} {'value':>8} {'status':<9} {'wall s':>8} {'atom-steps/s':>13} " + \
        " ".join(f"{m:>16} {'dev %':>7} {'/noise':>6}" for m in m0)
    lines = [head, "-" * len(head)]
    for lad in st.ladders:
        for p, v in zip(st.ladder_points(lad.key), lad.values, strict=False):
            is_ref = st.references.get(lad.key) == p.name
            ref = " (ref)" if is_ref else ""
            chosen = fmt_value(st.recommended.get(lad.key)) == fmt_value(v)
            rec = " <- recommended" if chosen else ""
            within = [st.within_noise(lad.key, p.name, m) for m in m0]
            noise = " (within noise)" if not is_ref and within and all(within) else ""
            cells = []
            for m in m0:
                val = p.values.get(m)
                dev = st.deviations.get(f"{lad.key}:{p.name}", {}).get(m)
                dev_text = f"{100 * dev:+.2f}" if dev is not None else "-"
                cells.append(f"{_num(val):>16} {dev_text:>7} "
                             f"{_ratio(st, lad.key, p.name, m):>6}")
            lines.append(f"{lad.key:<16} {fmt_value(v):>8} {p.status:<9} {_num(p.wall_s):>8} "
                         f"{_num(p.atom_steps_per_s):>13} " + " ".join(cells) + ref + noise
                         + rec)
        lines += _noise_lines(st, lad.key) + _zero_limit_lines(st, lad.key)
    if st.recommended:
        lines.append(f"recommended (error <= {100 * st.tolerance:g} %, per ladder): "
                     + ", ".join(f"{k}={fmt_value(v)}" for k, v in st.recommended.items()))
        est = ", ".join(f"{m} {100 * d:.2f} %" for m, d in st.recommended_estimate.items())
        lines.append(f"  summed deviations of the chosen points: {est}")
    if st.verification:
        v = st.verification
        devs = ", ".join(f"{m} {100 * d:+.2f} %" if d is not None else f"{m} -"
                         for m, d in v["deviation"].items())
        lines.append(f"  verification run {v['folder']} ({v['status']}): {devs} against "
                     f"{v['reference_folder']}; {_num(v['wall_s'])} s, "
                     f"{_num(v['speedup_vs_reference'])}x fewer atom-steps")
    lines += [f"note: {n}" for n in st.notes]
    return "\n".join(lines)


def _ratio(st: ErrorTimeStudy, key: str, name: str, metric: str) -> str:
    r = st.deviation_over_noise(key, name, metric)
    if r is not None:
        return f"{r:.2g}"
    within = st.within_noise(key, name, metric)  # a floor of 0: only an equal value is within
    return "-" if within is None else ("0" if within else "inf")


def _noise_lines(st: ErrorTimeStudy, key: str) -> list[str]:
    nf = st.noise.get(key)
    if nf is None:
        return []
    ks = ", ".join(f"{p.value:+d}" for p in nf.runs)
    done = len(nf.deviations)
    head = (f"  noise floor of {key}: {done} of {len(nf.runs)} runs of {nf.reference} with "
            f"{nf.key} x (1 + k {NOISE_STEP:g}), k = {ks}: ")
    cells = [f"{m} {100 * f:.3g} % (std {_pct(nf.std.get(m))})" if f is not None else f"{m} -"
             for m, f in nf.floor.items()] or ["-"]
    return [head + ", ".join(cells)]


def _zero_limit_lines(st: ErrorTimeStudy, key: str) -> list[str]:
    recs = st.zero_limits.get(key)
    if not recs:
        return []
    lines = [f"  zero limit ({key} -> 0, f = f0 + c {key}^p, Richardson):"]
    for m, r in recs.items():
        used = ", ".join(f"{x:g}" for x in r["x"])
        if r["resolved"]:
            caveat = "" if r["noise_checked"] else " (noise floor not measured: not checked)"
            err = r["reference_error"]
            lines.append(f"    {m}: f0 = {r['f0']:.4g}, p = {r['p']:.3g} ({r['method']}, "
                         f"{key} {used}); reference error "
                         f"{'-' if err is None else f'{100 * err:+.2f} %'}{caveat}")
        else:
            lines.append(f"    {m}: not resolved: {r['reason']}")
    return lines


def _pct(x: float | None) -> str:
    return "-" if x is None else f"{100 * x:.3g} %"


def _num(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    if not math.isfinite(x):
        return "-"
    return f"{x:.4g}"


# ----------------------------------------------------------------------------- sweep

def sweep_table(st: SweepStudy, metrics: Sequence[str] | None = None) -> str:
    """A plain-text table: one line per combination, mean +/- 95 % CI of each metric."""
    mets = list(metrics or default_metrics(st.scene, next(
        (p.values for p in st.points if p.status == COMPLETE), None)))
    lines = [f"{'setting':<32} {'n':>3} "
             + " ".join(f"{m + ' mean +/- CI95 (std)':>44}" for m in mets)]
    for g in st.groups:
        setting = ", ".join(f"{k}={fmt_value(v)}" for k, v in g["setting"].items()) or "base"
        cells = []
        for m in mets:
            s = g["stats"].get(m, {})
            cells.append(f"{_num(s.get('mean')):>14} +/- {_num(s.get('ci95')):>10} "
                         f"({_num(s.get('std')):>10})")
        left_out = g.get("unfinished_seeds") or []
        note = "" if not left_out else (
            f"  ({len(left_out)} at strain cap, seeds {', '.join(map(str, left_out))}: "
            + ("included)" if g.get("unfinished_included") else "left out)"))
        n = g.get("in_statistics", g["complete"])
        lines.append(f"{setting:<32} {n:>3} " + " ".join(f"{c:>44}" for c in cells) + note)
    return "\n".join(lines)


def write_sweep(st: SweepStudy, out: str | Path, stem: str = "sweep",
                metrics: Sequence[str] | None = None) -> dict[str, Path]:
    """Write ``<stem>.json``, ``<stem>.csv`` (one line per run) and ``<stem>.png`` (error bars)."""
    out = Path(out)
    data = st.to_dict()
    mets = list(metrics or default_metrics(st.scene, next(
        (p.values for p in st.points if p.status == COMPLETE), None)))
    paths = {"json": out / f"{stem}.json", "csv": out / f"{stem}.csv", "png": out / f"{stem}.png"}
    write_atomic(paths["json"], json.dumps(data, indent=2, default=_json_default) + "\n")
    keys = [v.key for v in st.vary]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["folder", *keys, st.seed_key, "status", "reached_stop", "wall_s", *mets])
    for p in st.points:
        w.writerow([p.name, *[p.changes.get(k) for k in keys], p.seed, p.status,
                    reached_stop(p) if p.status == COMPLETE else "", _num(p.wall_s),
                    *[_num(p.values.get(m)) for m in mets]])
    write_atomic(paths["csv"], buf.getvalue())
    plot_sweep(st, paths["png"], mets[0])
    return paths


def _unit(metric: str) -> tuple[float, str]:
    """Scale and label of a metric for a plot: stresses and moduli in MPa."""
    if metric.endswith("_Pa"):
        return 1e-6, metric[:-3].replace("_", " ") + " (MPa)"
    return 1.0, metric.replace("_", " ")


def plot_sweep(st: SweepStudy, path: Path, metric: str) -> None:
    """Mean and 95 % CI of ``metric`` for each combination (error bars), stresses in MPa; a
    bar of a quantity that cannot be negative is cut at zero (said on the plot); runs left out
    of the statistics (strain cap before the post-peak drop) are shown as open circles."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    scale, ylabel = _unit(metric)
    labels, means, lows, highs, ns, left_out = [], [], [], [], [], []
    for g in st.groups:
        s = g["stats"].get(metric, {})
        if s.get("mean") is None:
            continue
        labels.append(", ".join(fmt_value(v) for v in g["setting"].values()) or "base")
        m, ci = s["mean"] * scale, (s["ci95"] or 0.0) * scale
        means.append(m)
        lows.append(min(ci, m) if m >= 0 else ci)
        highs.append(ci)
        ns.append(s["n"])
        shown_apart = not g.get("unfinished_included")  # else they are in the mean already
        left_out.append([p.values.get(metric) for p in st.points
                         if shown_apart and p.status == COMPLETE and not reached_stop(p)
                         and all(p.changes.get(k) == v for k, v in g["setting"].items())])
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(labels) + 2), 3.8))
    ax.errorbar(range(len(means)), means, yerr=[lows, highs], fmt="o", color="k", capsize=4,
                label="mean, 95 % CI")
    for i, (m, n) in enumerate(zip(means, ns, strict=True)):  # runs behind each point
        ax.annotate(f"n={n}" + ("" if n > 1 else " (no CI)"), (i, m), textcoords="offset points",
                    xytext=(6, -3), fontsize=8)
    shown = False
    for i, vals in enumerate(left_out):
        ys = [v * scale for v in vals if isinstance(v, (int, float))]
        if ys:
            ax.plot([i] * len(ys), ys, "o", mfc="none", color="r",
                    label=None if shown else "at strain cap (left out)")
            shown = True
    if any(lo < hi for lo, hi in zip(lows, highs, strict=True)):
        ax.text(0.01, 0.01, "CI bars cut at zero", transform=ax.transAxes, fontsize=7)
    ax.set_xticks(range(len(labels)), labels, rotation=20, fontsize=8)
    ax.set_xlabel(", ".join(v.key for v in st.vary) or "replicates")
    ax.set_ylabel(ylabel)
    ax.set_ylim(bottom=min(0.0, *(m - lo for m, lo in zip(means, lows, strict=True)))
                if means else 0.0)
    ax.set_title(f"{st.scene}: {', '.join(v.key for v in st.vary) or 'replicates'} "
                 f"(seeds {', '.join(map(str, st.seeds))})", fontsize=10)
    ax.legend(fontsize=7, loc="best")
    fig.tight_layout()
    save_figure_atomic(fig, path)


def point_record(p: Point) -> dict[str, Any]:
    """The dataclass fields of a point as a dict (for scripts)."""
    return asdict(p)
