"""Accuracy sweep of the shape pipeline on synthetic photos -> bench/shape_accuracy.json.

PGF exact-match rate and SAR error (maximum axis length from the sub-pixel polygon, and the
pixel Feret max it replaced) against particle size in pixels, noise level and blur; the
smooth-outline rule (PGF = inf) on disks, ellipses and 8-10-gons; the sample -> refit round
trip of the built-in fits over many seeds, and the spread of the 19.0 mm SAR refit against
sample size; the photo pipeline's PGF on projections of generated clumps against the clump
generator's own measure_pgf; touching particles (clusters of 2-5 convex polygons, contacts up
to a third of the smaller perimeter) and realistic photos (notches, rough edges, uneven
lighting, shadows): recovered as one particle, merged, over-split, PGF exact / within one
edge, area and Feret errors, against the number of touching neighbours and the contact.

    python bench/shape_accuracy.py [--quick] [--only touching,pgf_sweep,...]

``--only`` re-runs the named sections and keeps the others from the existing JSON.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from lmpdem.shape.indices import max_axis, measure
from lmpdem.shape.polygon import DPParams, fit_polygon
from lmpdem.shape.segment import SegmentParams, segment
from lmpdem.shape.split import SplitParams
from lmpdem.shape.stats import fit_samples, published_statistics, sample_pgf, sample_sar
from lmpdem.shape.synth import (
    clump_projection_photo,
    grid_photo,
    polygon_photo,
    random_convex_polygon,
)
from lmpdem.shape.synth_real import Realism, cluster_photo, match_particles

REALISTIC = Realism(notch_prob=0.3, rough_frac=0.004, lighting=0.25, shade=0.3, shadow_px=6.0)
NOTCHED = Realism(notch_prob=1.0, rough_frac=0.004, lighting=0.25, shade=0.3, shadow_px=6.0)


def _rate(xs) -> float | None:
    return float(np.mean(xs)) if len(xs) else None


def touching_sweep(n_photos: int, cluster_sizes: tuple[int, int], realism: Realism | None,
                   neck_ratio: float, label: str, seed: int = 500,
                   clusters_per_photo: int = 6, method: str = "defects") -> dict:
    """Clusters of touching polygons: how each drawn particle was recovered (split by
    ``method``; ``neck_ratio`` is the watershed's)."""
    rng = np.random.default_rng(seed)
    params = SegmentParams(split=SplitParams(method=method, neck_ratio=neck_ratio))
    recs = []
    n_split_objects = 0
    for _ in range(n_photos):
        sizes = [int(k) for k in rng.integers(cluster_sizes[0], cluster_sizes[1] + 1,
                                              clusters_per_photo)]
        img, truth = cluster_photo(sizes, rng, size_px=150.0, realism=realism)
        seg = segment(img, params)
        n_split_objects += seg.n_split_objects
        for m in match_particles(seg.particles, truth, img.shape):
            e = m.truth.extra
            rec = {"outcome": m.outcome, "neighbours": e["neighbours"], "notched": e["notched"],
                   "contact_frac": e["contact_frac"], "n_edges": m.truth.n_edges}
            if m.outcome == "one":
                b = seg.particles[m.blob]
                f = fit_polygon(b.contour)
                fmax = measure(b.contour, b.area_px, 1.0)["feret_max_mm"]
                rec.update(pgf=f.pgf, area_err=b.area_px / e["area_px"] - 1.0,
                           feret_err=fmax / m.truth.feret_max_px - 1.0)
            recs.append(rec)

    def summary(rs: list[dict]) -> dict:
        one = [r for r in rs if r["outcome"] == "one"]
        convex = [r for r in one if not r["notched"]]
        d_pgf = [r["pgf"] - r["n_edges"] for r in convex]
        return {
            "n": len(rs),
            "one": _rate([r["outcome"] == "one" for r in rs]),
            "merged": int(sum(r["outcome"] == "merged" for r in rs)),
            "over_split": int(sum(r["outcome"] == "over_split" for r in rs)),
            "lost": int(sum(r["outcome"] == "lost" for r in rs)),
            "n_pgf": len(convex),
            "pgf_exact": _rate([d == 0 for d in d_pgf]),
            "pgf_within_1": _rate([abs(d) <= 1 for d in d_pgf]),
            "pgf_mean_diff": _rate([d for d in d_pgf if np.isfinite(d)]),
            "area_abs_err_mean": _rate([abs(r["area_err"]) for r in one]),
            "area_abs_err_p95": float(np.percentile([abs(r["area_err"]) for r in one], 95))
            if one else None,
            "feret_abs_err_mean": _rate([abs(r["feret_err"]) for r in one]),
            "feret_abs_err_p95": float(np.percentile([abs(r["feret_err"]) for r in one], 95))
            if one else None,
        }

    row = {"label": label, "method": method, "seed": seed,
           "neck_ratio": neck_ratio if method == "watershed" else None, "n_photos": n_photos,
           "cluster_sizes": list(cluster_sizes), "size_px": 150.0,
           "realism": None if realism is None else {k: getattr(realism, k) for k in (
               "notch_prob", "rough_frac", "lighting", "shade", "shadow_px")},
           "n_split_objects": n_split_objects, "all": summary(recs),
           "by_neighbours": {}, "by_contact_frac": {}}
    for k in sorted({r["neighbours"] for r in recs}):
        key = str(k) if k < 3 else "3+"
        rs = [r for r in recs if (r["neighbours"] == k if k < 3 else r["neighbours"] >= 3)]
        row["by_neighbours"][key] = summary(rs)
    for lo, hi in ((0.0, 0.1), (0.1, 0.2), (0.2, 0.34)):
        rs = [r for r in recs if r["neighbours"] > 0 and lo <= r["contact_frac"] < hi]
        row["by_contact_frac"][f"{lo:g}-{hi:g}"] = summary(rs)
    a = row["all"]
    print(f"{label} ({method}): n {a['n']} one {a['one']:.3f} merged {a['merged']} "
          f"over-split {a['over_split']} lost {a['lost']} | PGF exact {a['pgf_exact']:.3f} "
          f"within 1 {a['pgf_within_1']:.3f} | area {a['area_abs_err_mean']:.4f} "
          f"Feret {a['feret_abs_err_mean']:.4f}")
    return row


def touching_cases(quick: bool) -> list[dict]:
    n = 3 if quick else 10
    ws = {"method": "watershed"}
    return [
        touching_sweep(n, (2, 5), None, 0.85, "touching convex"),
        touching_sweep(n, (1, 1), REALISTIC, 0.85, "isolated realistic", clusters_per_photo=16),
        touching_sweep(n, (1, 1), NOTCHED, 0.85, "isolated notched", clusters_per_photo=16),
        touching_sweep(n, (1, 5), REALISTIC, 0.85, "mixed realistic"),
        touching_sweep(n, (2, 5), None, 0.85, "touching convex", **ws),
        touching_sweep(n, (1, 1), REALISTIC, 0.85, "isolated realistic", clusters_per_photo=16,
                       **ws),
        touching_sweep(n, (1, 5), REALISTIC, 0.85, "mixed realistic", **ws),
    ]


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
                ok, by_n, ferr, aerr, n_smooth = 0, {}, [], [], 0
                for b in seg.particles:
                    t = truth[int(np.argmin(((tc - np.array(b.centroid_px)) ** 2).sum(1)))]
                    f = fit_polygon(b.contour)
                    hit = f.pgf == t.n_edges  # a polygon read as smooth (PGF = inf) is a miss
                    n_smooth += f.smooth
                    ok += hit
                    by_n.setdefault(t.n_edges, []).append(hit)
                    fmax = measure(b.contour, b.area_px, 1.0)["feret_max_mm"]
                    ferr.append(fmax / t.feret_max_px - 1)
                    aerr.append(max_axis(fmax, f.max_axis_px, f.smooth)[0] / t.feret_max_px - 1)
                sferr, ferr = np.array(ferr), np.abs(ferr)
                saerr, aerr = np.array(aerr), np.abs(aerr)
                row = {
                    "size_px": size, "noise_sigma_grey": noise, "blur_sigma_px": blur,
                    "contrast_grey": 160, "n_found": len(seg.particles), "n_drawn": n_particles,
                    "pgf_exact": ok / max(len(seg.particles), 1),
                    "pgf_exact_by_edges": {str(k): float(np.mean(v))
                                           for k, v in sorted(by_n.items())},
                    "n_read_smooth": int(n_smooth),
                    # SAR = max axis / given thickness: its error is the max axis error.
                    # max axis = sub-pixel polygon (what SAR uses now)
                    "sar_abs_err_max": float(aerr.max()),
                    "sar_abs_err_p95": float(np.percentile(aerr, 95)),
                    "sar_within_3pct": float((aerr < 0.03).mean()),
                    "sar_rel_err_mean": float(saerr.mean()),
                    # the pixel Feret max (what SAR used before; still the feret_max column)
                    "feret_sar_abs_err_max": float(ferr.max()),
                    "feret_sar_abs_err_p95": float(np.percentile(ferr, 95)),
                    "feret_sar_within_3pct": float((ferr < 0.03).mean()),
                    "feret_sar_rel_err_mean": float(sferr.mean()),
                }
                print(f"size {size:4.0f} px noise {noise:4.1f} blur {blur:3.1f}: PGF exact "
                      f"{row['pgf_exact']:.3f} (smooth {n_smooth})  "
                      f"SAR<3% {row['sar_within_3pct']:.3f} "
                      f"max {row['sar_abs_err_max']:.4f} | "
                      f"pixel Feret {row['feret_sar_within_3pct']:.3f} "
                      f"max {row['feret_sar_abs_err_max']:.4f}")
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
            print(f"refit {kind} {lower:5g}: w sd {row['w_rel_err_sd']:.3f} "
                  f"pass {row['pass_rate_5pct']:.3f}")
            out.append(row)
    return out


def _circle(n: int = 720) -> np.ndarray:
    t = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return np.c_[np.cos(t), np.sin(t)]


SMOOTH_KINDS = ("disk", "ellipse 1.5", "ellipse 2", "ellipse 3", "8-gon", "9-gon", "10-gon",
                "regular 8-gon", "regular 10-gon")


def smooth_sweep(n_each: int, cases, seed: int = 7) -> list[dict]:
    """Fraction read as smooth (PGF = inf) per shape kind, size, noise, blur."""
    out = []
    for size, noise, blur in cases:
        rng = np.random.default_rng(seed)
        row = {"size_px": size, "noise_sigma_grey": noise, "blur_sigma_px": blur, "n_each": n_each,
               "inf_fraction": {}, "rms_px_range": {}, "pgf_exact_of_polygons": {}}
        for kind in SMOOTH_KINDS:
            infs, rms, exact = [], [], []
            for _ in range(n_each):
                if kind == "disk":
                    p = _circle()
                elif kind.startswith("ellipse"):
                    p = _circle() * [1.0, 1.0 / float(kind.split()[1])]
                else:
                    k = int(kind.split()[-1].split("-")[0])
                    p = random_convex_polygon(k, rng, regular=kind.startswith("regular"))
                side = int(size * 1.6)
                img, _ = polygon_photo([p], [(side / 2, side / 2)], size, (side, side), rng,
                                       noise_sigma=noise, blur_sigma_px=blur)
                (b,) = segment(img).particles
                f = fit_polygon(b.contour)
                infs.append(f.smooth)
                rms.append(f.smooth_rms_px)
                if kind.endswith("gon"):
                    exact.append(f.pgf == len(p))
            row["inf_fraction"][kind] = float(np.mean(infs))
            row["rms_px_range"][kind] = [float(min(rms)), float(max(rms))]
            if exact:
                row["pgf_exact_of_polygons"][kind] = float(np.mean(exact))
        print(f"smooth rule size {size} noise {noise} blur {blur}: " + ", ".join(
            f"{k} {v:.2f}" for k, v in row["inf_fraction"].items()))
        out.append(row)
    return out


def refit_vs_n(sieve: float, sizes, n_seeds: int) -> list[dict]:
    """Spread of the SAR refit of one sieve row against the sample size."""
    f = published_statistics()[sieve].sar
    out = []
    for n in sizes:
        e = []
        for seed in range(n_seeds):
            g = fit_samples(sample_sar(f, n, np.random.default_rng(seed)), "sar")
            e.append((g.xc / f.xc - 1, g.w / f.w - 1))
        e = np.array(e)
        row = {"sieve_mm": sieve, "n_samples": n, "n_seeds": n_seeds,
               "xc_rel_err_sd": float(e[:, 0].std()), "w_rel_err_sd": float(e[:, 1].std()),
               "w_rel_err_mean": float(e[:, 1].mean()),
               "w_pass_rate_5pct": float((np.abs(e[:, 1]) < 0.05).mean()),
               "pass_rate_5pct": float((np.abs(e) < 0.05).all(1).mean())}
        print(f"refit SAR {sieve:g} n {n:6d}: w sd {row['w_rel_err_sd']:.4f} "
              f"pass {row['pass_rate_5pct']:.3f}")
        out.append(row)
    return out


def clump_round_trip(sieves, n_clumps: int, size_px: float = 200.0, seed: int = 1) -> list[dict]:
    """Photo-pipeline PGF of clump projections (from above) vs the generator's measure_pgf."""
    from lmpdem.clumps import CuboidCutGenerator, measure_pgf

    out = []
    hull = DPParams(convex_hull=True)
    no_split = SegmentParams(split=SplitParams(enabled=False))
    for sieve in sieves:
        gen = CuboidCutGenerator(sieve, seed=seed)
        recs = []
        n_cut = 0
        for i in range(n_clumps):
            c = gen.clump(i)
            xy = c.centres[:, :2]
            d = xy[:, None] - xy[None]
            F = float(np.sqrt((d**2).sum(-1)).max() + 2 * c.radii.max())
            img = clump_projection_photo(c.centres, c.radii, size_px / F, np.random.default_rng(i),
                                         noise_sigma=5.0, blur_sigma_px=1.0)
            parts = segment(img).particles
            n_cut += len(parts) > 1
            if len(parts) > 1:  # one clump by construction: the PGF read without the split
                parts = segment(img, no_split).particles
            (b,) = parts
            recs.append((measure_pgf(c), c.drawn["PGF"], fit_polygon(b.contour).pgf,
                         fit_polygon(b.contour, hull).pgf))
        r = np.array(recs, float)
        row = {"sieve_mm": sieve, "n_clumps": n_clumps, "size_px": size_px, "seed": seed,
               "mean_pgf_measure_pgf": float(r[:, 0].mean()),
               "mean_pgf_drawn": float(r[:, 1].mean()),
               "measure_pgf_equals_drawn": float((r[:, 0] == r[:, 1]).mean()),
               "n_split_by_default": n_cut}
        for j, name in ((2, "outline"), (3, "hull")):
            fin = np.isfinite(r[:, j])
            row[name] = {
                "equal_measure_pgf": float((r[:, j] == r[:, 0]).mean()),
                "within_1_of_measure_pgf": float((np.abs(r[:, j] - r[:, 0]) <= 1).mean()),
                "equal_drawn": float((r[:, j] == r[:, 1]).mean()),
                "mean_pgf": float(r[fin, j].mean()), "n_inf": int((~fin).sum()),
                "mean_diff_vs_measure_pgf": float((r[fin, j] - r[fin, 0]).mean()),
            }
        print(f"clumps {sieve:g}: measure_pgf {row['mean_pgf_measure_pgf']:.2f}; photo outline "
              f"{row['outline']['mean_pgf']:.2f} (= {row['outline']['equal_measure_pgf']:.2f}), "
              f"hull {row['hull']['mean_pgf']:.2f} (= {row['hull']['equal_measure_pgf']:.2f}, "
              f"+-1 {row['hull']['within_1_of_measure_pgf']:.2f})")
        out.append(row)
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).with_name("shape_accuracy.json")))
    ap.add_argument("--only", default="", help="comma-separated sections to re-run")
    a = ap.parse_args()
    t0 = time.time()
    n = 40 if a.quick else 120
    sections = {
        "pgf_sweep": lambda: pgf_sweep(n, (60, 100, 150, 200, 300), (2.0, 5.0, 10.0, 20.0),
                                       (1.0,)),
        "blur_sweep": lambda: pgf_sweep(n, (150,), (5.0,), (0.5, 1.0, 2.0, 3.0)),
        "smooth_rule": lambda: smooth_sweep(4 if a.quick else 12, [
            (60, 5.0, 1.0), (100, 5.0, 1.0), (150, 5.0, 1.0), (150, 20.0, 1.0), (150, 5.0, 2.0),
            (200, 5.0, 1.0), (300, 5.0, 1.0)]),
        "refit": lambda: refit_sweep(50 if a.quick else 200),
        "refit_19mm_sar_vs_n": lambda: refit_vs_n(19.0, (500, 1000, 2000, 5000, 10000, 20000),
                                                  50 if a.quick else 200),
        "clump_projection_pgf": lambda: clump_round_trip((4.75, 13.2, 26.5),
                                                         15 if a.quick else 60),
        "touching": lambda: touching_cases(a.quick),
    }
    only = [x for x in a.only.split(",") if x]
    unknown = [x for x in only if x not in sections]
    if unknown:
        raise SystemExit(f"--only {','.join(unknown)}: unknown; allowed: {', '.join(sections)}")
    out = Path(a.out)
    doc = json.loads(out.read_text()) if only and out.is_file() else {}
    doc["what"] = ("synthetic convex polygons, 3-10 edges, half regular, random rotation; "
                   "grid_photo(); noise sigma and contrast in 8-bit grey levels; touching: "
                   "synth_real.cluster_photo(), 150 px, contacts up to 1/3 of the smaller "
                   "perimeter (capped by the shorter edge)")
    for name, run in sections.items():
        if not only or name in only:
            doc[name] = run()
    doc["seconds" if not only else f"seconds_{'+'.join(only)}"] = time.time() - t0
    out.write_text(json.dumps(doc, indent=2))
    print("wrote", out)


if __name__ == "__main__":
    main()
