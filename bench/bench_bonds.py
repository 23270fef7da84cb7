"""Benchmark (not a test): bond throughput of ``burgers`` against the built-in ``bpm/rotational``.

A simple-cubic lattice of 2.5 mm spheres (37**3 = 50,653 atoms, about 152,000 bonds to the six
nearest neighbours) runs the same number of steps with each bond style, in the same invocation,
on one rank; the bond time is LAMMPS's own "Bond" share of the timing breakdown (``timer full``,
which also gives the share of that wall time the process had a core: the "%CPU" column). Each
repeat runs ``burgers`` (the kernel's widest lanes on this CPU), ``burgers`` with
``LMPDEM_BURGERS_LANES=2`` and ``=1`` (two lanes, and its one-bond path: the same bits) and
``bpm/rotational`` (the order rotates between repeats); every repeat's ratios are kept and
their medians reported: the machine is shared, so only ratios measured side by side mean
anything. Two ratios per repeat:
of the wall-clock Bond times, and of the Bond CPU times (wall x %CPU, which removes the time a
loaded machine took the core away). The load average before and after is recorded.
``--rebuild`` adds one pair of runs that rebuild the bond list every step (``neigh_modify
every 1 delay 0 check no``), the worst case for the per-rebuild work of both styles' per-bond
history. The machine's memory bandwidth is measured crudely (numpy: best of 5 in-place
scalings of a 256 MB array, bytes read plus bytes written per second) and turned into the
bound it sets on ``burgers`` (``BYTES_PER_BOND_STEP``), so the ratio of the measured rate to
that limit is on record. Writes ``bench/bonds.json`` and prints one line per measurement.

    .venv/bin/python bench/bench_bonds.py [--steps 200] [--n 37] [--repeat 5] [--rebuild]
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import re
import statistics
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
timer full
run {steps}
"""

BURGERS = ("bond_style burgers\n"
           "bond_coeff 1 11.44e3 8.431e3 2.921e3 10.35e3 4.09e3 3.01e3 1.04e3 3.70e3 "
           "2.52e11 9.0e10 1.21e6 0.49e6 1.0")
BPM = ("bond_style bpm/rotational break no smooth no\n"
       "bond_coeff 1 1.2e6 4.4e5 1e-2 1e-2 1e9 1e9 1e9 1e9 0 0 0 0")


#: bytes the burgers kernel moves per bond and step (plugin/burgers/bond_burgers.cpp,
#: lanes_step()): the bond's record of 21 doubles read and written back, its bond-list entry
#: (3 ints) and its reference (6 ints), and of both atoms x, v, omega (3 doubles each) and the
#: radius read, f and torque (3 doubles each) read and written (the type constants, one cache
#: line per type, are not counted)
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
            "note": ("burgers_share_of_bound uses the best repeat's rate per CPU second; all: "
                     "every byte from memory; x_v_omega_and_bond_state: both atoms' x, v, "
                     "omega and the bond's record; streamed_only: what a large system must "
                     "stream (the record, bond-list entry and reference; each atom serves "
                     "several neighbouring bonds, so its data mostly comes from cache)")}


def bond_time(log: Path) -> dict:
    """From a log of a run under ``timer full``: the Bond time (s), the share of it the process
    had a core (the "%CPU" column, %), the bond count, LAMMPS's "% CPU use" of the whole loop
    and the kernel's lanes (``burgers`` only; 0 for other styles)."""
    text = log.read_text()
    num = r"\s*\|\s*([\d.eE+-]+)"
    m = re.findall(r"^Bond" + num * 5, text, re.M)
    nb = re.findall(r"(\d+) bonds", text)
    cpu = re.findall(r"([\d.]+)% CPU use", text)
    lanes = re.findall(r"Bond style burgers: kernel lanes (\d+)", text)
    return {"bond_time_s": float(m[-1][1]), "bond_cpu_percent": float(m[-1][4]),
            "bonds": int(nb[-1]), "cpu_use_percent": float(cpu[-1]) if cpu else float("nan"),
            "lanes": int(lanes[-1]) if lanes else 0}


def load_average() -> list[float]:
    """The 1, 5 and 15 minute load averages (how busy the shared machine was)."""
    try:
        return [float(v) for v in Path("/proc/loadavg").read_text().split()[:3]]
    except OSError:
        return [float(v) for v in os.getloadavg()]


#: the styles of one repeat: name -> (bond style lines, LMPDEM_BURGERS_LANES or None)
STYLES = {"burgers": (BURGERS, None), "burgers_lanes2": (BURGERS, "2"),
          "burgers_lanes1": (BURGERS, "1"), "bpm/rotational": (BPM, None)}


def run_style(args, name: str, neigh: str = "") -> dict:
    bond, lanes = STYLES[name]
    old = os.environ.pop("LMPDEM_BURGERS_LANES", None)
    if lanes:
        os.environ["LMPDEM_BURGERS_LANES"] = lanes
    try:
        with tempfile.TemporaryDirectory() as tmp:
            deck = DECK.format(n=args.n, d=D, cut=3 * D, cut2=1.1 * D, lo=0.99 * D, hi=1.01 * D,
                               bond=bond, steps=args.steps)
            if neigh:
                deck = deck.replace("fix 1 all nve/sphere\n", f"fix 1 all nve/sphere\n{neigh}\n")
            (Path(tmp) / "in.bench").write_text(deck)
            out = run_deck("in.bench", tmp, mode="lmp")
            rec = bond_time(out.log_path)
    finally:
        os.environ.pop("LMPDEM_BURGERS_LANES", None)
        if old is not None:
            os.environ["LMPDEM_BURGERS_LANES"] = old
    t, nb = rec["bond_time_s"], rec["bonds"]
    cpu_s = t * rec["bond_cpu_percent"] / 100.0
    rec.update(steps=args.steps, bond_steps_per_s=nb * args.steps / t,
               bond_cpu_s=cpu_s, bond_steps_per_cpu_s=nb * args.steps / cpu_s,
               loop_time_s=out.loop_time_s)
    return rec


