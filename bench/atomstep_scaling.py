"""Cost per atom-step against specimen size: why the uniaxial test's cost per step grew as
atoms^1.19 in bench/uniaxial.json, and what (if anything) fixes it.

The uniaxial scene on the built-in mortar cylinder (fcc, touching neighbours bonded, the
method's contacts) at several sizes (diameter = height), each deck written once
(``runner.write_deck``) and run as ``lmp -in`` for a fixed number of steps. Deck changes, by
text substitution only: ``run STEPS`` instead of ``run N upto``, the post-peak stop check
commented out (so every run does exactly STEPS steps; the other halt checks stay), no restart
files, and after the timed run a ``run 0`` that counts touching pairs (``compute
contact/atom``).

Why CPU time: the machine is shared (2 cores, other long jobs), so a run gets a varying share
of a core and its wall time mostly measures the load. LAMMPS reports the run loop's CPU share
("N% CPU use"); CPU time of a section = its wall time x that share (preemption falls on the
sections in proportion to their time over thousands of steps). ``timer full`` would give each
section's own CPU share, but it adds a CPU-clock call at every section boundary, several a
step, against a step of ~70 us for the smallest specimen (not used). Wall times are kept
beside.

Layout variants (hypotheses about memory layout and LAMMPS's atom sorting):
  default    the deck as lmpdem writes it: LAMMPS's default ``atom_modify sort 1000 0.0``
             (sort every 1000 steps, only on a reneighbouring step, and at the setup of each
             run; bin = half the neighbour cutoff)
  nosort     ``atom_modify sort 0 0.0``: the atoms stay in data-file order (the lattice's own
             order, columns along z)
  shuffled   the data file's atom lines in random order (same IDs, same bonds) and
             ``sort 0 0.0``: the worst memory layout, the scale of what layout can cost
  shuffled_sorted  the shuffled file with the default sort: does the setup sort repair it?

Runs are interleaved: repeat r runs every size, and at each size every variant, in an order
rotated with r. ``os.getloadavg()`` is recorded with each run.

Writes ``bench/atomstep_scaling.json`` and prints a table.

Replicated cases (``--replicated 30x2,30x3,30x4``): K x K copies of one cylinder side by side
in one deck (``replicate K K 1``), so the atom count grows at constant bonds per atom and
surface share; they separate a size effect (cache, anything O(N log N)) from bonds per atom.
``--hertz 20,30,50,70`` adds the same cylinders under ``contact_model=hertz`` (pair style
granular), run with the method's decks interleaved.

    .venv/bin/python bench/atomstep_scaling.py [--sizes 20,30,40,50,70,100] [--steps 1500]
        [--replicated 30x2,30x3,30x4] [--repeats 2]
        [--variants default,nosort,shuffled,shuffled_sorted] [--rep-variants default]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_record  # noqa: E402

from lmpdem import runner  # noqa: E402
from lmpdem.engine import _bin  # noqa: E402
from lmpdem.plugin import plugin_dir  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "runs" / "atomstep"
SECTIONS = ("Pair", "Bond", "Neigh", "Comm", "Output", "Modify", "Other")
VARIANTS = ("default", "nosort", "shuffled", "shuffled_sorted")

_SEC = re.compile(r"^(Pair|Bond|Neigh|Comm|Output|Modify)\s*\|\s*([\d.e+-]+)\s*\|\s*([\d.e+-]+)"
                  r"\s*\|\s*([\d.e+-]+)\s*\|\s*([\d.]+)\s*\|\s*([\d.]+)\s*$")
_OTHER = re.compile(r"^Other\s*\|\s*\|\s*([\d.e+-]+)\s*\|")
_LOOP = re.compile(r"^Loop time of ([\d.e+-]+) on 1 procs for (\d+) steps with (\d+) atoms")
_CPU = re.compile(r"^([\d.]+)% CPU use")
_MEM = re.compile(r"^Per MPI rank memory allocation \(min/avg/max\) = ([\d.]+)")
_NEIGH = re.compile(r"^Total # of neighbors = (\d+)")
_CONTACTS = re.compile(r"^atomstep: touching pairs ([\d.e+-]+)")

#: bytes a step touches, read off the sources (LAMMPS's AtomVecBPMSphere, the plugin's
#: fix_burgers_state.h / fix_contact_state.h): per atom x v f omega torque (5 x 3 doubles),
#: radius, rmass, tag, type, mask, num_bond, 12 bond partners (tagint), the neighbour list's
#: ilist/numneigh/firstneigh; per bond the working-copy record (21 doubles), its BurgersBondRef
#: (6 ints) and its neighbor->bondlist entry (3 ints); per neighbour pair one int.
BYTES = {"per_atom": 5 * 3 * 8 + 8 + 8 + 4 + 4 + 4 + 4 + 12 * 4 + 4 + 4 + 8,
         "per_bond": 21 * 8 + 6 * 4 + 3 * 4, "per_neighbour": 4,
         "note": "touched every step; the per-atom stores (burgers state 12 x 22 doubles, "
                 "contact slots 20 x 14 doubles) are touched only at a rebuild or for "
                 "touching pairs"}


def caches() -> dict[str, int]:
    """L1d/L2/L3 sizes in bytes as lscpu reports them (per instance where it says so)."""
    out = {}
    try:
        text = subprocess.run(["lscpu", "-B"], capture_output=True, text=True).stdout
    except OSError:
        return out
    for line in text.splitlines():
        m = re.match(r"^(L1d|L2|L3) cache:\s+(\d+)(?:\s+\((\d+) instances?\))?", line.strip())
        if m:
            total, inst = int(m.group(2)), int(m.group(3) or 1)
            out[f"{m.group(1)}_bytes_per_instance"] = total // inst
    return out


def _case(name: str) -> tuple[int, int, str]:
    """'70' -> (70, 1, 'method'); '30x3' -> (30, 3, 'method'); '70h' -> (70, 1, 'hertz'): the
    cylinder's size, the copies per side and the contact model (suffix h: Hertz-Mindlin, pair
    style granular, the scene's contact_model=hertz)."""
    model = "hertz" if name.endswith("h") else "method"
    size, _, k = name.rstrip("h").partition("x")
    return int(size), int(k or 1), model


def write_decks(name: str, steps: int) -> tuple[Path, dict]:
    """The decks of one case in runs/atomstep/d<name>/ (written once) and its counts.

    A case 'SxK' is the S mm cylinder's deck with ``replicate K K 1`` after ``read_data``:
    K x K copies side by side between the same platens (the box has 2 d of margin on each
    side, so copies are 4 d apart and never touch), the same bonds per atom and surface share
    as one cylinder at K^2 times the atoms."""
    size_mm, k, model = _case(name)
    folder = OUT / f"d{name}"
    src = OUT / f"d{size_mm}{'h' if model == 'hertz' else ''}"
    if not (src / "in.lmp").exists():
        s = size_mm * 1e-3
        runner.write_deck("uniaxial", {"diameter_m": s, "height_m": s, "restart_every": 0,
                                       "contact_model": model}, out=src, overwrite=True)
    meta = json.loads((src / "specimen.json").read_text())
    counts = {"atoms": int(meta["n_atoms"]) * k * k, "bonds": int(meta["n_bonds"]) * k * k}
    base = (src / "in.lmp").read_text()
    if k > 1:
        folder.mkdir(exist_ok=True)
        for f in ("specimen.data", "specimen.json"):
            if not (folder / f).exists():
                (folder / f).write_text((src / f).read_text())
        base = re.sub(r"(?m)^(read_data\s+specimen\.data)$",
                      rf"\1\nreplicate       {k} {k} 1", base, count=1)
    shuffled = folder / "specimen.shuffled.data"
    if not shuffled.exists():
        lines = (folder / "specimen.data").read_text().splitlines(keepends=True)
        start = next(i for i, ln in enumerate(lines) if ln.startswith("Atoms")) + 2
        n = int(meta["n_atoms"])
        rows = lines[start:start + n]
        order = np.random.default_rng(size_mm).permutation(n)
        lines[start:start + n] = [rows[j] for j in order]
        shuffled.write_text("".join(lines))
    for v in VARIANTS:
        deck = base
        deck = re.sub(r"(?m)^run\s+\d+\s+upto\s*$", f"run {steps}", deck)
        deck = re.sub(r"(?m)^fix\s+stop all halt",
                      "# atomstep: no post-peak stop\n# fix stop all halt", deck)
        if v.startswith("shuffled"):
            deck = re.sub(r"(?m)^read_data\s+specimen\.data",
                          "read_data       specimen.shuffled.data", deck)
        if v in ("nosort", "shuffled"):
            deck = re.sub(r"(?m)^(read_data .*)$", r"\1\natom_modify     sort 0 0.0", deck, count=1)
        deck += ("\n# atomstep: touching pairs at the end (not timed)\n"
                 "compute         atomstep_ca all contact/atom\n"
                 "compute         atomstep_cs all reduce sum c_atomstep_ca\n"
                 "thermo_style    custom step c_atomstep_cs\n"
                 "run             0 post no\n"
                 'print           "atomstep: touching pairs $(c_atomstep_cs/2)"\n')
        assert f"run {steps}" in deck and "# fix stop all halt" in deck
        (folder / f"in.{v}.lmp").write_text(deck)
    return folder, counts


def parse(log: Path) -> dict:
    """The first run's loop time, CPU share, sections (wall and CPU s), memory, neighbours."""
    rec: dict = {"sections_wall_s": {}}
    first_done = False
    for line in log.read_text().splitlines():
        if not first_done:
            if m := _LOOP.match(line):
                rec.update(loop_s=float(m.group(1)), steps=int(m.group(2)), atoms=int(m.group(3)))
            elif m := _CPU.match(line):
                rec["cpu_share"] = float(m.group(1)) / 100.0
            elif m := _SEC.match(line):
                rec["sections_wall_s"][m.group(1)] = float(m.group(3))
            elif m := _OTHER.match(line):
                rec["sections_wall_s"]["Other"] = float(m.group(1))
            elif m := _MEM.match(line):
                rec["memory_MB"] = float(m.group(1))
            elif m := _NEIGH.match(line):
                rec["neighbours"] = int(m.group(1))
                first_done = True
        elif m := _CONTACTS.match(line):
            rec["touching_pairs"] = float(m.group(1))
    rec["sections_cpu_s"] = {k: t * rec["cpu_share"] for k, t in rec["sections_wall_s"].items()}
    rec["loop_cpu_s"] = rec["loop_s"] * rec["cpu_share"]
    return rec


def run_one(folder: Path, variant: str) -> dict:
    env = dict(os.environ)
    env["LAMMPS_PLUGIN_PATH"] = plugin_dir()
    env["OMP_NUM_THREADS"] = "1"
    log = folder / f"log.{variant}.lammps"
    load0 = os.getloadavg()
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([_bin("lmp"), "-in", f"in.{variant}.lmp", "-log", log.name, "-screen", "none",
                    "-nocite"], cwd=folder, env=env, check=True)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    rec = parse(log)
    rec.update(variant=variant, process_wall_s=wall,
               process_cpu_s=(r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime),
               loadavg_before=load0, loadavg_after=os.getloadavg())
    return rec


def fit(x, y) -> float:
    return float(np.polyfit(np.log(np.asarray(x, float)), np.log(np.asarray(y, float)), 1)[0])


