"""Communication volume of the uniaxial test under MPI, per decomposition design (issue 16).

Writes the uniaxial deck of a specimen once (``lmpdem deck uniaxial``), makes variants of it by
text substitution and runs each on 1, 2 and 4 ranks (``nice -n 19 mpiexec -n N python THIS
--worker DIR``: the deck runs in-process on every rank, lmpdem's third run mode, so that each
rank can also report what LAMMPS's end-of-run statistics do not: its sub-domain, and how many
of its ghost atoms own a rigid body). From LAMMPS's log it takes Nlocal, Nghost, Neighs, the
task timing breakdown and the thermo; from a stated model (the ``MODEL`` constants, read off
LAMMPS's sources, see docs/scaling.md) it computes the doubles communicated per step and rank.

Designs:
  a      ``fix rigid/small molecule infile``, ``comm_modify vel yes cutoff`` = largest body + 2 d
         (the deck as lmpdem writes it today)
  a2     the same fix, the cutoff cut down to the largest owner-to-atom distance LAMMPS reports
         for the bodies + skin (what rigid/small itself checks)
  b      ``fix rigid molecule reinit no infile`` (global body sums, one MPI_Allreduce of 6 doubles
         per body per step), the cutoff back to 2.5 d + skin (bonds and contacts only)
each with ``brick`` (LAMMPS's default) and ``tiled`` (``comm_style tiled`` + ``balance 1.1 rcb``).

Then a strong-scaling model to 16 and 64 ranks: sub-domains from the same rules (LAMMPS's brick
grid, a recursive bisection like ``balance rcb``) laid over the specimen's atoms, ghosts counted
geometrically (checked against the measured 2- and 4-rank counts), and times from the 1-rank
compute rate and stated interconnect constants.

Usage: .venv/bin/python bench/mpi_comm.py [--specimen DIR] [--steps N] [--ranks 1,2,4]
"""
from __future__ import annotations

import argparse
import ctypes
import datetime as dt
import json
import math
import os
import platform
import re
import shutil
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
OUT_JSON = ROOT / "bench" / "mpi_comm.json"

#: doubles per atom or body, read off LAMMPS's sources (22 Jul 2025 and its neighbours):
#: AtomVec defaults x / x,v / f plus AtomVecBPMSphere's fields_comm_vel {omega, quat},
#: fields_reverse {torque}, fields_border_vel; FixRigidSmall::pack_forward_comm (INITIAL:
#: xcm, xgc, vcm, quat, omega, ex, ey, ez, conjqm; FINAL: vcm, omega, conjqm),
#: pack_reverse_comm (FORCE_TORQUE: fcm, torque); FixRigid::compute_forces_and_torques
#: (MPI_Allreduce of sum[nbody][6]).
MODEL = {
    "bytes_per_double": 8,
    "atom_forward_per_ghost": 13,   # x 3 + v 3 + omega 3 + quat 4 (comm_modify vel yes)
    "atom_reverse_per_ghost": 6,    # f 3 + torque 3 (newton pair on)
    "atom_border_per_ghost": 19,    # id type mask x v mol radius rmass omega quat; rebuilds
    "rigid_small_initial_per_ghost_body": 29,
    "rigid_small_final_per_ghost_body": 10,
    "rigid_small_reverse_per_ghost_body": 6,
    "rigid_allreduce_per_body": 6,
    "phases_per_step": {"rigid/small": 5, "rigid": 2},  # point-to-point phases per step
    "allreduce_per_step": {"rigid/small": 0, "rigid": 1},
}

#: interconnect assumed for the 16- and 64-rank model (not measured: this machine has 2 cores)
NET = {
    "latency_s": 2.0e-6,            # one MPI message, typical InfiniBand/Omni-Path, inter-node
    "bandwidth_B_s": 10.0e9,        # per rank link share, ~100 Gb/s HDR/EDR class
    "pack_B_s": 5.0e9,              # pack + unpack of ghost buffers (memory copy), per rank
}

DESIGNS = {
    "a": {"fix": "rigid/small", "cutoff": "deck"},
    "a2": {"fix": "rigid/small", "cutoff": "extent"},
    "b": {"fix": "rigid", "cutoff": "bonds"},
}
COMMS = ("brick", "tiled")


# ----------------------------------------------------------------------------- deck variants

def deck_values(text: str) -> dict[str, float]:
    """Numbers of the generated deck the variants need."""
    cut = float(re.search(r"^comm_modify\s+vel yes cutoff (\S+)", text, re.M).group(1))
    skin = float(re.search(r"^neighbor\s+(\S+) bin", text, re.M).group(1))
    return {"cutoff_deck_m": cut, "skin_m": skin}


