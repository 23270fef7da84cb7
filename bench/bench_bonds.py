"""Benchmark (not a test): bond throughput of ``burgers`` against the built-in ``bpm/rotational``.

A simple-cubic lattice of 2.5 mm spheres (37**3 = 50,653 atoms, about 152,000 bonds to the six
nearest neighbours) runs the same number of steps with each bond style, in the same invocation,
on one rank; the bond time is LAMMPS's own "Bond" share of the timing breakdown (the loop time
is recorded as well). The pair of runs is repeated ``--repeat`` times (the order of the two
styles alternates) and every repeat's ratio is kept: the machine is shared, so only ratios
measured side by side mean anything. ``--rebuild`` adds one pair of runs that rebuild the
bond list every step (``neigh_modify every 1 delay 0 check no``), the worst case for the
per-rebuild work of both styles' per-bond history. The machine's memory bandwidth is measured
crudely (numpy: best of 5 in-place scalings of a 256 MB array, bytes read plus bytes written
per second) and turned into the bound it sets on ``burgers`` (``BYTES_PER_BOND_STEP``), so the
ratio of the measured rate to that limit is on record. Writes ``bench/bonds.json`` and prints
one line per measurement.

    .venv/bin/python bench/bench_bonds.py [--steps 200] [--n 37] [--repeat 2] [--rebuild]
"""

from __future__ import annotations

import argparse
import datetime
import json
import platform
import re
import tempfile
import time
from pathlib import Path

import numpy as np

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


#: bytes the burgers kernel moves per bond and step (plugin/burgers/bond_burgers.cpp, compute()):
#: the bond's record of 21 doubles read and written back, its bond-list entry (3 ints) and its
#: reference (6 ints), and of both atoms x, v, omega (3 doubles each) and the radius read, f and
#: torque (3 doubles each) read and written
BYTES_PER_BOND_STEP = {
    "bond_record_read_write": 2 * 21 * 8,
    "bondlist_and_ref_read": 3 * 4 + 6 * 4,
    "atoms_x_v_omega_radius_read": 2 * (3 * 3 + 1) * 8,
    "atoms_f_torque_read_write": 2 * 2 * 2 * 3 * 8,
}


def stream_bandwidth_GB_s(mb: int = 256, repeat: int = 5) -> float:
    """Best of ``repeat`` in-place scalings of an ``mb`` MB float64 array, (read + write)/s."""
    a = np.ones(mb * 1024 * 1024 // 8)
    best = float("inf")
    for _ in range(repeat):
        t = time.perf_counter()
        np.multiply(a, 1.0000001, out=a)
        best = min(best, time.perf_counter() - t)
    return 2 * a.nbytes / best / 1e9


def memory_bound(rate: float) -> dict:
    """The bandwidth bound on bond-steps/s for three counts of the bytes per bond-step, and the
    measured ``rate`` as a share of each."""
    bw = stream_bandwidth_GB_s()
    b = BYTES_PER_BOND_STEP
    counts = {
        "all": sum(b.values()),
        "x_v_omega_and_bond_state": 2 * 3 * 3 * 8 + b["bond_record_read_write"],
        "streamed_only": b["bond_record_read_write"] + b["bondlist_and_ref_read"],
    }
    return {"stream_GB_per_s": bw,
            "stream_how": "numpy in-place scaling of a 256 MB float64 array, best of 5, "
                          "(bytes read + bytes written) / s, one core",
            "bytes_per_bond_step": b,
            "bound_bond_steps_per_s": {k: bw * 1e9 / v for k, v in counts.items()},
            "bytes_counted": counts,
            "burgers_share_of_bound": {k: rate / (bw * 1e9 / v) for k, v in counts.items()},
            "note": ("burgers_share_of_bound uses the best repeat's rate; all: every byte "
                     "from memory; x_v_omega_and_bond_state: both atoms' x, v, omega and the "
                     "bond's record; streamed_only: what a large system must stream (the "
                     "record, bond-list entry and reference; each atom serves several "
                     "neighbouring bonds, so its data mostly comes from cache)")}


def bond_time(log: Path) -> tuple[float, int, float]:
    """Bond time (s), bond count and LAMMPS's "% CPU use" (below 100: the core was shared)."""
    text = log.read_text()
    m = re.findall(r"^Bond\s*\|\s*([\d.eE+-]+)\s*\|\s*([\d.eE+-]+)", text, re.M)
    nb = re.findall(r"(\d+) bonds", text)
    cpu = re.findall(r"([\d.]+)% CPU use", text)
    return float(m[-1][1]), int(nb[-1]), float(cpu[-1]) if cpu else float("nan")


def run_pair(args, order, neigh: str = "") -> dict:
    res = {}
    for name in order:
        bond = BURGERS if name == "burgers" else BPM
        with tempfile.TemporaryDirectory() as tmp:
            deck = DECK.format(n=args.n, d=D, cut=3 * D, cut2=1.1 * D, lo=0.99 * D, hi=1.01 * D,
                               bond=bond, steps=args.steps)
            if neigh:
                deck = deck.replace("fix 1 all nve/sphere\n", f"fix 1 all nve/sphere\n{neigh}\n")
            (Path(tmp) / "in.bench").write_text(deck)
            out = run_deck("in.bench", tmp, mode="lmp")
            t, nb, cpu = bond_time(out.log_path)
            res[name] = {"bond_time_s": t, "bonds": nb, "steps": args.steps,
                         "bond_steps_per_s": nb * args.steps / t, "loop_time_s": out.loop_time_s,
                         "cpu_use_percent": cpu}
    b, p = res["burgers"], res["bpm/rotational"]
    # wall-clock Bond times scaled by the share of the loop the process had a core for
    cpu_ratio = ((p["bond_time_s"] * p["cpu_use_percent"])
                 / (b["bond_time_s"] * b["cpu_use_percent"]))
    return {"styles": res, "ratio_burgers_over_bpm": b["bond_steps_per_s"] / p["bond_steps_per_s"],
            "ratio_loop_time_bpm_over_burgers": p["loop_time_s"] / b["loop_time_s"],
            "ratio_cpu_normalised": cpu_ratio}


def report(label: str, rec: dict, args) -> None:
    b, p = rec["styles"]["burgers"], rec["styles"]["bpm/rotational"]
    print(f"{label}: {b['bonds']} bonds on {args.n**3} atoms, {args.steps} steps: burgers "
          f"{b['bond_steps_per_s'] / 1e6:.2f} M bond-steps/s, bpm/rotational "
          f"{p['bond_steps_per_s'] / 1e6:.2f} M bond-steps/s, ratio "
          f"{rec['ratio_burgers_over_bpm']:.2f} (target >= 0.9); loop-time ratio "
          f"{rec['ratio_loop_time_bpm_over_burgers']:.2f}; CPU use {b['cpu_use_percent']:.0f} % / "
          f"{p['cpu_use_percent']:.0f} % (CPU-normalised ratio {rec['ratio_cpu_normalised']:.2f})")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--n", type=int, default=37)
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--rebuild", action="store_true",
                    help="also measure a pair of runs that rebuild the bond list every step")
    args = ap.parse_args()
    plugin.build()
    repeats = []
    for k in range(args.repeat):
        order = ("burgers", "bpm/rotational") if k % 2 == 0 else ("bpm/rotational", "burgers")
        repeats.append(run_pair(args, order))
        report(f"bonds (repeat {k + 1})", repeats[-1], args)
    ratios = [r["ratio_burgers_over_bpm"] for r in repeats]
    record = {"atoms": args.n**3, "ranks": 1, "machine": platform.processor() or platform.machine(),
              "date": datetime.date.today().isoformat(),
              "styles": repeats[-1]["styles"],
              "ratio_burgers_over_bpm": min(ratios),
              "ratios_per_repeat": ratios,
              "ratio_loop_time_per_repeat": [r["ratio_loop_time_bpm_over_burgers"]
                                             for r in repeats],
              "ratio_cpu_normalised_per_repeat": [r["ratio_cpu_normalised"] for r in repeats],
              "repeats": repeats, "target": 0.9,
              "note": ("ratio_burgers_over_bpm is the lowest repeat (wall-clock Bond times); the "
                       "machine is shared (2 cores): cpu_use_percent below 100 means the run "
                       "lost its core part of the time, ratio_cpu_normalised corrects for it")}
    best = max(r["styles"]["burgers"]["bond_steps_per_s"] for r in repeats)
    record["memory_bound"] = memory_bound(best)
    mbd = record["memory_bound"]
    shares = ", ".join(f"{v:.2f} of the {k} bound"
                       for k, v in mbd["burgers_share_of_bound"].items())
    print(f"memory: {mbd['stream_GB_per_s']:.1f} GB/s; burgers at its best repeat is {shares}")
    if args.rebuild:
        rec = run_pair(args, ("burgers", "bpm/rotational"),
                       neigh="neigh_modify every 1 delay 0 check no")
        report("bonds, bond list rebuilt every step", rec, args)
        record["rebuild_every_step"] = rec
    (Path(__file__).parent / "bonds.json").write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