def _exponents(rows: list[dict]) -> dict[str, float]:
    n = [r["atoms"] for r in rows]
    exps = {"total_cpu": fit(n, [r["cpu_us_per_step"] for r in rows]),
            "total_wall": fit(n, [r["wall_us_per_step"] for r in rows])}
    for k in SECTIONS:
        ys = [r["section_cpu_ns_per_atom_step"][k] * r["atoms"] for r in rows]
        if min(ys) > 0:
            exps[k] = fit(n, ys)
    exps["bond_per_bond_step"] = fit(n, [r["bond_cpu_ns_per_bond_step"] for r in rows])
    exps["pair_per_atom_step"] = fit(n, [r["pair_cpu_ns_per_atom_step"] for r in rows])
    exps["pair_per_neighbour_step"] = fit(n, [r["pair_cpu_ns_per_neighbour_step"] for r in rows])
    exps["bonds_per_atom"] = fit(n, [r["bonds_per_atom"] for r in rows])
    return exps


def summarize(runs: list[dict], cases: dict[str, dict], groups: dict[str, list[str]],
              variants: dict[str, list[str]], min_atoms_fit: int) -> dict:
    """Per group (cylinder, replicated), variant and case: the mean over repeats of the per-step
    costs; exponents against atoms over all cases and over those with >= min_atoms_fit atoms."""
    out: dict = {}
    for g, names in groups.items():
        for v in variants[g]:
            rows = []
            for name in names:
                mine = [r for r in runs if r["variant"] == v and r["case"] == name]
                if not mine:
                    continue
                c = cases[name]
                steps = mine[0]["steps"]
                atoms, bonds, neigh = c["atoms"], c["bonds"], mine[0]["neighbours"]
                assert all(r["atoms"] == atoms for r in mine)
                sec = {k: float(np.mean([r["sections_cpu_s"].get(k, 0.0) for r in mine])) / steps
                       for k in SECTIONS}
                cpu = float(np.mean([r["loop_cpu_s"] for r in mine])) / steps
                wall = float(np.mean([r["loop_s"] for r in mine])) / steps
                rows.append({
                    "case": name, "atoms": atoms, "bonds": bonds,
                    "bonds_per_atom": bonds / atoms, "neighbours_per_atom": neigh / atoms,
                    "touching_pairs_per_atom": float(np.mean([r.get("touching_pairs", np.nan)
                                                              for r in mine])) / atoms,
                    "steps": steps, "repeats": len(mine),
                    "cpu_us_per_step": cpu * 1e6, "wall_us_per_step": wall * 1e6,
                    "cpu_ns_per_atom_step": cpu / atoms * 1e9,
                    "wall_ns_per_atom_step": wall / atoms * 1e9,
                    "section_cpu_ns_per_atom_step": {k: sec[k] / atoms * 1e9 for k in SECTIONS},
                    "bond_cpu_ns_per_bond_step": sec["Bond"] / bonds * 1e9,
                    "pair_cpu_ns_per_atom_step": sec["Pair"] / atoms * 1e9,
                    "pair_cpu_ns_per_neighbour_step": sec["Pair"] / neigh * 1e9,
                    "repeat_cpu_ns_per_atom_step": [r["loop_cpu_s"] / steps / atoms * 1e9
                                                    for r in mine],
                    "cpu_share": [r["cpu_share"] for r in mine],
                    "memory_MB": mine[0].get("memory_MB"),
                    "working_set_MB": (atoms * BYTES["per_atom"] + bonds * BYTES["per_bond"]
                                       + neigh * BYTES["per_neighbour"]) / 1e6,
                })
            entry: dict = {"rows": rows}
            if len(rows) >= 2:
                entry["exponents_vs_atoms"] = _exponents(rows)
            big = [r for r in rows if r["atoms"] >= min_atoms_fit]
            if len(big) >= 2:
                entry[f"exponents_vs_atoms_from_{min_atoms_fit}"] = _exponents(big)
            out[f"{g}:{v}"] = entry
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="20,30,40,50,70,100",
                    help="cylinder diameters = heights, mm (suffix h: contact_model=hertz)")
    ap.add_argument("--hertz", default="",
                    help="a third group: these sizes under contact_model=hertz (pair style "
                         "granular, newton on off), e.g. 20,30,40,50,70,100")
    ap.add_argument("--replicated", default="30x2,30x3,30x4",
                    help="cases SxK: K x K copies of the S mm cylinder ('' for none)")
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--variants", default=",".join(VARIANTS))
    ap.add_argument("--rep-variants", default="default")
    ap.add_argument("--min-atoms-fit", type=int, default=1000)
    ap.add_argument("--name", default="atomstep_scaling")
    a = ap.parse_args()
    groups = {"cylinder": a.sizes.split(",")}
    variants = {"cylinder": a.variants.split(",")}
    if a.replicated:
        base = sorted({_case(c)[0] for c in a.replicated.split(",")})  # method cylinders
        groups["replicated"] = [str(b) for b in base] + a.replicated.split(",")
        variants["replicated"] = a.rep_variants.split(",")
    if a.hertz:
        groups["hertz"] = [f"{x}h" for x in a.hertz.split(",")]
        variants["hertz"] = a.rep_variants.split(",")
    OUT.mkdir(parents=True, exist_ok=True)
    cases: dict[str, dict] = {}
    folders: dict[str, Path] = {}
    todo: list[tuple[str, list[str]]] = []    # case, its variants
    for g, names in groups.items():
        for name in names:
            if name not in cases:
                folders[name], cases[name] = write_decks(name, a.steps)
                todo.append((name, []))
            vs = next(t[1] for t in todo if t[0] == name)
            vs.extend(v for v in variants[g] if v not in vs)
    runs: list[dict] = []
    t_start = time.time()
    for rep in range(a.repeats):
        order = todo if rep % 2 == 0 else todo[::-1]
        for i, (name, vs) in enumerate(order):
            k = (rep + i) % len(vs)
            for v in vs[k:] + vs[:k]:
                rec = run_one(folders[name], v)
                rec.update(case=name, repeat=rep)
                runs.append(rec)
                print(f"rep {rep} {name:>6s} {v:16s} {rec['atoms']:6d} atoms  "
                      f"cpu {rec['loop_cpu_s'] / rec['steps'] / rec['atoms'] * 1e9:6.1f} "
                      f"ns/atom-step ({rec['cpu_share']:.0%} of a core, "
                      f"load {rec['loadavg_before'][0]:.2f})", flush=True)
    summary = summarize(runs, cases, groups, variants, a.min_atoms_fit)
    rec = {"what": "cost per atom-step of the uniaxial test (built-in mortar cylinder, method "
                   "contacts) against size, per LAMMPS timing section, in CPU time",
           "script": "bench/atomstep_scaling.py", "argv": sys.argv[1:], "steps": a.steps,
           "repeats": a.repeats, "groups": groups, "variants": variants,
           "caches": caches(), "bytes_touched_per_step": BYTES,
           "bench_seconds": time.time() - t_start, "summary": summary, "runs": runs}
    path = write_record(a.name, rec)
    print(f"wrote {path}")
    for key, entry in summary.items():
        print(f"\n{key}:")
        print("  case  atoms  bonds b/atom ws_MB ns/atom-step  Pair  Bond Modify Other "
              "Output  Bond/bond Pair/neigh")
        for r in entry["rows"]:
            sc = r["section_cpu_ns_per_atom_step"]
            print(f"{r['case']:>6s} {r['atoms']:6d} {r['bonds']:6d} {r['bonds_per_atom']:5.2f} "
                  f"{r['working_set_MB']:6.1f} {r['cpu_ns_per_atom_step']:8.1f}     "
                  f"{sc['Pair']:5.1f} {sc['Bond']:5.1f} {sc['Modify']:5.1f} {sc['Other']:5.1f} "
                  f"{sc['Output']:5.1f}  {r['bond_cpu_ns_per_bond_step']:8.2f}  "
                  f"{r['pair_cpu_ns_per_neighbour_step']:8.2f}")
        for ek in [k for k in entry if k.startswith("exponents")]:
            print(f"{ek}: " + ", ".join(f"{k} {x:.3f}" for k, x in entry[ek].items()))


if __name__ == "__main__":
    main()
