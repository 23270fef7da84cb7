"""The method's packing study at the method's size (issue 20, docs/packing.md "The study at
the method's size"): triaxial (3D: spheres, SAR 1.5-3.5 ellipsoid clumps) and biaxial (2D:
disks, PGF 4-8 polygon clumps) at 10 MPa, initial specimen 100 x 200 mm, AC-16/20/25, five
seeds per point, and a rate ladder (servo strain rate 10, 3, 1, 0.3 /s) on four points, AC-20:
3D spheres (seed 1), 2D PGF 6 polygon clumps (seeds 1-3), 3D SAR 1.5 ellipsoid clumps (seeds
1-3; at 1 /s also with the scenes' approach stage) and SAR 3.5 (seeds 1-3 at 3 /s, seed 1 at
1 /s with the approach stage; SAR 1.5 also at 0.3 /s): ``LADDER_RUNS``. The ladder shows the
clumps not converged at 10 /s, so the points run again under a slow protocol (``SLOW_RATE``
1 /s after an approach stage at 10 /s to solid fraction ``SLOW_APPROACH`` in 3D and area
fraction ``SLOW_APPROACH_2D`` in 2D, AC-20 first; PGF 6's ladder at 1 and 0.3 /s with the 2D
hand-over), and ``summarize`` gives its porosity and the statements' verdicts beside the 10 /s
ones.

Not part of the test suite. Resumable, in one lane or two (one per core):

    nice -n 10 .venv/bin/python bench/packing_method.py run --lane 1 --commit &  # what is missing
    nice -n 10 .venv/bin/python bench/packing_method.py run --lane 2 --commit &
    .venv/bin/python bench/packing_method.py plan                      # jobs, cost, core-hours
    .venv/bin/python bench/packing_method.py summarize                 # statistics, figure
                                          # -> bench/packing_method_summary.json, .png

``run`` goes through the jobs in priority order (one run of each kind first, to measure the
cost; the spheres' rate ladder; spheres and disks; the AC-20 curve of each clump shape and its
ladder; the slow protocol's AC-20 points, seed by seed; then the other gradations). Each lane
takes the next job that has no record and no other lane's claim
(``runs/packing_method/claims/<job>.lane``, made exclusively; a dead lane's claim is taken
over). After each finished run it writes the run's record into ``bench/packing_method.json``
(under a lock, atomically, keeping the other lane's records) and, with ``--commit``, commits
that file alone. A rerun skips every recorded job (``--retry-failed`` reruns the failed ones),
so an interrupted study carries on where it stopped. A run that stalls (the scenes' stall
check: on target, never balanced) runs again at half its step (``run_one``); its record keeps
the stalled runs. ``--deadline HH:MM`` (local time; the next
one, so an earlier hour is tomorrow's) starts no job whose wall time would end after it: its
measured wall time (same case, else same kind), or its sphere-steps at the pace of the last runs
of its kind finished, whichever is slower. Run folders go
under ``runs/packing_method/`` (not committed); ``touch runs/packing_method/STOP`` ends every
lane after its current job (a STOP older than a lane's start is ignored, so it needs no
cleaning up).
"""

from __future__ import annotations

import argparse
import contextlib
import fcntl
import json
import logging
import math
import os
import resource
import shutil
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from common import claim, git_commit, machine  # noqa: E402

RECORD = HERE / "packing_method.json"
SUMMARY = HERE / "packing_method_summary.json"
RUNS = Path("runs/packing_method")
CLAIMS = RUNS / "claims"    # one file per job a lane is running (bench/common.claim)
STOP = RUNS / "STOP"  # `touch` it: every lane ends after its current job
# the deadline's pace: sphere-steps per wall second of the last PACE_RUNS runs finished within
# PACE_WINDOW_S (on the shared machine the pace of one case's runs varied 2.3-fold)
PACE_RUNS = 2
PACE_WINDOW_S = 6 * 3600.0
GRADATIONS = ("AC-16", "AC-20", "AC-25")
SARS = (1.5, 2.0, 2.5, 3.0, 3.5)
PGFS = (4, 5, 6, 7, 8)
SEEDS = (1, 2, 3, 4, 5)
RATE = 10.0                     # the scenes' default servo strain rate, 1/s
#: measurement region inset from the final walls, in largest body sizes: the scenes' default 2
#: leaves no region in a graded specimen (AC-20: 2 x 22.4 mm inside a final radius of about
#: 35 mm); half a body size keeps the region clear of the wall-contact layer's centres
WALL_MARGIN = 0.5
#: the same in 2D, a quarter: the rectangle compacts to about half its width (area fraction 0.2
#: -> 0.8) against 0.69 of the cylinder's, and half a body in leaves AC-25's rectangle (24 mm)
#: narrower than its largest body (28.9 mm)
WALL_MARGIN_2D = 0.25
MAX_TIME_S = 0.3                # the scenes' default cap on the simulated time, at RATE
LADDER = (3.0, 1.0, 0.3)        # the rate ladder's slower rungs
#: hand-over solid fraction of the ladder's approach-stage runs, per SAR: before the bodies
#: meet, where the mean wall stress first reaches 10 kPa: SAR 1.5 at 0.43-0.49 of the initial
#: volume at 3 /s (seeds 1-3), 0.40 at 1 /s (seed 1); SAR 3.5 at 0.52 at 3 /s (seed 1; its
#: elongated bodies jam looser). So 0.4 (the hand-over at volume 0.5) and 0.3 (volume 0.67)
#: In 2D (eleventh session), PGF 6 seed 1 at 3 /s: the mean wall stress stays above 10 kPa
#: only from area fraction 0.716 (bursts of a few hundred Pa from single bodies before, the
#: first at 0.40), reached at step 452,800 of 560,800: 81 % of the run is the loose approach.
#: So 0.5 (area 0.41 of the initial), well before the bodies meet
APPROACH = {"SAR 1.5": 0.4, "SAR 3.5": 0.3, "PGF 6": 0.5}
#: a job: scene, case, gradation, seed, servo rate, approach stage's hand-over fraction or None
Job = tuple[str, str, str, int, float, float | None]
#: the ladder's runs: (scene, case, gradation, seeds, rates, approach), each seed at each rate,
#: all paired with the same seed at RATE. Lone spheres (seed 1); 2D PGF 6 polygon clumps (about
#: 10 CPU minutes a seed: seed 1 alone gave 3 /s 0.035 below 10 /s, 2.5 times the spread
#: between seeds, so seeds 2 and 3 were added); 3D ellipsoid clumps: SAR 1.5, the cheapest (112
#: CPU s at 10 /s) and the tightest CI, came out 0.018 and 0.034 below 10 /s at 3 and 1 /s
#: (seed 1), so SAR 1.5 runs seeds 1-3 at 3 and 1 /s and SAR 3.5 seeds 1-3 at 3 /s (does the
#: rate's bias depend on SAR, which the SAR statement rests on?) and seed 1 at 1 /s.
#: ``approach``, when not None, is the hand-over solid fraction of an approach stage at RATE
#: (the scenes' ``approach_strain_rate_per_s``): the servo's slow rate starts only there, which
#: halves a 1 /s run (SAR 1.5 seed 1: 583,600 steps against 1,104,600); such a ladder is paired
#: with the same seed's plain run at RATE, and its rungs with the plain runs at their rate
#: (does the cheaper protocol give the slow rate's porosity?). SAR 1.5 at 1 /s lay 0.024 below
#: 10 /s, so it runs 0.3 /s too (approach stage only: about 1.8 M steps a seed): is 1 /s
#: converged? PGF 6 seeds 1-3 at 1 /s after an approach stage to 0.5 (eleventh session): does
#: the cheaper protocol give 1 /s's porosity in 2D too, and at what cost, for the 2D grid? And
#: 0.3 /s with it: is 1 /s converged in 2D? (run after the 2D slow grid's first curve)
LADDER_RUNS: tuple[tuple[str, str, str, tuple[int, ...], tuple[float, ...], float | None],
                   ...] = (
    ("triaxial", "sphere", "AC-20", (1,), (3.0, 1.0), None),
    ("biaxial", "PGF 6", "AC-20", (1, 2, 3), (3.0, 1.0), None),
    ("triaxial", "SAR 1.5", "AC-20", (1,), (3.0, 1.0), None),
    ("triaxial", "SAR 1.5", "AC-20", (2, 3), (3.0,), None),
    ("triaxial", "SAR 3.5", "AC-20", (1, 2), (3.0,), None),
    ("triaxial", "SAR 1.5", "AC-20", (1, 2, 3), (1.0,), APPROACH["SAR 1.5"]),
    ("triaxial", "SAR 1.5", "AC-20", (2, 3), (1.0,), None),
    ("triaxial", "SAR 3.5", "AC-20", (1,), (1.0,), APPROACH["SAR 3.5"]),
    ("triaxial", "SAR 3.5", "AC-20", (3,), (3.0,), None),
    ("triaxial", "SAR 1.5", "AC-20", (1, 2, 3), (0.3,), APPROACH["SAR 1.5"]),
    ("biaxial", "PGF 6", "AC-20", (1, 2, 3), (1.0,), APPROACH["PGF 6"]),
    ("biaxial", "PGF 6", "AC-20", (1, 2, 3), (0.3,), APPROACH["PGF 6"]))
