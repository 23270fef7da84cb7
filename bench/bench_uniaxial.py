"""Benchmark: the default AC-20 uniaxial test, its profile, MPI 1 vs 2 ranks, and how cost
grows with specimen size.

- Builds the default AC-20 specimen once (kept in ``bench/out/``, git-ignored) and runs the
  default uniaxial test on it for a fixed number of steps (``strain_max`` cut so the run stops
  after about ``--steps`` steps: the rate does not need the whole test): atom-steps/s, wall
  time, the share of the wall time outside LAMMPS's run loop (target < 5 %), LAMMPS's timing
  breakdown (Pair, Bond, Neigh, Comm, Modify, Output, Other) and the steps a whole test needs.
- The same on 2 MPI ranks (speed-up; the machine's own 2-process scaling is in engine.json).
- Size scaling: the built-in mortar cylinder at three sizes, same steps: atom-steps/s and the
  exponent of time per step against atom count, in wall time and in CPU time (loop time x
  LAMMPS's "% CPU use"): on the shared machine the wall-time exponent mostly measures how the
  load changed between the runs (docs/scaling.md, "Cost per atom-step against size").

Writes ``bench/uniaxial.json`` and prints a table.

    .venv/bin/python bench/bench_uniaxial.py [--steps 3000]
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import BENCH, write_record  # noqa: E402

from lmpdem import runner  # noqa: E402
from lmpdem.scenes import get_scene  # noqa: E402

OUT = BENCH / "out"
_ROW = re.compile(r"^(Pair|Bond|Neigh|Comm|Modify|Output|Other)\s*\|.*\|\s*([\d.]+)\s*$")
_CPU = re.compile(r"^([\d.]+)% CPU use")


def breakdown(log: Path) -> dict[str, float]:
    """LAMMPS's '%total' column of the last timing breakdown in a log."""
    rows: dict[str, float] = {}
    for line in log.read_text().splitlines():
        m = _ROW.match(line)
        if m:
            rows[m.group(1)] = float(m.group(2))
    return rows


def specimen() -> Path:
    """The default AC-20 specimen, built once."""
    folder = OUT / "spec_ac20"
    man = folder / "manifest.json"
    if man.exists() and json.loads(man.read_text()).get("status") == "complete":
        return folder
    runner.run("specimen", {}, out=folder, overwrite=True)
    return folder


def cpu_share(log: Path) -> float:
    """The run loop's CPU share ("N% CPU use") of the first run in a log."""
    for line in log.read_text().splitlines():
        m = _CPU.match(line)
        if m:
            return float(m.group(1)) / 100.0
    raise ValueError(f"{log}: no '% CPU use' line")


def strain_for(params: dict, steps: int) -> float:
    sc = get_scene("uniaxial")
    prep = sc.prepare(sc.Params.from_mapping(params))
    d = prep.derived
    h = float(d["specimen"]["height_m"])
    return steps * d["platen_speed_m_s"] * d["timestep_used_s"] / h


def timed_run(name: str, params: dict, steps: int, np_: int = 1) -> dict:
    p = {**params, "strain_max": strain_for(params, steps)}
    res = runner.run("uniaxial", p, out=OUT / name, np=np_, overwrite=True)
    t = res.manifest["timings_s"]
    atoms = int(res["n_atoms"])
    done = int(res["steps"])
    wall = t["lammps"] + t["prepare"] + t["analyze"]
    return {"atoms": atoms, "bonds": int(res["n_bonds"]), "steps": done, "np": np_,
            "wall_s": wall, "loop_s": t["lammps_loop"],
            "atom_steps_per_s": atoms * done / t["lammps_loop"],
            "share_outside_run_loop": 1.0 - t["lammps_loop"] / wall,
            "loop_cpu_share": cpu_share(res.run_dir / "log.lammps"),
            "breakdown_pct": breakdown(res.run_dir / "log.lammps")}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    a = ap.parse_args()
    spec = str(specimen())
    base = {"specimen": spec}
    one = timed_run("u_ac20_np1", base, a.steps)
    two = timed_run("u_ac20_np2", base, a.steps, 2)
    # steps a whole default test needs: the demo-size curve reaches 80 % post-peak near 1.4 %
    sc = get_scene("uniaxial")
    d = sc.prepare(sc.Params.from_mapping(base)).derived
    step_strain = d["platen_speed_m_s"] * d["timestep_used_s"] / float(d["specimen"]["height_m"])
    full_steps = 0.014 / step_strain
    sizes = []
    for size in (0.03, 0.05, 0.07):
        sizes.append(timed_run(f"u_mortar_{int(size * 1e3)}",
                               {"diameter_m": size, "height_m": size}, a.steps))
    n = np.array([s["atoms"] for s in sizes], float)
    per_step = np.array([s["loop_s"] / s["steps"] for s in sizes])
    exponent = float(np.polyfit(np.log(n), np.log(per_step), 1)[0])
    cpu_step = per_step * np.array([s["loop_cpu_share"] for s in sizes])
    cpu_exponent = float(np.polyfit(np.log(n), np.log(cpu_step), 1)[0])
    rec = {"ac20_np1": one, "ac20_np2": two, "mpi_speedup_2_ranks": one["loop_s"] / two["loop_s"]
           * two["steps"] / one["steps"],
           "full_test_steps_estimate": full_steps,
           "full_test_wall_s_estimate_np1": full_steps * one["atoms"] / one["atom_steps_per_s"],
           "size_scaling": sizes, "wall_per_step_vs_atoms_exponent": exponent,
           "cpu_per_step_vs_atoms_exponent": cpu_exponent,
           "target_share_outside_run_loop": 0.05}
    write_record("uniaxial", rec)
    print(f"AC-20 uniaxial: {one['atoms']} atoms, "
          f"{one['atom_steps_per_s'] / 1e6:.2f} M atom-steps/s "
          f"(1 rank), outside run loop {one['share_outside_run_loop']:.1%}, "
          f"2 ranks speed-up {rec['mpi_speedup_2_ranks']:.2f}")
    print("profile (% of loop): "
          + ", ".join(f"{k} {v:.1f}" for k, v in one["breakdown_pct"].items()))
    print(f"whole test: about {full_steps:,.0f} steps, "
          f"{rec['full_test_wall_s_estimate_np1'] / 60:.0f} min on 1 rank")
    print("size scaling: " + ", ".join(f"{s['atoms']} atoms {s['atom_steps_per_s'] / 1e6:.2f} M/s"
                                       for s in sizes)
          + f"; time/step ~ atoms^{exponent:.2f} (wall), atoms^{cpu_exponent:.2f} (CPU)")


if __name__ == "__main__":
    main()
