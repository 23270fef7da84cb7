"""Build time of the default AC-20 specimen (the ``specimen`` scene with default settings), with
the share spent in Python and in LAMMPS. Writes bench/specimen.json.

    .venv/bin/python bench/bench_specimen.py [--gradation AC-20] [--out runs/bench_specimen]
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path

from lmpdem import runner

OUT = Path(__file__).with_name("specimen.json")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gradation", default="AC-20")
    ap.add_argument("--out", default=None, help="run folder (default runs/bench_specimen_<g>)")
    ap.add_argument("--json", default=None, help="result file (default bench/specimen.json "
                    "for AC-20, bench/specimen_<g>.json otherwise)")
    args = ap.parse_args()
    out_json = Path(args.json) if args.json else (
        OUT if args.gradation == "AC-20" else OUT.with_name(f"specimen_{args.gradation}.json"))
    args.out = args.out or f"runs/bench_specimen_{args.gradation}"
    t0 = time.perf_counter()
    c0 = time.process_time()
    res = runner.run("specimen", {"gradation": args.gradation}, out=args.out, overwrite=True,
                     progress=False)
    total = time.perf_counter() - t0
    cpu = time.process_time() - c0
    st = res.manifest["derived"]["stage_times_s"]  # prepare's parts
    timings = res.manifest["timings_s"]  # the run's stages: compaction deck, fill, check deck
    lammps = timings["lammps"] + timings["stages"]["check"]
    v = res.values
    out = {
        "gradation": args.gradation, "machine": platform.platform(), "total_s": total,
        "cpu_s": cpu, "cpu_use": cpu / total,
        "note": "wall-clock times on a shared 2-core machine (cpu_use = CPU s of this process, "
                "LAMMPS in-process, over wall s)",
        "lammps_s": lammps, "python_s": total - lammps,
        "lammps_share": lammps / total, "python_share": (total - lammps) / total,
        "stage_times_s": st, "timings_s": res.manifest["timings_s"],
        "clumps": v["clumps"], "skeleton_atoms": v["atoms"],
        "skeleton_porosity": v["skeleton_porosity"], "settled": v["settled"],
        "equilibrium_criterion": v["equilibrium_criterion"], "hold_steps": v["hold_steps"],
        "ke_ratio_final": v["ke_ratio_final"], "force_change_final": v["force_change_final"],
        "wall_force_final_N": v["wall_force_final_N"],
        "simulated_time_s": v["simulated_time_s"], "timestep": res.manifest.get("timestep"),
        "skeleton_top_m": v["skeleton_top_m"],
        "solid_fraction_by_third": v["solid_fraction_by_third"],
        "void_error_pp": v["fill"]["void_error_pp"],
        "r2": v["gradation_check"]["r2"], "all_in_band": v["gradation_check"]["all_in_band"],
        "fill": v["fill"], "lammps_check": v["lammps_check"],
        "max_overlap_over_r": v["max_overlap_over_r"],
    }
    out_json.write_text(json.dumps(out, indent=1) + "\n")
    print(f"{args.gradation}: settled {v['settled']}, R^2 {out['r2']:.5f}, "
          f"{total:.1f} s, LAMMPS {100 * out['lammps_share']:.0f} %, "
          f"Python {100 * out['python_share']:.0f} %")


if __name__ == "__main__":
    main()