def variant(text: str, design: str, comm: str, steps: int, thermo: int, cutoff_m: float) -> str:
    """The generated deck with the design's fix, cutoff and comm style, run for ``steps``."""
    fix = DESIGNS[design]["fix"]
    out = re.sub(r"^comm_modify\s+vel yes cutoff \S+",
                 ("comm_style      tiled\n" if comm == "tiled" else "")
                 + f"comm_modify     vel yes cutoff {cutoff_m!r}", text, count=1, flags=re.M)
    if comm == "tiled":
        # CommTiled has no reverse_comm_variable, which granular contact history
        # (FixNeighHistory::pre_exchange_newton) needs with newton pair on: pairs off
        out = re.sub(r"^newton\s+on off$", "newton          off off", out, count=1, flags=re.M)
        out = re.sub(r"^(read_data\s+\S+)$", r"\1\nbalance         1.1 rcb", out, count=1,
                     flags=re.M)
    if fix == "rigid":
        # reinit no: with infile, a second run would otherwise reset the bodies to the file
        out = re.sub(r"rigid/small molecule infile (\S+)", r"rigid molecule reinit no infile \1",
                     out, count=1)
    run = f"run             {steps}"
    if fix == "rigid/small":
        # who owns each body, read by the worker after the run (defined before it, so that the
        # run initialises it; it is evaluated only when asked)
        run = "compute         owners aggregate rigid/local bodies id\n" + run
    out = re.sub(r"^run\s+\d+ upto$", run, out, count=1, flags=re.M)
    out = re.sub(r"^thermo\s+\d+$", f"thermo          {thermo}", out, count=1, flags=re.M)
    out = re.sub(r"^(thermo_modify\s+lost.*)$", r"\1\nthermo_modify   format float %.16g", out,
                 count=1, flags=re.M)
    out = re.sub(r"^restart\s+.*\n", "", out, flags=re.M)
    for key in ("rigid/small" if fix == "rigid" else "rigid molecule", "upto"):
        if key in out:
            raise SystemExit(f"variant {design}/{comm}: substitution left {key!r} in the deck")
    return out


# ----------------------------------------------------------------------------- worker (per rank)

def _new_lammps(args: list[str]):
    for f in metadata.files("mpich") or []:
        if f.name == "libmpi.so.12":
            ctypes.CDLL(str(f.locate()), mode=ctypes.RTLD_GLOBAL)
            break
    from lmpdem.plugin import plugin_dir

    os.environ["LAMMPS_PLUGIN_PATH"] = plugin_dir()
    from lammps import LMP_STYLE_LOCAL, LMP_TYPE_VECTOR, lammps

    return lammps(cmdargs=args), LMP_STYLE_LOCAL, LMP_TYPE_VECTOR


def worker(run_dir: Path) -> None:
    """Run ``in.lmp`` on this rank, then write what this rank holds (``rank.K.json``)."""
    os.chdir(run_dir)
    lmp, style_local, type_vector = _new_lammps(["-log", "log.lammps", "-screen", "none"])
    lmp.file("in.lmp")
    rank = lmp.extract_setting("world_rank")
    nlocal, nghost = lmp.extract_setting("nlocal"), lmp.extract_setting("nghost")
    tags = np.asarray(lmp.numpy.extract_atom("id", nelem=nlocal + nghost), dtype=np.int64)
    owners: list[int] = []
    if "rigid/small" in Path("in.lmp").read_text():
        vec = lmp.numpy.extract_compute("owners", style_local, type_vector)
        owners = [] if vec is None else [int(t) for t in np.atleast_1d(vec)]
    rec = {"rank": rank, "nlocal": nlocal, "nghost": nghost,
           "sublo": list(lmp.extract_global("sublo")), "subhi": list(lmp.extract_global("subhi")),
           "owners_local": owners}
    np.save(f"ghost_tags.{rank}.npy", tags[nlocal:])
    Path(f"rank.{rank}.json").write_text(json.dumps(rec))
    lmp.close()


# ----------------------------------------------------------------------------- log parsing

