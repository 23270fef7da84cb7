"""Strength against aggregate shape (docs/method.md s. 9: strength rises with PGF 5 -> 7 and falls
with SAR 1.75 -> 3.0), on small specimens, replicate seeds.

Not part of the test suite. A thin wrapper of ``lmpdem study specimens``
(:func:`lmpdem.study.run_specimens`), one study per shape parameter: each (setting, seed)
builds a 50 mm AC-16 specimen whose clumps are drawn with the PGF (or SAR) fit centred at the
given value (widths kept: the ``pgf_xc`` / ``sar_xc`` parameters of the specimen scene) and
compresses it to 80 % post-peak, in ``WORK/<key>-<value>_seed-<S>/{specimen,uniaxial}``.

    .venv/bin/python bench/shape_strength_study.py --seeds 1 2 [--set rate_speedup=3000]
    .venv/bin/python bench/shape_strength_study.py --gradation AC-20 --size-m 0.1 \
        --settings pgf_xc=5 pgf_xc=7 --record shape_strength_study_100mm    # the method's size

A finished (setting, seed) folder is read back, not rerun (``--no-reuse`` reruns it). Writes
``WORK/sweep_<key>.{json,csv,png}`` per parameter and the bench record ``bench/<record>.json``
(the peaks of the runs that reached 80 % post-peak, per setting).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from common import write_record  # noqa: E402

from lmpdem import study  # noqa: E402

SPEC = {"gradation": "AC-16", "specimen_diameter_m": 0.05, "specimen_height_m": 0.05,
        "column_height_m": 0.125}
SETTINGS = [("pgf_xc", 5.0), ("pgf_xc", 7.0), ("sar_xc", 1.75), ("sar_xc", 3.0)]
KEEP = ("peak_stress_Pa", "strain_at_peak", "post_peak_reached", "initial_modulus_Pa")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--set", action="append", default=[], help="uniaxial setting KEY=V")
    ap.add_argument("--gradation", default="AC-16", choices=("AC-16", "AC-20", "AC-25"))
    ap.add_argument("--size-m", type=float, default=0.05, help="specimen diameter = height")
    ap.add_argument("--settings", nargs="+", metavar="KEY=V",
                    help="a subset of " + " ".join(f"{k}={v:g}" for k, v in SETTINGS))
    ap.add_argument("--record", default="shape_strength_study", help="bench/<record>.json")
    ap.add_argument("--no-reuse", action="store_true")
    a = ap.parse_args()
    uni = study.parse_overrides(a.set)
    settings = SETTINGS if not a.settings else [
        (k, float(v)) for k, v in (t.split("=", 1) for t in a.settings)]
    ladders: dict[str, list[float]] = {}  # one study per shape parameter, not their product
    for key, value in settings:
        ladders.setdefault(key, []).append(value)
    spec_base = {**SPEC, "gradation": a.gradation, "specimen_diameter_m": a.size_m,
                 "specimen_height_m": a.size_m, "column_height_m": 2.5 * a.size_m}
    work = ROOT / "runs" / ("shape_strength" if a.gradation == "AC-16" and a.size_m == 0.05
                            else f"shape_strength_{a.gradation}_{round(a.size_m * 1e3)}mm")
    rows, groups, t0 = [], {}, time.perf_counter()
    for key, values in ladders.items():
        st = study.run_specimens([study.Ladder(key, tuple(values))], a.seeds, spec_base,
                                 "uniaxial", uni, out=work, reuse=not a.no_reuse)
        study.write_sweep(st, work, stem=f"sweep_{key}", metrics=KEEP[:2])
        print(study.sweep_table(st, KEEP[:2]))
        for p in st.points:
            value = p.changes[key]
            row = {"key": key, "value": value, "seed": p.seed, "status": p.status}
            if p.status == "complete":
                row.update({k: p.values[k] for k in KEEP})
            else:
                row["message"] = p.error[:300]
            rows.append(row)
        for value in values:
            peaks = [r["peak_stress_Pa"] for r in rows if r["key"] == key
                     and r["value"] == value and r["status"] == "complete"
                     and r["post_peak_reached"]]
            groups[f"{key}={value:g}"] = {"n": len(peaks), "peaks_Pa": peaks,
                                          **(study.replicate_stats(peaks) if peaks else {})}
    write_record(a.record, {"specimen": spec_base, "uniaxial": uni, "seeds": a.seeds,
                            "rows": rows, "groups": groups, "study_folder": str(work),
                            "total_wall_s": time.perf_counter() - t0})
    for g, v in groups.items():
        print(g, v.get("n"), v.get("mean"), v.get("ci95"))


if __name__ == "__main__":
    main()
