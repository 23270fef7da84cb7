"""``pour``: monodisperse spheres poured into a cylinder under gravity, settled, porosity measured.

The scene of the foundation: a real granular run on LAMMPS's ``fix pour``, ``pair granular``
(Hertz-Mindlin, Coulomb friction, damping of the restitution asked for) and steel walls.

Settling criterion (stated): after the fall, the run continues until the mean kinetic energy
per sphere (translational + rotational) falls below ``settle_ke_ratio`` times ``m g d`` (checked
every ``halt_every`` steps), or until ``settle_max_time_s``; the result says which.

Porosity (stated): the exact volume of sphere material (spherical caps for spheres cut by the
planes) between two horizontal planes, over the full cylinder cross-section, from two
diameters above the floor to two diameters below the highest sphere top. The side wall's
effect on packing is included, as in a laboratory measurement of a specimen.

Example:
    >>> from lmpdem.scenes.pour import PourParams
    >>> PourParams(n_spheres=500).diameter_m
    0.005
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__
from ..contact import wall_effective_modulus, wall_gran_modulus
from ..deck import render
from ..errors import InputError
from ..logparse import read_dump_frames
from ..measure import overlaps, slab_packing_fraction
from ..params import Params, param
from ..timestep import hertz_limit, hertz_wall_limit, propose, rayleigh_limit
from .base import AnyParams, Outcome, Prepared, Results, Scene, main_output

G = 9.81
INSERT_MARGIN = 1.0  # diameters between the wall and the insertion region


@dataclass(frozen=True)
class PourParams(Params):
    n_spheres: int = param(3000, doc="number of spheres poured", lo=10, hi=500_000)
    diameter_m: float = param(0.005, unit="m", doc="sphere diameter", lo=0.0, hi=0.05, lo_open=True)
    cylinder_diameter_m: float = param(0.1, unit="m", doc="inner diameter of the cylinder",
                                       lo=0.0, hi=2.0, lo_open=True)
    density_kg_m3: float = param(2700.0, unit="kg/m^3", doc="particle density (limestone-like)",
                                 lo=100.0, hi=20000.0)
    youngs_modulus_Pa: float = param(
        1e8, unit="Pa", lo=1e5, hi=1e12,
        doc="particle Young's modulus; softened from limestone's 39.3 GPa so the step is 20x "
            "larger; the result reports the overlaps, which stay far below 1 % of d")
    poisson: float = param(0.23, doc="Poisson's ratio", lo=0.0, hi=0.5, hi_open=True)
    friction: float = param(0.5, doc="Coulomb friction coefficient (particles and walls)",
                            lo=0.0, hi=10.0)
    restitution: float = param(0.5, doc="normal coefficient of restitution (exact for "
                               "Hertz, lmpdem.contact)", lo=0.0, hi=1.0, lo_open=True)
    seed: int = param(12345, doc="random seed of fix pour", lo=1, hi=900_000_000)
    insert_fraction: float = param(0.2, doc="solid fraction of the insertion region",
                                   lo=0.01, hi=0.35)
    settle_ke_ratio: float = param(1e-6, doc="settled when mean KE per sphere < this x m g d",
                                   lo=0.0, lo_open=True, hi=1.0)
    settle_max_time_s: float = param(3.0, unit="s", doc="cap on the settling time",
                                     lo=0.0, lo_open=True, hi=100.0)
    halt_every: int = param(200, doc="steps between checks of the settling criterion",
                            lo=1, hi=1_000_000)
    thermo_every: int = param(1000, doc="steps between thermo lines", lo=1, hi=10_000_000)
    timestep_s: float | None = param(None, unit="s", doc="time step (default: proposed from "
                                     "Rayleigh and Hertz limits)", lo=0.0, lo_open=True)


class PourScene(Scene):
    name = "pour"
    summary = "spheres poured into a cylinder under gravity, settled; porosity"
    Params = PourParams
    progress_key = "v_ke_ratio"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        d, rc = p.diameter_m, p.cylinder_diameter_m / 2.0
        if d > p.cylinder_diameter_m / 4.0:
            raise InputError(f"diameter_m = {d} m is too large for cylinder_diameter_m = "
                             f"{p.cylinder_diameter_m} m; allowed up to a quarter of it "
                             f"({p.cylinder_diameter_m / 4:g} m).")
        v_sphere = math.pi / 6.0 * d**3
        r_ins = rc - INSERT_MARGIN * d
        a_ins = math.pi * r_ins**2
        bed_guess = p.n_spheres * v_sphere / (0.55 * math.pi * rc**2)
        if bed_guess < 7.0 * d:
            need = int(math.ceil(7.0 * d * 0.55 * math.pi * rc**2 / v_sphere))
            raise InputError(
                f"n_spheres = {p.n_spheres} makes a bed of about {bed_guess * 1e3:.0f} mm, "
                f"under the 7 diameters ({7e3 * d:.0f} mm) the porosity measurement needs "
                f"(two at the floor, two at the surface); allowed: n_spheres >= {need} for "
                "these sizes.")
        insert_lo = bed_guess + 2.0 * d
        insert_hi = insert_lo + p.n_spheres * v_sphere / (p.insert_fraction * a_ins) + d
        fall_speed = math.sqrt(2.0 * G * insert_hi)
        limits = [rayleigh_limit(d / 2, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson),
                  hertz_limit(d / 2, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson, fall_speed),
                  hertz_wall_limit(d / 2, p.density_kg_m3,
                                   wall_effective_modulus(p.youngs_modulus_Pa, p.poisson),
                                   fall_speed)]
        ts = propose(limits, p.timestep_s)
        dt = ts.dt_s
        t_fall = math.sqrt(2.0 * insert_hi / G)
        pour_steps = int(math.ceil((1.2 * t_fall + 0.05) / dt))
        mass = p.density_kg_m3 * v_sphere
        context: dict[str, Any] = {
            **p.to_dict(),
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "timestep_s": dt,
            "cylinder_radius_m": rc,
            "box_lo_m": -(rc + d), "box_hi_m": rc + d,
            "box_top_m": insert_hi + 2.0 * d,
            "insert_radius_m": r_ins,
            "insert_lo_m": insert_lo,
            "insert_hi_m": insert_hi,
            "wall_modulus_Pa": wall_gran_modulus(p.youngs_modulus_Pa, p.poisson),
            "skin_m": 0.2 * d,
            "ke_reference_J": mass * G * d,
            "pour_steps": pour_steps,
            "settle_max_steps": int(math.ceil(p.settle_max_time_s / dt)),
        }
        deck = render("pour.lmp.j2", context)
        derived = {k: context[k] for k in ("cylinder_radius_m", "insert_lo_m", "insert_hi_m",
                                           "pour_steps", "settle_max_steps", "ke_reference_J",
                                           "wall_modulus_Pa")}
        return Prepared(deck=deck, timestep=ts, derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, PourParams)
        output = main_output(results)
        step, cols, data = read_dump_frames(run_dir / "final.dump")[-1]
        col = {c: data[:, i] for i, c in enumerate(cols)}
        z, r = col["z"], col["radius"]
        xyz = np.column_stack([col["x"], col["y"], col["z"]])
        d, rc = p.diameter_m, p.cylinder_diameter_m / 2.0
        top = float((z + r).max())
        z_lo, z_hi = 2.0 * d, top - 2.0 * d
        if z_hi - z_lo < 2.0 * d:
            raise InputError(f"the settled bed is {top * 1e3:.1f} mm high, too shallow to measure "
                             f"porosity away from floor and surface; pour more spheres "
                             f"(n_spheres = {p.n_spheres}).")
        phi = slab_packing_fraction(z, r, math.pi * rc**2, z_lo, z_hi)
        inside = (z > z_lo) & (z < z_hi)
        ov = overlaps(xyz, r)
        settle = output.thermo[1] if len(output.thermo) > 1 else {}
        settle_steps = int(settle["Step"][-1] - settle["Step"][0]) if settle else 0
        settled = bool(settle) and settle_steps < prepared.derived["settle_max_steps"]
        ke_ratio_final = float(output.thermo[-1]["v_ke_ratio"][-1])
        return Outcome({
            "n_spheres": int(len(z)),
            "packing_fraction": phi,
            "porosity": 1.0 - phi,
            "measurement": {"method": "exact sphere volume between planes, full cross-section",
                            "z_lo_m": z_lo, "z_hi_m": z_hi, "bed_top_m": top},
            "coordination_number": float(col["c_coord"][inside].mean()),
            "max_overlap_over_d": float(ov.max() / d) if ov.size else 0.0,
            "mean_overlap_over_d": float(ov.mean() / d) if ov.size else 0.0,
            "settled": settled,
            "settle_criterion": f"mean KE per sphere < {p.settle_ke_ratio:g} m g d",
            "ke_ratio_final": ke_ratio_final,
            "simulated_time_s": float(output.thermo[-1]["Step"][-1]) * prepared.timestep.dt_s,
        })
