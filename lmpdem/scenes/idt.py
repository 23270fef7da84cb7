"""``idt``: the indirect tensile (splitting) test of a cylinder loaded across a diameter
between two curved loading strips, to 80 % of the peak load after the peak (docs/idt.md).

Frame. The specimen keeps its own frame: the cylinder's axis is z (the thickness ``t`` is its
height), and the load acts along x, across the diameter, perpendicular to the axis; the
strips' length runs along z. The laboratory's "vertical" is x here, its "horizontal
diameter" is y. A specimen folder from the ``specimen`` scene built with
``specimen_height_m = 0.0635`` is the Marshall specimen as it is, no rotation needed.

Strips. Each strip is the inner face of a steel cylinder of the specimen's radius (the
standard's curved strip), seen only by the spheres whose centres lie within the strip's
width (``|y| <= w/2``, fixed to the spheres at the start) and near the surface; the lower
strip (x = -R) is fixed, the upper one (x = +R) moves along -x at the lab speed times
``rate_speedup`` (``fix wall/gran/region`` on a moving ``cylinder`` region). Their contact is
the platens' of the uniaxial test: Hertz against steel (:func:`lmpdem.contact.wall_gran_modulus`)
with Mindlin friction and the restitution's dashpot.

Outputs: the load P on the upper strip against its travel (the vertical displacement), the
IDT strength ``2 P_max / (pi D t)``, the horizontal deformation (the change of the y-diameter
between the sphere groups at its ends), the fracture energy to ``post_peak_fraction`` after the
peak (the area under P-travel over ``D t``), the mean stresses of the central spheres (the
elastic check, ``2P/(pi D t)`` at the centre), and where the first bonds broke.

Example:
    >>> from lmpdem.scenes.idt import IdtParams
    >>> round(IdtParams().strip_speed_lab_m_s * 60 * 1000, 6)
    50.0
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, cracks
from ..clumps.lammps_io import scale_infile_masses
from ..contact import wall_gran_modulus
from ..deck import render
from ..errors import InputError
from ..materials import bond_coeff_line, burgers_bond_coeffs, load_materials
from ..params import Params, param
from ..specimen.datafile import atoms_table
from ..specimen.folder import DATA, INFILE, SpecimenFiles, load_specimen, mortar_density
from ..specimen.mortar import mortar_cylinder
from ..timestep import check_wall_step, rayleigh_limit, scene_step
from . import fields
from .base import AnyParams, Outcome, Prepared, Results, Scene
from .stress_control import contact_lines
from .uniaxial import body_contact_limit, bond_lattice_limit

log = logging.getLogger(__name__)

CURVE = "idt_curve.txt"
LAB_SPEED_M_S = 50e-3 / 60.0  # 50 mm/min, the standard's
#: thickness over diameter allowed (a disc to a cylinder as long as it is wide)
THICKNESS_RATIO = (0.1, 1.0)
#: strip width over diameter allowed (the standard's is 0.127)
STRIP_RATIO_MAX = 0.5
#: the central spheres whose stresses are averaged: within this fraction of D of the axis
CENTRE_RADIUS_FRACTION = 0.1
#: the groups at the ends of the horizontal diameter: centres within this many mortar
#: diameters of the surface and of the plane x = 0
GAUGE_DEPTH_D = 2.0
MAX_STEPS = 50_000_000


@dataclass(frozen=True)
class IdtParams(Params):
    specimen: str = fields.specimen("; its height is the thickness t")
    diameter_m: float = param(0.1, unit="m", doc="built-in specimen: diameter D", lo=0.005,
                              hi=1.0)
    thickness_m: float = param(0.0635, unit="m", doc="built-in specimen: thickness t (the "
                               "cylinder's height; t/D within 0.1-1)", lo=0.002, hi=1.0)
    fill_diameter_m: float = fields.fill_diameter()
    lattice: str = fields.lattice()
    void_fraction: float = fields.void_fraction()
    mortar_density_kg_m3: float = fields.mortar_density()
    specimen_seed: int = fields.specimen_seed()
    materials: str = fields.materials()
    strip_width_m: float = param(0.0127, unit="m", doc="loading strip width (chord; the "
                                 "standard's 12.7 mm for D = 100 mm); at most 0.5 D and at "
                                 "least one mortar diameter", lo=0.0, lo_open=True, hi=0.5)
    strip_speed_lab_m_s: float = param(LAB_SPEED_M_S, unit="m/s", doc="laboratory loading "
                                       "speed of the upper strip (the standard's 50 mm/min)",
                                       lo=0.0, lo_open=True, hi=1.0)
    rate_speedup: float = param(30.0, doc="factor on the strip speed (viscosities divided by "
                                "it); on the Marshall AC-20 specimen 30 is within 0.2 % of 10 "
                                "in strength (noise floor 10 %), 100 and 300 are 23 and 38 % "
                                "above (docs/idt.md, bench/idt_ladder_marshall.json)",
                                lo=1.0, hi=1e7)
    mass_scale: float = fields.mass_scale()
    post_peak_fraction: float = param(0.8, doc="stop when the load < this x its peak, after "
                                      "the peak", lo=0.0, lo_open=True, hi=1.0, hi_open=True)
    travel_max_fraction: float = param(0.05, doc="stop at this strip travel over D at the "
                                       "latest", lo=0.0, lo_open=True, hi=0.3)
    check_travel_fraction: float = param(1e-4, doc="strip travel over D between two checks of "
                                         "the stop criterion", lo=1e-7, hi=0.01)
    curve_points_per_check: int = param(5, doc="curve points written per check", lo=1, hi=1000)
    first_cracks: int = param(20, doc="broken bonds whose positions are recorded as the first "
                              "crack (the crack dump's frames until that many have "
                              "broken)", lo=1, hi=100000)
    mortar_friction: float = param(0.5, doc="mortar contact and strip friction (assumed)",
                                   lo=0.0, hi=10.0)
    aggregate_friction: float = param(0.5, doc="aggregate slip-model and strip friction "
                                      "(assumed)", lo=0.0, hi=10.0)
    restitution: float = param(0.5, doc="normal restitution of the strips' contacts and of the "
                               "aggregates' slip contacts", lo=0.0, hi=1.0, lo_open=True)
    pb_stiffness_scale: float = param(1.0, doc="factor on the parallel bond's stiffnesses "
                                      "(pb_kn, pb_ks)", lo=1e-3, hi=10.0)
    max_contacts: int = fields.max_contacts()
    timestep_factor: float = fields.timestep_factor()
    timestep_s: float | None = fields.timestep_s()
    above_critical_step: bool = fields.above_critical_step()
    inertial_number_max: float = fields.inertial_number_max()
    thermo_every: int = fields.thermo_every()
    crack_dump: bool = param(True, doc="dump the spheres that have lost a bond (cracks.dump, "
                             "OVITO/ParaView), draw where bonds broke (crack_peak.png, "
                             "crack_end.png) and find the first cracks (docs/cracks.md); reads "
                             "only: the run is the same without it")
    crack_dump_every: int = param(1, doc="curve points between two crack frames (the "
                                  "breakage displacement is known to one interval)", lo=1,
                                  hi=10**6)


def check_geometry(D: float, t: float, w: float, d: float, where: str) -> None:
    """Refuse a specimen and strip the test cannot load: t/D outside ``THICKNESS_RATIO``, a
    strip wider than ``STRIP_RATIO_MAX`` D or narrower than a mortar sphere.

    >>> check_geometry(0.1, 0.0635, 0.0127, 0.0025, "x")
    """
    lo, hi = THICKNESS_RATIO
    if not lo * D <= t <= hi * D:
        raise InputError(f"{where}: thickness t = {t:g} m is {t / D:.3g} D for D = {D:g} m; "
                         f"allowed {lo:g} D to {hi:g} D ({lo * D:g} to {hi * D:g} m; values in "
                         "metres).")
    if w > STRIP_RATIO_MAX * D:
        raise InputError(f"strip_width_m = {w:g} m is wider than {STRIP_RATIO_MAX:g} D = "
                         f"{STRIP_RATIO_MAX * D:g} m ({where}, D = {D:g} m); the standard's is "
                         f"0.127 D = {0.127 * D:.4g} m; values in metres.")
    if w < d:
        raise InputError(f"strip_width_m = {w:g} m is narrower than one mortar sphere "
                         f"({d:g} m, {where}); allowed {d:g} to {STRIP_RATIO_MAX * D:g} m.")


def hondros_centre_factors(strip_width_m: float, diameter_m: float) -> tuple[float, float]:
    """The centre stresses of an elastic disc under a radial pressure on two opposite arcs of
    chord ``w`` (Hondros 1959), over ``2P/(pi D t)``: the horizontal (tensile)
    ``sin(2a)/a - 1`` and the vertical (compressive) ``-(sin(2a)/a + 1)``, ``sin a = w/D``;
    1 and -3 for point loads.

    >>> [round(f, 4) for f in hondros_centre_factors(0.0127, 0.1)]
    [0.9784, -2.9784]
    """
    a = math.asin(strip_width_m / diameter_m)
    return math.sin(2 * a) / a - 1.0, -(math.sin(2 * a) / a + 1.0)


def _specimen(p: IdtParams) -> SpecimenFiles:
    if p.specimen:
        return load_specimen(p.specimen)
    check_geometry(p.diameter_m, p.thickness_m, p.strip_width_m, p.fill_diameter_m,
                   "the built-in specimen")
    return mortar_cylinder(p.diameter_m, p.thickness_m, p.fill_diameter_m,
                           void_fraction=p.void_fraction, density_kg_m3=p.mortar_density_kg_m3,
                           seed=p.specimen_seed, lattice=p.lattice)


def seating_centres(atoms: np.ndarray, R: float, w: float) -> tuple[float, float]:
    """Where the strips' cylinders (radius R) start, seated on the specimen: the x of the
    upper one's axis at which it first touches a sphere of its reach (centres ``|y| <= w/2``,
    ``x > 0``) coming from +x, ``max(x_i - sqrt((R - r_i)^2 - y_i^2))``, and the lower one's
    from -x, ``min(x_i + sqrt((R - r_i)^2 - y_i^2))``. A lattice's outermost spheres lie a
    fraction of a diameter inside the nominal radius; seated strips touch them at zero load (the
    laboratory's seating), and the travel counts from there."""
    x, y, r = atoms[:, 5], atoms[:, 6], atoms[:, 3] / 2.0
    inside = np.sqrt(np.clip((R - r) ** 2 - y**2, 0.0, None))
    up = (np.abs(y) <= w / 2.0) & (x > 0)
    lo = (np.abs(y) <= w / 2.0) & (x < 0)
    return float(np.max(x[up] - inside[up])), float(np.min(x[lo] + inside[lo]))


#: each lattice site's volume and the spacing of its layers along z, in fill diameters
SITE_VOLUME_D3 = {"sc": 1.0, "fcc": 1.0 / math.sqrt(2.0), "bcc": 4.0 / (3.0 * math.sqrt(3.0))}
LAYER_SPACING_D = {"sc": 1.0, "fcc": 1.0 / math.sqrt(2.0), "bcc": 1.0 / math.sqrt(3.0)}


def sphere_volume(meta: dict[str, Any], D: float, t: float) -> float:
    """The volume each sphere stands for (its share of the specimen, which averages the
    spheres' virials into a stress): a lattice site's over the share of sites kept
    (``1 - void_fraction``) for the built-in cylinder, else the specimen's volume over its
    spheres."""
    lattice, d = str(meta.get("lattice", "")), float(meta["fill_diameter_m"])
    if "void_fraction" in meta and lattice in SITE_VOLUME_D3:
        return SITE_VOLUME_D3[lattice] * d**3 / (1.0 - float(meta["void_fraction"]))
    return math.pi * D**2 / 4.0 * t / int(meta["n_atoms"])


def lattice_equivalent_size(atoms: np.ndarray, meta: dict[str, Any]) -> tuple[float, float]:
    """The diameter and thickness of the continuous disc a built-in lattice cylinder stands
    for: the thickness its layers own (their number times their spacing; the nominal height
    reaches the outer spheres' faces, half a diameter past the last layer's centres) and the
    diameter that gives the disc the volume the spheres stand for."""
    lattice, d = str(meta.get("lattice", "")), float(meta["fill_diameter_m"])
    if lattice not in LAYER_SPACING_D:
        return float(meta["diameter_m"]), float(meta["height_m"])
    layers = len(np.unique(np.round(atoms[:, 7] / d, 6)))
    t = layers * LAYER_SPACING_D[lattice] * d
    v = len(atoms) * sphere_volume(meta, float(meta["diameter_m"]), float(meta["height_m"]))
    return math.sqrt(4.0 * v / (math.pi * t)), t


def disc_point_load_stress(x: np.ndarray, y: np.ndarray, P: float, R: float, t: float
                           ) -> tuple[np.ndarray, np.ndarray]:
    """The elastic disc of radius R and thickness t under two opposite point loads P along x
    (at x = +-R; plane stress, any isotropic material): the stresses ``sigma_xx`` (along the
    load) and ``sigma_yy`` (horizontal), tension > 0; at the centre ``-6P/(pi D t)`` and
    ``2P/(pi D t)`` (the Flamant solutions of the two loads and a uniform tension).

    >>> sx, sy = disc_point_load_stress(np.zeros(1), np.zeros(1), np.pi, 1.0, 1.0)
    >>> round(float(sx[0]), 6), round(float(sy[0]), 6)
    (-3.0, 1.0)
    """
    r1 = y**2 + (R - x) ** 2
    r2 = y**2 + (R + x) ** 2
    k = 2.0 * P / (math.pi * t)
    sxx = -k * ((R - x) ** 3 / r1**2 + (R + x) ** 3 / r2**2 - 1.0 / (2.0 * R))
    syy = -k * (y**2 * (R - x) / r1**2 + y**2 * (R + x) / r2**2 - 1.0 / (2.0 * R))
    return sxx, syy


def centre_radius(atoms: np.ndarray, near_m: float) -> float:
    """The central group's radius: midway between the two spheres' distances from the axis
    that bracket ``near_m`` (a lattice puts many spheres at one distance; a radius between
    two shells gives the deck's region and the analysis the same spheres)."""
    r = np.unique(np.round(np.hypot(atoms[:, 5], atoms[:, 6]), 12))
    k = int(np.searchsorted(r, near_m))
    if k == 0 or k >= len(r):
        return near_m
    return float(0.5 * (r[k - 1] + r[k]))


def _group_counts(atoms: np.ndarray, R: float, w: float, band: float, d: float,
                  b: float) -> dict[str, int]:
    """Spheres in the strips' reach, the horizontal-diameter end groups and the centre."""
    x, y = atoms[:, 5], atoms[:, 6]
    r = np.hypot(x, y)
    near = (np.abs(y) <= w / 2.0) & (r > R - band)
    ends = (np.abs(x) <= GAUGE_DEPTH_D * d) & (np.abs(y) > R - GAUGE_DEPTH_D * d)
    return {"upper": int(np.sum(near & (x > 0))), "lower": int(np.sum(near & (x < 0))),
            "east": int(np.sum(ends & (y > 0))), "west": int(np.sum(ends & (y < 0))),
            "centre": int(np.sum(r <= b))}


class IdtScene(Scene):
    name = "idt"
    summary = "indirect tensile (splitting) test between curved strips to 80 % post-peak"
    Params = IdtParams
    progress_key = "v_load"

    def prepare(self, params: AnyParams) -> Prepared:
        p = self.params(params)
        spec = _specimen(p)
        meta = spec.meta
        mats = load_materials(p.materials or None)
        d = float(meta["fill_diameter_m"])
        r = d / 2.0
        D, t = float(meta["diameter_m"]), float(meta["height_m"])
        R = D / 2.0
        where = p.specimen or "the built-in specimen"
        check_geometry(D, t, p.strip_width_m, d, where)
        rho = mortar_density(meta) * p.mass_scale
        files: dict[str, str | bytes] = {**spec.files()}
        if spec.infile is not None and p.mass_scale != 1.0:
            files[INFILE] = scale_infile_masses(spec.infile, p.mass_scale)
        v = p.strip_speed_lab_m_s * p.rate_speedup
        coeffs = burgers_bond_coeffs(mats, r, r)
        for k in ("Cmn", "Ckn", "Cms", "Cks"):
            coeffs[k] = coeffs[k] / p.rate_speedup
        for k in ("pb_kn", "pb_ks"):
            coeffs[k] = coeffs[k] * p.pb_stiffness_scale
        m_sphere = rho * 4.0 / 3.0 * math.pi * r**3
        limits = [bond_lattice_limit(coeffs, mats, m_sphere, r, str(meta.get("lattice", "fcc")),
                                     p.restitution, "method"),
                  rayleigh_limit(r, rho, mats.mortar.E, mats.mortar.nu)]
        if spec.infile is not None:
            body = body_contact_limit(spec.data, str(files.get(INFILE, spec.infile)), mats)
            if body is not None:
                limits.append(body)
        ts, dt, binding = scene_step(limits, p.timestep_s, p.timestep_factor,
                                      p.above_critical_step)
        check_wall_step(v, dt, d, p.rate_speedup, wall="upper strip")
        step_travel = v * dt
        chunk = max(p.curve_points_per_check,
                    int(round(p.check_travel_fraction * D / step_travel)))
        chunk -= chunk % p.curve_points_per_check
        max_step = int(math.ceil(p.travel_max_fraction * D / step_travel))
        if max_step > MAX_STEPS:
            raise InputError(f"rate_speedup = {p.rate_speedup:g} and the time step {dt:.3g} s "
                             f"need {max_step:,} steps to reach travel_max_fraction = "
                             f"{p.travel_max_fraction:g}; allowed up to {MAX_STEPS:,}: raise "
                             "rate_speedup or mass_scale.")
        has_bodies = spec.infile is not None
        groups = [{"name": "mortar", "E_eff_Pa": wall_gran_modulus(mats.mortar.E,
                                                                   mats.mortar.nu),
                   "nu": mats.mortar.nu, "friction": p.mortar_friction}]
        if has_bodies:
            groups.append({"name": "aggregate",
                           "E_eff_Pa": wall_gran_modulus(mats.limestone.E, mats.limestone.nu),
                           "nu": mats.limestone.nu, "friction": p.aggregate_friction})
        band = 3.0 * d + p.travel_max_fraction * D
        atoms = atoms_table(spec.data)
        b = centre_radius(atoms, max(CENTRE_RADIUS_FRACTION * D, 2.0 * d))
        counts = _group_counts(atoms, R, p.strip_width_m, band, d, b)
        for name, n in counts.items():
            if n == 0:
                raise InputError(f"{where} has no sphere in the {name} group (strip width "
                                 f"{p.strip_width_m:g} m, mortar diameter {d:g} m); check its "
                                 "diameter_m in specimen.json or widen the strip.")
        x_up, x_lo = seating_centres(atoms, R, p.strip_width_m)
        zb, zt = float(meta["z_bottom_m"]), float(meta["z_top_m"])
        every = chunk // p.curve_points_per_check
        ctx: dict[str, Any] = {
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "has_bodies": has_bodies, "bodies_infile": INFILE,
            "mortar_density_scaled_kg_m3": (rho if p.mass_scale != 1.0 else None),
            "mass_scale": p.mass_scale, "comm_cutoff_m": 2.5 * d, "skin_m": 0.1 * d,
            "timestep_s": dt, "max_contacts": p.max_contacts,
            "contact_lines": contact_lines(mats, p, p.rate_speedup),  # type: ignore[arg-type]
            "bond_coeff_lines": [bond_coeff_line(k, coeffs) for k in (1, 2)],
            "restitution": p.restitution, "strip_groups": groups,
            "strip_speed_m_s": v, "radius_m": R, "half_width_m": p.strip_width_m / 2.0,
            "band_inner_m": R - band, "upper_axis_x_m": x_up, "lower_axis_x_m": x_lo,
            "z_lo_m": zb - D, "z_hi_m": zt + D,
            "gauge_x_m": GAUGE_DEPTH_D * d, "gauge_y_m": R - GAUGE_DEPTH_D * d,
            "centre_radius_m": b,
            "centre_volume_m3": counts["centre"] * sphere_volume(meta, D, t),
            "intact_bond_sum": 2 * int(meta["n_bonds"]), "thermo_every": p.thermo_every,
            "print_every": every, "curve_file": CURVE,
            "cracks": ({"every": every * p.crack_dump_every, "file": cracks.DUMP,
                        "bond_files": {k: cracks.bonds0_file(k) for k, _, _ in cracks.KINDS}}
                       if p.crack_dump else None),
            "post_peak_fraction": p.post_peak_fraction, "max_step": max_step,
        }
        deck = render("idt.lmp.j2", ctx)
        derived = {"specimen": meta, "strip_speed_m_s": v, "rate_speedup": p.rate_speedup,
                   "viscosity_scale": 1.0 / p.rate_speedup, "mass_scale": p.mass_scale,
                   "timestep_used_s": dt, "chunk_steps": chunk, "max_step": max_step,
                   "diameter_m": D, "thickness_m": t, "groups": counts,
                   "centre_radius_m": b, "bond_coeffs": coeffs,
                   "seating_m": {"upper_axis_x": x_up, "lower_axis_x": x_lo},
                   "crack_every_steps": every * p.crack_dump_every if p.crack_dump else 0}
        if p.crack_dump:
            files.update(cracks.initial_bond_files(spec.data))
        return Prepared(deck=deck, timestep=ts, files=files, derived=derived)

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, IdtParams)
        der = prepared.derived
        curve = with_origin(read_curve(run_dir / CURVE))
        if len(curve) < 3:
            raise InputError(f"{run_dir / CURVE} holds {len(curve)} points; the run stopped "
                             "before loading.")
        D, t = der["diameter_m"], der["thickness_m"]
        res = summarize_idt(curve, D, t, p.post_peak_fraction)
        meta = der["specimen"]
        atoms = atoms_table((run_dir / DATA).read_text())
        res.update(elastic_check(curve, D, t, atoms, meta, der["centre_radius_m"]))
        hy, hx = hondros_centre_factors(p.strip_width_m, D)
        res["hondros_centre_factors"] = {"horizontal": hy, "vertical": hx}
        frames = cracks.read_frames(run_dir / cracks.DUMP) if p.crack_dump else []
        first = first_cracks(frames, p.first_cracks, D / 2.0, p.strip_width_m,
                             float(meta["fill_diameter_m"]))
        res["first_cracks"] = first
        peak_step = int(curve[int(np.argmax(curve[:, 2])), 0])
        pattern = (crack_pattern(frames, peak_step, D / 2.0, p.strip_width_m,
                                 float(meta["fill_diameter_m"])) if frames else {})
        res["crack_pattern"] = pattern
        d = float(meta["fill_diameter_m"])
        rho = mortar_density(meta) * p.mass_scale
        rate = der["strip_speed_m_s"] / D
        s = res["idt_strength_Pa"]
        inertial = rate * d * math.sqrt(rho / s) if s > 0 else math.inf
        res.update({
            "inertial_number": inertial, "quasi_static": inertial <= p.inertial_number_max,
            "time_scaling": {"rate_speedup": p.rate_speedup, "mass_scale": p.mass_scale,
                             "viscosity_scale": 1.0 / p.rate_speedup,
                             "strip_speed_m_s": der["strip_speed_m_s"],
                             "strip_speed_lab_m_s": p.strip_speed_lab_m_s},
            "diameter_m": D, "thickness_m": t, "strip_width_m": p.strip_width_m,
            "timestep_s": der["timestep_used_s"], "groups": der["groups"],
            "steps": int(curve[-1, 0]), "n_atoms": int(meta["n_atoms"]),
            "n_bonds": int(meta["n_bonds"]),
        })
        warnings = []
        if not res["post_peak_reached"]:
            warnings.append(f"the test ended at travel {res['final_travel_m']:.4g} m "
                            f"(travel_max_fraction = {p.travel_max_fraction:g}) before the load "
                            f"fell to {p.post_peak_fraction:g} of its peak: the peak and the "
                            "fracture energy are those at the cap")
        if pattern.get("splits") is False:
            warnings.append(f"at the peak {pattern['peak']['share_central_third']:.0%} of the "
                            "spheres that have lost a bond lie in the central third (under "
                            f"{SPLIT_SHARE_MIN:.0%}), {pattern['peak']['share_at_strips']:.0%} "
                            "at the strips: the peak is the strips' local crushing, not the "
                            "splitting along the loaded diameter, and may not be a tensile "
                            "strength (docs/idt.md)")
        if not res["quasi_static"]:
            warnings.append(f"inertial number {inertial:.3g} exceeds "
                            f"{p.inertial_number_max:g}: the test is not quasi-static; lower "
                            "rate_speedup or mass_scale")
        if warnings:
            res["warning"] = "; ".join(warnings)
            log.warning(res["warning"])
        files: dict[str, str | bytes] = {"idt_curve.csv": curve_csv_text(curve)}
        figures = {"idt_curve.png": curve_figure(curve, res)}
        if p.crack_dump:
            R, d = D / 2.0, float(meta["fill_diameter_m"])
            zb, zt = float(meta["z_bottom_m"]), float(meta["z_top_m"])
            # the laboratory's view: the face (y across, x the load's vertical), the cut a
            # slab of one mortar diameter either side of the mid-thickness
            view = cracks.View(1, 0, 2, 0.5 * (zb + zt), d, ((-R - d, R + d), (-R - d, R + d)))
            values, more, drawn = cracks.crack_outputs(
                frames, curve[:, 0], curve[:, 1], peak_step, view,
                every_steps=der["crack_every_steps"], loading_name="travel_m",
                loading_label="vertical displacement (mm)", loading_scale=1e3, what="idt")
            res["cracks"] = values
            files.update(more)
            figures.update(drawn)
        return Outcome(res, files=files, figures=figures)


