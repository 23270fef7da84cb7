"""Benchmark: the time-scaling ladder of ``idt`` (issue 18).

On a small mortar disc (the built-in cylinder, D = 20 mm, t = 5 mm nominal, fcc, 1 mm spheres,
4 % voids, the default materials; strips 2.54 mm = 0.127 D), the test runs at a ladder of
``rate_speedup`` and each point's IDT strength and fracture energy are compared with those of
the slowest point (the reference). The recommendation is the largest speed-up whose IDT
strength and fracture energy are within 5 % of the reference. On this disc the peak is the
strips' local crushing (docs/idt.md), so the ladder measures the rate dependence of that.

Each point's run folder is kept in ``--out`` and not rerun (delete it to rerun). Writes
``bench/idt_ladder.json``; one run at a time (the machine is shared).

    .venv/bin/python bench/idt_ladder.py [--out bench/out/idt_ladder]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_record  # noqa: E402

from lmpdem import runner  # noqa: E402

DISC = {"diameter_m": 0.02, "thickness_m": 0.005, "fill_diameter_m": 0.001,
        "strip_width_m": 0.00254}
LADDER = (3.0, 10.0, 30.0, 100.0, 300.0)
TOLERANCE = 0.05


def point(out: Path, rate: float) -> dict:
    folder = out / f"rate_{rate:g}"
    if not (folder / "result.json").is_file():
        runner.run("idt", {**DISC, "rate_speedup": rate}, out=folder, progress=False,
                   overwrite=True)
    v = json.loads((folder / "result.json").read_text())["values"]
    man = json.loads((folder / "manifest.json").read_text())
    return {"rate_speedup": rate, "idt_strength_Pa": v["idt_strength_Pa"],
            "fracture_energy_J_m2": v["fracture_energy_J_m2"],
            "travel_at_peak_m": v["travel_at_peak_m"], "steps": v["steps"],
            "post_peak_reached": v["post_peak_reached"],
            "first_cracks_share_at_strips": v["first_cracks"].get("share_at_strips"),
            "run_time_s": man["timings_s"].get("lammps")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default="bench/out/idt_ladder")
    args = ap.parse_args()
    out = Path(args.out)
    rows = [point(out, r) for r in LADDER]
    ref = rows[0]
    for row in rows:
        row["strength_error"] = row["idt_strength_Pa"] / ref["idt_strength_Pa"] - 1.0
        row["fracture_energy_error"] = (row["fracture_energy_J_m2"]
                                        / ref["fracture_energy_J_m2"] - 1.0)
    ok = [r for r in rows if abs(r["strength_error"]) < TOLERANCE
          and abs(r["fracture_energy_error"]) < TOLERANCE]
    record = {"specimen": DISC, "reference_rate_speedup": ref["rate_speedup"],
              "tolerance": TOLERANCE, "points": rows,
              "recommended_rate_speedup": max(r["rate_speedup"] for r in ok) if ok else None}
    write_record("idt_ladder", record)
    for r in rows:
        print(f"rate {r['rate_speedup']:>6g}: strength {r['idt_strength_Pa'] / 1e3:8.4g} kPa "
              f"({r['strength_error']:+.2%}), fracture energy {r['fracture_energy_J_m2']:.4g} "
              f"J/m^2 ({r['fracture_energy_error']:+.2%}), {r['steps']} steps, "
              f"{r['run_time_s']:.1f} s")
    print("recommended rate_speedup:", record["recommended_rate_speedup"])


if __name__ == "__main__":
    main()