#: the 3D points again under a slower protocol (eighth session), since the ladder shows the
#: ellipsoids' porosity not converged at 10 /s: the servo at SLOW_RATE after an approach stage
#: at RATE up to solid fraction SLOW_APPROACH, one hand-over for every shape (0.3: volume 0.67,
#: before the bodies of any SAR meet, SAR 3.5 at 0.52); spheres too, so that the statements
#: compare runs of one protocol. AC-20 first, five seeds, a whole curve over SAR per seed.
SLOW_RATE, SLOW_APPROACH = 1.0, 0.3
SLOW_CASES = ("sphere", *(f"SAR {x:g}" for x in SARS))
SLOW_GRADATIONS = ("AC-20", "AC-16", "AC-25")  # AC-20 first: its grids before the others
#: the 2D points under the same slow rate (eleventh session): PGF 6 at 10 /s lay 0.010 above
#: 1 /s in global porosity, and 81 % of a 2D run is the loose approach, so the 2D hand-over is
#: at area fraction SLOW_APPROACH_2D (APPROACH["PGF 6"]: the bodies meet from about 0.7).
#: Disks too, for the same reason as the spheres. AC-20, five seeds, a curve over PGF per seed.
#: Both grids for AC-16 and AC-25 too (twelfth session), after AC-20's: ``jobs``.
SLOW_APPROACH_2D = APPROACH["PGF 6"]
SLOW_CASES_2D = ("disk", *(f"PGF {k}" for k in PGFS))


def slow_approach(scene: str) -> float:
    """The slow protocol's hand-over fraction in ``scene``: 0.3 of the volume in 3D, 0.5 of
    the area in 2D."""
    return SLOW_APPROACH_2D if scene == "biaxial" else SLOW_APPROACH
T95 = {2: 12.71, 3: 4.303, 4: 3.182, 5: 2.776, 6: 2.571, 7: 2.447, 8: 2.365, 9: 2.306, 10: 2.262}
VALUES = ("porosity", "global_porosity", "coordination_number", "rattler_fraction",
          "equilibrated", "pressure_error", "unbalanced_force_ratio", "equilibrium_time_s",
          "steps", "n_bodies", "n_spheres", "max_overlap_over_d", "mean_overlap_over_d",
          "inertial_number_loaded_max", "inertial_number_final", "inertial_number_servo_limit",
          "kinetic_over_work_max", "kinetic_energy_max_J", "wall_work_J",
          "inertial_number_d_m", "stalled")
#: a run that stalls (the scenes' stall check: both stresses on target for ``stall_time_s``,
#: the bodies never balanced) runs again at half its step, at most this many times; a record
#: made before the check existed that ended at the cap on target and unbalanced counts as one
#: (AC-25 PGF 8 seed 2: a dashpot cycle at the Rayleigh step, docs/packing.md)
MAX_HALVINGS = 2


def shape(case: str) -> dict:
    """Scene parameters of a case name: ``sphere``, ``SAR 2.5``, ``disk``, ``PGF 6``."""
    if case in ("sphere", "disk"):
        return {"particle": case}
    kind, value = case.split()
    if kind == "SAR":
        return {"particle": "ellipsoid", "sar": float(value)}
    return {"particle": "polygon", "pgf": int(value)}


def kind(scene: str, case: str) -> str:
    return {"sphere": "3D spheres", "disk": "2D disks"}.get(
        case, "3D ellipsoid clumps" if scene == "triaxial" else "2D polygon clumps")


def key(scene: str, case: str, gradation: str, seed: int, rate: float,
        approach: float | None = None) -> str:
    return (f"{scene}|{case}|{gradation}|seed {seed}|rate {rate:g}"
            + ("" if approach is None else f"|approach {RATE:g} to {approach:g}"))


def job_of(rec: dict) -> Job:
    return (rec["scene"], rec["case"], rec["gradation"], rec["seed"],
            rec["servo_strain_rate_per_s"], rec.get("approach_solid_fraction"))


def _ladder_jobs(scene: str, case: str) -> list[Job]:
    """The ladder's jobs of one scene whose case starts with ``case``, in LADDER_RUNS' order."""
    return [(sc, c, g, sd, r, ap) for sc, c, g, seeds, rates, ap in LADDER_RUNS
            if sc == scene and c.startswith(case) for sd in seeds for r in rates]