def run_set(args, order, neigh: str = "") -> dict:
    load = load_average()
    res = {name: run_style(args, name, neigh) for name in order}
    p = res["bpm/rotational"]
    rec = {"styles": res, "load_average_before": load, "load_average_after": load_average()}
    for name in order:
        if name == "bpm/rotational":
            continue
        b = res[name]
        rec[f"ratio_{name}_over_bpm"] = b["bond_steps_per_s"] / p["bond_steps_per_s"]
        rec[f"ratio_cpu_{name}_over_bpm"] = b["bond_steps_per_cpu_s"] / p["bond_steps_per_cpu_s"]
    return rec


def report(label: str, rec: dict, args) -> None:
    res = rec["styles"]
    b = res["burgers"]
    parts = [f"{name} {r['bond_steps_per_s'] / 1e6:.2f} M bond-steps/s "
             f"({r['bond_steps_per_cpu_s'] / 1e6:.2f} M per CPU-s, "
             f"{r['bond_cpu_percent']:.0f} % CPU)" for name, r in res.items()]
    print(f"{label}: {b['bonds']} bonds on {args.n**3} atoms, {args.steps} steps, lanes "
          f"{b['lanes']}: " + "; ".join(parts) + "; burgers/bpm "
          f"{rec['ratio_burgers_over_bpm']:.2f} wall, "
          f"{rec['ratio_cpu_burgers_over_bpm']:.2f} CPU; load {rec['load_average_before'][0]:.1f} "
          f"-> {rec['load_average_after'][0]:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--n", type=int, default=37)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--rebuild", action="store_true",
                    help="also measure a pair of runs that rebuild the bond list every step")
    args = ap.parse_args()
    plugin.build()
    repeats = []
    names = list(STYLES)
    for k in range(args.repeat):
        order = names[k % len(names):] + names[:k % len(names)]
        repeats.append(run_set(args, order))
        report(f"bonds (repeat {k + 1})", repeats[-1], args)

    def per_repeat(key: str) -> list[float]:
        return [r[key] for r in repeats]

    med = statistics.median
    record = {"atoms": args.n**3, "ranks": 1, "cores": os.cpu_count(),
              "machine": platform.processor() or platform.machine(),
              "date": datetime.date.today().isoformat(),
              "lanes": repeats[-1]["styles"]["burgers"]["lanes"],
              "styles": repeats[-1]["styles"],
              "ratio_burgers_over_bpm": med(per_repeat("ratio_burgers_over_bpm")),
              "ratios_per_repeat": per_repeat("ratio_burgers_over_bpm"),
              "ratio_cpu_burgers_over_bpm": med(per_repeat("ratio_cpu_burgers_over_bpm")),
              "ratio_cpu_per_repeat": per_repeat("ratio_cpu_burgers_over_bpm"),
              "ratio_lanes2_over_bpm": med(per_repeat("ratio_burgers_lanes2_over_bpm")),
              "ratio_cpu_lanes2_over_bpm": med(per_repeat("ratio_cpu_burgers_lanes2_over_bpm")),
              "ratio_lanes1_over_bpm": med(per_repeat("ratio_burgers_lanes1_over_bpm")),
              "ratio_cpu_lanes1_over_bpm": med(per_repeat("ratio_cpu_burgers_lanes1_over_bpm")),
              "load_average_per_repeat": [r["load_average_before"] for r in repeats],
              "repeats": repeats, "target": 3.0,
              "note": ("ratios are medians over the repeats of burgers' bond-steps/s over "
                       "bpm/rotational's in the same repeat: ratio_* from the wall-clock Bond "
                       "times, ratio_cpu_* from the Bond CPU times (wall x the %CPU column of "
                       "timer full: the machine is shared, 2 cores, and a loaded core inflates "
                       "wall times); lanes2, lanes1: the kernel capped at two lanes and its "
                       "one-bond path (LMPDEM_BURGERS_LANES=2 and 1, the same bits); target: "
                       "issue 16")}
    best = max(r["styles"]["burgers"]["bond_steps_per_cpu_s"] for r in repeats)
    record["memory_bound"] = memory_bound(best)
    mbd = record["memory_bound"]
    shares = ", ".join(f"{v:.2f} of the {k} bound"
                       for k, v in mbd["burgers_share_of_bound"].items())
    print(f"median ratio burgers/bpm: {record['ratio_burgers_over_bpm']:.2f} wall, "
          f"{record['ratio_cpu_burgers_over_bpm']:.2f} CPU (two lanes "
          f"{record['ratio_cpu_lanes2_over_bpm']:.2f}, one-bond path "
          f"{record['ratio_cpu_lanes1_over_bpm']:.2f} CPU)")
    print(f"memory: {mbd['stream_GB_per_s']:.1f} GB/s; burgers at its best repeat is {shares}")
    if args.rebuild:
        rec = run_set(args, ("burgers", "bpm/rotational"),
                      neigh="neigh_modify every 1 delay 0 check no")
        report("bonds, bond list rebuilt every step", rec, args)
        record["rebuild_every_step"] = rec
    (Path(__file__).parent / "bonds.json").write_text(json.dumps(record, indent=2) + "\n")


if __name__ == "__main__":
    main()
