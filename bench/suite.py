"""``make bench``: run every benchmark in its own process, record peak memory of each, collect
their JSON records into ``bench/results.json`` and print a table.

Each figure is a ratio measured side by side in the same run or a rate with its reference
beside it (the machine is shared and noisy). Peak memory is the child's maximum resident set
(``os.wait4``).

    .venv/bin/python bench/suite.py [--only NAME ...]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import BENCH, machine  # noqa: E402

# name -> (script, extra arguments, JSON it writes, headline extractor)
SUITE: dict[str, tuple[str, list[str], str]] = {
    "engine": ("bench_engine.py", [], "engine.json"),
    "parse": ("bench_parse.py", [], "parse.json"),
    "bonds": ("bench_bonds.py", [], "bonds.json"),
    "clumps": ("bench_clumps.py", [], "clumps.json"),
    "shape": ("bench_shape.py", [], "shape.json"),
    "specimen": ("bench_specimen.py", [], "specimen.json"),
    "uniaxial": ("bench_uniaxial.py", [], "uniaxial.json"),
    "scenes": ("bench_scenes.py", [], "scenes.json"),
    # the method's 100 mm test (each finished run is kept in bench/out/ and not rerun)
    "speedup": ("speedup.py", [], "speedup.json"),
    "timestep_limit": ("timestep_limit.py", [], "timestep_limit.json"),
    # cost per atom-step against size (about 30 minutes), the new scenes' time-scaling ladders
    "atomstep_scaling": ("atomstep_scaling.py", [], "atomstep_scaling.json"),
    "viscoelastic_ladder": ("viscoelastic_ladder.py", [], "viscoelastic_ladder.json"),
    "idt_ladder": ("idt_ladder.py", [], "idt_ladder.json"),
    # the triaxial side wall's compute wall/radial against the variable it replaced (4 minutes)
    "wall_radial": ("wall_radial.py", [], "wall_radial.json"),
    "mpi_comm": ("mpi_comm.py", ["--specimen", str(BENCH / "out" / "speedup" / "spec_drop_seed1"),
                                 "--work", str(BENCH / "out" / "mpi")], "mpi_comm.json"),
}


def headline(name: str, rec: dict) -> str:
    """The one line of the table for a benchmark's record."""
    if name == "engine":
        return (f"chute {rec['chute_plain_lmp_atom_steps_per_s'] / 1e6:.1f} M atom-steps/s "
                "(plain lmp); "
                f"packing scene {rec['packing_over_chute']:.2f} x chute; "
                f"in-process/lmp {rec['inprocess_over_lmp']:.3f}; "
                f"2-rank speed-up {rec['machine_2_process_speedup']:.2f}")
    if name == "parse":
        r = rec["dump_MB_per_s"]
        return (f"dump {r['lmpdem']:.0f} MB/s vs numpy {r['numpy_loadtxt']:.0f}, "
                f"MDAnalysis {r['MDAnalysis']:.0f}; log {rec['log_MB_per_s']:.0f} MB/s")
    if name == "bonds":
        return (f"burgers/bpm bond-steps ratio {rec['ratio_burgers_over_bpm']:.2f} "
                f"(target {rec.get('target', 0.9)})")
    if name == "uniaxial":
        one = rec["ac20_np1"]
        return (f"AC-20 {one['atom_steps_per_s'] / 1e6:.2f} M atom-steps/s, outside loop "
                f"{one['share_outside_run_loop']:.1%}, 2-rank speed-up "
                f"{rec['mpi_speedup_2_ranks']:.2f}, "
                f"time/step ~ N^{rec['wall_per_step_vs_atoms_exponent']:.2f}")
    if name == "speedup":
        return (f"100 mm test {rec['wall_ratio_base_over_new']:.2f}x less wall time than "
                f"{rec['base_commit']} (target 2.5x)")
    if name == "timestep_limit":
        return (f"blow-up at {rec['limit_over_lattice_bound']:.2f} of the lattice bound, "
                f"default step margin {rec['margin_of_default']:.2f}x")
    if name == "atomstep_scaling":
        e = rec["summary"]["cylinder:default"]["exponents_vs_atoms_from_1000"]
        return (f"CPU per step ~ N^{e['total_cpu']:.3f} from 1,000 atoms (bonds per atom "
                f"N^{e['bonds_per_atom']:.3f}, per bond-step N^{e['bond_per_bond_step']:.3f})")
    if name == "idt_ladder":
        return (f"recommended rate_speedup {rec['recommended_rate_speedup']} against "
                f"{rec['reference_rate_speedup']} (tolerance {rec['tolerance']:.0%})")
    if name == "wall_radial":
        return (f"compute wall/radial {rec['speedup']:.2f}x the variable on {rec['atoms']} "
                f"spheres, final dumps {'identical' if rec['final_dump_identical'] else 'differ'}")
    if name == "scenes":
        return "; ".join(f"{k} {r['wall_s']:.0f} s, "
                         f"{r['atom_steps_per_s'] / 1e6:.2f} M atom-steps/s"
                         for k, r in rec["scenes"].items())
    keys = [k for k, v in rec.items() if isinstance(v, (int, float)) and k != "machine"]
    return ", ".join(f"{k}={rec[k]:.3g}" for k in keys[:4])


def run_one(script: str, args: list[str]) -> tuple[int, float, float]:
    """Run a benchmark; return (exit code, wall s, peak RSS MB)."""
    t0 = time.perf_counter()
    proc = subprocess.Popen([sys.executable, str(BENCH / script), *args])
    _, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    return proc.returncode, time.perf_counter() - t0, usage.ru_maxrss / 1024.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="*", choices=sorted(SUITE))
    a = ap.parse_args()
    results_path = BENCH / "results.json"
    results = json.loads(results_path.read_text()) if results_path.exists() else {}
    results.setdefault("benchmarks", {})
    failed = 0
    for name in a.only or list(SUITE):
        script, args, record = SUITE[name]
        print(f"== {name}: {script}", flush=True)
        code, wall, rss = run_one(script, args)
        entry = {"exit_code": code, "wall_s": wall, "peak_rss_MB": rss}
        if code == 0 and (BENCH / record).exists():
            entry["record"] = json.loads((BENCH / record).read_text())
        else:
            failed += 1
        results["benchmarks"][name] = entry
    results["machine"] = machine()
    results_path.write_text(json.dumps(results, indent=2, sort_keys=True) + "\n")
    print(f"\n{'benchmark':<10} {'wall s':>8} {'peak MB':>8}  headline")
    for name, e in results["benchmarks"].items():
        head = headline(name, e["record"]) if "record" in e else f"FAILED (exit {e['exit_code']})"
        print(f"{name:<10} {e['wall_s']:8.1f} {e['peak_rss_MB']:8.0f}  {head}")
    print(f"\nwritten: {results_path}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