#: the curve file's columns
COLUMNS = ("step", "travel_m", "load_N", "load_upper_N", "load_lower_N",
           "horizontal_deformation_m",
           "broken_bonds", "centre_sigma_x_Pa", "centre_sigma_y_Pa")


def read_curve(path: Path) -> np.ndarray:
    """The curve file (columns :data:`COLUMNS`; maybe no rows)."""
    if not path.is_file():
        return np.zeros((0, len(COLUMNS)))
    return np.loadtxt(path, comments="#", ndmin=2).reshape(-1, len(COLUMNS))


def with_origin(curve: np.ndarray) -> np.ndarray:
    """The curve from step 0 (the deck's first point is one print interval in; at step 0
    nothing is loaded: every column 0)."""
    if len(curve) and curve[0, 0] > 0:
        return np.vstack([np.zeros((1, curve.shape[1])), curve])
    return curve


def summarize_idt(curve: np.ndarray, D: float, t: float, post_peak_fraction: float
                  ) -> dict[str, Any]:
    """Peak load, IDT strength ``2 P_max / (pi D t)``, travel and horizontal deformation at
    the peak, the fracture energy (the area under load-travel up to the first point after the
    peak below ``post_peak_fraction`` of it, or the end, over ``D t``).

    >>> c = np.array([[0, 0, 0, 0, 0, 0, 0, 0, 0], [1, 1e-3, 10, 10, 10, 1e-4, 0, 0, 0],
    ...               [2, 2e-3, 5, 5, 5, 2e-4, 3, 0, 0]], float)
    >>> r = summarize_idt(c, 0.1, 0.05, 0.8)
    >>> r["peak_load_N"], round(r["fracture_energy_J_m2"], 3)
    (10.0, 2.5)
    """
    travel, load = curve[:, 1], curve[:, 2]
    k = int(np.argmax(load))
    peak = float(load[k])
    below = np.nonzero(load[k:] < post_peak_fraction * peak)[0]
    end = k + int(below[0]) if len(below) and peak > 0 else len(load) - 1
    work = float(np.trapezoid(load[:end + 1], travel[:end + 1]))
    return {"peak_load_N": peak, "idt_strength_Pa": 2.0 * peak / (math.pi * D * t),
            "travel_at_peak_m": float(travel[k]),
            "horizontal_deformation_at_peak_m": float(curve[k, 5]),
            "post_peak_reached": bool(len(below) and peak > 0),
            "fracture_work_J": work, "fracture_energy_J_m2": work / (D * t),
            "fracture_energy_end_travel_m": float(travel[end]),
            "final_travel_m": float(travel[-1]), "final_load_N": float(load[-1]),
            "broken_bonds_at_peak": int(curve[k, 6]), "broken_bonds_final": int(curve[-1, 6]),
            "points": int(len(curve))}


