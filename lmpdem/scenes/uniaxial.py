"""``uniaxial``: unconfined compression of a specimen to 80 % of its peak after the peak.

The bottom platen is fixed, the top platen moves down at the chosen rate, the side is free.
Axial stress = force on the top platen / the specimen's initial cross-section; axial strain =
platen travel / initial height. The deck loads in chunks and checks after each chunk whether
the stress has fallen to ``post_peak_fraction`` of its running peak after the peak (a LAMMPS
loop, so ``lmp -in in.lmp`` does the same on its own).

Time scaling (stated, reported in every result): the method's 2 mm/min is sped up by
``rate_speedup``; the Burger's viscosities are divided by the same factor so that every
viscoelastic time constant shrinks with the loading time (the response per unit strain is
kept); densities may be multiplied by ``mass_scale`` (a larger stable step). The quasi-static
check is the inertial number ``I = strain_rate * d * sqrt(rho / sigma_peak)`` (MiDi 2004);
above ``inertial_number_max`` the result carries a warning.

Example:
    >>> from lmpdem.scenes.uniaxial import UniaxialParams
    >>> UniaxialParams().platen_speed_lab_m_s
    3.3333333333333335e-05
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import __version__, cracks
from ..clumps.lammps_io import scale_infile_masses
from ..contact import wall_gran_modulus
from ..deck import render
from ..engine import STOP_NAME
from ..errors import InputError, RunFolderError
from ..materials import (
    bond_coeff_line,
    burgers_bond_coeffs,
    burgers_contact_coeffs,
    load_materials,
    pair_coeff_line,
    slip_contact_coeffs,
    slip_stiffness_N_m,
)
from ..params import Params, param
from ..plugin import burgers_lattice_limit
from ..specimen.datafile import atoms_table
from ..specimen.folder import INFILE, SpecimenFiles, load_specimen, mortar_density
from ..specimen.mortar import mortar_cylinder
from ..timestep import (
    CONTACT_OVERLAP_SHARE,
    Limit,
    check_wall_step,
    contact_damping_ratio,
    hertz_limit,
    hertz_mindlin_tangent,
    rayleigh_limit,
    rigid_contact_limit,
    scene_step,
)
from . import fields
from .base import AnyParams, Outcome, Prepared, Results, Scene

log = logging.getLogger(__name__)

CURVE = "stress_strain.txt"
#: the strain between two crack frames when ``crack_dump_every`` is 0 (the default): a 100 mm
#: test to 1 % strain writes 100 frames, not the 500 of a point every 2e-5 strain
CRACK_STRAIN = 1e-4
#: a run asked to stop (SIGINT/SIGTERM: :mod:`lmpdem.engine` writes ``STOP_NAME``) ends at its
#: next check and writes this restart to resume from
STOP_RESTART = "restart.stop.bin"
LAB_RATE_M_S = 2e-3 / 60.0  # 2 mm/min


@dataclass(frozen=True)
class UniaxialParams(Params):
    specimen: str = fields.specimen()
    diameter_m: float = param(0.05, unit="m", doc="built-in specimen: diameter", lo=0.005, hi=1.0)
    height_m: float = param(0.05, unit="m", doc="built-in specimen: height", lo=0.005, hi=1.0)
    fill_diameter_m: float = fields.fill_diameter()
    lattice: str = fields.lattice()
    void_fraction: float = fields.void_fraction()
    mortar_density_kg_m3: float = fields.mortar_density()
    specimen_seed: int = fields.specimen_seed()
    materials: str = fields.materials()
    platen_speed_lab_m_s: float = param(LAB_RATE_M_S, unit="m/s", doc="laboratory loading "
                                        "rate (the method's 2 mm/min)", lo=0.0, lo_open=True,
                                        hi=1.0)
    rate_speedup: float = param(300.0, doc="factor on the loading rate (viscosities divided "
                                "by it); 300 keeps the peak within 5 % on 50 mm specimens; on "
                                "the 100 mm AC-20 specimen 1000 is within 0.1 % of 300 and 3x "
                                "cheaper (bench/errortime.json)", lo=1.0, hi=1e7)
    mass_scale: float = fields.mass_scale()
    post_peak_fraction: float = param(0.8, doc="stop when stress < this x peak, after the peak",
                                      lo=0.0, lo_open=True, hi=1.0, hi_open=True)
    strain_max: float = param(0.05, doc="stop at this axial strain at the latest", lo=0.0,
                              lo_open=True, hi=0.5)
    check_strain: float = param(5e-4, doc="strain between two checks of the stop criterion",
                                lo=1e-7, hi=0.01)
    curve_points_per_check: int = param(5, doc="stress-strain points written per check", lo=1,
                                        hi=1000)
    mortar_friction: float = param(0.5, doc="mortar contact friction (assumed)", lo=0.0, hi=10.0)
    aggregate_friction: float = param(0.5, doc="aggregate slip-model friction (assumed)",
                                      lo=0.0, hi=10.0)
    restitution: float = param(0.5, doc="normal restitution of the Hertz contacts (damping "
                               "coeff_restitution) and, with contact_model=method, of the "
                               "aggregates' slip contacts", lo=0.0, hi=1.0, lo_open=True)
    contact_model: str = param("method", doc="method: the method's contacts (mortar-mortar and "
                               "aggregate-mortar the Burger's contact, bonded or not, "
                               "aggregate-aggregate the linear slip model; docs/"
                               "contact_burgers.md); hertz: Hertz-Mindlin between all spheres, "
                               "the Burger's body only inside intact bonds",
                               choices=("method", "hertz"))
    pb_stiffness_scale: float = param(1.0, doc="factor on the parallel bond's stiffnesses "
                                      "(pb_kn, pb_ks; the method gives none): sensitivity "
                                      "studies", lo=1e-3, hi=10.0)
    max_contacts: int = fields.max_contacts("contact_model=method: contact slots per sphere "
                                            "(the run stops with an error naming the sphere "
                                            "if one needs more)")
    timestep_factor: float = fields.timestep_factor()
    timestep_s: float | None = fields.timestep_s()
    above_critical_step: bool = fields.above_critical_step()
    restart_every: int = param(20000, doc="steps between restart files (two alternating "
                               "files; 0: none), for `lmpdem run ... --resume`", lo=0, hi=10**9)
    inertial_number_max: float = fields.inertial_number_max()
    thermo_every: int = fields.thermo_every()
    crack_dump: bool = param(True, doc="dump the spheres that have lost a bond (cracks.dump, "
                             "OVITO/ParaView) and draw where bonds broke (crack_peak.png, "
                             "crack_end.png; docs/cracks.md); reads only: the run is the same "
                             "without it")
    crack_dump_every: int = param(0, doc="stress-strain points between two crack frames (the "
                                  "breakage strain is known to one interval); 0: a frame about "
                                  f"every {CRACK_STRAIN:g} strain", lo=0, hi=10**6)


def bond_lattice_limit(coeffs: dict[str, float], mats: Any, mass_kg: float, radius_m: float,
                       lattice: str, restitution: float, contact_model: str = "hertz") -> Limit:
    """The critical step of the specimen's bonded mortar lattice (docs/engine.md, time step):
    the ``burgers`` bonds of every sphere to its lattice neighbours. Under ``hertz`` the
    Hertz-Mindlin contact that acts beside each bond is added at an overlap of
    ``CONTACT_OVERLAP_SHARE`` of the diameter (the stiffer of mortar-mortar and
    mortar-aggregate) with its damping; under ``method`` nothing acts beside an intact
    bond (the Burger's contact takes over when it breaks, with springs a hundred times softer
    than the parallel bond)."""
    if contact_model == "method":
        return burgers_lattice_limit(coeffs, mass_kg, radius_m, lattice)
    m, a = mats.mortar, mats.limestone
    e_mm = 1.0 / (2.0 * (1.0 - m.nu**2) / m.E)
    e_ma = 1.0 / ((1.0 - m.nu**2) / m.E + (1.0 - a.nu**2) / a.E)
    g = {"mortar": m.E / (2.0 * (1.0 + m.nu)), "aggregate": a.E / (2.0 * (1.0 + a.nu))}
    # Mindlin's 1/G* = (2 - nu1)/G1 + (2 - nu2)/G2
    g_mm = 1.0 / (2.0 * (2.0 - m.nu) / g["mortar"])
    g_ma = 1.0 / ((2.0 - m.nu) / g["mortar"] + (2.0 - a.nu) / g["aggregate"])
    kn, ks = hertz_mindlin_tangent(max(e_mm, e_ma), max(g_mm, g_ma), radius_m / 2.0,
                                   CONTACT_OVERLAP_SHARE * 2.0 * radius_m)
    bond_kn = coeffs["Kmn"] + coeffs["pb_kn"] * math.pi * (coeffs["lambda"] * radius_m) ** 2
    zeta = contact_damping_ratio(restitution, kn, kn + bond_kn)
    return burgers_lattice_limit(coeffs, mass_kg, radius_m, lattice, contact_kn=kn,
                                 contact_ks=ks, damping_ratio=zeta)


def body_contact_limit(spec_data: str, infile: str, mats: Any) -> Limit | None:
    """The critical step of the rigid aggregates on their slip contacts
    (:func:`lmpdem.timestep.rigid_contact_limit`), from the specimen's inter-body contacts
    (aggregate spheres of two bodies closer than 1.02 diameters) and the bodies' masses and
    inertias in the infile (after any mass scaling). None without such contacts."""
    from scipy.spatial import cKDTree

    atoms = atoms_table(spec_data)
    agg = atoms[atoms[:, 2] == 2]
    rows = [ln.split() for ln in infile.splitlines()
            if ln.strip() and not ln.lstrip().startswith("#") and len(ln.split()) >= 11]
    if not len(agg) or not rows:
        return None
    table = np.array([[float(t) for t in r[:11]] for r in rows])
    index = {int(b): k for k, b in enumerate(table[:, 0])}
    masses, com = table[:, 1], table[:, 2:5]
    ixx, iyy, izz, ixy, ixz, iyz = table[:, 5:11].T
    inertias = np.stack([np.stack([ixx, ixy, ixz], 1), np.stack([ixy, iyy, iyz], 1),
                         np.stack([ixz, iyz, izz], 1)], 1)
    mol, d, xyz = agg[:, 1].astype(int), agg[:, 3], agg[:, 5:8]
    pairs = cKDTree(xyz).query_pairs(1.02 * float(d.max()), output_type="ndarray")
    pairs = pairs[mol[pairs[:, 0]] != mol[pairs[:, 1]]]
    pairs = pairs[np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1)
                  < 1.02 * 0.5 * (d[pairs[:, 0]] + d[pairs[:, 1]])]
    levers: list[list[np.ndarray]] = [[] for _ in masses]
    normals: list[list[np.ndarray]] = [[] for _ in masses]
    for i, j in pairs:
        n = xyz[i] - xyz[j]
        n = n / np.linalg.norm(n)
        point = 0.5 * (xyz[i] + xyz[j])
        for a in (i, j):
            b = index[int(mol[a])]
            levers[b].append(point - com[b])
            normals[b].append(n)
    kn, ks = slip_stiffness_N_m(mats, float(d.min()) / 2.0, float(d.min()) / 2.0)
    return rigid_contact_limit("slip contacts of rigid bodies", masses, inertias,
                               [np.array(x).reshape(-1, 3) for x in levers],
                               [np.array(x).reshape(-1, 3) for x in normals], kn, ks)


def _specimen(p: UniaxialParams) -> SpecimenFiles:
    if p.specimen:
        return load_specimen(p.specimen)
    return mortar_cylinder(p.diameter_m, p.height_m, p.fill_diameter_m,
                           void_fraction=p.void_fraction, density_kg_m3=p.mortar_density_kg_m3,
                           seed=p.specimen_seed, lattice=p.lattice)


class UniaxialScene(Scene):
    name = "uniaxial"
    summary = "unconfined compression to 80 % post-peak; stress-strain, peak, modulus"
    Params = UniaxialParams
    progress_key = "v_stress"

    def prepare(self, params: AnyParams, resume: dict[str, Any] | None = None) -> Prepared:
        p = self.params(params)
        spec = _specimen(p)
        meta = spec.meta
        mats = load_materials(p.materials or None)
        d = float(meta["fill_diameter_m"])
        r = d / 2.0
        rho = mortar_density(meta) * p.mass_scale
        H, D = float(meta["height_m"]), float(meta["diameter_m"])
        has_bodies = spec.infile is not None
        files: dict[str, str | bytes] = {**spec.files()}
        # ghosts as far as contacts and bonds reach: the bodies are `fix rigid` (global sums),
        # which needs no ghost of a whole body (docs/scaling.md)
        cutoff = 2.5 * d
        if spec.infile is not None:  # has_bodies, written out so mypy knows infile is a str
            if p.mass_scale != 1.0:
                files[INFILE] = scale_infile_masses(spec.infile, p.mass_scale)
        v = p.platen_speed_lab_m_s * p.rate_speedup
        coeffs = burgers_bond_coeffs(mats, r, r)
        for k in ("Cmn", "Ckn", "Cms", "Cks"):
            coeffs[k] = coeffs[k] / p.rate_speedup
        for k in ("pb_kn", "pb_ks"):
            coeffs[k] = coeffs[k] * p.pb_stiffness_scale
        m_sphere = rho * 4.0 / 3.0 * math.pi * r**3
        method = p.contact_model == "method"
        limits = [bond_lattice_limit(coeffs, mats, m_sphere, r, str(meta.get("lattice", "fcc")),
                                     p.restitution, p.contact_model),
                  rayleigh_limit(r, rho, mats.mortar.E, mats.mortar.nu)]
        if not method:
            limits.append(hertz_limit(r, rho, mats.mortar.E, mats.mortar.nu, max(v, 1e-6)))
        if method and spec.infile is not None:
            body = body_contact_limit(spec.data, str(files.get(INFILE, spec.infile)), mats)
            if body is not None:
                limits.append(body)
        ts, dt, binding = scene_step(limits, p.timestep_s, p.timestep_factor,
                                      p.above_critical_step)
        check_wall_step(v, dt, d, p.rate_speedup)
        step_strain = v * dt / H
        chunk = max(p.curve_points_per_check, int(round(p.check_strain / step_strain)))
        chunk -= chunk % p.curve_points_per_check
        max_step = int(math.ceil(p.strain_max / step_strain))
        if max_step > 50_000_000:
            raise InputError(f"rate_speedup = {p.rate_speedup:g} and the time step {dt:.3g} s need "
                             f"{max_step:,} steps to reach strain_max = {p.strain_max}; allowed up "
                             "to 50,000,000: raise rate_speedup or mass_scale.")
        e_eff = {g: wall_gran_modulus(E, nu)  # steel platens (lmpdem.contact)
                 for g, E, nu in (("mortar", mats.mortar.E, mats.mortar.nu),
                                  ("aggregate", mats.limestone.E, mats.limestone.nu))}
        groups = [{"name": "mortar", "E_eff_Pa": e_eff["mortar"], "nu": mats.mortar.nu,
                   "friction": p.mortar_friction}]
        if has_bodies:
            groups.append({"name": "aggregate", "E_eff_Pa": e_eff["aggregate"],
                           "nu": mats.limestone.nu, "friction": p.aggregate_friction})
        intact = 2 * int(meta["n_bonds"])  # nbond/atom counts each bond on both atoms (newton off)
        every = chunk // p.curve_points_per_check
        # a run begun without the crack dump (an older lmpdem) is resumed without it
        dump_cracks = p.crack_dump and bool((resume or {}).get("cracks", True))
        crack_points = p.crack_dump_every or max(1, round(CRACK_STRAIN / (every * step_strain)))
        crack_ctx = None
        if dump_cracks:
            files.update(cracks.initial_bond_files(spec.data))
            crack_ctx = {"every": every * crack_points,
                         "file": cracks.dump_file((resume or {}).get("segment", 0)),
                         "bond_files": {k: cracks.bonds0_file(k) for k, _, _ in cracks.KINDS}}
        ctx: dict[str, Any] = {
            "scene": self.name, "title": self.summary, "lmpdem_version": __version__,
            "restart_file": (resume or {}).get("restart_file", ""),
            "bodies_infile": (resume or {}).get("rigid_file", INFILE),
            "stop_file": STOP_NAME, "stop_restart": STOP_RESTART,
            "has_bodies": has_bodies,
            "mortar_density_scaled_kg_m3": (rho if p.mass_scale != 1.0 else None),
            "mass_scale": p.mass_scale,
            "comm_cutoff_m": cutoff, "skin_m": 0.1 * d, "timestep_s": dt,
            "mortar_E_Pa": mats.mortar.E, "mortar_nu": mats.mortar.nu,
            "aggregate_E_Pa": mats.limestone.E, "aggregate_nu": mats.limestone.nu,
            "mortar_friction": p.mortar_friction, "aggregate_friction": p.aggregate_friction,
            "restitution": p.restitution,
            "contact_model": p.contact_model, "max_contacts": p.max_contacts,
            "newton": "off off" if method else "on off",
            "contact_lines": contact_lines(mats, p) if method else [],
            "bond_coeff_lines": [bond_coeff_line(t, coeffs) for t in (1, 2)],
            "platen_speed_m_s": v, "start_step": 0,
            "z_top_m": float(meta["z_top_m"]), "z_bottom_m": float(meta["z_bottom_m"]),
            "platen_groups": groups,
            # spheres farther from a platen than this cannot reach it before strain_max
            "platen_band_m": 3.0 * d + p.strain_max * H, "area_m2": math.pi * D**2 / 4.0,
            "height_m": H,
            "intact_bond_sum": intact, "thermo_every": p.thermo_every,
            "print_every": every, "cracks": crack_ctx,
            "curve_file": curve_file((resume or {}).get("segment", 0)), "curve_mode": "file",
            "curve_title": ' title "# step strain stress_Pa broken_bonds' + (
                f' (segment {resume["segment"]}, from step {resume["step"]})"' if resume else '"'),
            "restart_every": p.restart_every, "post_peak_fraction": p.post_peak_fraction,
            "peak_stress_start": float((resume or {}).get("peak_Pa", 0.0)),
            "chunk_steps": chunk, "max_step": max_step,
        }
        ctx["near_top_z_m"] = ctx["z_top_m"] - ctx["platen_band_m"]
        ctx["near_bottom_z_m"] = ctx["z_bottom_m"] + ctx["platen_band_m"]
        deck = render("uniaxial_resume.lmp.j2" if resume is not None else "uniaxial.lmp.j2", ctx)
        derived = {"specimen": meta, "platen_speed_m_s": v, "strain_rate_1_s": v / H,
                   "bond_coeffs": coeffs, "chunk_steps": chunk, "max_step": max_step,
                   "mass_scale": p.mass_scale, "rate_speedup": p.rate_speedup,
                   "contact_model": p.contact_model,
                   "viscosity_scale": 1.0 / p.rate_speedup, "timestep_used_s": dt,
                   "crack_every_steps": every * crack_points if dump_cracks else 0}
        return Prepared(deck=deck, timestep=ts, files=files, derived=derived)

    def resume_point(self, run_dir: Path, restart_file: str, step: int, segment: int
                     ) -> dict[str, Any]:
        """Where resumed segment ``segment`` starts: the restart file, the rigid bodies' state
        written with it (``<restart>.rigid``, which must be of the same step), and the running
        peak of the curve so far (all earlier segments joined up to ``step``). Reads only.

        Raises:
            RunFolderError: the bodies' file is missing or of another step (a kill between the
                two writes); the runner then tries an older restart.
        """
        point: dict[str, Any] = {"restart_file": restart_file, "step": step, "segment": segment}
        if (run_dir / INFILE).is_file():
            rigid = run_dir / f"{restart_file}.rigid"
            found = rigid_file_step(rigid)
            if found != step:
                state = "missing" if found is None else f"of step {found}"
                raise RunFolderError(f"{rigid} is {state}, not of the restart's step {step}.")
            point["rigid_file"] = rigid.name
        curve = joined_curve(run_dir, upto_step=step)
        point["peak_Pa"] = float(curve[:, 2].max()) if len(curve) else 0.0
        point["cracks"] = (run_dir / cracks.dump_file(0)).is_file()
        return point

    def analyze(self, run_dir: Path, results: Results, prepared: Prepared,
                params: AnyParams) -> Outcome:
        p = params
        assert isinstance(p, UniaxialParams)
        curve = joined_curve(run_dir)
        if not len(curve):
            raise InputError(f"{run_dir} holds no stress-strain points; the run stopped before "
                             "loading.")
        res = summarize_curve(curve, p.post_peak_fraction)
        meta = prepared.derived["specimen"]
        d = float(meta["fill_diameter_m"])
        rho = mortar_density(meta) * p.mass_scale
        rate = prepared.derived["strain_rate_1_s"]
        inertial = (rate * d * math.sqrt(rho / res["peak_stress_Pa"])
                    if res["peak_stress_Pa"] > 0 else math.inf)
        res.update({
            "inertial_number": inertial,
            "quasi_static": inertial <= p.inertial_number_max,
            "time_scaling": {"rate_speedup": p.rate_speedup, "mass_scale": p.mass_scale,
                             "viscosity_scale": 1.0 / p.rate_speedup,
                             "platen_speed_m_s": prepared.derived["platen_speed_m_s"],
                             "strain_rate_1_s": rate},
            "timestep_s": prepared.derived["timestep_used_s"],
            "contact_model": p.contact_model,
            "steps": int(curve[-1, 0]) if len(curve) else 0,
            "n_atoms": int(meta["n_atoms"]), "n_bonds": int(meta["n_bonds"]),
            # specimens written before 2026-12-16 (fifth session) do not have it
            "specimen_end_faces": meta.get("fill", {}).get("end_faces"),
        })
        warnings = []
        if not res["post_peak_reached"]:
            faces = res["specimen_end_faces"]
            flush = (f" ({faces['top']['clumps']} stones flush with the top face and "
                     f"{faces['bottom']['clumps']} with the bottom one: docs/specimen.md "
                     "\"Stones at the faces\")" if faces else "")
            warnings.append(
                f"the test ended at strain {res['final_strain']:.4g} (strain_max = "
                f"{p.strain_max:g}) before the stress fell to {p.post_peak_fraction:g} of its "
                f"peak: the 'peak' may be the stress at the cap (a jammed specimen?{flush}); "
                "studies leave it out of their statistics unless asked")
        if not res["quasi_static"]:
            warnings.append(f"inertial number {inertial:.3g} exceeds {p.inertial_number_max:g}: "
                            "the test is not quasi-static; lower rate_speedup or mass_scale")
        if warnings:
            res["warning"] = "; ".join(warnings)
            log.warning(res["warning"])
        files: dict[str, str | bytes] = {"stress_strain.csv": curve_csv_text(curve)}
        figures = {"stress_strain.png": curve_figure(curve, res)}
        if p.crack_dump and prepared.derived["crack_every_steps"]:
            values, more, drawn = crack_pictures(run_dir, curve, meta,
                                                 prepared.derived["crack_every_steps"])
            res["cracks"] = values
            files.update(more)
            figures.update(drawn)
        return Outcome(res, files=files, figures=figures)


def crack_pictures(run_dir: Path, curve: np.ndarray, meta: dict[str, Any], every_steps: int
                   ) -> tuple[dict[str, Any], dict[str, str], dict[str, Any]]:
    """Where bonds broke (:mod:`lmpdem.cracks`): the crack frames of all segments joined, each
    sphere coloured by the axial strain at which it first lost a bond of each kind; the side
    projection on x-z and the central cut ``|y| < d`` (one mortar diameter), at the peak and
    at the end."""
    frames = cracks.joined_frames(run_dir, segment_starts(run_dir))
    R, d = float(meta["diameter_m"]) / 2.0, float(meta["fill_diameter_m"])
    zb, zt = float(meta["z_bottom_m"]), float(meta["z_top_m"])
    view = cracks.View(0, 2, 1, 0.0, d, ((-R - d, R + d), (zb - d, zt + d)))
    steps, strain = np.concatenate([[0], curve[:, 0]]), np.concatenate([[0.0], curve[:, 1]])
    peak_step = int(curve[int(np.argmax(curve[:, 2])), 0])
    return cracks.crack_outputs(frames, steps, strain, peak_step, view, every_steps=every_steps,
                                loading_name="strain", loading_label="axial strain (%)",
                                loading_scale=100.0, what="uniaxial")


def contact_lines(mats: Any, p: UniaxialParams) -> list[str]:
    """The ``pair_coeff`` lines of pair style ``burgers/contact`` (contact_model=method): type 1
    mortar, type 2 aggregate; the Burger's viscosities divided by ``rate_speedup`` as the
    bonds' are."""
    body = burgers_contact_coeffs(mats, p.mortar_friction, 1.0 / p.rate_speedup)
    slip = slip_contact_coeffs(mats, p.aggregate_friction, p.restitution)
    return [pair_coeff_line("1 1", "burgers", body), pair_coeff_line("1 2", "burgers", body),
            pair_coeff_line("2 2", "slip", slip)]


