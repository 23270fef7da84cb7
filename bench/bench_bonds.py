"""Benchmark (not a test): bond throughput of ``burgers`` against the built-in ``bpm/rotational``.

A simple-cubic lattice of 2.5 mm spheres (37**3 = 50,653 atoms, about 148,000 bonds to the six
nearest neighbours) runs the same number of steps with each bond style, in the same invocation,
on one rank; the bond time is LAMMPS's own "Bond" share of the timing breakdown. Writes
``bench/bonds.json`` and prints one line.

    .venv/bin/python bench/bench_bonds.py [--steps 200] [--n 37]
"""

from __future__ import annotations

import argparse
import json
import platform
import re
import tempfile
from pathlib import Path

from lmpdem import plugin
from lmpdem.engine import run_deck  # noqa: E402

D = 2.5e-3

DECK = """\
units si
atom_style bpm/sphere
boundary p p p
newton on off
comm_modify vel yes cutoff {cut}
special_bonds lj 0 1 1 coul 0 1 1
lattice sc {d}
region box block 0 {n} 0 {n} 0 {n}
create_box 1 box bond/types 1 extra/bond/per/atom 8 extra/special/per/atom 30
create_atoms 1 box
set type 1 diameter {d}
set type 1 density 2400
pair_style zero {cut2}
pair_coeff * *
{bond}
create_bonds many all all 1 {lo} {hi}
special_bonds lj 0 1 1 coul 1 1 1
velocity all create 1e12 4928459 dist gaussian
fix 1 all nve/sphere
timestep 2e-6
thermo_style custom step ke
thermo {steps}
run {steps}
"""

BURGERS = ("bond_style burgers\n"
           "bond_coeff 1 11.44e3 8.431e3 2.921e3 10.35e3 4.09e3 3.01e3 1.04e3 3.70e3 "
           "2.52e11 9.0e10 1.21e6 0.49e6 1.0")
BPM = ("bond_style bpm/rotational break no smooth no\n"
       "bond_coeff 1 1.2e6 4.4e5 1e-2 1e-2 1e9 1e9 1e9 1e9 0 0 0 0")


def bond_time(log: Path) -> tuple[float, int]:
    text = log.read_text()
    m = re.findall(r"^Bond\s*\|\s*([\d.eE+-]+)\s*\|\s*([\d.eE+-]+)", text, re.M)
    nb = re.findall(r"(\d+) bonds", text)
    return float(m[-1][1]), int(nb[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--n", type=int, default=37)
    args = ap.parse_args()
    plugin.build()
    res = {}
    for name, bond in (("burgers", BURGERS), ("bpm/rotational", BPM)):
        with tempfile.TemporaryDirectory() as tmp:
            deck = DECK.format(n=args.n, d=D, cut=3 * D, cut2=1.1 * D, lo=0.99 * D, hi=1.01 * D,
                               bond=bond, steps=args.steps)
            (Path(tmp) / "in.bench").write_text(deck)
            out = run_deck("in.bench", tmp, mode="lmp")
            t, nb = bond_time(out.log_path)
            res[name] = {"bond_time_s": t, "bonds": nb, "steps": args.steps,
                         "bond_steps_per_s": nb * args.steps / t, "loop_time_s": out.loop_time_s}
    ratio = res["burgers"]["bond_steps_per_s"] / res["bpm/rotational"]["bond_steps_per_s"]
    record = {"atoms": args.n**3, "ranks": 1, "machine": platform.processor() or platform.machine(),
              "styles": res, "ratio_burgers_over_bpm": ratio, "target": 0.9}
    (Path(__file__).parent / "bonds.json").write_text(json.dumps(record, indent=2) + "\n")
    print(f"bonds: {res['burgers']['bonds']} on {args.n**3} atoms, {args.steps} steps: burgers "
          f"{res['burgers']['bond_steps_per_s'] / 1e6:.2f} M bond-steps/s, bpm/rotational "
          f"{res['bpm/rotational']['bond_steps_per_s'] / 1e6:.2f} M bond-steps/s, ratio {ratio:.2f} "
          f"(target >= 0.9)")


if __name__ == "__main__":
    main()
