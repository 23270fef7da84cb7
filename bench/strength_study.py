"""Strength against gradation (METHOD.md s. 8: AC-16 > AC-20 > AC-25), replicate seeds.

Not part of the test suite. Each (gradation, seed) builds a specimen (``specimen`` scene) and
compresses it (``uniaxial``) to 80 % post-peak; per gradation the mean, std and 95 % CI of
the peak stress (``lmpdem.study.replicate_stats``), then the trend with its numbers.

    .venv/bin/python bench/strength_study.py --seeds 1 2 3            # 50 mm, ~2.5 min per run
    .venv/bin/python bench/strength_study.py --check-only              # build checks only, ~1 min

Shape control (PGF 5-7, SAR 1.75-3.0) is not a parameter of the ``specimen`` scene (its clumps
draw PGF and SAR from the published distributions), so only gradation is varied here.
A (gradation, seed) that the specimen scene refuses is recorded with its message, not
replaced by another seed (no selection of specimens).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from common import machine  # noqa: E402

from lmpdem import runner, study  # noqa: E402
from lmpdem.errors import EngineError, InputError  # noqa: E402

GRADATIONS = ("AC-16", "AC-20", "AC-25")
D_MAX_MM = {"AC-16": 19.0, "AC-20": 26.5, "AC-25": 31.5}


def one(gradation: str, seed: int, size_m: float, uniaxial: dict[str, Any], check_only: bool,
        work: Path, fill_m: float, reuse: bool = True) -> dict[str, Any]:
    spec = {"gradation": gradation, "specimen_diameter_m": size_m, "specimen_height_m": size_m,
            "column_height_m": 2.5 * size_m, "seed": seed, "fill_diameter_m": fill_m}
    row: dict[str, Any] = {"gradation": gradation, "seed": seed, "specimen": spec}
    sdir = work / f"specimen_{gradation}_seed-{seed}"
    try:
        if check_only:
            from lmpdem.runner import make_params
            from lmpdem.scenes import get_scene

            sc = get_scene("specimen")
            sc.prepare(make_params(sc, spec))
            row["status"] = "build check passed"
            return row
        if not (sdir / "result.json").is_file():
            runner.run("specimen", spec, out=sdir, overwrite=True, progress=False)
        udir = work / f"uniaxial_{gradation}_seed-{seed}"
        res = runner.Result.load(udir) if reuse and (udir / "result.json").is_file() else None
        if res is not None and any(res.manifest["parameters"].get(k) != v
                                   for k, v in uniaxial.items()):
            res = None  # finished with other settings: rerun
        if res is None:
            res = runner.run("uniaxial", {**uniaxial, "specimen": str(sdir)}, out=udir,
                             overwrite=True, progress=False)
    except (InputError, EngineError) as exc:
        row.update(status="refused" if isinstance(exc, InputError) else "failed",
                   message=str(exc))
        return row
    v = res.values
    row.update(status="complete", peak_stress_Pa=v["peak_stress_Pa"],
               strain_at_peak=v["strain_at_peak"], initial_modulus_Pa=v["initial_modulus_Pa"],
               broken_bonds_at_peak=v["broken_bonds_at_peak"], quasi_static=v["quasi_static"],
               wall_s=res.manifest["timings_s"].get("lammps"))
    return row


def trend(groups: dict[str, dict[str, Any]]) -> str:
    means = {g: s["peak_stress_Pa"]["mean"] for g, s in groups.items()
             if s["peak_stress_Pa"]["mean"] is not None}
    if len(means) < 2:
        return ("not testable: fewer than two gradations produced a result ("
                + ", ".join(f"{g} {m / 1e6:.3g} MPa" for g, m in means.items()) + ")")
    order = [g for g in GRADATIONS if g in means]
    holds = all(means[a] > means[b] for a, b in zip(order, order[1:], strict=False))
    txt = " > ".join(f"{g} {means[g] / 1e6:.3g} MPa" for g in order)
    return ("method's trend holds: " if holds else "method's trend does NOT hold: ") + txt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    ap.add_argument("--size-m", type=float, default=0.05)
    ap.add_argument("--fill-m", type=float, default=0.0025)
    ap.add_argument("--set", action="append", default=[], help="uniaxial setting KEY=V")
    ap.add_argument("--gradations", nargs="+", default=list(GRADATIONS), choices=GRADATIONS)
    ap.add_argument("--check-only", action="store_true")
    ap.add_argument("--no-reuse", action="store_true", help="rerun finished uniaxial tests "
                    "(default: a folder with result.json is read back)")
    ap.add_argument("--work", help="folder of the run folders "
                    "(default runs/strength_study_<size>mm)")
    ap.add_argument("--out", default=str(HERE / "strength_study.json"))
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    uniaxial = study.parse_overrides(args.set)
    work = Path(args.work) if args.work else (
        ROOT / "runs" / f"strength_study_{round(args.size_m * 1e3)}mm")
    t0 = time.perf_counter()
    rows = [one(g, s, args.size_m, uniaxial, args.check_only, work, args.fill_m,
                not args.no_reuse)
            for g in args.gradations for s in args.seeds]
    groups = {}
    for g in args.gradations:
        done = [r for r in rows if r["gradation"] == g and r["status"] == "complete"]
        groups[g] = {k: study.replicate_stats([r[k] for r in done])
                     for k in ("peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa")}
        groups[g]["D_over_dmax"] = args.size_m * 1e3 / D_MAX_MM[g]
        groups[g]["runs"] = sum(r["gradation"] == g for r in rows)
        groups[g]["complete"] = len(done)
    rec = {"machine": machine(), "size_m": args.size_m, "fill_diameter_m": args.fill_m,
           "uniaxial": uniaxial or "scene defaults", "seeds": args.seeds,
           "check_only": args.check_only, "rows": rows, "groups": groups,
           "trend": trend(groups), "total_wall_s": time.perf_counter() - t0,
           "shape_study": "not run: the specimen scene exposes no PGF/SAR control"}
    Path(args.out).write_text(json.dumps(rec, indent=2, default=str) + "\n")
    for r in rows:
        print(r["gradation"], r["seed"], r["status"], r.get("peak_stress_Pa", ""),
              (r.get("message") or "")[:120])
    print(rec["trend"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