def curve_file(segment: int) -> str:
    """The stress-strain file of a segment: the first run's, then one per resumed segment."""
    return CURVE if segment == 0 else CURVE.replace(".txt", f".{segment}.txt")


def read_curve(path: Path) -> np.ndarray:
    """A stress-strain file: columns step, strain, stress (Pa), broken bonds (maybe no rows)."""
    if not path.is_file():
        return np.zeros((0, 4))
    data = np.loadtxt(path, comments="#", ndmin=2)
    return data.reshape(-1, 4)


_FROM = re.compile(r"\(segment \d+, from step (\d+)\)")


def joined_curve(run_dir: Path, upto_step: int | None = None) -> np.ndarray:
    """The curve of all segments joined: each segment's points before the restart step the next
    one resumed from (its header says which: a killed segment ran on past its last restart,
    and those points are replaced by the next segment's), then the last segment whole;
    ``upto_step`` cuts the end. No point is doubled and none is missing."""
    found = segment_starts(run_dir)
    segments = [read_curve(run_dir / curve_file(k)) for k, _ in found]
    starts = [s for _, s in found]
    parts = []
    for j, seg in enumerate(segments):
        # a segment counts up to (not including) the earliest restart resumed after it: the
        # resumed one prints that step itself when it falls on its print interval
        later = starts[j + 1:]
        parts.append(seg[seg[:, 0] < min(later)] if later else seg)
    curve = np.concatenate(parts) if parts else np.zeros((0, 4))
    if upto_step is not None:
        curve = curve[curve[:, 0] <= upto_step]
    return curve


def segment_starts(run_dir: Path) -> list[tuple[int, int]]:
    """The segments that printed a curve and the step each started from (its curve file's
    header: ``(segment K, from step N)``; the first run's 0), in order. A segment killed before
    it printed has no file and is left out."""
    numbered = sorted(int(m.group(1)) for f in run_dir.glob("stress_strain.*.txt")
                      if (m := re.fullmatch(r"stress_strain\.(\d+)\.txt", f.name)))
    out = []
    for k in [0, *numbered]:
        path = run_dir / curve_file(k)
        if path.is_file():
            m = _FROM.search(path.read_text().split("\n", 1)[0])
            out.append((k, int(m.group(1)) if m else 0))
    return out


def rigid_file_step(path: Path) -> int | None:
    """The time step in the header of a ``fix rigid`` state file, or None if it is unreadable
    or cut short (a kill while LAMMPS wrote it): the header names the number of bodies, and
    every body's line must be there, whole."""
    try:
        lines = Path(path).read_text().splitlines(keepends=True)
    except (OSError, UnicodeDecodeError):
        return None
    m = re.search(r"for (\d+) bodies on timestep (\d+)", lines[0] if lines else "")
    if not m:
        return None
    rows = [ln for ln in lines[1:] if ln.strip() and not ln.lstrip().startswith("#")]
    bodies = int(m.group(1))
    # the count line, then one line per body; the last one ends with its newline
    if len(rows) != bodies + 1 or not rows[-1].endswith("\n") or len(
            {len(r.split()) for r in rows[1:]}) > 1:
        return None
    return int(m.group(2))


