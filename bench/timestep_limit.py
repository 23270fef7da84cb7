"""Benchmark: the real time-step limit of the uniaxial test at the method's size.

Bisects the time step (``timestep_s``) between a stable and an unstable value on a specimen
(default: the 100 mm AC-20 specimen of bench/speedup.py), two trial steps per round (one per
core), each a test run to ``--strain`` (about two thirds of the way to the peak, where the
bonded lattice is loaded and the first bonds break). A step is unstable when LAMMPS stops the
run: the energy guard (kinetic energy above the platen's work), or a bond stretched by more
than half its length in one step. The record states the measured limit against the bonded
lattice's critical step (``lmpdem.timestep.lattice_limit``) and the margin of the default step;
each stable trial's stress, broken bonds and modulus at the end strain show what the step does
to the answer (a trial folder ``dt_<step>`` added by hand, e.g. a smaller step, is read too).

Finished trial runs are kept in ``--out`` and not rerun. Writes ``bench/timestep_limit.json``.

    .venv/bin/python bench/timestep_limit.py [--lo 1.5e-6 --hi 2.6e-6] [--ratio 1.08]
    .venv/bin/python bench/timestep_limit.py --record timestep_limit_method \
        --specimen bench/out/contact_study/gradation_method/gradation-AC-20_seed-1/specimen \
        --out bench/out/timestep_limit_method --strain 0.003 --hi 1.6e-6 --ratio 1.15

(``bench/speedup.py`` builds the default specimen first.)
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import BENCH, write_record  # noqa: E402

ROOT = BENCH.parent


def trial(out: Path, specimen: Path, rate: float, strain: float, dt: float | None) -> dict:
    """One run (reused when its folder is there): stable or not, and where it stopped."""
    folder = out / ("default" if dt is None else f"dt_{dt:.4e}")
    man = folder / "manifest.json"
    if not (man.exists() and json.loads(man.read_text()).get("status") in ("complete",
                                                                             "failed")):
        args = [sys.executable, "-m", "lmpdem.cli", "run", "uniaxial", "--out", str(folder),
                "--overwrite", "--set", f"specimen={specimen}", "--set", f"rate_speedup={rate:g}",
                "--set", f"strain_max={strain:g}"]
        if dt is not None:
            args += ["--set", f"timestep_s={dt:.6e}", "--set", "above_critical_step=true"]
        with open(folder.parent / (folder.name + ".out"), "w") as log:
            subprocess.run(args, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    m = json.loads(man.read_text())
    row = {"folder": folder.name, "timestep_s": m["derived"]["timestep_used_s"],
           "stable": m.get("status") == "complete",
           "limits": m["timestep"]["limits"], "wall_s": m.get("timings_s", {}).get("lammps")}
    if row["stable"]:  # what the step does to the answer, at the same strain
        v = json.loads((folder / "result.json").read_text())["values"]
        row.update({k: v.get(k) for k in ("final_strain", "final_stress_Pa",
                                          "broken_bonds_final", "initial_modulus_Pa")})
    else:
        text = (folder / "log.lammps").read_text() if (folder / "log.lammps").exists() else ""
        err = [ln for ln in text.splitlines() if ln.startswith("ERROR")]
        row["error"] = err[-1] if err else m.get("error", "")
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--specimen", type=Path,
                    default=BENCH / "out" / "speedup" / "spec_drop_seed1")
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--strain", type=float, default=0.004, help="strain_max of each trial")
    ap.add_argument("--lo", type=float, help="a stable time step, s (default: the proposed one)")
    ap.add_argument("--hi", type=float,
                    help="an unstable time step, s (default: the bonded lattice's bound)")
    ap.add_argument("--ratio", type=float, default=1.08, help="stop when hi/lo is below this")
    ap.add_argument("--out", type=Path, default=BENCH / "out" / "timestep_limit")
    ap.add_argument("--record", default="timestep_limit",
                    help="the record's name: bench/<record>.json")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    rows = [trial(a.out, a.specimen, a.rate, a.strain, None)]
    bound = next(x["bound_s"] for x in rows[0]["limits"]
                 if x["name"].startswith("bond burgers lattice"))
    lo = a.lo if a.lo is not None else rows[0]["timestep_s"]
    hi = a.hi if a.hi is not None else bound
    # the default run is the stable end when no --lo is given (no second run of the same step)
    ends = [rows[0], trial(a.out, a.specimen, a.rate, a.strain, hi)] if a.lo is None else \
        _pair(a, [lo, hi])
    rows += ends if a.lo is not None else ends[1:]
    if not ends[0]["stable"] or ends[1]["stable"]:
        sys.exit(f"--lo {lo:g} must be stable and --hi {hi:g} unstable: got "
                 f"{ends[0]['stable']} and {ends[1]['stable']}")
    while hi / lo > a.ratio:
        q = (hi / lo) ** (1.0 / 3.0)
        pts = [lo * q, lo * q * q]
        res = _pair(a, pts)
        rows += res
        stable = [r["timestep_s"] for r in res if r["stable"]]
        unstable = [r["timestep_s"] for r in res if not r["stable"]]
        lo = max([lo, *stable])
        hi = min([hi, *[u for u in unstable if u > lo]] or [hi])
        print(f"bracket [{lo:.4g}, {hi:.4g}] s", flush=True)
    default = rows[0]
    # every trial in the folder, this invocation's and earlier ones'
    rows = [default] + [trial(a.out, a.specimen, a.rate, a.strain, float(f.name[3:]))
                        for f in sorted(a.out.glob("dt_*")) if f.is_dir()]
    lat = next(x for x in default["limits"] if x["name"].startswith("bond burgers lattice"))
    rec = {"what": "bisection of the uniaxial test's time step on the energy guard",
           "specimen": str(a.specimen), "rate_speedup": a.rate, "strain_max": a.strain,
           "stable_s": lo, "unstable_s": hi, "default_s": default["timestep_s"],
           "lattice_bound_s": lat["bound_s"],
           "limit_over_lattice_bound": lo / lat["bound_s"],
           "margin_of_default": lo / default["timestep_s"],
           "trials": sorted(rows[1:], key=lambda r: r["timestep_s"])}
    man = json.loads((a.out / "default" / "manifest.json").read_text())
    rec["contact_model"] = man["parameters"].get("contact_model")
    rec["binding_limit"] = min(default["limits"], key=lambda x: x["bound_s"])
    path = write_record(a.record, rec)
    for r in rec["trials"]:
        print(f"{r['timestep_s']:.4e} s  {'stable' if r['stable'] else 'UNSTABLE':8} "
              f"{r.get('error', '')[:90]}")
    print(f"limit between {lo:.4g} and {hi:.4g} s = {rec['limit_over_lattice_bound']:.2f} x the "
          f"lattice bound {lat['bound_s']:.4g} s; default {default['timestep_s']:.4g} s, margin "
          f"{rec['margin_of_default']:.2f}x. Wrote {path}")


def _pair(a, pts: list[float]) -> list[dict]:
    """Two trials side by side (one per core)."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(2) as pool:
        return list(pool.map(lambda dt: trial(a.out, a.specimen, a.rate, a.strain, dt), pts))


if __name__ == "__main__":
    main()