def elastic_check(curve: np.ndarray, D: float, t: float, atoms: np.ndarray,
                  meta: dict[str, Any], centre_radius_m: float) -> dict[str, Any]:
    """The central spheres' mean stresses against the elastic disc: the slopes of the
    horizontal (y, tensile) and vertical (x) stress on the load over the rising
    branch from 10 % to 60 % of the peak, (a) in units of ``2/(pi D t)`` with the nominal D and
    t (1 and -3 at the centre for point loads; :func:`hondros_centre_factors` for the strips),
    (b) over the point-load solution averaged over the same spheres' positions in the disc the
    lattice stands for (:func:`lattice_equivalent_size`; built-in cylinders, mortar only)."""
    load = curve[:, 2]
    k = int(np.argmax(load))
    peak = float(curve[k, 2])
    rising = (np.arange(len(load)) <= k) & (load >= 0.1 * peak) & (load <= 0.6 * peak)
    out: dict[str, Any] = {"centre_stress_points": int(rising.sum()),
                           "centre_radius_m": centre_radius_m}
    if rising.sum() < 3:
        return out
    slope_y = float(np.polyfit(load[rising], curve[rising, 8], 1)[0])
    slope_x = float(np.polyfit(load[rising], curve[rising, 7], 1)[0])
    # a ratio of means: the strips' loads oscillate against each other (a fit of one on the
    # other would be biased low by that scatter)
    out["lower_over_upper_load"] = float(np.mean(curve[rising, 4]) / np.mean(curve[rising, 3]))
    unit = 2.0 / (math.pi * D * t)
    out["centre_horizontal_stress_factor"] = slope_y / unit
    out["centre_vertical_stress_factor"] = slope_x / unit
    centre = np.hypot(atoms[:, 5], atoms[:, 6]) <= centre_radius_m
    mortar_only = bool(np.all(atoms[centre, 2] == 1))
    if mortar_only and "void_fraction" in meta:
        De, te = lattice_equivalent_size(atoms, meta)
        sx, sy = disc_point_load_stress(atoms[centre, 5], atoms[centre, 6], 1.0, De / 2.0, te)
        out["centre_elastic_reference"] = {
            "equivalent_diameter_m": De, "equivalent_thickness_m": te,
            "n_spheres": int(centre.sum()),
            "horizontal_ratio": slope_y / float(np.mean(sy)),
            "vertical_ratio": slope_x / float(np.mean(sx)),
            "horizontal_ratio_to_centre_value": slope_y / (2.0 / (math.pi * De * te))}
    return out


def _regions(xyz: np.ndarray, R: float, strip_width_m: float, d: float) -> dict[str, np.ndarray]:
    """Masks of the places :func:`first_cracks` and :func:`crack_pattern` count spheres in:
    the central third of the loaded diameter (``|x| < R/3``, ``|y| < R/3``), within 2 mortar
    diameters of a strip's face, and the loaded-diameter band (``|y| < R/3``) off the strips."""
    x, y = xyz[:, 0], xyz[:, 1]
    r = np.hypot(x, y)
    at_strip = (R - r < 2.0 * d) & (np.abs(y) <= strip_width_m / 2.0 + 2.0 * d)
    return {"central_third": (np.abs(x) < R / 3.0) & (np.abs(y) < R / 3.0),
            "at_strips": at_strip, "loaded_band": (np.abs(y) < R / 3.0) & ~at_strip}


def first_cracks(frames: list[cracks.CrackFrame], n_bonds: int, R: float, strip_width_m: float,
                 d: float) -> dict[str, Any]:
    """Where the first ``n_bonds`` broken bonds lie: from the dump of the spheres that have
    lost a bond (each broken bond marks its two spheres), the spheres in the order they first
    appear, two per bond; their mean distance from the axis (over R), from the loaded diameter
    (``|y|`` over R) and from the nearer strip's middle (over R), and the share lying in the
    central third of the loaded diameter (``|x| < R/3``, ``|y| < R/3``) and within 2 mortar
    diameters of a strip's face."""
    seen: dict[int, np.ndarray] = {}
    step_of: dict[int, int] = {}
    for f in frames:
        if sum(cracks.broken_bonds(f).values()) > n_bonds:
            break
        for k in np.argsort(f.ids):
            i = int(f.ids[k])
            if i not in seen:
                seen[i] = f.xyz[k]
                step_of[i] = f.step
        if len(seen) >= 2 * n_bonds:
            break
    if not seen:
        return {"n": 0}
    ids = sorted(seen, key=lambda i: (step_of[i], i))[:2 * n_bonds]
    xyz = np.array([seen[i] for i in ids])
    x, y = xyz[:, 0], xyz[:, 1]
    r = np.hypot(x, y)
    to_strip = np.hypot(np.abs(x) - R, y)
    where = _regions(xyz, R, strip_width_m, d)
    return {"n_spheres": len(ids), "first_step": int(min(step_of.values())),
            "last_step": int(max(step_of[i] for i in ids)),
            "mean_distance_from_centre_over_R": float(np.mean(r) / R),
            "mean_distance_from_loaded_diameter_over_R": float(np.mean(np.abs(y)) / R),
            "mean_distance_from_nearer_strip_over_R": float(np.mean(to_strip) / R),
            "share_in_central_third": float(np.mean(where["central_third"])),
            "share_at_strips": float(np.mean(where["at_strips"])),
            "positions_m": [[round(float(v), 7) for v in p] for p in xyz]}


#: below this share of the spheres that have lost a bond by the peak in the central third, the
#: peak is the strips' local crushing (a uniform spread puts 4/(9 pi) = 14 % there)
SPLIT_SHARE_MIN = 0.05


def crack_pattern(frames: list[cracks.CrackFrame], peak_step: int, R: float,
                  strip_width_m: float, d: float) -> dict[str, Any]:
    """Where the spheres that have lost a bond (either kind) lie at the peak and at the end:
    their number and the shares in the central third, at the strips and in the loaded-diameter
    band off the strips (:func:`_regions`); ``splits`` says whether the peak's share in the
    central third reaches :data:`SPLIT_SHARE_MIN` (the crack runs through the centre)."""
    out: dict[str, Any] = {}
    for name, f in (("peak", cracks.frame_at(frames, peak_step)),
                    ("end", frames[-1] if frames else None)):
        if f is None:
            continue
        lost = np.sum([f.lost[k] for k, _, _ in cracks.KINDS], axis=0) > 0
        if not lost.any():
            out[name] = {"step": f.step, "n_spheres": 0}
            continue
        where = _regions(f.xyz[lost], R, strip_width_m, d)
        out[name] = {"step": f.step, "n_spheres": int(lost.sum()),
                     **{f"share_{k}": float(np.mean(m)) for k, m in where.items()}}
    peak = out.get("peak", {})
    if peak.get("n_spheres"):
        out["splits"] = bool(peak["share_central_third"] >= SPLIT_SHARE_MIN)
    return out


def curve_csv_text(curve: np.ndarray) -> str:
    """The curve as CSV, columns :data:`COLUMNS`."""
    lines = [",".join(COLUMNS)]
    lines += [",".join([str(int(row[0]))] + [f"{v:.10g}" for v in row[1:6]]
                       + [str(int(row[6]))] + [f"{v:.10g}" for v in row[7:]]) for row in curve]
    return "\n".join(lines) + "\n"


def curve_figure(curve: np.ndarray, res: dict[str, Any]) -> Any:
    """Load against vertical displacement, the peak marked; the horizontal deformation on the
    right axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(curve[:, 1] * 1e3, curve[:, 2] / 1e3, "k-", lw=1.2, label="load P")
    ax.plot(res["travel_at_peak_m"] * 1e3, res["peak_load_N"] / 1e3, "ro",
            label=f"peak: IDT strength {res['idt_strength_Pa'] / 1e6:.3g} MPa")
    ax.set_xlabel("vertical displacement (mm)")
    ax.set_ylabel("load (kN)")
    ax2 = ax.twinx()
    ax2.plot(curve[:, 1] * 1e3, curve[:, 5] * 1e3, "b:", lw=1)
    ax2.set_ylabel("horizontal deformation (mm)", color="b")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig
