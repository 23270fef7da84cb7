"""Benchmark: the time-scaling ladder of ``idt`` with its noise floor (issue 18).

Two cases, each run through ``lmpdem.study.errortime``: every point's IDT strength and fracture
energy against the ladder's slowest point (the reference), and two more runs of the reference
with the time step x (1 +/- 1e-5), whose spread is the noise floor a deviation has to exceed to
mean anything. The recommendation is the largest speed-up within 5 % on both metrics; the study
says when the floor is above the tolerance.

- ``disc``: a small mortar disc (the built-in cylinder, D = 20 mm, t = 5 mm nominal, fcc, 1 mm
  spheres, 4 % voids, the default materials; strips 2.54 mm = 0.127 D), rate 3-300. Its peak is
  the strips' local crushing (docs/idt.md), so this ladder measures the rate dependence of that.
  Writes ``bench/idt_ladder.json``.
- ``marshall``: the Marshall specimen with aggregates (the ``specimen`` scene's defaults, AC-20
  seed 1, 100 mm x 63.5 mm, 28,824 spheres; built once into ``<out>/specimen``), strips 12.7 mm,
  the method's contacts, rate 10-300. It splits along the loaded diameter (docs/idt.md).
  Writes ``bench/idt_ladder_marshall.json``.

Run folders are kept in ``--out`` and read back (delete one to rerun it); one run at a time.

    .venv/bin/python bench/idt_ladder.py [--case disc|marshall] [--out DIR]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_record  # noqa: E402

from lmpdem import runner, study  # noqa: E402

TOLERANCE = 0.05
METRICS = ("idt_strength_Pa", "fracture_energy_J_m2")
CASES = {
    "disc": {"record": "idt_ladder", "out": "bench/out/idt_ladder",
             "base": {"diameter_m": 0.02, "thickness_m": 0.005, "fill_diameter_m": 0.001,
                      "strip_width_m": 0.00254},
             "ladder": (3.0, 10.0, 30.0, 100.0, 300.0)},
    # rate 3 would cost about 35 min a run here (x3 with the noise floor): the ladder starts at 10
    "marshall": {"record": "idt_ladder_marshall", "out": "bench/out/idt_ladder_marshall",
                 "specimen": {"specimen_height_m": 0.0635},
                 "base": {}, "ladder": (10.0, 30.0, 100.0, 300.0)},
}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", choices=sorted(CASES), default="disc")
    ap.add_argument("--out", help="run folders (default: the case's under bench/out/)")
    args = ap.parse_args()
    case = CASES[args.case]
    out = Path(args.out or case["out"])
    base = dict(case["base"])
    if "specimen" in case:
        spec = out / "specimen"
        if not (spec / "result.json").is_file():
            runner.run("specimen", case["specimen"], out=spec, overwrite=True)
        base["specimen"] = str(spec)
    ladder = case["ladder"]
    st = study.errortime("idt", [study.Ladder("rate_speedup", ladder)], base, out=out,
                         reference={"rate_speedup": ladder[0]}, tolerance=TOLERANCE,
                         metrics=METRICS, verify=False, progress=False)
    study.write_errortime(st, out)
    table = study.errortime_table(st)
    print(table)
    write_record(case["record"], {"case": args.case, "specimen": case.get("specimen", base),
                                  "reference_rate_speedup": ladder[0], "tolerance": TOLERANCE,
                                  "table": table.splitlines(), **st.to_dict()})


if __name__ == "__main__":
    main()