def summarize_curve(curve: np.ndarray, post_peak_fraction: float) -> dict[str, Any]:
    """Peak stress, strain at peak, initial modulus, whether the post-peak stop was reached.

    The initial modulus is the least-squares slope of stress on strain over the rising branch
    between 10 % and 40 % of the peak (a secant-free, noise-tolerant reading of the start).
    """
    strain, stress, broken = curve[:, 1], curve[:, 2], curve[:, 3]
    k = int(np.argmax(stress))
    peak = float(stress[k])
    rising = (np.arange(len(stress)) <= k) & (stress >= 0.1 * peak) & (stress <= 0.4 * peak)
    if rising.sum() >= 2:
        modulus = float(np.polyfit(strain[rising], stress[rising], 1)[0])
    else:
        modulus = float(stress[k] / strain[k]) if strain[k] > 0 else float("nan")
    after = stress[k:]
    reached = bool(peak > 0 and np.any(after < post_peak_fraction * peak))
    return {"peak_stress_Pa": peak, "strain_at_peak": float(strain[k]),
            "initial_modulus_Pa": modulus, "post_peak_reached": reached,
            "final_strain": float(strain[-1]), "final_stress_Pa": float(stress[-1]),
            "broken_bonds_at_peak": int(broken[k]), "broken_bonds_final": int(broken[-1]),
            "points": int(len(curve))}


def curve_csv_text(curve: np.ndarray) -> str:
    """The curve as CSV: step, strain, stress_Pa, broken_bonds."""
    lines = ["step,strain,stress_Pa,broken_bonds"]
    lines += [f"{int(s)},{e:.10g},{sig:.10g},{int(b)}" for s, e, sig, b in curve]
    return "\n".join(lines) + "\n"


def curve_figure(curve: np.ndarray, res: dict[str, Any]) -> Any:
    """Stress and broken bonds against strain, the peak marked (a matplotlib figure)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(curve[:, 1] * 100, curve[:, 2] / 1e6, "k-", lw=1.2, label="axial stress")
    ax.plot(res["strain_at_peak"] * 100, res["peak_stress_Pa"] / 1e6, "ro",
            label=f"peak {res['peak_stress_Pa'] / 1e6:.3g} MPa")
    ax.set_xlabel("axial strain (%)")
    ax.set_ylabel("axial stress (MPa)")
    ax2 = ax.twinx()
    ax2.plot(curve[:, 1] * 100, curve[:, 3], "b:", lw=1, label="broken bonds")
    ax2.set_ylabel("broken bonds", color="b")
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig
