"""Benchmark: the whole default AC-20 100 mm uniaxial test, today's code against a base commit.

Issue 16's target: at least 2.5x less wall time than main at ``--base`` (61dc2c0) on the same
specimen and machine, with peak stress, strain at peak and initial modulus within 1 % (or the
change explained). The two tests run side by side, one per core, so both see the same machine:

- the specimen (seed ``--seed``, default parameters) is built once by today's code, with every
  aggregate sphere (``keep``) and with the interior ones left out (``drop``, today's default);
- ``base``: the base commit's code (a git worktree of it, with its own plugin build) tests the
  ``keep`` specimen at ``rate_speedup`` ``--rate``;
- ``new``: today's code tests the ``drop`` specimen at the same rate with its defaults;
- ``--noise N``: N more tests of today's code with the time step changed by k x 1e-5 (k = 1,
  -1, 2, ...): a perturbation without physical meaning, whose spread is the noise floor a
  deviation has to exceed to mean something (a granular test is chaotic).

Every finished test is kept in ``--out`` and not rerun (delete its folder to rerun), so the
benchmark can be stopped and started again. Writes ``bench/speedup.json`` and prints a table.

    .venv/bin/python bench/speedup.py [--base 61dc2c0] [--noise 2]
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
from bench_uniaxial import breakdown  # noqa: E402
from common import BENCH, write_record  # noqa: E402

ROOT = BENCH.parent
PY = sys.executable
METRICS = ("peak_stress_Pa", "strain_at_peak", "initial_modulus_Pa")


def _complete(folder: Path) -> bool:
    man = folder / "manifest.json"
    return man.exists() and json.loads(man.read_text()).get("status") == "complete"


def _lmpdem(args: list[str], env: dict | None = None, log: Path | None = None) -> subprocess.Popen:
    """``python -m lmpdem.cli ARGS`` as a child process (its output into ``log``), run in the
    source tree whose code it is (``python -m`` puts the working folder first on sys.path)."""
    out = open(log, "w") if log else subprocess.DEVNULL  # noqa: SIM115 (closed by the child's end)
    cwd = (env or {}).get("PYTHONPATH", ROOT)
    return subprocess.Popen([PY, "-m", "lmpdem.cli", *args], env=env, stdout=out,
                            stderr=subprocess.STDOUT, cwd=cwd)


def base_tree(rev: str, out: Path) -> dict[str, str]:
    """A worktree of ``rev`` with its own plugin build; the environment that runs its code."""
    src = out / f"base_{rev}"
    if not src.exists():
        subprocess.run(["git", "worktree", "add", "--detach", str(src), rev], cwd=ROOT,
                       check=True, capture_output=True)
    plugins = src / "lmpdem" / "_plugins"  # where the old plugin module builds
    env = {**os.environ, "PYTHONPATH": str(src), "LMPDEM_PLUGIN_DIR": str(plugins),
           "LMPDEM_TEMPLATES": str(src / "templates")}
    subprocess.run([PY, "-m", "lmpdem.plugin", "build"], env=env, check=True, cwd=src,
                   capture_output=True)
    so = subprocess.run([PY, "-m", "lmpdem.plugin", "path"], env=env, check=True, cwd=src,
                        capture_output=True, text=True).stdout.strip()
    env["LMPDEM_PLUGIN_DIR"] = env["LAMMPS_PLUGIN_PATH"] = str(Path(so).parent)
    return env


def specimens(out: Path, seed: int) -> dict[str, Path]:
    """The seed's default specimen with all aggregate spheres and with the interior ones out."""
    folders = {k: out / f"spec_{k}_seed{seed}" for k in ("keep", "drop")}
    jobs = [_lmpdem(["run", "specimen", "--out", str(f), "--overwrite", "--set", f"seed={seed}",
                     "--set", f"interior_spheres={k}"], log=f.parent / (f.name + ".out"))
            for k, f in folders.items() if not _complete(f)]
    for j in jobs:
        if j.wait():
            sys.exit(f"a specimen build failed (exit {j.returncode}): see {out}/*.out")
    return folders


def record(folder: Path) -> dict:
    """What one finished test took and gave."""
    man = json.loads((folder / "manifest.json").read_text())
    vals = json.loads((folder / "result.json").read_text())["values"]
    t = man["timings_s"]
    atoms, steps = int(vals["n_atoms"]), int(vals["steps"])
    return {"folder": str(folder), "atoms": atoms, "bonds": int(vals["n_bonds"]),
            "steps": steps, "timestep_s": vals["timestep_s"], "wall_s": t["lammps"],
            "loop_s": t.get("lammps_loop"), "atom_steps_per_s": atoms * steps / t["lammps"],
            "breakdown_pct": breakdown(folder / "log.lammps"),
            **{m: vals[m] for m in (*METRICS, "broken_bonds_at_peak", "post_peak_reached")}}


def run_lanes(jobs: list[tuple[Path, list[str], dict | None]]) -> None:
    """Run the tests two at a time (one per core); finished folders are skipped."""
    todo = [j for j in jobs if not _complete(j[0])]
    running: list[tuple[Path, subprocess.Popen]] = []
    while todo or running:
        while todo and len(running) < 2:
            folder, args, env = todo.pop(0)
            print(f"running {folder.name} ...", flush=True)
            running.append((folder, _lmpdem(["run", "uniaxial", "--out", str(folder),
                                             "--overwrite", *args], env,
                                            folder.parent / (folder.name + ".out"))))
        time.sleep(5)
        for item in [r for r in running if r[1].poll() is not None]:
            running.remove(item)
            if item[1].returncode:
                print(f"{item[0].name} failed (exit {item[1].returncode}): "
                      f"{item[0].name + '.out'}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--base", default="61dc2c0", help="commit to compare with")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rate", type=float, default=1000.0, help="rate_speedup of both tests")
    ap.add_argument("--noise", type=int, default=2, help="perturbed reruns of today's test")
    ap.add_argument("--out", type=Path, default=BENCH / "out" / "speedup")
    a = ap.parse_args()
    a.out.mkdir(parents=True, exist_ok=True)
    env_base = base_tree(a.base, a.out)
    spec = specimens(a.out, a.seed)
    rate = ["--set", f"rate_speedup={a.rate:g}"]
    base = a.out / f"test_base_{a.base}"
    new = a.out / "test_new"
    ks = [(k + 2) // 2 * (1 if k % 2 == 0 else -1) for k in range(a.noise)]
    noise = {k: a.out / f"test_new_dt{1 + k * 1e-5:.5f}" for k in ks}
    run_lanes([(base, ["--set", f"specimen={spec['keep']}", *rate], env_base),
               (new, ["--set", f"specimen={spec['drop']}", *rate], None)]
              + [(f, ["--set", f"specimen={spec['drop']}", *rate,
                      "--set", f"timestep_factor={1 + k * 1e-5:.5f}"], None)
                 for k, f in noise.items()])
    if not (_complete(base) and _complete(new)):
        sys.exit("the base or the new test did not finish; rerun to continue")
    rb, rn = record(base), record(new)
    rows = [record(f) for f in noise.values() if _complete(f)]
    dev = {m: rn[m] / rb[m] - 1.0 for m in METRICS}
    floor = {m: max((abs(r[m] / rn[m] - 1.0) for r in rows), default=None) for m in METRICS}
    rec = {"what": "whole default AC-20 100 mm uniaxial test: base commit vs today, side by side",
           "base_commit": a.base, "seed": a.seed, "rate_speedup": a.rate,
           "base": rb, "new": rn, "noise_runs": rows,
           "wall_ratio_base_over_new": rb["wall_s"] / rn["wall_s"],
           "steps_ratio": rb["steps"] / rn["steps"],
           "atom_steps_per_s_ratio": rn["atom_steps_per_s"] / rb["atom_steps_per_s"],
           "deviation_new_vs_base": dev, "noise_floor": floor,
           "target": {"wall_ratio": 2.5, "metric_tolerance": 0.01}}
    path = write_record("speedup", rec)
    print(f"{'':8} {'atoms':>7} {'steps':>7} {'wall s':>8} {'atom-steps/s':>13} "
          + " ".join(f"{m:>20}" for m in METRICS))
    for name, r in (("base", rb), ("new", rn), *((f"noise{i}", r) for i, r in enumerate(rows))):
        print(f"{name:8} {r['atoms']:7d} {r['steps']:7d} {r['wall_s']:8.1f} "
              f"{r['atom_steps_per_s']:13.4g} " + " ".join(f"{r[m]:20.5g}" for m in METRICS))
    print(f"wall base/new {rec['wall_ratio_base_over_new']:.2f}x (target 2.5x); steps "
          f"{rec['steps_ratio']:.2f}x; atom-steps/s {rec['atom_steps_per_s_ratio']:.2f}x")
    for m in METRICS:
        nf = floor[m]
        print(f"{m}: new vs base {100 * dev[m]:+.2f} %; noise floor "
              + (f"{100 * nf:.2f} %" if nf is not None else "not measured"))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
