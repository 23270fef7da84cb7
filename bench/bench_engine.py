"""Benchmark: LAMMPS's own granular reference and the cost of lmpdem's engine wrapper.

- The wheel's shipped ``bench/in.chute`` (32,000 grains) through plain ``lmp``: atom-steps/s.
- The same deck through ``lmpdem.engine.run_deck`` in-process and as ``lmp``, alternated
  ``--repeat`` times in one invocation: wall-time ratio in-process / lmp (target within 3 %),
  and the share of the wall time outside LAMMPS's run loop.
- The same deck on 1 and 2 MPI ranks: the machine's own 2-process scaling.

Writes ``bench/engine.json`` and prints a table.

    .venv/bin/python bench/bench_engine.py [--steps 2000] [--repeat 3]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from importlib.util import find_spec
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_record  # noqa: E402

from lmpdem.engine import run_deck  # noqa: E402

ATOMS = 32000


def chute_files() -> tuple[Path, Path]:
    spec = find_spec("lammps")
    assert spec and spec.origin
    bench = Path(spec.origin).parent / "share" / "lammps" / "bench"
    return bench / "in.chute", bench / "data.chute"


def prepare(folder: Path, steps: int) -> None:
    deck, data = chute_files()
    text = deck.read_text()
    lines = [ln for ln in text.splitlines() if not ln.strip().startswith("run")]
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "in.lmp").write_text("\n".join(lines) + f"\nrun {steps}\n")
    shutil.copy(data, folder / "data.chute")


def plain_lmp(folder: Path, np: int = 1) -> float:
    lmp = str(Path(sys.executable).parent / "lmp")
    cmd = [lmp, "-in", "in.lmp", "-log", "log.plain", "-screen", "none"]
    if np > 1:
        cmd = [str(Path(sys.executable).parent / "mpiexec"), "-n", str(np), *cmd]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=folder, check=True)
    return time.perf_counter() - t0


def packing_rate(root: Path, steps: int) -> dict:
    """The project's triaxial packing scene (monodisperse 4.2 mm spheres: ~8,100 of them; the
    scene's Python placement of 32,000 takes minutes) for about ``steps`` steps: atom-steps/s
    inside LAMMPS's run loop, to set beside the chute's per-atom rate."""
    from lmpdem import runner
    from lmpdem.materials import load_materials
    from lmpdem.timestep import rayleigh_limit

    d = 0.0042
    lime = load_materials().limestone
    dt = rayleigh_limit(d / 2, 2700.0, lime.E, lime.nu).dt_s  # the scene's binding limit
    res = runner.run("triaxial", {"diameter_m": d, "max_time_s": steps * dt},
                     out=root / "packing")
    t = res.manifest["timings_s"]
    atoms = int(res.values.get("n_bodies", res.values.get("n_particles", 0)) or 0)
    log = (res.run_dir / "log.lammps").read_text()
    import re

    atoms = max([int(x) for x in re.findall(r"with (\d+) atoms", log)] or [atoms])
    done = sum(int(x) for x in re.findall(r"for (\d+) steps", log))
    return {"atoms": atoms, "steps": done, "loop_s": t["lammps_loop"],
            "atom_steps_per_s": atoms * done / t["lammps_loop"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        walls = {"inprocess": [], "lmp": [], "plain": []}
        loops = {"inprocess": [], "lmp": []}
        for i in range(a.repeat):
            for mode in ("inprocess", "lmp"):
                d = root / f"{mode}{i}"
                prepare(d, a.steps)
                out = run_deck("in.lmp", d, mode=mode)
                walls[mode].append(out.wall_time_s)
                loops[mode].append(out.loop_time_s)
            d = root / f"plain{i}"
            prepare(d, a.steps)
            walls["plain"].append(plain_lmp(d))
        packing = packing_rate(root, a.steps)
        mpi = {}
        for np in (1, 2):
            d = root / f"np{np}"
            prepare(d, a.steps)
            mpi[np] = plain_lmp(d, np)
    med = {k: statistics.median(v) for k, v in walls.items()}
    rate = ATOMS * a.steps / med["plain"]
    ratio = med["inprocess"] / med["lmp"]
    outside = {m: 1 - statistics.median(loops[m]) / med[m] for m in loops}
    rec = {
        "steps": a.steps, "atoms": ATOMS, "repeat": a.repeat,
        "chute_plain_lmp_atom_steps_per_s": rate,
        "wall_s_median": med,
        "inprocess_over_lmp": ratio, "target_inprocess_over_lmp": "within 3 % of 1",
        "share_outside_run_loop": outside,
        "packing_scene": packing,
        "packing_over_chute": packing["atom_steps_per_s"] / rate,
        "chute_1_rank_s": mpi[1], "chute_2_ranks_s": mpi[2],
        "machine_2_process_speedup": mpi[1] / mpi[2],
    }
    write_record("engine", rec)
    print(f"chute (plain lmp, 1 rank): {rate / 1e6:.2f} M atom-steps/s")
    print(f"engine: in-process / lmp wall = {ratio:.3f}  (outside run loop: "
          f"in-process {outside['inprocess']:.1%}, lmp {outside['lmp']:.1%})")
    print(f"triaxial packing scene: {packing['atoms']} spheres, "
          f"{packing['atom_steps_per_s'] / 1e6:.2f} M atom-steps/s = "
          f"{rec['packing_over_chute']:.2f} x chute")
    print(f"chute 1 -> 2 ranks speed-up: {mpi[1] / mpi[2]:.2f}")


if __name__ == "__main__":
    main()