def parse_log(path: Path) -> dict:
    text = path.read_text()
    out: dict = {}
    m = re.search(r"Loop time of (\S+) on (\d+) procs for (\d+) steps with (\d+) atoms", text)
    out.update(loop_s=float(m.group(1)), procs=int(m.group(2)), steps=int(m.group(3)),
               atoms=int(m.group(4)))
    grids = re.findall(r"(\d+) by (\d+) by (\d+) MPI processor grid", text)
    out["grid"] = [int(v) for v in grids[-1]] if grids else None
    m = re.search(r"ghost atom cutoff = (\S+)", text)
    out["ghost_cutoff_m"] = float(m.group(1))
    m = re.search(r"(\S+) = max distance from body owner to body atom", text)
    out["max_owner_distance_m"] = float(m.group(1)) if m else None
    timing = {}
    for name in ("Pair", "Bond", "Neigh", "Comm", "Output", "Modify"):
        m = re.search(rf"^{name}\s+\|\s*(\S+)\s+\|\s*(\S+)\s+\|\s*(\S+)\s+\|\s*(\S+)\s+\|\s*(\S+)",
                      text, re.M)
        timing[name] = {"min_s": float(m.group(1)), "avg_s": float(m.group(2)),
                        "max_s": float(m.group(3)), "pct": float(m.group(5))}
    m = re.search(r"^Other\s+\|\s+\|\s*(\S+)\s+\|.*\|\s*(\S+)$", text, re.M)
    timing["Other"] = {"avg_s": float(m.group(1)), "pct": float(m.group(2))}
    out["timing"] = timing
    for name in ("Nlocal", "Nghost", "Neighs"):
        m = re.search(rf"^{name}:\s+(\S+) ave\s+(\S+) max\s+(\S+) min", text, re.M)
        out[name] = {"ave": float(m.group(1)), "max": float(m.group(2)), "min": float(m.group(3))}
    out["neighbor_builds"] = int(re.search(r"Neighbor list builds = (\d+)", text).group(1))
    # thermo: the block after the "Step ..." header up to "Loop time"
    block = text.split("   Step ")[-1].split("Loop time")[0].splitlines()
    cols = ["Step", *block[0].split()]
    rows = [[float(v) for v in ln.split()] for ln in block[1:] if ln.strip()]
    out["thermo"] = {"columns": cols, "rows": rows}
    return out


# ----------------------------------------------------------------------------- the model

def comm_doubles(fix: str, nghost: float, ghost_bodies: float, nbody: int, procs: int,
                 newton_pair: bool = True) -> dict:
    """Doubles one rank moves per (non-rebuild) step, by part (no reverse comm of atom forces
    with newton pair off)."""
    mdl = MODEL
    parts = {"atom_forward": mdl["atom_forward_per_ghost"] * nghost,
             "atom_reverse": mdl["atom_reverse_per_ghost"] * nghost if newton_pair else 0.0}
    if fix == "rigid/small":
        parts["bodies_p2p"] = (mdl["rigid_small_initial_per_ghost_body"]
                               + mdl["rigid_small_final_per_ghost_body"]
                               + mdl["rigid_small_reverse_per_ghost_body"]) * ghost_bodies
        parts["bodies_allreduce"] = 0.0
    else:
        parts["bodies_p2p"] = 0.0
        # bandwidth-optimal allreduce (reduce-scatter + allgather): 2 (P-1)/P of the vector sent
        parts["bodies_allreduce"] = (mdl["rigid_allreduce_per_body"] * nbody
                                     * 2.0 * (procs - 1) / procs) if procs > 1 else 0.0
    parts["total"] = sum(parts.values())
    return parts


