"""Packing study (docs/method.md s. 7): porosity against SAR (triaxial: spheres vs ellipsoid
clumps 1.5-3.5) and against PGF (biaxial: disks vs polygon clumps 4-8), replicates over seeds.

Not part of the test suite. Run:

    .venv/bin/python bench/packing_study.py --seeds 5 --workers 2

Writes ``bench/packing_study.json`` (every run's values, mean, std and 95 % CI per case, the
trend statements with their numbers) and ``bench/packing_study.png``. The scale (specimen and
body sizes, strain rate) is in the JSON; ``--scale method`` uses the method's 100 x 200 mm
specimen (hours on 2 cores).
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SARS = (1.5, 2.0, 2.5, 3.0, 3.5)
PGFS = (4, 5, 6, 7, 8)
T95 = {2: 12.71, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306, 10: 2.262}

SCALES = {
    # small: what fits tens of minutes on 2 shared cores
    "small": {"triaxial": {"cylinder_diameter_m": 0.04, "height_m": 0.08, "diameter_m": 0.006,
                           "wall_margin": 1.0, "servo_strain_rate_per_s": 20.0,
                           "initial_solid_fraction": 0.15},
              "biaxial": {"width_m": 0.06, "height_m": 0.12, "diameter_m": 0.008,
                          "wall_margin": 1.0, "servo_strain_rate_per_s": 20.0}},
    "method": {"triaxial": {"cylinder_diameter_m": 0.1, "height_m": 0.2, "diameter_m": 0.01},
               "biaxial": {"width_m": 0.1, "height_m": 0.2, "diameter_m": 0.01}},
}


def cases() -> list[tuple[str, str, dict]]:
    """(scene, case name, shape parameters) of the study."""
    out = [("triaxial", "sphere", {"particle": "sphere"})]
    out += [("triaxial", f"SAR {s:g}", {"particle": "ellipsoid", "sar": s}) for s in SARS]
    out += [("biaxial", "disk", {"particle": "disk"})]
    out += [("biaxial", f"PGF {k}", {"particle": "polygon", "pgf": k}) for k in PGFS]
    return out


def _one(job: tuple[str, str, dict, int, str]) -> dict:
    from lmpdem import runner

    scene, name, params, seed, out = job
    t0 = time.perf_counter()
    want = {**params, "seed": seed}
    try:  # a finished run with the same parameters is reused (the study can be resumed)
        res = runner.Result.load(out)
        if any(res.manifest["parameters"].get(k) != v for k, v in want.items()):
            raise ValueError("other parameters")
    except Exception:  # noqa: BLE001 - missing, incomplete or different: run it
        try:
            res = runner.run(scene, want, out=out, overwrite=True, mode="lmp")
        except Exception as exc:  # noqa: BLE001 - a failed replicate is recorded, not fatal
            return {"scene": scene, "case": name, "seed": seed, "error": str(exc)}
    v = res.values
    frac = v["packing_fraction"] if scene == "triaxial" else v["area_fraction"]
    return {"scene": scene, "case": name, "seed": seed, "porosity": 1.0 - frac,
            "global_porosity": 1.0 - v.get("global_packing_fraction",
                                           v.get("solid_area_fraction", float("nan"))),
            "coordination_number": v["coordination_number"], "equilibrated": v["equilibrated"],
            "pressure_error": v["pressure_error"], "equilibrium_time_s": v["equilibrium_time_s"],
            "n_bodies": v["n_bodies"], "wall_s": time.perf_counter() - t0}


def _stats(xs: list[float]) -> dict:
    a = np.asarray(xs, float)
    n = len(a)
    sd = float(a.std(ddof=1)) if n > 1 else float("nan")
    ci95 = T95.get(n, 1.96) * sd / math.sqrt(n) if n > 1 else float("nan")
    return {"mean": float(a.mean()), "std": sd, "ci95": ci95, "n": n}


def trends(summary: dict) -> dict:
    """The method's three statements, each with the numbers it rests on."""
    ell = [summary[f"SAR {s:g}"]["porosity"] for s in SARS]
    means = np.array([e["mean"] for e in ell])
    slope = float(np.polyfit(SARS, means, 1)[0])
    rises = bool(slope > 0 and means[-1] - means[0] > ell[0]["ci95"] + ell[-1]["ci95"])
    pg = [summary[f"PGF {k}"]["porosity"] for k in PGFS]
    pm = np.array([e["mean"] for e in pg])
    d = np.diff(pm)
    sign_changes = int((np.sign(d[1:]) != np.sign(d[:-1])).sum())
    i_ext = int(np.argmax(np.abs(pm - 0.5 * (pm[0] + pm[-1]))))
    interior = 0 < i_ext < len(PGFS) - 1
    sph = summary["sphere"]["porosity"]
    diffs = {f"SAR {s:g}": summary[f"SAR {s:g}"]["porosity"]["mean"] - sph["mean"] for s in SARS}
    return {
        "porosity_rises_with_SAR": {
            "holds": rises, "linear_slope_per_unit_SAR": slope,
            "means": dict(zip([f"{s:g}" for s in SARS], means.tolist(), strict=True)),
            "test": "slope > 0 and (SAR 3.5 - SAR 1.5) larger than the sum of their 95 % CIs"},
        "porosity_depends_on_PGF_non_monotonically": {
            "holds": bool(sign_changes >= 1 and interior),
            "sign_changes_of_successive_differences": sign_changes,
            "means": dict(zip([str(k) for k in PGFS], pm.tolist(), strict=True)),
            "ci95": dict(zip([str(k) for k in PGFS], [e["ci95"] for e in pg], strict=True)),
            "disk": summary["disk"]["porosity"]["mean"],
            "test": "at least one sign change of successive differences, with the extreme "
                    "inside 4-8"},
        "spheres_compact_differently_from_ellipsoids": {
            "sphere_mean": sph["mean"], "sphere_ci95": sph["ci95"],
            "ellipsoid_minus_sphere": diffs,
            "holds": bool(any(abs(v) > sph["ci95"] + summary[k]["porosity"]["ci95"]
                              for k, v in diffs.items()))},
    }


