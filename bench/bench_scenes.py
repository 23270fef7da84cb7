"""Benchmark: every scene at its default settings: run time and atom-steps per second.

The packing scenes (``pour``, ``triaxial`` with spheres and with SAR ellipsoids, ``biaxial``
with disks and with PGF polygons) run here whole, at their defaults, each to its own stop
criterion (equilibrium or time cap, recorded). ``compaction``/``specimen`` and ``uniaxial`` at
their defaults are the 100 mm AC-20 runs of ``bench_specimen.py`` and ``bench_uniaxial.py``
(minutes and hours); their records are read from ``bench/specimen.json`` and
``bench/uniaxial.json`` into the same table, with the date they were measured.

Per scene: LAMMPS wall time, steps, atoms, atom-steps/s, the result that scene exists for
(porosity, coordination, settled/equilibrium) — so a rate is never quoted without the work it
did. Rates on this shared 2-core machine are noisy; compare them within one record.

    .venv/bin/python bench/bench_scenes.py [--only pour triaxial_sphere ...]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import BENCH, write_record  # noqa: E402

from lmpdem import study  # noqa: E402

# name -> (scene, overrides of the defaults: only the family switch)
PACKING = {
    "pour": ("pour", {}),
    "triaxial_sphere": ("triaxial", {}),
    "triaxial_ellipsoid": ("triaxial", {"particle": "ellipsoid"}),
    "biaxial_disk": ("biaxial", {}),
    "biaxial_polygon": ("biaxial", {"particle": "polygon"}),
}
KEEP = ("porosity", "packing_fraction", "solid_fraction", "area_fraction", "coordination_number",
        "settled", "equilibrated", "equilibrium_time_s", "n_bodies", "n_spheres", "timestep_s")


def _packing(name: str, out: Path) -> dict:
    scene, changes = PACKING[name]
    pt = study.Point(name, dict(changes), dict(changes))
    study.run_points(scene, [pt], out, reuse=False, progress=False)
    rec = {"scene": scene, "changes": changes, "status": pt.status,
           "wall_s": pt.wall_s, "lammps_loop_s": pt.loop_s, "steps": pt.steps,
           "atoms": pt.n_atoms, "atom_steps_per_s": pt.atom_steps_per_s, "error": pt.error}
    rec.update({k: pt.values[k] for k in KEEP if k in pt.values})
    return rec


def _date(d: dict) -> str | None:
    m = d.get("machine")
    return m.get("date") if isinstance(m, dict) else None


def _from_records() -> dict:
    out: dict[str, dict] = {}
    spec = BENCH / "specimen.json"
    if spec.is_file():
        d = json.loads(spec.read_text())
        out["specimen (AC-20 100 mm, incl. compaction)"] = {
            "source": "bench/specimen.json", "measured": _date(d),
            **{k: d[k] for k in d if k != "machine" and not isinstance(d[k], (dict, list))}}
    uni = BENCH / "uniaxial.json"
    if uni.is_file():
        d = json.loads(uni.read_text())
        r = d.get("ac20_np1", {})
        out["uniaxial (AC-20 100 mm, first steps)"] = {
            "source": "bench/uniaxial.json", "measured": _date(d),
            "atoms": r.get("atoms"), "steps": r.get("steps"), "wall_s": r.get("wall_s"),
            "atom_steps_per_s": r.get("atom_steps_per_s"),
            "whole_test_steps_estimate": d.get("full_test_steps_estimate"),
            "whole_test_wall_s_estimate": d.get("full_test_wall_s_estimate_np1")}
    et = BENCH / "errortime.json"
    if et.is_file():
        d = json.loads(et.read_text())
        case = d.get("cases", {}).get("ac20_100", {})
        ref = next((r for r in case.get("rows", []) if r.get("reference")), None)
        if ref:
            out["uniaxial (AC-20 100 mm, whole test at the defaults)"] = {
                "source": "bench/errortime.json (case ac20_100, rate_speedup 300)",
                "measured": _date(d), "atoms": ref.get("n_atoms"), "steps": ref.get("steps"),
                "wall_s": ref.get("wall_s"), "atom_steps_per_s": ref.get("atom_steps_per_s"),
                "peak_stress_Pa": ref.get("peak_stress_Pa")}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", choices=list(PACKING))
    args = ap.parse_args()
    work = BENCH / "out" / "scenes"
    rows = {name: _packing(name, work) for name in (args.only or PACKING)}
    rec = {"scenes": rows, "from_other_records": _from_records(),
           "note": "each packing scene at its defaults, run whole to its own stop; wall_s is "
                   "LAMMPS's wall time from the run folder's manifest"}
    path = write_record("scenes", rec)
    print(f"{'scene':<22} {'status':<9} {'atoms':>7} {'steps':>8} {'wall s':>8} "
          f"{'Matom-steps/s':>13}  result")
    for name, r in rows.items():
        res = ", ".join(f"{k} {r[k]:.4g}" if isinstance(r[k], float) else f"{k} {r[k]}"
                        for k in KEEP if k in r and k != "timestep_s")
        print(f"{name:<22} {r['status']:<9} {r['atoms']:>7} {r['steps']:>8} {r['wall_s']:>8.1f} "
              f"{r['atom_steps_per_s'] / 1e6:>13.3f}  {res}")
    for name, r in rec["from_other_records"].items():
        print(f"{name}: {json.dumps(r, default=str)[:200]}")
    print(f"-> {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
