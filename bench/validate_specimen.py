"""Validation of the graded delivery: AC-16, AC-20 and AC-25 with default settings, five seeds
each; R^2 of the coarse volume shares against the design (the method's check) and every sieve
against its JTG F40-2004 band. Writes bench/validate_specimen.json.

The check is on the delivered skeleton (compaction keeps every clump and its volume, so the
shares are the same after it); the full specimen builds are in bench/bench_specimen.py.

    .venv/bin/python bench/validate_specimen.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from lmpdem.scenes.compaction import CompactionParams
from lmpdem.specimen.check import gradation_check
from lmpdem.specimen.delivery import deliver
from lmpdem.specimen.gradation import BUILTIN, builtin, mass_targets

OUT = Path(__file__).with_name("validate_specimen.json")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5)
    args = ap.parse_args()
    p = CompactionParams()
    rows = []
    for name in BUILTIN:
        g = builtin(name)
        t = mass_targets(g)
        design_v = sum(x["volume_m3"] for x in t["groups"])
        for seed in range(1, args.seeds + 1):
            t0 = time.perf_counter()
            d = deliver(t, column_diameter_m=p.specimen_diameter_m,
                        column_height_m=p.column_height_m, seed=seed,
                        sphere_ratio=p.sphere_ratio, size_over_r_e=p.size_over_r_e,
                        dem_size_over_r=p.dem_size_over_r, shell_only=p.shell_only)
            rep = gradation_check(g, d.volume_by_group(), design_v)
            rows.append({
                "gradation": name, "seed": seed, "r2": rep["r2"],
                "all_in_band": rep["all_in_band"],
                "out_of_band": [r["sieve_mm"] for r in rep["sieves"] if not r.get("in_band", True)],
                "clumps": len(d.placed),
                "mass_error_pct": {str(x["lower_mm"]): x["mass_error_pct"] for x in d.groups},
                "seconds": time.perf_counter() - t0,
            })
            print(f"{name} seed {seed}: R^2 = {rep['r2']:.5f}, in band: {rep['all_in_band']}, "
                  f"{len(d.placed)} clumps, {rows[-1]['seconds']:.1f} s")
    summary = {g: {"r2_min": min(r["r2"] for r in rows if r["gradation"] == g),
                   "all_seeds_r2_ge_0.99": all(r["r2"] >= 0.99
                                               for r in rows if r["gradation"] == g),
                   "all_in_band": all(r["all_in_band"] for r in rows if r["gradation"] == g)}
               for g in BUILTIN}
    OUT.write_text(json.dumps({"what": "delivery R^2 and band check, default settings",
                               "r2_formula": "1 - sum (g_i - s_i)^2 / sum (s_i - mean s)^2",
                               "machine": platform.platform(), "summary": summary,
                               "runs": rows}, indent=1) + "\n")
    print(json.dumps(summary, indent=1))


if __name__ == "__main__":
    main()
