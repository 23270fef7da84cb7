"""Strength against gradation (docs/method.md s. 9: AC-16 > AC-20 > AC-25), replicate seeds.

Not part of the test suite. A thin wrapper of ``lmpdem study specimens``
(:func:`lmpdem.study.run_specimens`): each (gradation, seed) builds a specimen (``specimen``
scene) and compresses it (``uniaxial``) to 80 % post-peak in
``WORK/gradation-<G>_seed-<S>/{specimen,uniaxial}``; a finished point is read back, not rerun
(``--no-reuse`` reruns it). Beside the study's ``WORK/sweep.{json,csv,png}`` it writes the
bench record (``--out``, default ``bench/strength_study.json``): the machine, per gradation
the mean, std and 95 % CI of the peak stress and D/d_max, then the trend with its numbers.

    .venv/bin/python bench/strength_study.py --seeds 1 2 3            # 50 mm, ~2.5 min per run
    .venv/bin/python bench/strength_study.py --check-only              # build checks only, ~1 min

A (gradation, seed) that the specimen scene refuses or whose run fails is recorded with its
message, not replaced by another seed (no selection of specimens).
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

from lmpdem import study  # noqa: E402
from lmpdem.errors import ConfigError, InputError  # noqa: E402

GRADATIONS = ("AC-16", "AC-20", "AC-25")
D_MAX_MM = {"AC-16": 19.0, "AC-20": 26.5, "AC-25": 31.5}
METRICS = ("peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa")


def check_only(gradations: list[str], seeds: list[int], spec_base: dict[str, Any],
               uniaxial: dict[str, Any]) -> list[dict[str, Any]]:
    """The study's checks before any run (:func:`lmpdem.study.plan_specimens`) per point."""
    rows = []
    for g in gradations:
        for s in seeds:
            row: dict[str, Any] = {"gradation": g, "seed": s}
            try:
                study.plan_specimens([study.Ladder("gradation", (g,))], [s], spec_base,
                                     "uniaxial", uniaxial)
                row["status"] = "build check passed"
            except (InputError, ConfigError) as exc:
                row.update(status="refused", message=str(exc))
            rows.append(row)
    return rows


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
    ap.add_argument("--no-reuse", action="store_true", help="rerun finished points "
                    "(default: a complete folder is read back)")
    ap.add_argument("--work", help="study folder (default runs/strength_study_<size>mm)")
    ap.add_argument("--out", default=str(HERE / "strength_study.json"))
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s: %(message)s")
    uniaxial = study.parse_overrides(args.set)
    spec_base = {"specimen_diameter_m": args.size_m, "specimen_height_m": args.size_m,
                 "column_height_m": 2.5 * args.size_m, "fill_diameter_m": args.fill_m}
    work = Path(args.work) if args.work else (
        ROOT / "runs" / f"strength_study_{round(args.size_m * 1e3)}mm")
    t0 = time.perf_counter()
    rec: dict[str, Any] = {"machine": machine(), "size_m": args.size_m,
                           "fill_diameter_m": args.fill_m,
                           "uniaxial": uniaxial or "scene defaults", "seeds": args.seeds,
                           "check_only": args.check_only, "study_folder": str(work)}
    if args.check_only:
        rows = check_only(args.gradations, args.seeds, spec_base, uniaxial)
        rec.update(rows=rows, total_wall_s=time.perf_counter() - t0)
        Path(args.out).write_text(json.dumps(rec, indent=2, default=str) + "\n")
        for r in rows:
            print(r["gradation"], r["seed"], r["status"], (r.get("message") or "")[:120])
        return 0
    vary = [study.Ladder("gradation", tuple(args.gradations))]
    st = study.run_specimens(vary, args.seeds, spec_base, "uniaxial", uniaxial, out=work,
                             reuse=not args.no_reuse, progress=False)
    study.write_sweep(st, work, metrics=METRICS)
    groups = {}
    for g in st.groups:
        grad = g["setting"]["gradation"]
        groups[grad] = {m: g["stats"].get(m, study.replicate_stats([])) for m in METRICS}
        groups[grad].update(D_over_dmax=args.size_m * 1e3 / D_MAX_MM[grad], runs=g["runs"],
                            complete=g["complete"])
    rec.update(rows=st.to_dict()["runs"], groups=groups, trend=trend(groups),
               total_wall_s=time.perf_counter() - t0)
    Path(args.out).write_text(json.dumps(rec, indent=2, default=str) + "\n")
    print(study.sweep_table(st, METRICS))
    for p in st.points:
        if p.status != "complete":
            print(f"not complete: {p.name}: {p.status} {(p.error or '')[:120]}")
    print(rec["trend"])
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