def jobs() -> list[Job]:
    """Every job, in the order ``run`` takes them."""
    out: list[Job] = [("triaxial", "sphere", "AC-20", 1, RATE, None),
                      ("biaxial", "disk", "AC-20", 1, RATE, None),
                      ("biaxial", "PGF 6", "AC-20", 1, RATE, None),
                      ("triaxial", "SAR 2.5", "AC-20", 1, RATE, None)]
    out += _ladder_jobs("triaxial", "sphere")
    # cheapest first (bodies are lone spheres and disks), then every shape of one gradation
    # (AC-20, the method's specimen's) before the others: a whole curve over shape comes first
    out += [("triaxial", "sphere", g, s, RATE, None) for g in GRADATIONS for s in SEEDS]
    out += [("biaxial", "disk", g, s, RATE, None) for g in GRADATIONS for s in SEEDS]
    # each clump shape's AC-20 curve and its ladder, then the other gradations
    out += [("biaxial", f"PGF {k}", "AC-20", s, RATE, None) for s in SEEDS for k in PGFS]
    # the 2D slow protocol: the PGF 6 ladder's 1 /s approach runs, one curve over PGF (seed 1),
    # the ladder's 0.3 /s rung, then seeds 2-5 (a 2D run costs a tenth of a 3D one)
    def slow_grid(scene: str, g: str) -> list[Job]:  # seed by seed: a whole curve per seed
        cases = SLOW_CASES if scene == "triaxial" else SLOW_CASES_2D
        return [(scene, c, g, s, SLOW_RATE, slow_approach(scene)) for s in SEEDS for c in cases]

    first, *others = SLOW_GRADATIONS
    slow_2d = slow_grid("biaxial", first)
    ladder_2d = _ladder_jobs("biaxial", "PGF")
    out += [j for j in ladder_2d if j[4] >= SLOW_RATE]
    out += slow_2d[:len(SLOW_CASES_2D)]
    out += [j for j in ladder_2d if j[4] < SLOW_RATE]
    out += slow_2d[len(SLOW_CASES_2D):]
    out += [("triaxial", f"SAR {x:g}", "AC-20", s, RATE, None) for s in SEEDS for x in SARS]
    out += _ladder_jobs("triaxial", "SAR")
    out += slow_grid("triaxial", first)
    # the other gradations: the 2D slow grids (a tenth of a 3D run's cost), the 10 /s grids,
    # then the 3D slow grids (some 19 core-hours each)
    for g in others:
        out += slow_grid("biaxial", g)
    for g in ("AC-16", "AC-25"):
        out += [("biaxial", f"PGF {k}", g, s, RATE, None) for s in SEEDS for k in PGFS]
    for g in ("AC-16", "AC-25"):
        out += [("triaxial", f"SAR {x:g}", g, s, RATE, None) for s in SEEDS for x in SARS]
    for g in others:
        out += slow_grid("triaxial", g)
    unique: dict[str, Job] = {}
    for j in out:  # the probes come again in their sets: keep the first place
        unique.setdefault(key(*j), j)
    return list(unique.values())


def load() -> dict:
    if RECORD.exists():
        return json.loads(RECORD.read_text())
    return {"study": "packing at the method's size (issue 20)", "records": {}}


def save(data: dict) -> None:
    data["machine"] = machine()
    tmp = RECORD.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    os.replace(tmp, RECORD)


def job_params(case: str, gradation: str, seed: int, rate: float,
               approach: float | None = None) -> dict:
    p = {**shape(case), "gradation": gradation, "seed": seed, "servo_strain_rate_per_s": rate,
         "wall_margin": WALL_MARGIN_2D if case == "disk" or case.startswith("PGF") else
         WALL_MARGIN}
    if rate < RATE:  # the loose approach alone takes 0.04 s at 10 /s: the cap grows with 1/rate
        p["max_time_s"] = MAX_TIME_S * RATE / rate
    if approach is not None:  # the loose approach at the study's rate up to this fraction
        p.update(approach_strain_rate_per_s=RATE, approach_solid_fraction=approach)
    return p


def stale_step(rec: dict, job: tuple, cache: dict[tuple[str, str], float]) -> bool:
    """A polygon record run at another time step than the scene proposes today (the clumps'
    dashpot limit changed on 2026-12-16 for PGF 4, 5 and 7: docs/packing.md), halved
    ``step_halvings`` times after a stall, is run again. The step depends on the shape and the
    gradation, not the seed: one ``prepare`` each."""
    scene, case, gradation = job[0], job[1], job[2]
    if not case.startswith("PGF") or "timestep_s" not in rec:
        return False
    if (case, gradation) not in cache:
        from lmpdem.scenes import get_scene

        sc = get_scene(scene)
        prep = sc.prepare(sc.Params.from_mapping(job_params(*job[1:])))
        cache[(case, gradation)] = float(prep.timestep.dt_s)
    proposed = cache[(case, gradation)] / 2 ** rec.get("step_halvings", 0)
    return abs(rec["timestep_s"] / proposed - 1.0) > 1e-6


def stalled(rec: dict) -> bool:
    """Whether a finished run stalled: the deck's stall check stopped it, or (a record made
    before that check) it reached the cap with both stresses within the scenes' tolerance and
    the unbalanced force above its bound, the same signature."""
    if rec.get("status") != "ok" or rec["equilibrated"]:
        return False
    if "stalled" in rec:
        return bool(rec["stalled"])
    from lmpdem.scenes.packing import PackingParams

    p = PackingParams()
    return (rec["pressure_error"] < p.pressure_tolerance
            and rec["unbalanced_force_ratio"] > p.unbalanced_force_ratio)


def _attempt(rec: dict) -> dict:
    """What a stalled run's record keeps of it once the job runs again at half its step."""
    return {k: rec[k] for k in ("timestep_s", "steps", "wall_s", "cpu_s", "porosity",
                                "pressure_error", "unbalanced_force_ratio", "finished_unix_s")
            if k in rec}


def new_record(job: Job, out: Path) -> dict:
    scene, case, gradation, seed, rate, approach = job
    rec = {"scene": scene, "case": case, "gradation": gradation, "seed": seed,
           "servo_strain_rate_per_s": rate, "kind": kind(scene, case),
           "params": job_params(case, gradation, seed, rate, approach), "run_dir": str(out)}
    if approach is not None:
        rec["approach_solid_fraction"] = approach
    return rec


def finished_record(rec: dict, res: Any, cpu_s: float, wall_s: float) -> dict:
    """``rec`` with the measurements of a finished run ``res`` (a :class:`lmpdem.runner.Result`)
    and its CPU and wall time."""
    v = res.values
    man = res.manifest
    rec.update(status="ok", cpu_s=cpu_s, wall_s=wall_s,
               lammps_s=float(man.get("timings_s", {}).get("lammps", float("nan"))),
               timestep_s=float(man["timestep"]["dt_s"]),
               global_porosity=1.0 - v.get("global_packing_fraction",
                                           v.get("global_area_fraction", float("nan"))),
               **{k: v[k] for k in VALUES if k in v and k != "global_porosity"})
    rec["simulated_time_s"] = rec["steps"] * rec["timestep_s"]
    rec["atom_steps_per_s"] = rec["n_spheres"] * rec["steps"] / rec["lammps_s"]
    rec["finished_unix_s"] = time.time()  # when: the deadline follows the recent runs' pace
    return rec


def run_one(*job: Any, before: dict | None = None,
            may_go_on: Callable[[float], bool] = lambda wall_s: True) -> dict:
    """Run a job and return its record. A run that stalls (:func:`stalled`) runs again at
    half its step, up to :data:`MAX_HALVINGS` times, while ``may_go_on(wall_s)`` (the stalled
    run's wall time: the lane's deadline and STOP) allows; else its stalled record is
    returned, to go on from in a later lane. ``before``, the job's record that stalled (or
    failed after halving) at today's parameters and step, makes the first run one at half of
    its last stalled step. The record keeps the halvings (``step_halvings``) and the stalled
    runs (``attempts``, each with its run folder, moved aside); its cost is that of its last
    run."""
    from lmpdem import runner

    out = RUNS / key(*job).replace("|", "_").replace(" ", "")
    attempts = [] if before is None else [*before.get("attempts", [])]
    if before is not None and stalled(before):
        attempts.append(_attempt(before))
    while True:
        halvings = len(attempts)
        if attempts and "run_dir" not in attempts[-1] and out.exists():
            aside = out.with_name(f"{out.name}_stalled_at_step_halving_{halvings - 1}")
            shutil.rmtree(aside, ignore_errors=True)
            out.rename(aside)  # the stalled run's log stays
            attempts[-1]["run_dir"] = str(aside)
        rec = new_record(job, out)
        params = rec["params"]
        if attempts:  # the job's own parameters stay its record's: the step is the stall's
            params = {**params, "timestep_s": attempts[-1]["timestep_s"] / 2.0}
        t0 = time.perf_counter()
        # the run is in-process (one rank): this process's CPU time is the run's, whatever
        # else the shared machine is doing (its wall time is not)
        c0 = resource.getrusage(resource.RUSAGE_SELF)
        try:
            res = runner.run(job[0], params, out=out, overwrite=True)
        except Exception as exc:  # noqa: BLE001 - a failed replicate is recorded with its message
            rec.update(status="failed", error=str(exc), wall_s=time.perf_counter() - t0)
            break
        c1 = resource.getrusage(resource.RUSAGE_SELF)
        rec = finished_record(rec, res, (c1.ru_utime - c0.ru_utime)
                              + (c1.ru_stime - c0.ru_stime), time.perf_counter() - t0)
        if not stalled(rec) or halvings >= MAX_HALVINGS or not may_go_on(rec["wall_s"]):
            break
        logging.warning("%s stalled at the step %.4g s: again at half of it", key(*job),
                        rec["timestep_s"])
        attempts.append(_attempt(rec))
    if attempts:
        rec.update(step_halvings=len(attempts), attempts=attempts)
    return rec