def plot(summary: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4))
    m = [summary[f"SAR {s:g}"]["porosity"] for s in SARS]
    a1.errorbar(SARS, [x["mean"] for x in m], yerr=[x["ci95"] for x in m], fmt="o-", capsize=3,
                label="ellipsoid clumps")
    s = summary["sphere"]["porosity"]
    a1.axhspan(s["mean"] - s["ci95"], s["mean"] + s["ci95"], color="grey", alpha=0.3,
               label="spheres (mean +- 95 % CI)")
    a1.set_xlabel("SAR")
    a1.set_ylabel("porosity (measurement region)")
    a1.set_title("triaxial, 3D")
    a1.legend()
    m = [summary[f"PGF {k}"]["porosity"] for k in PGFS]
    a2.errorbar(PGFS, [x["mean"] for x in m], yerr=[x["ci95"] for x in m], fmt="s-", capsize=3,
                label="polygon clumps")
    s = summary["disk"]["porosity"]
    a2.axhspan(s["mean"] - s["ci95"], s["mean"] + s["ci95"], color="grey", alpha=0.3,
               label="disks (mean +- 95 % CI)")
    a2.set_xlabel("PGF")
    a2.set_ylabel("porosity (area, measurement region)")
    a2.set_title("biaxial, 2D")
    a2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scale", choices=sorted(SCALES), default="small")
    ap.add_argument("--runs", default="runs/packing_study")
    ap.add_argument("--out", default=str(HERE / "packing_study.json"))
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    scale = SCALES[args.scale]
    jobs = [(scene, name, {**scale[scene], **shape}, 1000 + k,
             f"{args.runs}/{name.replace(' ', '')}_s{k}")
            for scene, name, shape in cases() for k in range(args.seeds)]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(_one, jobs))
    summary = {}
    for _, name, _ in cases():
        sel = [r for r in rows if r["case"] == name and "error" not in r]
        summary[name] = {k: _stats([r[k] for r in sel]) for k in
                         ("porosity", "global_porosity", "coordination_number",
                          "equilibrium_time_s", "wall_s")}
        summary[name]["all_equilibrated"] = all(r["equilibrated"] for r in sel)
        summary[name]["failed"] = [r for r in rows if r["case"] == name and "error" in r]
    out = {"scale": args.scale, "parameters": scale, "seeds": args.seeds,
           "gradation": "mono (one size per study; graded runs are possible, not run here)",
           "confining_pressure_Pa": 1e7, "wall_time_s": time.perf_counter() - t0,
           "porosity_definition": "1 - solid fraction of the measurement region (union of "
                                  "spheres / disks, clump overlaps once); global = all solid "
                                  "/ wall-enclosed",
           "summary": summary, "trends": trends(summary), "runs": rows}
    Path(args.out).write_text(json.dumps(out, indent=1))
    plot(summary, Path(args.out).with_suffix(".png"))


if __name__ == "__main__":
    main()