def brick_grid(procs: int, box: np.ndarray) -> tuple[int, int, int]:
    """LAMMPS's default grid: the factorisation with the least sub-domain surface (first found)."""
    lx, ly, lz = box[1] - box[0]
    best, grid = math.inf, (procs, 1, 1)
    for px in range(1, procs + 1):
        if procs % px:
            continue
        for py in range(1, procs // px + 1):
            if (procs // px) % py:
                continue
            pz = procs // px // py
            surf = lx / px * ly / py + lx / px * lz / pz + ly / py * lz / pz
            if surf < best:
                best, grid = surf, (px, py, pz)
    return grid


def brick_domains(procs: int, box: np.ndarray) -> list[np.ndarray]:
    px, py, pz = brick_grid(procs, box)
    edges = [np.linspace(box[0, k], box[1, k], n + 1) for k, n in enumerate((px, py, pz))]
    return [np.array([[edges[0][i], edges[1][j], edges[2][k]],
                      [edges[0][i + 1], edges[1][j + 1], edges[2][k + 1]]])
            for k in range(pz) for j in range(py) for i in range(px)]


def rcb_domains(procs: int, box: np.ndarray, x: np.ndarray) -> list[np.ndarray]:
    """Recursive bisection of the longest side at the atom-count quantile (like balance rcb)."""
    if procs == 1:
        return [box]
    dim = int(np.argmax(box[1] - box[0]))
    lo_p = procs // 2
    cut = float(np.quantile(x[:, dim], lo_p / procs)) if len(x) else float(box[:, dim].mean())
    left, right = box.copy(), box.copy()
    left[1, dim] = right[0, dim] = cut
    inside = x[:, dim] < cut
    return rcb_domains(lo_p, left, x[inside]) + rcb_domains(procs - lo_p, right, x[~inside])


def ghosts_in(dom: np.ndarray, x: np.ndarray, cut: float) -> np.ndarray:
    """Atoms within the sub-domain grown by the ghost cutoff and not in the sub-domain."""
    grown = np.all((x >= dom[0] - cut) & (x < dom[1] + cut), axis=1)
    own = np.all((x >= dom[0]) & (x < dom[1]), axis=1)
    return grown & ~own


def geometry(doms: list[np.ndarray], x: np.ndarray, owner_x: np.ndarray, cut: float) -> dict:
    """Nlocal, Nghost, ghost bodies and message partners per rank, from sub-domains alone."""
    nloc, ngh, gb, partners = [], [], [], []
    for i, d in enumerate(doms):
        nloc.append(int(np.all((x >= d[0]) & (x < d[1]), axis=1).sum()))
        ngh.append(int(ghosts_in(d, x, cut).sum()))
        gb.append(int(ghosts_in(d, owner_x, cut).sum()) if len(owner_x) else 0)
        partners.append(sum(1 for j, e in enumerate(doms) if j != i
                            and np.all(e[0] < d[1] + cut) and np.all(e[1] > d[0] - cut)))
    return {"nlocal": nloc, "nghost": ngh, "ghost_bodies": gb, "partners": partners}


def read_atoms(data: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tags, positions and box of a bpm/sphere data file."""
    lines = data.read_text().splitlines()
    box = np.zeros((2, 3))
    for ln in lines[:20]:
        for k, ax in enumerate("xyz"):
            if ln.endswith(f"{ax}lo {ax}hi"):
                box[:, k] = [float(v) for v in ln.split()[:2]]
    start = next(i for i, ln in enumerate(lines) if ln.startswith("Atoms")) + 2
    rows = []
    for ln in lines[start:]:
        if not ln.strip():
            break
        rows.append(ln.split()[:8])
    arr = np.array(rows, dtype=float)
    return arr[:, 0].astype(np.int64), arr[:, 5:8], box


# ----------------------------------------------------------------------------- driver

def run_case(case_dir: Path, procs: int) -> str | None:
    """Run one case; the LAMMPS error (or the launcher's tail) if it failed, else None."""
    for old in case_dir.glob("rank.*.json"):
        old.unlink()
    for old in case_dir.glob("ghost_tags.*.npy"):
        old.unlink()
    cmd = ["nice", "-n", "19", str(VENV_BIN / "mpiexec"), "-n", str(procs), sys.executable,
           str(Path(__file__).resolve()), "--worker", str(case_dir)]
    env = dict(os.environ, OMP_NUM_THREADS="1")
    res = subprocess.run(cmd, cwd=case_dir, env=env, capture_output=True, text=True)
    if res.returncode == 0:
        (case_dir / "failed.txt").unlink(missing_ok=True)
        return None
    log = case_dir / "log.lammps"
    errors = [ln for ln in log.read_text().splitlines() if ln.startswith("ERROR")] \
        if log.exists() else []
    msg = errors[0] if errors else (res.stdout + res.stderr)[-2000:]
    (case_dir / "failed.txt").write_text(msg + "\n")
    return msg


def collect(case_dir: Path, fix: str, nbody: int) -> dict:
    row = parse_log(case_dir / "log.lammps")
    ranks = sorted((json.loads(p.read_text()) for p in case_dir.glob("rank.*.json")),
                   key=lambda r: r["rank"])
    owners = {t for r in ranks for t in r["owners_local"]}
    gb = []
    for r in ranks:
        tags = np.load(case_dir / f"ghost_tags.{r['rank']}.npy")
        gb.append(int(np.isin(tags, np.fromiter(owners, dtype=np.int64)).sum()) if owners else 0)
    row["per_rank"] = [{"rank": r["rank"], "nlocal": r["nlocal"], "nghost": r["nghost"],
                        "ghost_bodies": g, "sublo": r["sublo"], "subhi": r["subhi"]}
                       for r, g in zip(ranks, gb, strict=True)]
    row["bodies_owned_total"] = len(owners) if fix == "rigid/small" else nbody
    newton = re.search(r"^newton\s+on", (case_dir / "in.lmp").read_text(), re.M) is not None
    row["newton_pair"] = newton
    per = [comm_doubles(fix, r["nghost"], g, nbody, row["procs"], newton)
           for r, g in zip(ranks, gb, strict=True)]
    bpd = MODEL["bytes_per_double"]
    row["comm_bytes_per_step"] = {
        "ave": float(np.mean([p["total"] for p in per]) * bpd),
        "max": float(np.max([p["total"] for p in per]) * bpd),
        "parts_ave": {k: float(np.mean([p[k] for p in per]) * bpd) for k in per[0]},
    }
    row["ghost_bodies"] = {"ave": float(np.mean(gb)), "max": int(np.max(gb))}
    row["imbalance_nlocal"] = row["Nlocal"]["max"] / row["Nlocal"]["ave"]
    row["step_s"] = row["loop_s"] / row["steps"]
    return row


def physics_check(rows: dict, procs: int = 1) -> dict:
    """Largest difference of thermo columns between designs a and b on one rank (brick)."""
    ta, tb = rows.get(f"a_brick_{procs}"), rows.get(f"b_brick_{procs}")
    if not ta or not tb:
        return {}
    cols = ta["thermo"]["columns"]
    A, B = np.array(ta["thermo"]["rows"]), np.array(tb["thermo"]["rows"])
    n = min(len(A), len(B))
    out = {"ranks": procs, "rows_compared": n, "last_step": int(A[n - 1, 0])}
    for name in ("v_stress", "c_kinetic", "v_broken"):
        k = cols.index(name)
        a, b = A[:n, k], B[:n, k]
        scale = np.maximum(np.abs(a), 1e-300)
        rel = np.abs(a - b) / scale
        out[name] = {"max_abs_diff": float(np.max(np.abs(a - b))),
                     "max_rel_diff": float(np.max(rel[np.abs(a) > 0])) if np.any(a) else 0.0,
                     "final_a": float(a[-1]), "final_b": float(b[-1])}
    return out


def scaling_model(rows: dict, x: np.ndarray, owner_x: np.ndarray, box: np.ndarray,
                  cutoffs: dict[str, float], nbody: int, procs_list: list[int]) -> dict:
    """Per-step time per design and rank count: compute from the 1-rank rate, comm from the
    geometric ghost counts and NET."""
    one = rows.get("a_brick_1")
    t_atom = one["step_s"] / one["atoms"]
    model: dict = {"t_atom_step_s": t_atom, "net": NET, "designs": {}}
    bpd = MODEL["bytes_per_double"]
    for design, spec in DESIGNS.items():
        fix, cut = spec["fix"], cutoffs[design]
        for comm in COMMS:
            key = f"{design}_{comm}"
            out = []
            for p in procs_list:
                doms = brick_domains(p, box) if comm == "brick" else rcb_domains(p, box, x)
                g = geometry(doms, x, owner_x if fix == "rigid/small" else x[:0], cut)
                per = [comm_doubles(fix, ng, gb, nbody, p, comm == "brick")
                       for ng, gb in zip(g["nghost"], g["ghost_bodies"], strict=True)]
                vol = [q["total"] * bpd for q in per]
                imax = int(np.argmax(np.array(g["nlocal"]) + 0.0 * np.array(vol)))
                t_comp = t_atom * max(g["nlocal"])
                phases = MODEL["phases_per_step"][fix] - (0 if comm == "brick" else 1)
                msgs = phases * max(g["partners"])
                t_lat = msgs * NET["latency_s"]
                t_bw = max(vol) / NET["bandwidth_B_s"] + max(vol) / NET["pack_B_s"]
                t_red = 0.0
                if MODEL["allreduce_per_step"][fix] and p > 1:
                    t_red = (2 * math.ceil(math.log2(p)) * NET["latency_s"]
                             + MODEL["rigid_allreduce_per_body"] * nbody * bpd * 2 * (p - 1) / p
                             / NET["bandwidth_B_s"])
                t_comm = t_lat + t_bw
                t = t_comp + t_comm
                out.append({
                    "procs": p, "nlocal_max": max(g["nlocal"]),
                    "nlocal_ave": float(np.mean(g["nlocal"])),
                    "imbalance": max(g["nlocal"]) / float(np.mean(g["nlocal"])),
                    "nghost_ave": float(np.mean(g["nghost"])), "nghost_max": max(g["nghost"]),
                    "ghost_bodies_max": max(g["ghost_bodies"]),
                    "partners_max": max(g["partners"]),
                    "bytes_per_step_ave": float(np.mean(vol)), "bytes_per_step_max": max(vol),
                    "heaviest_rank": imax,
                    "t_compute_s": t_comp, "t_p2p_s": t_comm, "t_allreduce_s": t_red,
                    "t_step_s": t + t_red,
                })
            t1 = out[0]["t_step_s"] if out[0]["procs"] == 1 else t_atom * len(x)
            for o in out:
                o["speedup"] = t1 / o["t_step_s"]
                o["efficiency"] = o["speedup"] / o["procs"]
            model["designs"][key] = {"fix": fix, "ghost_cutoff_m": cut, "points": out}
    return model


def resume_deck(deck: str, restart: str) -> str:
    """A fresh-test variant made into a resumed segment the way uniaxial_resume.lmp.j2 does it:
    the restart instead of the data file, no platen groups (they persist), no bond style or
    coefficients (in the restart), the bodies' infile from the restart's ``.rigid`` file."""
    out = re.sub(r"^read_data\s+\S+$", f"read_restart    {restart}", deck, count=1, flags=re.M)
    out = re.sub(r"^(region\s+near_|group\s+(near_|top_|bottom_)|bond_style|bond_coeff).*\n",
                 "", out, flags=re.M)
    out = re.sub(r"infile \S+", f"infile {restart}.rigid", out, count=1)
    return re.sub(r"^restart\s+.*\n", "", out, flags=re.M)


def restart_check(text: str, work: Path, cutoffs: dict[str, float], steps: int = 300,
                  every: int = 100) -> dict:
    """Does each fix write ``<restart>.rigid`` beside its restarts, and does a run resumed from
    one (read_restart + the fix's infile from it) follow the uninterrupted run?"""
    out: dict = {}
    for design in ("a", "b"):
        case = work / f"restart_{design}"
        case.mkdir(parents=True, exist_ok=True)
        for f in ("specimen.data", "bodies.infile"):
            if not (case / f).exists():
                shutil.copyfile(work / "base" / f, case / f)
        ref = variant(text, design, "brick", steps, 20, cutoffs[design])
        ref = re.sub(r"^(thermo\s+\d+)$", rf"\1\nrestart         {every} restart.a.bin "
                     "restart.b.bin", ref, count=1, flags=re.M)
        (case / "in.lmp").write_text(ref)
        res = resume_deck(ref, "restart.a.bin")
        res = re.sub(r"^run\s+\d+$", f"run             {steps - every}", res, count=1,
                     flags=re.M)
        (case / "in.resume.lmp").write_text(res)
        env = dict(os.environ, OMP_NUM_THREADS="1")
        lmp = str(VENV_BIN / "lmp")
        r1 = subprocess.run(["nice", "-n", "19", lmp, "-in", "in.lmp", "-log", "log.lammps",
                             "-screen", "none"], cwd=case, env=env)
        rigid = sorted(p.name for p in case.glob("restart.*.rigid"))
        head = (case / "restart.a.bin.rigid").read_text().splitlines()[0] \
            if (case / "restart.a.bin.rigid").exists() else None
        row = {"fix": DESIGNS[design]["fix"], "rigid_files": rigid, "rigid_header": head,
               "ref_exit": r1.returncode}
        if head:
            r2 = subprocess.run(["nice", "-n", "19", lmp, "-in", "in.resume.lmp", "-log",
                                 "log.resume.lammps", "-screen", "none"], cwd=case, env=env)
            row["resume_exit"] = r2.returncode
            errs = [ln for ln in (case / "log.resume.lammps").read_text().splitlines()
                    if ln.startswith("ERROR")]
            row["resume_error"] = errs[0] if errs else None
            if r2.returncode == 0:
                a = parse_log(case / "log.lammps")["thermo"]
                b = parse_log(case / "log.resume.lammps")["thermo"]
                A, B = np.array(a["rows"]), np.array(b["rows"])
                common = sorted(set(A[:, 0]) & set(B[:, 0]) - {float(every)})
                k = a["columns"].index("v_stress")
                ka = a["columns"].index("c_kinetic")
                da = {int(s): (A[A[:, 0] == s][0], B[B[:, 0] == s][0]) for s in common}
                row["compared_steps"] = [int(s) for s in common]
                row["stress_max_rel_diff"] = max(abs(x[k] - y[k]) / abs(x[k])
                                                 for x, y in da.values())
                row["ke_max_rel_diff"] = max(abs(x[ka] - y[ka]) / abs(x[ka])
                                             for x, y in da.values())
        out[design] = row
    return out


def machine() -> dict:
    cpu = ""
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo")
                   if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(),
            "python": platform.python_version(), "lammps": metadata.version("lammps"),
            "mpich": metadata.version("mpich"), "loadavg_at_start": load,
            "note": "shared 2-core machine, runs under nice -n 19, 4 ranks oversubscribed"}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--specimen", default=str(ROOT / "runs" / "speed" / "spec_drop"))
    ap.add_argument("--steps", type=int, default=300)
    ap.add_argument("--ranks", default="1,2,4")
    ap.add_argument("--thermo", type=int, default=20)
    ap.add_argument("--work", default=str(ROOT / "runs" / "mpi"),
                    help="scratch folder (git-ignored)")
    ap.add_argument("--model-ranks", default="1,2,4,16,64")
    ap.add_argument("--rerun", action="store_true", help="run cases whose log is already there")
    ap.add_argument("--collect-only", action="store_true",
                    help="run nothing new: record the cases already run, list the others")
    ap.add_argument("--restart-steps", type=int, default=120,
                    help="steps of the restart check (a restart at half of them)")
    ap.add_argument("--no-restart-check", action="store_true",
                    help="skip the write_restart / read_restart check of the two fixes")
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        worker(Path(args.worker))
        return 0

    ranks = [int(v) for v in args.ranks.split(",")]
    work = Path(args.work)
    base = work / "base"
    if not (base / "in.lmp").exists():
        work.mkdir(parents=True, exist_ok=True)
        subprocess.run([str(VENV_BIN / "lmpdem"), "deck", "uniaxial", "--out", str(base),
                        "--set", f"specimen={args.specimen}"], check=True)
    text = (base / "in.lmp").read_text()
    vals = deck_values(text)
    meta = json.loads((base / "specimen.json").read_text())
    d = float(meta["fill_diameter_m"])
    nbody = int(meta["n_bodies"])
    cut_bonds = 2.5 * d + vals["skin_m"]
    cutoffs = {"a": vals["cutoff_deck_m"], "b": cut_bonds}

    rows: dict = {}
    failed: dict[str, str] = {}
    order = [("a", c) for c in COMMS] + [("b", c) for c in COMMS] + [("a2", c) for c in COMMS]
    for design, comm in order:
        if design == "a2":
            ext = rows["a_brick_1"]["max_owner_distance_m"] if "a_brick_1" in rows else None
            if ext is None:
                continue
            cutoffs["a2"] = max(ext + vals["skin_m"], cut_bonds)
        for p in ranks:
            key = f"{design}_{comm}_{p}"
            case = work / key
            deck = variant(text, design, comm, args.steps, args.thermo, cutoffs[design])
            same = (case / "in.lmp").exists() and (case / "in.lmp").read_text() == deck
            done = same and (case / "log.lammps").exists() and (
                list(case.glob("rank.*.json")) or (case / "failed.txt").exists())
            if not done and args.collect_only:
                failed[key] = "not run (--collect-only)"
                continue
            if args.rerun or not done:
                case.mkdir(parents=True, exist_ok=True)
                for f in ("specimen.data", "bodies.infile"):
                    if not (case / f).exists():
                        shutil.copyfile(base / f, case / f)
                (case / "in.lmp").write_text(deck)
                (case / "log.lammps").unlink(missing_ok=True)
                print(f"running {key} ...", flush=True)
                run_case(case, p)
            if (case / "failed.txt").exists() and not (same and list(case.glob("rank.*.json"))):
                failed[key] = (case / "failed.txt").read_text().strip()
                print(f"  {key} failed: {failed[key]}", flush=True)
                continue
            row = collect(case, DESIGNS[design]["fix"], nbody)
            row.update(design=design, comm=comm, fix=DESIGNS[design]["fix"],
                       cutoff_set_m=cutoffs[design])
            rows[key] = row

    tags, x, box = read_atoms(base / "specimen.data")
    owners = set()
    for p in ranks:
        case = work / f"a_brick_{p}"
        for rf in case.glob("rank.*.json"):
            owners.update(json.loads(rf.read_text())["owners_local"])
        if owners:
            break
    owner_x = x[np.isin(tags, np.fromiter(owners, dtype=np.int64))]
    model = scaling_model(rows, x, owner_x, box, cutoffs, nbody,
                          [int(v) for v in args.model_ranks.split(",")])
    # the geometric ghost count against the measured one, same sub-domains
    checks = []
    for key, row in rows.items():
        doms = [np.array([r["sublo"], r["subhi"]]) for r in row["per_rank"]]
        fix = row["fix"]
        g = geometry(doms, x, owner_x if fix == "rigid/small" else x[:0], row["ghost_cutoff_m"])
        checks.append({"case": key,
                       "nghost_measured_ave": row["Nghost"]["ave"],
                       "nghost_geometric_ave": float(np.mean(g["nghost"])),
                       "ghost_bodies_measured_ave": row["ghost_bodies"]["ave"],
                       "ghost_bodies_geometric_ave": float(np.mean(g["ghost_bodies"]))})
    model["geometry_check"] = checks

    restarts = {} if args.no_restart_check else restart_check(
        text, work, cutoffs, args.restart_steps, args.restart_steps // 2)
    record = {
        "what": "communication volume of the uniaxial test per MPI decomposition design",
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "machine": machine(),
        "command": " ".join([Path(sys.executable).name, "bench/mpi_comm.py",
                             *(argv if argv is not None else sys.argv[1:])]),
        "specimen": {"path": args.specimen, "atoms": int(meta["n_atoms"]),
                     "bonds": int(meta["n_bonds"]), "bodies": nbody, "sphere_diameter_m": d,
                     "box_m": box.tolist()},
        "steps": args.steps, "cutoffs_m": cutoffs, "skin_m": vals["skin_m"],
        "model_constants": MODEL,
        "failed_cases": failed,
        "cases": {k: {kk: vv for kk, vv in v.items() if kk != "thermo"} for k, v in rows.items()},
        "thermo": {k: v["thermo"] for k, v in rows.items() if k.endswith("_1")},
        "physics_check_a_vs_b": physics_check(rows),
        "restart_check": restarts,
        "scaling_model": model,
    }
    OUT_JSON.write_text(json.dumps(record, indent=1) + "\n")
    print_table(rows, model, record["physics_check_a_vs_b"])
    print(f"\nwritten {OUT_JSON}")
    return 0


def print_table(rows: dict, model: dict, phys: dict) -> None:
    head = (f"{'case':<14}{'P':>3}{'cut mm':>8}{'Nloc ave':>10}{'max/ave':>8}{'Ngh ave':>9}"
            f"{'Ngh max':>9}{'Gbody':>7}{'kB/step ave':>12}{'kB max':>9}{'Comm %':>8}"
            f"{'ms/step':>9}")
    print(head)
    for r in rows.values():
        name = r["design"] + "_" + r["comm"]
        print(f"{name:<14}{r['procs']:>3}{r['ghost_cutoff_m'] * 1e3:>8.2f}"
              f"{r['Nlocal']['ave']:>10.0f}{r['imbalance_nlocal']:>8.3f}"
              f"{r['Nghost']['ave']:>9.0f}"
              f"{r['Nghost']['max']:>9.0f}{r['ghost_bodies']['ave']:>7.0f}"
              f"{r['comm_bytes_per_step']['ave'] / 1e3:>12.1f}"
              f"{r['comm_bytes_per_step']['max'] / 1e3:>9.1f}"
              f"{r['timing']['Comm']['pct']:>8.2f}{r['step_s'] * 1e3:>9.2f}")
    print("\nmodel (geometric ghosts, NET constants):")
    print(f"{'design':<10}{'P':>4}{'max/ave':>8}{'Ngh max':>9}{'kB max':>9}{'t_step ms':>10}"
          f"{'comm %':>8}{'eff':>6}")
    for key, m in model["designs"].items():
        for o in m["points"]:
            tc = o["t_p2p_s"] + o["t_allreduce_s"]
            print(f"{key:<10}{o['procs']:>4}{o['imbalance']:>8.3f}{o['nghost_max']:>9}"
                  f"{o['bytes_per_step_max'] / 1e3:>9.1f}{o['t_step_s'] * 1e3:>10.3f}"
                  f"{100 * tc / o['t_step_s']:>8.1f}{o['efficiency']:>6.2f}")
    if phys:
        print("\nphysics a vs b (1 rank):",
              {k: v for k, v in phys.items() if not isinstance(v, dict)},
              {k: f"rel {v['max_rel_diff']:.2e}" for k, v in phys.items() if isinstance(v, dict)})


if __name__ == "__main__":
    sys.exit(main())
