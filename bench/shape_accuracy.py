"""Accuracy sweep of the shape pipeline on synthetic photos -> bench/shape_accuracy.json.

PGF exact-match rate and Feret/SAR error against particle size in pixels, noise level and
blur; and the sample -> refit round trip of the built-in fits over many seeds.

    python bench/shape_accuracy.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lmpdem.shape.indices import measure
from lmpdem.shape.polygon import fit_polygon
from lmpdem.shape.segment import segment
from lmpdem.shape.stats import fit_samples, published_statistics, sample_pgf, sample_sar
from lmpdem.shape.synth import grid_photo


def pgf_sweep(n_particles: int, sizes, noises, blurs, seed: int = 100) -> list[dict]:
    out = []
    for size in sizes:
        for noise in noises:
            for blur in blurs:
                rng = np.random.default_rng(seed)
                img, truth = grid_photo(n_particles, rng, size_px=size, noise_sigma=noise,
                                        blur_sigma_px=blur)
                seg = segment(img)
                tc = np.array([t.centre_px for t in truth])
                ok, by_n, ferr = 0, {}, []
                for b in seg.particles:
                    t = truth[int(np.argmin(((tc - np.array(b.centroid_px)) ** 2).sum(1)))]
                    hit = fit_polygon(b.contour).n_vertices == t.n_edges
                    ok += hit
                    by_n.setdefault(t.n_edges, []).append(hit)
                    ferr.append(measure(b.contour, b.area_px, 1.0)["feret_max_mm"] / t.feret_max_px - 1)
                ferr = np.abs(ferr)
                row = {
                    "size_px": size, "noise_sigma_grey": noise, "blur_sigma_px": blur,
                    "contrast_grey": 160, "n_found": len(seg.particles), "n_drawn": n_particles,
                    "pgf_exact": ok / max(len(seg.particles), 1),
                    "pgf_exact_by_edges": {str(k): float(np.mean(v)) for k, v in sorted(by_n.items())},
                    # SAR = Feret max / given thickness: its error is the Feret max error
                    "sar_abs_err_max": float(ferr.max()), "sar_abs_err_p95": float(np.percentile(ferr, 95)),
                    "sar_within_3pct": float((ferr < 0.03).mean()),
                }
                print(f"size {size:4.0f} px noise {noise:4.1f} blur {blur:3.1f}: PGF exact "
                      f"{row['pgf_exact']:.3f}  SAR err max {row['sar_abs_err_max']:.4f}")
                out.append(row)
    return out


def refit_sweep(n_seeds: int, n: int = 2000) -> list[dict]:
    out = []
    for kind in ("pgf", "sar"):
        for lower, s in published_statistics().items():
            f = getattr(s, kind)
            errs = []
            for seed in range(n_seeds):
                rng = np.random.default_rng(seed)
                v = sample_pgf(f, n, rng) if kind == "pgf" else sample_sar(f, n, rng)
                g = fit_samples(v, kind)
                errs.append((g.xc / f.xc - 1, g.w / f.w - 1))
            e = np.array(errs)
            row = {"kind": kind, "sieve_mm": lower, "n_samples": n, "n_seeds": n_seeds,
                   "xc_rel_err_sd": float(e[:, 0].std()), "w_rel_err_sd": float(e[:, 1].std()),
                   "xc_rel_err_max": float(np.abs(e[:, 0]).max()),
                   "w_rel_err_max": float(np.abs(e[:, 1]).max()),
                   "pass_rate_5pct": float((np.abs(e) < 0.05).all(1).mean())}
            print(f"refit {kind} {lower:5g}: w sd {row['w_rel_err_sd']:.3f} pass {row['pass_rate_5pct']:.3f}")
            out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).with_name("shape_accuracy.json")))
    a = ap.parse_args()
    t0 = time.time()
    n = 40 if a.quick else 120
    doc = {
        "what": "synthetic convex polygons, 3-10 edges, half regular, random rotation; "
                "grid_photo(); noise sigma and contrast in 8-bit grey levels",
        "pgf_sweep": pgf_sweep(n, (60, 100, 150, 200, 300), (2.0, 5.0, 10.0, 20.0), (1.0,)),
        "blur_sweep": pgf_sweep(n, (150,), (5.0,), (0.5, 1.0, 2.0, 3.0)),
        "refit": refit_sweep(50 if a.quick else 200),
    }
    doc["seconds"] = time.time() - t0
    Path(a.out).write_text(json.dumps(doc, indent=2))
    print("wrote", a.out)


if __name__ == "__main__":
    main()
