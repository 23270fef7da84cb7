"""Strength against aggregate shape (METHOD.md s. 8: strength rises with PGF 5 -> 7 and falls
with SAR 1.75 -> 3.0), on small specimens, replicate seeds.

Not part of the test suite. Each (setting, seed) builds a 50 mm AC-16 specimen whose clumps
are drawn with the PGF (or SAR) fit centred at the given value (widths kept: the
``pgf_xc`` / ``sar_xc`` parameters of the specimen scene) and compresses it to 80 % post-peak.

    .venv/bin/python bench/shape_strength_study.py --seeds 1 2 [--set rate_speedup=3000]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

from common import write_record  # noqa: E402

from lmpdem import runner, study  # noqa: E402
from lmpdem.errors import LmpdemError  # noqa: E402

SPEC = {"gradation": "AC-16", "specimen_diameter_m": 0.05, "specimen_height_m": 0.05,
        "column_height_m": 0.125}
SETTINGS = [("pgf_xc", 5.0), ("pgf_xc", 7.0), ("sar_xc", 1.75), ("sar_xc", 3.0)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--set", action="append", default=[], help="uniaxial setting KEY=V")
    a = ap.parse_args()
    uni = {k: float(v) for k, v in (s.split("=", 1) for s in a.set)}
    rows, t0 = [], time.perf_counter()
    for key, value in SETTINGS:
        for seed in a.seeds:
            tag = f"{key}-{value:g}_seed-{seed}"
            out = ROOT / "runs" / "shape_strength" / tag
            try:
                spec = runner.run("specimen", {**SPEC, key: value, "seed": seed},
                                  out=out / "specimen", overwrite=True)
                res = runner.run("uniaxial", {**uni, "specimen": str(spec.run_dir)},
                                 out=out / "uniaxial", overwrite=True)
                rows.append({"key": key, "value": value, "seed": seed, "status": "complete",
                             **{k: res[k] for k in ("peak_stress_Pa", "strain_at_peak",
                                                     "post_peak_reached", "initial_modulus_Pa")}})
            except LmpdemError as exc:
                rows.append({"key": key, "value": value, "seed": seed, "status": "failed",
                             "message": str(exc)[:300]})
            print(json.dumps(rows[-1]), flush=True)
    groups = {}
    for key, value in SETTINGS:
        peaks = [r["peak_stress_Pa"] for r in rows if r["key"] == key and r["value"] == value
                 and r["status"] == "complete" and r["post_peak_reached"]]
        groups[f"{key}={value:g}"] = {"n": len(peaks), "peaks_Pa": peaks,
                                      **(study.replicate_stats(peaks) if peaks else {})}
    write_record("shape_strength_study", {"specimen": SPEC, "uniaxial": uni, "seeds": a.seeds,
                                          "rows": rows, "groups": groups,
                                          "total_wall_s": time.perf_counter() - t0})
    for g, v in groups.items():
        print(g, v.get("n"), v.get("mean"), v.get("ci95"))


if __name__ == "__main__":
    main()
