"""Clumps per second per sieve group at the default r_e; writes bench/clumps.json.

The default r_e is the rule of ``lmpdem.clumps.default_r_e`` (mean opening of the group / 10).
Each row also holds the round trip (measured PGF / SAR of 200 clumps per sieve against the
target distributions: means, widths, goodness of fit) and whether it meets the issue's
targets (|mean PGF - target| <= 0.3, |mean SAR / target - 1| <= 5 %). ``--fine`` adds, per
sieve, the old fixed r_e = 1.25 mm and a finer r_e = mean opening / 14, for the resolution
table of docs/clumps.md. Rates are given per wall-clock second and per CPU second of this
process (the machine may be shared).

    python bench/bench_clumps.py [--count 200] [--fine]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from lmpdem.clumps import CuboidCutGenerator, default_r_e, measure_pgf, measure_sar
from lmpdem.shape.stats import published_statistics, sample_pgf, sample_sar


def one(sieve: float, r_e: float | None, count: int, label: str) -> dict:
    st = published_statistics()[sieve]
    g = CuboidCutGenerator(sieve, r_e_m=r_e, seed=1)
    t0, c0 = time.perf_counter(), time.process_time()
    cs = g.generate(count)
    dt, dc = time.perf_counter() - t0, time.process_time() - c0
    rng = np.random.default_rng(0)
    pgf_s = sample_pgf(st.pgf, 100_000, rng)
    sar_s = np.sort(sample_sar(st.sar, 100_000, rng))
    pgf_t, sar_t = float(pgf_s.mean()), float(sar_s.mean())
    pgf = np.array([measure_pgf(c) for c in cs])
    sar = np.array([measure_sar(c) for c in cs])
    # goodness of fit: total variation distance of the PGF histograms (0 = same, 1 = disjoint)
    # and the Kolmogorov-Smirnov statistic of the SAR distributions
    ks = np.arange(2, 12)
    tv = 0.5 * float(np.abs([np.mean(pgf == k) - np.mean(pgf_s == k) for k in ks]).sum())
    xs = np.sort(sar)
    cdf_t = np.searchsorted(sar_s, xs, side="right") / len(sar_s)
    ks_sar = float(np.max(np.maximum(np.arange(1, len(xs) + 1) / len(xs) - cdf_t,
                                     cdf_t - np.arange(len(xs)) / len(xs))))
    pgf_diff = float(pgf.mean() - pgf_t)
    sar_rel = float(sar.mean() / sar_t - 1)
    return {
        "sieve_mm": sieve, "r_e_rule": label, "r_e_mm": g.r_e * 1e3, "count": count,
        "seconds": dt, "cpu_seconds": dc, "clumps_per_s": count / dt,
        "clumps_per_cpu_s": count / dc,
        "mean_spheres": float(np.mean([c.n_spheres for c in cs])),
        "max_spheres": int(max(c.n_spheres for c in cs)),
        "rejection_rate": g.report.rejection_rate, "rejected": dict(g.report.rejected),
        "lattice_shifted_fraction": float(np.mean([c.drawn["lattice_parity"] != [0, 0, 0]
                                                   for c in cs])),
        "pgf_target_mean": pgf_t, "pgf_target_sd": float(pgf_s.std()),
        "pgf_measured_mean": float(pgf.mean()), "pgf_measured_sd": float(pgf.std()),
        "pgf_diff": pgf_diff,
        "pgf_drawn_mean": float(np.mean([c.drawn["PGF"] for c in cs])),
        "pgf_exact_fraction": float(np.mean(pgf == [c.drawn["PGF"] for c in cs])),
        "pgf_total_variation": tv,
        "sar_target_mean": sar_t, "sar_target_sd": float(sar_s.std()),
        "sar_measured_mean": float(sar.mean()), "sar_measured_sd": float(sar.std()),
        "sar_rel_error": sar_rel, "sar_ks": ks_sar,
        "passes_targets": bool(abs(pgf_diff) <= 0.3 and abs(sar_rel) <= 0.05),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--fine", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).with_name("clumps.json")))
    a = ap.parse_args()
    rows = []
    for sieve in sorted(published_statistics()):
        runs: list[tuple[float | None, str]] = [(None, "default (mean opening / 10)")]
        if a.fine:
            runs += [(1.25e-3, "fixed 1.25 mm"),
                     (default_r_e(sieve, 14.0), "fine (mean opening / 14)")]
        for r_e, label in runs:
            r = one(sieve, r_e, a.count, label)
            rows.append(r)
            print(f"{sieve:5g} mm r_e {r['r_e_mm']:.3f} mm ({label}): "
                  f"{r['clumps_per_s']:6.1f} clumps/s ({r['clumps_per_cpu_s']:6.1f} per CPU s), "
                  f"{r['mean_spheres']:5.0f} spheres, reject {r['rejection_rate']:.1%}, PGF "
                  f"{r['pgf_measured_mean']:.2f} vs {r['pgf_target_mean']:.2f} "
                  f"(TV {r['pgf_total_variation']:.2f}), SAR {r['sar_measured_mean']:.3f} vs "
                  f"{r['sar_target_mean']:.3f} (KS {r['sar_ks']:.2f}) "
                  f"{'ok' if r['passes_targets'] else 'FAILS'}", flush=True)
    Path(a.out).write_text(json.dumps(
        {"machine": platform.platform(), "count": a.count, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