def _mean_cost(sel: list[dict], *, wall: bool = False) -> float:
    """Mean cost (s) of finished records: their CPU times where any were recorded (a wall
    time on the shared machine was up to 10 times the CPU time), else their wall times; with
    ``wall``, their wall times."""
    if wall:
        return float(np.mean([r["wall_s"] for r in sel]))
    timed = [r for r in sel if "cpu_s" in r] or sel
    return float(np.mean([r.get("cpu_s", r["wall_s"]) for r in timed]))


def _cost_basis(data: dict, job: tuple) -> tuple[list[dict], float]:
    """The finished records a job's cost is measured on, and the factor on their mean: its
    case's at its rate and approach (factor 1), else its kind's there scaled by the case's
    cost over the kind's at the study's rate (a SAR 3.5 run at 1 /s from SAR 1.5's: about 3
    times its cost), else its kind's there; none: the cost is unknown."""
    recs = [r for r in data["records"].values() if r.get("status") == "ok"]
    at_rate = [r for r in recs if r["servo_strain_rate_per_s"] == job[4]]
    same = [r for r in at_rate if r["scene"] == job[0] and r["case"] == job[1]
            and r.get("approach_solid_fraction") == job[5]]
    if same:
        return same, 1.0
    kinds = [r for r in at_rate if r["kind"] == kind(job[0], job[1])
             and r.get("approach_solid_fraction") == job[5]]  # the same protocol's runs
    at_used = [r for r in recs if r["servo_strain_rate_per_s"] == RATE]
    case_used = [r for r in at_used if r["scene"] == job[0] and r["case"] == job[1]]
    kind_used = [r for r in at_used if r["kind"] == kind(job[0], job[1])
                 and r["case"] in {q["case"] for q in kinds}]
    if kinds and case_used and kind_used:
        return kinds, _mean_cost(case_used) / _mean_cost(kind_used)
    return kinds, 1.0


def cost_s(data: dict, job: tuple, *, wall: bool = False) -> float | None:
    """Measured cost (s) of a job: :func:`_mean_cost` of :func:`_cost_basis`, times its
    factor (the same mean as the factor's); with ``wall``, the mean wall time (what a deadline
    needs on a shared machine)."""
    same, factor = _cost_basis(data, job)
    if not same:
        return None
    return factor * _mean_cost(same, wall=wall)


def cost_from_wall(data: dict, job: tuple) -> bool:
    """Whether :func:`cost_s` of a job rests on a wall time (runs that recorded no CPU time:
    on a shared machine an upper bound, up to 10x the CPU time): none of its basis has one."""
    basis = _cost_basis(data, job)[0]
    return bool(basis) and not any("cpu_s" in r for r in basis)


def recent_pace(data: dict, now: float, of_kind: str) -> float | None:
    """Sphere-steps per wall second of the last :data:`PACE_RUNS` finished runs of the kind
    ``of_kind`` that ended within :data:`PACE_WINDOW_S` before ``now`` (their totals' ratio,
    so a long run weighs more than a short one); None when none did. Only the kind's own runs
    count: a 47-disk run spends most of its 20 s setting up, at a fifth of a polygon run's
    pace, and two of them would make every polygon job look five times its cost."""
    recent = sorted((r for r in data["records"].values() if r.get("status") == "ok"
                     and r["kind"] == of_kind
                     and now - r.get("finished_unix_s", -math.inf) <= PACE_WINDOW_S),
                    key=lambda r: r["finished_unix_s"])[-PACE_RUNS:]
    if not recent:
        return None
    return (sum(r["n_spheres"] * r["steps"] for r in recent)
            / sum(r["wall_s"] for r in recent))


def deadline_wall_s(data: dict, job: tuple, now: float) -> tuple[float, float | None] | None:
    """The wall time (s) a deadline reckons for a job, and the recent pace it used (None:
    none): the slower of its measured wall time (:func:`cost_s` with ``wall``) and its basis's
    mean sphere-steps (times the case factor) at :func:`recent_pace` of its kind. A run
    measured when the machine was fast is not taken at that pace when it is slow now. None:
    the cost is unknown."""
    basis, factor = _cost_basis(data, job)
    if not basis:
        return None
    measured = factor * _mean_cost(basis, wall=True)
    pace = recent_pace(data, now, kind(job[0], job[1]))
    if pace is None:
        return measured, None
    work = factor * float(np.mean([r["n_spheres"] * r["steps"] for r in basis]))
    return max(measured, work / pace), pace


def _recorded(data: dict, job: tuple, steps: dict, retry_failed: bool) -> bool:
    """Whether a job's record stands: made with today's parameters and step, and finished
    (or failed, unless failed runs are retried)."""
    rec = data["records"].get(key(*job))
    if rec is None or rec["params"] != job_params(*job[1:]) or stale_step(rec, job, steps):
        return False
    if stalled(rec) and rec.get("step_halvings", 0) < MAX_HALVINGS:
        return False  # runs again at half its step
    return rec["status"] == "ok" or not retry_failed


def _stalled_before(data: dict, job: tuple, steps: dict) -> dict | None:
    """The job's record if it stands but for a stall (or failed in a run at a halved step):
    its run again starts at half its last stalled step."""
    rec = data["records"].get(key(*job))
    if rec is None or rec["params"] != job_params(*job[1:]) or stale_step(rec, job, steps):
        return None
    if stalled(rec):
        return rec if rec.get("step_halvings", 0) < MAX_HALVINGS else None
    if rec["status"] == "failed" and rec.get("attempts"):
        return rec  # it failed at a halved step: that step again
    return None


