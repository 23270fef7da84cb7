"""Clumps per second per sieve group at the default r_e (1.25 mm); writes bench/clumps.json.

Also the round trip (measured mean PGF / SAR against the target distributions, 200 clumps per
sieve) at the default r_e and, with ``--fine``, at r_e = lower sieve / 12.

    python bench/bench_clumps.py [--count 200] [--fine]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

import numpy as np

from lmpdem.clumps import CuboidCutGenerator, measure_pgf, measure_sar
from lmpdem.shape.stats import published_statistics, sample_pgf, sample_sar


def one(sieve: float, r_e: float, count: int) -> dict:
    st = published_statistics()[sieve]
    g = CuboidCutGenerator(sieve, r_e_m=r_e, seed=1)
    t0 = time.perf_counter()
    cs = g.generate(count)
    dt = time.perf_counter() - t0
    rng = np.random.default_rng(0)
    pgf_t = float(sample_pgf(st.pgf, 100_000, rng).mean())
    sar_t = float(sample_sar(st.sar, 100_000, rng).mean())
    pgf = np.array([measure_pgf(c) for c in cs])
    sar = np.array([measure_sar(c) for c in cs])
    return {
        "sieve_mm": sieve, "r_e_mm": r_e * 1e3, "count": count, "seconds": dt,
        "clumps_per_s": count / dt, "mean_spheres": float(np.mean([c.n_spheres for c in cs])),
        "rejection_rate": g.report.rejection_rate, "rejected": dict(g.report.rejected),
        "pgf_target_mean": pgf_t, "pgf_measured_mean": float(pgf.mean()),
        "pgf_measured_sd": float(pgf.std()), "pgf_drawn_mean": float(np.mean([c.drawn["PGF"] for c in cs])),
        "pgf_exact_fraction": float(np.mean(pgf == [c.drawn["PGF"] for c in cs])),
        "sar_target_mean": sar_t, "sar_measured_mean": float(sar.mean()),
        "sar_measured_sd": float(sar.std()), "sar_rel_error": float(sar.mean() / sar_t - 1),
    }


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--fine", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).with_name("clumps.json")))
    a = ap.parse_args()
    rows = []
    for sieve in sorted(published_statistics()):
        for r_e in [1.25e-3] + ([sieve * 1e-3 / 12] if a.fine else []):
            r = one(sieve, r_e, a.count)
            rows.append(r)
            print(f"{sieve:5g} mm r_e {r['r_e_mm']:.2f} mm: {r['clumps_per_s']:6.1f} clumps/s, "
                  f"{r['mean_spheres']:6.0f} spheres, reject {r['rejection_rate']:.1%}, PGF "
                  f"{r['pgf_measured_mean']:.2f} vs {r['pgf_target_mean']:.2f}, SAR "
                  f"{r['sar_measured_mean']:.3f} vs {r['sar_target_mean']:.3f}", flush=True)
    Path(a.out).write_text(json.dumps({"machine": platform.platform(), "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
