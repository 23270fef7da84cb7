"""``compaction``: the graded coarse skeleton delivered into the tall column, compacted by the
top wall to the specimen height and held to equilibrium (docs/method.md sections 6 and 8).

Python (``prepare``): gradation -> mass per coarse group -> capacity check -> clumps placed
at random without overlap (:mod:`lmpdem.specimen.delivery`) -> a ``bpm/sphere`` data file and
a ``fix rigid/small`` infile with each solid's true mass, centre and inertia.

LAMMPS: Hertz-Mindlin with Coulomb friction between aggregates (the "slip" contact) and with
the floor, the side and the top wall; the top wall moves down at ``wall_speed_m_s`` from the
column top to the specimen height, then stays there. Gravity ``gravity_m_s2`` is 0 by default
(stated reading of "compress to 100 mm": the coarse fraction of the specimen, 0.44-0.54, is
below what a skeleton settled under gravity packs to, ~0.6, so under gravity alone it would
rest at 70-85 mm with a mortar cap above; in the mix the mortar carries the aggregates, so the
skeleton is compacted without gravity and stays spread over the specimen height, held by the
walls; docs/specimen.md).

Equilibrium criterion (stated): the hold ends when, at a check every ``halt_every`` steps,
(1) the kinetic energy of the skeleton is below ``settle_ke_ratio`` times ``M g d`` (total
mass, smallest sieve), and (2) the top-wall force averaged over the last ``halt_every`` steps
differs from its average over the last ``2 halt_every`` steps by less than ``wall_force_tol``
of ``max(|F|, 1 % of the skeleton's weight)``, and (3) at least two windows have passed; or at
``hold_max_time_s`` (the result says which).

Skeleton porosity (stated): ``1 - V_solid / (pi R^2 H)`` with ``V_solid`` the sum of the
aggregates' solid volumes (not their spheres') and ``H`` the specimen height; the height of
the skeleton itself (highest solid vertex) is reported beside it.

Compaction flow (stated): while the wall travels, every atom is dragged with the time constant
``compaction_drag_time_s`` toward the uniform compression field ``v_z = -v_wall z / z_wall``
(``v_x = v_y = 0``), the clumps carried by the mix as it compacts, so that the wall does not
sweep them into a dense band under it; during the hold, ``-m v / hold_damping_time_s`` per atom.

Contact stiffness: limestone's E = 39.3 GPa would need a step about 16 times smaller; the
default softens it to 0.05 GPa and the result reports the overlaps it gives.

Example:
    >>> from lmpdem.scenes.compaction import CompactionParams
    >>> CompactionParams().gradation
    'AC-20'
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..contact import wall_effective_modulus, wall_gran_modulus
from ..deck import render
from ..errors import InputError
from ..logparse import read_dump_frames
from ..measure import overlaps
from ..params import Params, param
from ..runlog import RunOutput
from ..specimen.check import check_figure, check_table, gradation_check
from ..specimen.delivery import Delivery, check_capacity, deliver
from ..specimen.gradation import Gradation, get_gradation, mass_targets
from ..specimen.skeleton import read_poses, skeleton_files
from ..timestep import Limit, propose
from .base import AnyParams, Outcome, Prepared, Results, Scene, main_output

log = logging.getLogger(__name__)

G = 9.81
DATA_FILE, RIGID_FILE, DUMP_FILE = "skeleton.data", "bodies.rigid", "skeleton.dump"
HOLD_FILE = "hold.txt"
HERTZ_STEPS = 15.0


@dataclass(frozen=True)
class CompactionParams(Params):
    gradation: str = param("AC-20", doc="AC-16, AC-20, AC-25 or a gradation file (.toml/.csv)")
    shape_statistics: str = param("", doc="PGF/SAR statistics JSON (`lmpdem shape analyze` "
                                  "output); empty: the method's published fits")
    pgf_xc: float | None = param(None, doc="shape study: PGF fit centre for every sieve group "
                                 "(widths kept); none: as the statistics say", lo=3.0, hi=10.0)
    sar_xc: float | None = param(None, doc="shape study: SAR fit centre for every sieve group "
                                 "(widths kept); none: as the statistics say", lo=1.0, hi=3.5)
    asphalt_content_pct: float | None = param(
        None, unit="%", doc="asphalt content by mass of mixture (default: the gradation's "
        "optimum, 5.1/4.6/4.0 % for AC-16/20/25)", lo=0.0, hi=20.0, lo_open=True)
    air_voids_pct: float = param(4.0, unit="%", doc="target air voids of the specimen",
                                 lo=0.0, hi=30.0)
    aggregate_density_kg_m3: float = param(2700.0, unit="kg/m^3", doc="limestone aggregate",
                                           lo=1000.0, hi=5000.0)
    binder_density_kg_m3: float = param(1030.0, unit="kg/m^3", doc="asphalt binder",
                                        lo=800.0, hi=1500.0)
    specimen_diameter_m: float = param(0.1, unit="m", doc="cylinder diameter", lo=0.02, hi=0.5)
    specimen_height_m: float = param(0.1, unit="m", doc="specimen height after compaction",
                                     lo=0.02, hi=0.5)
    column_height_m: float = param(0.25, unit="m", doc="height of the delivery column",
                                   lo=0.02, hi=2.0)
    seed: int = param(1, doc="seed of clump generation and placement", lo=0, hi=900_000_000)
    size_over_r_e: float = param(10.0, doc="shape resolution: mean sieve opening of a group "
                                 "over the clump generator's r_e (10: its default rule, every "
                                 "sieve passes the PGF/SAR round trip)", lo=2.0, lo_open=True,
                                 hi=40.0)
    dem_size_over_r: float = param(5.0, doc="contact resolution: mean sieve opening over the "
                                   "radius of the spheres each solid is re-meshed with for "
                                   "the compaction", lo=1.0, hi=40.0)
    sphere_ratio: float | None = param(None, doc="if given, one sphere radius for shape and "
                                       "contacts: this times the group's lower sieve (the old "
                                       "rule, 0.3)", lo=0.05, hi=0.45)
    gravity_m_s2: float = param(0.0, unit="m/s^2", doc="gravity during the compaction (0: the "
                                "skeleton stays spread over the specimen height, as the mortar "
                                "would hold it; 9.81: it settles, see docs/specimen.md)",
                                lo=0.0, hi=100.0)
    shell_only: bool = param(True, doc="drop the clump spheres buried inside the lattice")
    youngs_modulus_Pa: float = param(
        5e7, unit="Pa", lo=1e5, hi=1e12,
        doc="aggregate Young's modulus in contacts; softened from limestone's 39.3 GPa so the "
            "step is about 14 times larger (the result reports the overlaps)")
    poisson: float = param(0.23, doc="aggregate Poisson's ratio (limestone)", lo=0.0, hi=0.5,
                           hi_open=True)
    friction: float = param(0.5, doc="Coulomb friction, aggregate-aggregate and walls",
                            lo=0.0, hi=10.0)
    restitution: float = param(0.3, doc="normal coefficient of restitution (exact for "
                               "Hertz, lmpdem.contact)", lo=0.0, hi=1.0, lo_open=True)
    wall_speed_m_s: float = param(2.0, unit="m/s", doc="speed of the top wall going down",
                                  lo=0.0, hi=10.0, lo_open=True)
    settle_ke_ratio: float = param(1e-5, doc="settled when KE < this x M g d_min "
                                   "(1e-5: mean speed about 1 mm/s)", lo=0.0,
                                   lo_open=True, hi=1.0)
    wall_force_tol: float = param(0.02, doc="settled when the wall force changes by less than "
                                  "this share between windows", lo=0.0, lo_open=True, hi=1.0)
    halt_every: int = param(500, doc="steps per check window of the equilibrium criterion",
                            lo=20, hi=1_000_000)
    hold_damping_time_s: float = param(
        0.005, unit="s", doc="time constant tau of the damping -m v / tau per atom during the "
        "hold (0 = none)", lo=0.0, hi=10.0)
    compaction_drag_time_s: float = param(
        0.005, unit="s", doc="during the wall's travel every atom is dragged with this time "
        "constant toward the uniform compression field (v_z = -v_wall z / z_wall): the clumps "
        "follow the mix's compaction and stay spread over the height (0 = free clumps, which "
        "the wall sweeps into a dense band)", lo=0.0, hi=10.0)
    hold_max_time_s: float = param(0.15, unit="s", doc="cap on the hold", lo=0.0, lo_open=True,
                                   hi=100.0)
    skin_over_r_min: float = param(1.0, doc="neighbour skin over the smallest clump sphere "
                                   "radius", lo=0.05, hi=20.0)
    thermo_every: int = param(1000, doc="steps between thermo lines", lo=1, hi=10_000_000)
    timestep_s: float | None = param(None, unit="s", doc="time step (default: from the Hertz "
                                     "collision time of the lightest clump)", lo=0.0,
                                     lo_open=True)


#: a specimen narrower than this many times its largest stone is warned about before it is built
NARROW_RATIO = 3.0


@dataclass
class SkeletonPrepared(Prepared):
    """A prepared compaction, with the Python objects ``analyze`` needs (not in the manifest)."""

    gradation: Gradation | None = None
    targets: dict[str, Any] = field(default_factory=dict)
    delivery: Delivery | None = None
    body_of_atom: np.ndarray | None = None


def contact_mass(mass_kg: float, inertia_min_kg_m2: float, lever_m: float) -> float:
    """Mass a contact at distance ``lever_m`` from the centre of mass sees:
    ``1/(1/m + L^2/I_min)`` (translation plus the turn about the weakest axis).

    >>> round(contact_mass(1.0, 1.0, 1.0), 3)
    0.5
    """
    return 1.0 / (1.0 / mass_kg + lever_m**2 / inertia_min_kg_m2)


def clump_hertz_limit(contact_mass_kg: float, radius_m: float, youngs_Pa: float, poisson: float,
                      speed_m_s: float, steps: float = HERTZ_STEPS, *,
                      wall: bool = False) -> Limit:
    """Hertz collision time of two clumps meeting on one sphere each, with the smallest
    contact mass of the skeleton (:func:`contact_mass`); ``m* = m_c/2``, ``R* = r/2``,
    ``E* = E/(2(1-nu^2))``, at ``speed_m_s``, over ``steps``. With ``wall``: one clump against
    a steel wall, ``m* = m_c``, ``R* = r``, ``E*`` of
    :func:`lmpdem.contact.wall_effective_modulus`."""
    if wall:
        m_eff, r_eff = contact_mass_kg, radius_m
        e_eff = wall_effective_modulus(youngs_Pa, poisson)
    else:
        m_eff, r_eff = contact_mass_kg / 2.0, radius_m / 2.0
        e_eff = youngs_Pa / (2.0 * (1.0 - poisson**2))
    t_c = 2.87 * (m_eff**2 / (r_eff * e_eff**2 * speed_m_s)) ** 0.2
    if wall:
        return Limit("hertz-clump-wall", t_c / steps, t_c,
                     f"2.87 (m_c^2/(r E*_wall^2 v))^(1/5) / {steps:g}, smallest contact mass m_c")
    return Limit("hertz-clump", t_c / steps, t_c,
                 f"2.87 ((m_c/2)^2/(r/2 E*^2 v))^(1/5) / {steps:g}, smallest contact mass m_c")


def shape_statistics(p: CompactionParams) -> dict:
    """The PGF/SAR statistics the clumps are drawn from: a file or the published fits, with the
    shape-study overrides of the fit centres applied (widths and baselines kept)."""
    import dataclasses

    from ..shape.stats import load_statistics, published_statistics

    table = load_statistics(p.shape_statistics) if p.shape_statistics else published_statistics()
    if p.pgf_xc is None and p.sar_xc is None:
        return table
    out = {}
    for k, st in table.items():
        pgf = st.pgf if p.pgf_xc is None else dataclasses.replace(st.pgf, xc=float(p.pgf_xc))
        sar = st.sar if p.sar_xc is None else dataclasses.replace(st.sar, xc=float(p.sar_xc))
        note = "".join(f"; {n} centre set to {v:g}"
                       for n, v in (("PGF", p.pgf_xc), ("SAR", p.sar_xc)) if v is not None)
        out[k] = dataclasses.replace(st, pgf=pgf, sar=sar, source=st.source + note)
    return out


class CompactionScene(Scene):
    name = "compaction"
    summary = "graded clump skeleton delivered, compacted by the top wall, held to equilibrium"
    Params = CompactionParams
    progress_key = "v_ke_ratio"

    # ---------------------------------------------------------------- prepare
    def prepare(self, params: AnyParams) -> SkeletonPrepared:
        p = self.params(params)
        stages: dict[str, float] = {}
        t0 = time.perf_counter()
        g, targets = self._targets(p)
        if p.column_height_m < p.specimen_height_m:
            raise InputError(f"column_height_m = {p.column_height_m} m is below "
                             f"specimen_height_m = {p.specimen_height_m} m; the column must be "
                             "at least the specimen height.")
        ratio = p.specimen_diameter_m * 1e3 / g.max_size_mm
        if ratio < NARROW_RATIO:
            log.warning("specimen_diameter_m = %g m is %.2f times the largest stone of %s "
                        "(%g mm), under %g: stones may bridge the specimen and jam between the "
                        "platens, and its strength is not the mix's; use a wider specimen or a "
                        "finer gradation", p.specimen_diameter_m, ratio, p.gradation,
                        g.max_size_mm, NARROW_RATIO)
        coarse_v = sum(x["volume_m3"] for x in targets["groups"])
        capacity = check_capacity(coarse_v, p.specimen_diameter_m / 2, p.column_height_m,
                                  p.specimen_height_m)
        stages["gradation_s"] = time.perf_counter() - t0
        t0 = time.perf_counter()
        d = deliver(targets, column_diameter_m=p.specimen_diameter_m,
                    column_height_m=p.column_height_m, seed=p.seed, sphere_ratio=p.sphere_ratio,
                    size_over_r_e=p.size_over_r_e, dem_size_over_r=p.dem_size_over_r,
                    shell_only=p.shell_only,
                    generator_options={"stats": shape_statistics(p)})
        stages["delivery_s"] = time.perf_counter() - t0
        stages.update({f"delivery_{k}_s": v for k, v in d.seconds.items()})
        t0 = time.perf_counter()
        rc = p.specimen_diameter_m / 2
        margin = 0.01 * rc + 0.0
        sk = skeleton_files(d, box=((-rc - margin, rc + margin), (-rc - margin, rc + margin),
                                    (-margin, p.column_height_m + margin)))
        mc = [(contact_mass(x.mass_kg, float(x.clump.principal_moments[0]),
                            x.clump.bounding_radius), float(x.clump.radii.max())) for x in d.placed]
        m_c, r_c = min(mc)
        speed = max(p.wall_speed_m_s, math.sqrt(2 * p.gravity_m_s2 * p.column_height_m))
        ts = propose([clump_hertz_limit(m_c, r_c, p.youngs_modulus_Pa, p.poisson, speed),
                      clump_hertz_limit(m_c, r_c, p.youngs_modulus_Pa, p.poisson, speed,
                                        wall=True)], p.timestep_s)
        dt = ts.dt_s
        travel = p.column_height_m - p.specimen_height_m
        mass = sum(x.mass_kg for x in d.placed)
        d_min = min(x["lower_mm"] for x in targets["groups"]) * 1e-3
        sample_every = max(1, p.halt_every // 10)
        halt_every = sample_every * (p.halt_every // sample_every)
        context: dict[str, Any] = {
            **p.to_dict(),
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "timestep_s": dt, "data_file": DATA_FILE, "rigid_file": RIGID_FILE,
            "dump_file": DUMP_FILE, "hold_file": HOLD_FILE,
            "column_radius_m": rc,
            "comm_cutoff_m": 2.0 * sk.max_bound_m + 4.0 * sk.max_radius_m,
            "skin_m": p.skin_over_r_min * sk.min_radius_m,
            "wall_modulus_Pa": wall_gran_modulus(p.youngs_modulus_Pa, p.poisson),
            "wall_travel_m": travel,
            # a whole number of windows, so that the hold's checks meet the averages' outputs
            "compress_steps": halt_every * (int(math.ceil(travel / p.wall_speed_m_s / dt
                                                          / halt_every)) + 1),
            "hold_max_steps": int(math.ceil(p.hold_max_time_s / dt)),
            "ke_reference_J": mass * G * d_min,
            "force_reference_N": 0.01 * mass * G,
            "halt_every": halt_every, "sample_every": sample_every,
            "samples_per_window": halt_every // sample_every, "long_window_steps": 2 * halt_every,
        }
        deck = render("compaction.lmp.j2", context)
        stages["files_s"] = time.perf_counter() - t0
        derived = {
            "gradation": g.to_dict(), "mass_calculation": targets, "capacity": capacity,
            "delivery": d.summary(), "atoms": sk.n_atoms,
            "diameter_over_largest_stone": ratio,
            "stage_times_s": stages,  # of prepare; the run's stages are in timings_s
            **{k: context[k] for k in ("compress_steps", "hold_max_steps", "ke_reference_J",
                                       "force_reference_N", "wall_modulus_Pa", "comm_cutoff_m",
                                       "halt_every")},
            "equilibrium_criterion": (
                f"KE < {p.settle_ke_ratio:g} M g d_min and |<F>_{halt_every} - "
                f"<F>_{2 * halt_every}| < {p.wall_force_tol:g} max(|F|, 0.01 M g), checked "
                f"every {halt_every} steps, at least two windows into the hold"),
        }
        log.info("compaction: %d clumps, %d spheres, dt = %.3g s", len(d.placed), sk.n_atoms, dt)
        return SkeletonPrepared(deck=deck, timestep=ts,
                                files={DATA_FILE: sk.data, RIGID_FILE: sk.rigid},
                                derived=derived, gradation=g, targets=targets, delivery=d,
                                body_of_atom=sk.body_of_atom)

    @staticmethod
    def _targets(p: CompactionParams) -> tuple[Gradation, dict[str, Any]]:
        g = get_gradation(p.gradation)
        t = mass_targets(g, diameter_m=p.specimen_diameter_m, height_m=p.specimen_height_m,
                         asphalt_content_pct=p.asphalt_content_pct, air_voids_pct=p.air_voids_pct,
                         aggregate_density_kg_m3=p.aggregate_density_kg_m3,
                         binder_density_kg_m3=p.binder_density_kg_m3)
        return g, t

    # ---------------------------------------------------------------- analyze
    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, CompactionParams) and isinstance(prepared, SkeletonPrepared)
        return self.skeleton_outcome(run_dir, main_output(results), prepared, p)

    def skeleton_outcome(self, run_dir: Path, output: RunOutput, prepared: SkeletonPrepared,
                         p: CompactionParams) -> Outcome:
        """Poses, porosity, equilibrium record, overlaps and the gradation check (table and
        figure); the delivery's poses are set to the compacted ones."""
        d, g = prepared.delivery, prepared.gradation
        assert d is not None and g is not None
        _, cols, data = read_dump_frames(run_dir / DUMP_FILE)[-1]
        col = {c: data[:, i] for i, c in enumerate(cols)}
        xyz = np.column_stack([col["x"], col["y"], col["z"]])
        fit = read_poses(d, col["id"].astype(int), xyz)
        rc, h = p.specimen_diameter_m / 2, p.specimen_height_m
        v_solid = sum(x.volume_m3 for x in d.placed)
        top = max(float((x.clump.solid_vertices @ x.rotation.T + x.com_m)[:, 2].max())
                  for x in d.placed)
        # coarse solid fraction per third of the specimen height (solids by centre of mass)
        zc = np.array([x.com_m[2] for x in d.placed])
        vol = np.array([x.volume_m3 for x in d.placed])
        slab = math.pi * rc * rc * h / 3
        thirds = [float(vol[(zc >= k * h / 3) & (zc < (k + 1) * h / 3)].sum() / slab)
                  for k in range(3)]
        hold = output.thermo[1] if len(output.thermo) > 1 else {}
        hold_steps = int(hold["Step"][-1] - hold["Step"][0]) if hold else 0
        checks = np.loadtxt(run_dir / HOLD_FILE, ndmin=2) if (run_dir / HOLD_FILE).is_file() \
            else np.zeros((0, 4))
        settled = bool(len(checks)) and bool(checks[-1, 3] > 0.5)
        rep = gradation_check(g, d.volume_by_group(),
                              sum(x["volume_m3"] for x in prepared.targets["groups"]))
        ov = overlaps(xyz[np.argsort(col["id"])], col["radius"][np.argsort(col["id"])],
                            prepared.body_of_atom)
        r_min = float(col["radius"].min())
        values = {
            "clumps": len(d.placed),
            "atoms": int(len(xyz)),
            "skeleton_porosity": 1.0 - v_solid / (math.pi * rc * rc * h),
            "coarse_solid_fraction": v_solid / (math.pi * rc * rc * h),
            "porosity_measurement": "1 - sum of solid volumes / (pi R^2 H), H = specimen height",
            "skeleton_top_m": top,
            "solid_fraction_by_third": thirds,
            "solid_fraction_by_third_measurement": "solid volume of the clumps whose centre "
            "of mass is in the bottom / middle / top third, over the third's volume",
            "settled": settled,
            "equilibrium_criterion": prepared.derived["equilibrium_criterion"],
            "hold_steps": hold_steps,
            "ke_ratio_final": float(hold["v_ke_ratio"][-1]) if hold else float("nan"),
            "wall_force_final_N": float(hold["v_wall_force"][-1]) if hold else float("nan"),
            "force_change_final": float(checks[-1, 2]) if len(checks) else float("nan"),
            "equilibrium_checks": int(len(checks)),
            "weight_N": sum(x.mass_kg for x in d.placed) * G,
            "max_overlap_over_r": float(ov.max() / r_min) if ov.size else 0.0,
            "mean_overlap_over_r": float(ov.mean() / r_min) if ov.size else 0.0,
            "pose_fit_residual_m": fit["max_fit_residual_m"],
            "gradation_check": rep,
            "simulated_time_s": float(output.thermo[-1]["Step"][-1]) * prepared.timestep.dt_s,
        }
        return Outcome(values, files={"gradation_check.txt": check_table(rep)},
                       figures={"gradation_check.png": check_figure(rep)})