@contextlib.contextmanager
def _record_lock() -> Iterator[None]:
    """Hold the record file for one read-modify-write-commit: the lanes share one file."""
    RUNS.mkdir(parents=True, exist_ok=True)
    with open(RUNS / "record.lock", "w") as f:
        fcntl.flock(f, fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def deadline_unix(hhmm: str, now: float) -> float:
    """The next HH:MM (local time) after ``now``, as a Unix time: a deadline earlier in the day
    than ``now`` is tomorrow's (a session that crosses midnight)."""
    try:
        hh, mm = (int(x) for x in hhmm.split(":"))
    except ValueError:
        raise SystemExit(f"--deadline {hhmm!r}: give HH:MM, e.g. 01:25") from None
    if not (0 <= hh <= 23 and 0 <= mm <= 59):
        raise SystemExit(f"--deadline {hhmm!r}: hours 00-23 and minutes 00-59")
    t = time.localtime(now)
    at = time.mktime((t.tm_year, t.tm_mon, t.tm_mday, hh, mm, 0, 0, 0, -1))
    if at <= now:  # mktime normalises a day past the month's end
        at = time.mktime((t.tm_year, t.tm_mon, t.tm_mday + 1, hh, mm, 0, 0, 0, -1))
    return at


def cmd_run(args: argparse.Namespace) -> None:
    started = time.time()
    deadline = deadline_unix(args.deadline, started) if args.deadline else None
    steps: dict[tuple[str, str], float] = {}  # the step the scene proposes now, per shape

    def stop_made() -> bool:  # a STOP made before the lane started is an old one's
        return STOP.exists() and STOP.stat().st_mtime >= started

    def may_go_on(wall_s: float) -> bool:  # a stalled run's rerun at half the step: twice it
        return not stop_made() and (deadline is None or time.time() + 2.0 * wall_s < deadline)

    for job in jobs():
        if stop_made():
            logging.warning("%s made: stopping before the next job", STOP)
            return
        k = key(*job)
        if args.only and not any(s in k for s in args.only):
            continue
        data = load()  # another lane may have recorded it since this lane started
        if _recorded(data, job, steps, args.retry_failed):
            continue
        held = CLAIMS / (k.replace("|", "_").replace(" ", "") + ".lane")
        if not claim(held, args.lane):
            continue  # another lane is running it
        try:
            data = load()  # it may have landed between the check and the claim
            if _recorded(data, job, steps, args.retry_failed):
                continue
            est = cost_s(data, job)
            reckoned = deadline_wall_s(data, job, time.time())
            if deadline is not None and reckoned is not None and (
                    time.time() + 1.1 * reckoned[0] > deadline):
                pace = reckoned[1]
                logging.warning("skip %s: its wall time %.0f s (%s) would end after the "
                                "deadline", k, reckoned[0], "measured" if pace is None else
                                f"at the recent pace of {pace / 1e6:.2f} M sphere-steps/s "
                                "or as measured, the slower")
                continue
            logging.warning("lane %s: run %s (measured cost of its kind: %s s)", args.lane, k,
                            "unknown" if est is None else f"{est:.0f}")
            rec = run_one(*job, before=_stalled_before(data, job, steps), may_go_on=may_go_on)
            with _record_lock():
                data = load()  # records written by another lane meanwhile are kept
                data["records"][k] = rec
                save(data)
                logging.warning("done %s: %s", k, rec["status"] if rec["status"] != "ok" else
                                f"porosity {rec['porosity']:.4f}, {rec['n_bodies']} bodies, "
                                f"{rec['steps']} steps, {rec['wall_s']:.0f} s")
                if args.commit:
                    what = (f"porosity {rec['porosity']:.4f}, Z {rec['coordination_number']:.2f}"
                            f", I {rec['inertial_number_loaded_max']:.2g}, {rec['n_bodies']} "
                            f"bodies, {rec['steps']} steps, {rec['wall_s']:.0f} s"
                            + (f", step halved {rec['step_halvings']}x after a stall"
                               if rec.get("step_halvings") else "")
                            + ("" if rec["equilibrated"] else ", NOT equilibrated")
                            if rec["status"] == "ok" else f"failed: {rec['error'][:200]}")
                    git_commit(HERE.parent, RECORD, f"packing study record {k}: {what}")
        finally:
            held.unlink(missing_ok=True)


def _stats(xs: list[float]) -> dict:
    a = np.asarray(xs, float)
    n = len(a)
    sd = float(a.std(ddof=1)) if n > 1 else float("nan")
    ci = T95.get(n, 1.96) * sd / math.sqrt(n) if n > 1 else float("nan")
    return {"mean": float(a.mean()) if n else float("nan"), "std": sd, "ci95": ci, "n": n}


def current(data: dict) -> list[dict]:
    """The finished records made with today's parameters of their job and today's step."""
    cache: dict[tuple[str, str], float] = {}
    return [r for r in data["records"].values() if r.get("status") == "ok"
            and r["params"] == job_params(*job_of(r)[1:]) and not stale_step(r, job_of(r), cache)]


def _of_protocol(cur: list[dict], rate: float, approach: float | None) -> list[dict]:
    return [r for r in cur if r["servo_strain_rate_per_s"] == rate
            and r.get("approach_solid_fraction") == approach]


def _points(recs: list[dict]) -> dict:
    """Per gradation and case: the statistics of the seeds' runs of one protocol."""
    out: dict = {}
    for g in GRADATIONS:
        for case in ("sphere", *(f"SAR {x:g}" for x in SARS), "disk", *(f"PGF {k}" for k in PGFS)):
            sel = [r for r in recs if r["gradation"] == g and r["case"] == case]
            if not sel:
                continue
            out.setdefault(g, {})[case] = {
                **{q: _stats([r[q] for r in sel]) for q in
                   ("porosity", "global_porosity", "coordination_number",
                    "inertial_number_loaded_max", "wall_s", "n_bodies")},
                "all_equilibrated": all(r["equilibrated"] for r in sel),
                "seeds": sorted(r["seed"] for r in sel),
                # the seeds run again at half the step after a stall (the step it took)
                "seeds_step_halved": sorted(r["seed"] for r in sel if r.get("step_halvings"))}
    return out


def summarize(data: dict, cur: list[dict]) -> dict:
    """Statistics of the current records ``cur`` (:func:`current`, which prepares the polygon
    scenes again: one call serves the summary and its tables)."""
    recs = _of_protocol(cur, RATE, None)
    out = _points(recs)
    slow_recs = [r for r in cur if r["servo_strain_rate_per_s"] == SLOW_RATE
                 and r.get("approach_solid_fraction") == slow_approach(r["scene"])]
    slow = _points(slow_recs)
    ladder = {}
    planned: dict[tuple[str, str, str, float | None], set[tuple[int, float]]] = {}
    for sc, c, g, sds, rates, ap in LADDER_RUNS:
        planned.setdefault((sc, c, g, ap), set()).update(
            (sd, x) for sd in sds for x in (RATE, *rates))
    fields = ("porosity", "global_porosity", "coordination_number", "inertial_number_loaded_max",
              "wall_s", "steps", "equilibrated")
    for (sc, c, g, ap), plan in planned.items():
        same = [r for r in cur if (r["scene"], r["case"], r["gradation"]) == (sc, c, g)]
        plain = [r for r in same if r.get("approach_solid_fraction") is None]
        # the slower rungs run this point's protocol; the rate used is the plain run there
        sel = [r for r in same if r["servo_strain_rate_per_s"] != RATE
               and r.get("approach_solid_fraction") == ap]
        seeds = sorted({r["seed"] for r in sel})
        if not seeds:
            continue
        rungs: dict = {}
        for r in sorted([q for q in plain if q["servo_strain_rate_per_s"] == RATE] + sel,
                        key=lambda q: (-q["servo_strain_rate_per_s"], q["seed"])):
            if r["seed"] in seeds:
                rungs.setdefault(f"{r['servo_strain_rate_per_s']:g}", {})[str(r["seed"])] = {
                    q: r[q] for q in fields}
        # the rungs may hold different seeds (3D ellipsoids: three at 3 /s, one at 1 /s): their
        # means are over their own seeds, the changes below are paired by seed
        means = {rate: _stats([v["porosity"] for v in rs.values()]) for rate, rs in rungs.items()}
        ci = out.get(g, {}).get(c, {}).get("porosity", {}).get("ci95", math.nan)
        sd = out.get(g, {}).get(c, {}).get("porosity", {}).get("std", math.nan)
        complete = all(str(k) in rungs.get(f"{x:g}", {}) for k, x in plan)

        def changes(a: dict, b: dict, q: str) -> dict | None:
            d = [a[k][q] - b[k][q] for k in a if k in b]
            return None if not d else {"mean_change": float(np.mean(d)), "changes": d,
                                       "ci95": _stats(d)["ci95"]}

        # per slower rate: the mean change from the rate used, paired by seed
        paired, paired_global = (
            {f"{x:g}": ch for x in LADDER if (ch := changes(
                rungs.get(f"{x:g}", {}), rungs.get(f"{RATE:g}", {}), q)) is not None}
            for q in ("porosity", "global_porosity"))
        largest = max((abs(v["mean_change"]) for v in paired.values()), default=math.nan)
        name = " ".join((sc, c, g)) + ("" if ap is None else f" (approach {RATE:g} /s to {ap:g})")
        entry = {
            "seeds": seeds, "rungs": rungs, "porosity_by_rate": means,
            "change_from_rate_used": paired, "global_change_from_rate_used": paired_global,
            "largest_mean_change": largest, "seeds_ci95_at_rate": ci, "seeds_sd_at_rate": sd,
            "complete": complete,
            # converged at the rate used: every slower rung's mean change from it (paired by
            # seed) within the 95 % CI of the five seeds' mean there
            "converged_within_ci": bool(complete and ci == ci and largest <= ci)}
        if ap is not None:  # the protocol against the plain runs at the same rate and seed
            entry["approach_minus_plain"] = {}  # per slower rate, per quantity
            for x in LADDER:
                mine = rungs.get(f"{x:g}", {})
                theirs = {str(r["seed"]): {q: r[q] for q in fields} for r in plain
                          if r["servo_strain_rate_per_s"] == x}
                for q in ("porosity", "global_porosity"):
                    ch = changes(mine, theirs, q)
                    if ch is not None:
                        entry["approach_minus_plain"].setdefault(f"{x:g}", {})[q] = ch
        # the same rule at the slow protocol's rate, for a point with rungs below it: every
        # slower rung's mean change from SLOW_RATE (paired) within the CI of the slow
        # protocol's seeds there
        slower = [x for x in LADDER if x < SLOW_RATE and f"{x:g}" in rungs]
        if f"{SLOW_RATE:g}" in rungs and slower:
            base = rungs[f"{SLOW_RATE:g}"]
            from_slow, global_from_slow = (
                {f"{x:g}": ch for x in slower if (ch := changes(rungs[f"{x:g}"], base, q))
                 is not None} for q in ("porosity", "global_porosity"))
            sci = slow.get(g, {}).get(c, {}).get("porosity", {}).get("ci95", math.nan)
            big = max((abs(v["mean_change"]) for v in from_slow.values()), default=math.nan)
            entry.update(change_from_slow_rate=from_slow,
                         global_change_from_slow_rate=global_from_slow,
                         seeds_ci95_at_slow_rate=sci,
                         converged_at_slow_rate=bool(complete and sci == sci and big <= sci))
        ladder[name] = entry
    failed = {k: r["error"] for k, r in data["records"].items() if r.get("status") != "ok"}
    res = _with_ladder(trends(out, recs), ladder, "converged_within_ci")
    slow_res = _with_ladder(trends(slow, slow_recs), ladder, "converged_at_slow_rate")
    return {"by_gradation": out, "rate_ladder": ladder, "failed": failed, "trends": res,
            "slow_protocol": {"servo_strain_rate_per_s": SLOW_RATE,
                              "approach_strain_rate_per_s": RATE,
                              "approach_solid_fraction": {sc: slow_approach(sc) for sc in
                                                          ("triaxial", "biaxial")},
                              "by_gradation": slow, "trends": slow_res}}


def _with_ladder(res: dict, ladder: dict, converged: str) -> dict:
    """Each statement with whether the ladder's points of its shapes show the porosity
    converged at its protocol's rate (``converged``: the ladder entry's flag; None: no ladder
    point of its shapes has one)."""
    shapes = {"porosity_rises_with_SAR": ("SAR",), "porosity_vs_PGF": ("PGF",),
              "spheres_vs_ellipsoids": ("sphere", "SAR")}
    for t in res.values():
        for what, v in t.items():
            on = {n: e[converged] for n, e in ladder.items()
                  if n.split()[1].startswith(shapes[what]) and converged in e}
            v["ladder_converged_at_rate"] = all(on.values()) if on else None
            v["ladder_points"] = on
    return res


REPRODUCED, NOT_RESOLVED, CONTRADICTED = "reproduced", "not resolved", "contradicted"


def _slope(x: list[float], y: list[float]) -> dict:
    """Least-squares slope of ``y`` on ``x`` over the single runs, with its 95 % CI (t, n - 2)
    and two-sided p value."""
    from scipy import stats

    fit = stats.linregress(x, y)
    tq = float(stats.t.ppf(0.975, len(x) - 2))
    return {"slope": float(fit.slope), "ci95": tq * float(fit.stderr), "p": float(fit.pvalue),
            "runs": len(x)}


def trends(by_g: dict, recs: list[dict]) -> dict:
    """The method's three statements per gradation, each with a verdict (reproduced, not
    resolved, contradicted) and the numbers it rests on, from the single runs at the study's
    rate (points with at least two seeds; at least three SAR points, all five PGF points):

    * porosity rises with SAR: the slope of porosity on SAR over the runs, reproduced if it is
      positive beyond its 95 % CI, contradicted if negative beyond it;
    * porosity depends on PGF non-monotonically: a one-way ANOVA over PGF 4-8 first (no
      dependence found at p < 0.05: not resolved); then reproduced if an interior PGF lies
      above (or below) both ends by more than its CI and theirs, contradicted if the means
      are monotonic and the slope on PGF is beyond its CI, else not resolved;
    * spheres compact differently from ellipsoids: Welch's t test of each SAR against the
      spheres; reproduced if one differs at p < 0.05 after Holm's correction over the SARs,
      else not resolved (the statement names no direction, so nothing contradicts it).
    """
    from scipy import stats

    res: dict = {}
    for g, cases in by_g.items():
        t: dict = {}
        runs = {c: [r["porosity"] for r in recs if r["gradation"] == g and r["case"] == c]
                for c in cases}
        sars = [x for x in SARS if len(runs.get(f"SAR {x:g}", [])) >= 2]
        if len(sars) >= 3:
            xs = [x for x in sars for _ in runs[f"SAR {x:g}"]]
            ys = [v for x in sars for v in runs[f"SAR {x:g}"]]
            fit = _slope(xs, ys)
            verdict = (REPRODUCED if fit["slope"] - fit["ci95"] > 0 else CONTRADICTED
                       if fit["slope"] + fit["ci95"] < 0 else NOT_RESOLVED)
            t["porosity_rises_with_SAR"] = {
                "verdict": verdict, "fit_over_runs": fit, "sars": sars,
                "means": [cases[f"SAR {x:g}"]["porosity"]["mean"] for x in sars],
                "ci95": [cases[f"SAR {x:g}"]["porosity"]["ci95"] for x in sars],
                "seeds": [cases[f"SAR {x:g}"]["porosity"]["n"] for x in sars]}
        sph = runs.get("sphere", [])
        if len(sph) >= 2 and sars:
            tests = {f"{x:g}": stats.ttest_ind(runs[f"SAR {x:g}"], sph, equal_var=False)
                     for x in sars}
            order = sorted(tests, key=lambda k: float(tests[k].pvalue))
            holm = {k: min(1.0, float(tests[k].pvalue) * (len(order) - i))
                    for i, k in enumerate(order)}
            for i in range(1, len(order)):  # Holm's adjusted p values do not decrease
                holm[order[i]] = max(holm[order[i]], holm[order[i - 1]])
            t["spheres_vs_ellipsoids"] = {
                "verdict": REPRODUCED if min(holm.values()) < 0.05 else NOT_RESOLVED,
                "sphere": [cases["sphere"]["porosity"]["mean"],
                           cases["sphere"]["porosity"]["ci95"]],
                "ellipsoid_minus_sphere": {
                    k: {"difference": float(np.mean(runs[f"SAR {k}"]) - np.mean(sph)),
                        "p_welch": float(tests[k].pvalue), "p_holm": holm[k]} for k in tests}}
        pg = [cases.get(f"PGF {k}", {}).get("porosity") for k in PGFS]
        if all(e is not None and e["n"] >= 2 for e in pg):
            pm = np.array([e["mean"] for e in pg])
            ci = [e["ci95"] for e in pg]
            anova = stats.f_oneway(*[runs[f"PGF {k}"] for k in PGFS])
            # non-monotonic beyond noise: an interior point above (or below) both ends by more
            # than its CI plus theirs
            beyond = [bool(pm[i] - max(pm[0], pm[-1]) > ci[i] + max(ci[0], ci[-1])
                           or min(pm[0], pm[-1]) - pm[i] > ci[i] + max(ci[0], ci[-1]))
                      for i in range(1, 4)]
            d = np.diff(pm)
            monotonic = bool((d > 0).all() or (d < 0).all())
            fit = _slope([k for k in PGFS for _ in runs[f"PGF {k}"]],
                         [v for k in PGFS for v in runs[f"PGF {k}"]])
            if float(anova.pvalue) >= 0.05:
                verdict = NOT_RESOLVED
            elif any(beyond):
                verdict = REPRODUCED
            elif monotonic and abs(fit["slope"]) > fit["ci95"]:
                verdict = CONTRADICTED
            else:
                verdict = NOT_RESOLVED
            t["porosity_vs_PGF"] = {
                "verdict": verdict, "means": pm.tolist(), "ci95": ci,
                "seeds": [e["n"] for e in pg], "anova_p": float(anova.pvalue),
                "interior_beyond_ends": dict(zip(("5", "6", "7"), beyond, strict=True)),
                "monotonic_means": monotonic, "fit_over_runs": fit,
                "disk": cases.get("disk", {}).get("porosity")}
        res[g] = t
    return res


def plot(summary: dict, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2, a3) = plt.subplots(1, 3, figsize=(16, 4.2))
    for i, (g, cases) in enumerate(summary["by_gradation"].items()):
        off = (i - 1) * 0.05
        xs = [x for x in SARS if f"SAR {x:g}" in cases]
        if xs:
            m = [cases[f"SAR {x:g}"]["porosity"] for x in xs]
            a1.errorbar(np.array(xs) + off, [q["mean"] for q in m],
                        yerr=[0 if q["n"] < 2 else q["ci95"] for q in m], fmt="o-",
                        capsize=3, label=f"{g} ellipsoids", color=f"C{i}")
        if "sphere" in cases:
            q = cases["sphere"]["porosity"]
            a1.errorbar([1.0 + off], [q["mean"]], yerr=[0 if q["n"] < 2 else q["ci95"]],
                        fmt="s", capsize=3, color=f"C{i}", mfc="white",
                        label=f"{g} spheres (at SAR 1)")
        ks = [k for k in PGFS if f"PGF {k}" in cases]
        if ks:
            m = [cases[f"PGF {k}"]["porosity"] for k in ks]
            a2.errorbar(np.array(ks) + off * 2, [q["mean"] for q in m],
                        yerr=[0 if q["n"] < 2 else q["ci95"] for q in m], fmt="o-",
                        capsize=3, label=f"{g} polygons", color=f"C{i}")
        if "disk" in cases:
            q = cases["disk"]["porosity"]
            a2.errorbar([9.0 + off * 2], [q["mean"]], yerr=[0 if q["n"] < 2 else q["ci95"]],
                        fmt="s", capsize=3, color=f"C{i}", mfc="white",
                        label=f"{g} disks (at PGF 9)")
    for g, cases in summary["slow_protocol"]["by_gradation"].items():  # dashed, open markers
        i = GRADATIONS.index(g)
        xs = [x for x in SARS if f"SAR {x:g}" in cases]
        m = [cases[f"SAR {x:g}"]["porosity"] for x in xs]
        if "sphere" in cases:
            xs, m = [1.0, *xs], [cases["sphere"]["porosity"], *m]
        if xs:
            a1.errorbar(np.array(xs) + 0.1, [q["mean"] for q in m],
                        yerr=[0 if q["n"] < 2 else q["ci95"] for q in m], fmt="D--",
                        mfc="white", capsize=3, color=f"C{i}",
                        label=f"{g} at {SLOW_RATE:g} /s (approach; sphere at SAR 1)")
        ks = [k for k in PGFS if f"PGF {k}" in cases]
        m = [cases[f"PGF {k}"]["porosity"] for k in ks]
        if ks:
            a2.errorbar(np.array(ks) + 0.1, [q["mean"] for q in m],
                        yerr=[0 if q["n"] < 2 else q["ci95"] for q in m], fmt="D--",
                        mfc="white", capsize=3, color=f"C{i}",
                        label=f"{g} at {SLOW_RATE:g} /s (approach)")
        if "disk" in cases:
            q = cases["disk"]["porosity"]
            a2.errorbar([9.1], [q["mean"]], yerr=[0 if q["n"] < 2 else q["ci95"]], fmt="D",
                        capsize=3, color=f"C{i}", mfc="white")
    a1.set_xlabel("SAR")
    a1.set_ylabel("porosity (measurement region)")
    a1.set_title("triaxial, 3D, 10 MPa, 100 x 200 mm (mean +- 95 % CI)")
    a2.set_xlabel("PGF")
    a2.set_ylabel("porosity (area, measurement region)")
    a2.set_title("biaxial, 2D, 10 MPa, 100 x 200 mm")
    # the ladder: each point's change from its seeds at the study's rate (paired), per rate
    for i, (name, v) in enumerate(summary["rate_ladder"].items()):
        rates = [RATE] + [x for x in LADDER if f"{x:g}" in v["change_from_rate_used"]]
        ch = [0.0] + [v["change_from_rate_used"][f"{x:g}"]["mean_change"] for x in rates[1:]]
        ci = [0.0] + [v["change_from_rate_used"][f"{x:g}"]["ci95"] for x in rates[1:]]
        a3.errorbar(np.array(rates) * (1 + 0.03 * i), ch, yerr=np.nan_to_num(ci), fmt="o-",
                    capsize=3, label=f"{name}, n = {len(v['seeds'])}", color=f"C{i}")
    a3.axhline(0.0, color="k", lw=0.5)
    a3.set_xscale("log")
    a3.set_xlabel("servo strain rate (1/s)")
    a3.set_ylabel("porosity change from 10 /s (paired by seed)")
    a3.set_title("rate ladder, AC-20 (mean +- 95 % CI)")
    for a in (a1, a2, a3):
        a.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def cmd_plan(args: argparse.Namespace) -> None:
    data = load()
    total = known = 0.0
    missing = 0
    per_kind: dict[str, list[float]] = {}
    from_wall: set[str] = set()
    steps: dict[tuple[str, str], float] = {}
    for job in jobs():
        if _recorded(data, job, steps, retry_failed=True):  # what `run --retry-failed` skips
            continue
        missing += 1
        est = cost_s(data, job)
        if est is None:
            continue
        known += 1
        total += est
        per_kind.setdefault(kind(job[0], job[1]), []).append(est)
        if cost_from_wall(data, job):
            from_wall.add(kind(job[0], job[1]))
    print(f"{len(jobs())} jobs, {missing} to run; {known:.0f} of them with a measured cost: "
          f"{total / 3600:.1f} core-hours")
    for kd, xs in per_kind.items():
        print(f"  {kd}: {len(xs)} runs, {sum(xs) / 3600:.2f} core-hours" +
              (" (from wall times of runs that recorded no CPU time: an upper bound on a "
               "shared machine; docs/packing.md)" if kd in from_wall else ""))


def _porosity_rows(by_g: dict) -> list[str]:
    rows = ["| gradation | case | n | porosity (region) | global | Z | I (loaded max) |",
            "|---|---|---|---|---|---|---|"]
    for g, cases in by_g.items():
        for c, v in cases.items():
            p, gl = v["porosity"], v["global_porosity"]
            ci = "" if p["n"] < 2 else f" +- {p['ci95']:.4f}"
            halved = v.get("seeds_step_halved")  # a summary written before the field had none
            n = (f"{p['n']}" + (" (not all equilibrated)" if not v["all_equilibrated"] else "")
                 + (f" (seed {', '.join(map(str, halved))} at a halved step)" if halved else ""))
            rows.append(f"| {g} | {c} | {n} | {p['mean']:.4f}{ci} | {gl['mean']:.4f} | "
                        f"{v['coordination_number']['mean']:.2f} | "
                        f"{v['inertial_number_loaded_max']['mean']:.2g} |")
    return rows


def _verdict_rows(trends_: dict, rate: str) -> list[str]:
    verdicts = [f"| gradation | statement | verdict at {rate} | numbers | converged at {rate} "
                "(ladder) |", "|---|---|---|---|---|"]
    for g, t in trends_.items():
        for what, v in t.items():
            if what == "porosity_rises_with_SAR":
                f = v["fit_over_runs"]
                nums = (f"slope {f['slope']:+.4f} +- {f['ci95']:.4f} per unit SAR over "
                        f"{f['runs']} runs (p {f['p']:.2g})")
            elif what == "porosity_vs_PGF":
                nums = (f"ANOVA p {v['anova_p']:.2g}; means " +
                        ", ".join(f"{m:.4f}" for m in v["means"]) + " (PGF 4-8)")
            else:
                nums = "; ".join(f"SAR {k}: {q['difference']:+.4f} (Holm p {q['p_holm']:.2g})"
                                 for k, q in v["ellipsoid_minus_sphere"].items())
            conv = {True: "yes", False: "no", None: "no ladder"}[v["ladder_converged_at_rate"]]
            verdicts.append(f"| {g} | {what} | {v['verdict']} | {nums} | {conv} |")
    return verdicts


def markdown(summary: dict, cur: list[dict]) -> str:
    """The tables of docs/packing.md: porosity per case and gradation, cost per kind, the
    ladder, the verdicts; then the slow protocol's porosity and verdicts."""
    rows = _porosity_rows(summary["by_gradation"])
    cost = ["| kind (first record) | bodies | atoms | steps | simulated s | CPU s | wall s |",
            "|---|---|---|---|---|---|---|"]
    seen = set()
    for r in cur:
        if r["kind"] in seen or r["servo_strain_rate_per_s"] != RATE:
            continue
        seen.add(r["kind"])
        cpu = r.get("cpu_s")
        cost.append(f"| {r['kind']} ({r['case']}, {r['gradation']}) | {r['n_bodies']} | "
                    f"{r['n_spheres']} | {r['steps']} | {r['simulated_time_s']:.4f} | "
                    f"{'-' if cpu is None else f'{cpu:.0f}'} | {r['wall_s']:.0f} |")
    def change(ch: dict | None) -> str:
        return "" if ch is None else f"{ch['mean_change']:+.4f}" + (
            "" if len(ch["changes"]) < 2 else f" +- {ch['ci95']:.4f}")

    lad = ["| point | seeds | rate (1/s) | porosity (mean +- CI) | change from 10 /s (paired) | "
           "global change (paired) | I (loaded max) | steps |",
           "|---|---|---|---|---|---|---|---|"]
    for name, v in summary["rate_ladder"].items():
        for rate, rs in v["rungs"].items():
            inertial = np.mean([q["inertial_number_loaded_max"] for q in rs.values()])
            m = v["porosity_by_rate"][rate]
            mean = f"{m['mean']:.4f}" + ("" if m["n"] < 2 else f" +- {m['ci95']:.4f}")
            lad.append(f"| {name} | {len(rs)} | {rate} | {mean} | "
                       f"{change(v['change_from_rate_used'].get(rate))} | "
                       f"{change(v['global_change_from_rate_used'].get(rate))} | "
                       f"{inertial:.2g} | {np.mean([q['steps'] for q in rs.values()]):.0f} |")
        for rate, by_q in v.get("approach_minus_plain", {}).items():
            for q, ch in by_q.items():
                lad.append(f"| {name}, minus plain | {len(ch['changes'])} | {rate} | {q}: "
                           f"{change(ch)} | | | | |")
        for rate, ch in v.get("change_from_slow_rate", {}).items():
            gl = v["global_change_from_slow_rate"].get(rate)
            sci = v["seeds_ci95_at_slow_rate"]
            lad.append(f"| {name}, minus {SLOW_RATE:g} /s | {len(ch['changes'])} | {rate} | "
                       f"porosity: {change(ch)}; global: {change(gl)} (slow protocol's CI: "
                       f"{'under two seeds' if math.isnan(sci) else f'{sci:.4f}'}) | | | | |")
    verdicts = _verdict_rows(summary["trends"], f"{RATE:g} /s")
    slow = summary["slow_protocol"]
    label = (f"{SLOW_RATE:g} /s, approach {RATE:g} /s to {SLOW_APPROACH:g} in 3D, "
             f"{SLOW_APPROACH_2D:g} in 2D")
    tables = [rows, cost, lad, verdicts]
    if slow["by_gradation"]:
        tables += [[f"Slow protocol ({label}):"], _porosity_rows(slow["by_gradation"]),
                   _verdict_rows(slow["trends"], f"{SLOW_RATE:g} /s")]
    return "\n\n".join("\n".join(t) for t in tables) + "\n"


def cmd_summarize(args: argparse.Namespace) -> None:
    """Statistics into ``packing_method_summary.json`` (the lanes alone write the records)."""
    data = load()
    cur = current(data)
    summary = summarize(data, cur)
    SUMMARY.write_text(json.dumps(summary, indent=1, sort_keys=True) + "\n")
    plot(summary, RECORD.with_suffix(".png"))
    print(markdown(summary, cur))
    print(json.dumps(summary["trends"], indent=1))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("--commit", action="store_true", help="commit the record file after each run")
    r.add_argument("--retry-failed", action="store_true")
    r.add_argument("--deadline", help="HH:MM local time: start no job that would end after it")
    r.add_argument("--only", nargs="*", help="run only jobs whose key holds one of these")
    r.add_argument("--lane", default="1", help="the lane's name in the log and its claims")
    sub.add_parser("plan")
    sub.add_parser("summarize")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(asctime)s %(message)s")
    {"run": cmd_run, "plan": cmd_plan, "summarize": cmd_summarize}[args.cmd](args)


if __name__ == "__main__":
    main()
