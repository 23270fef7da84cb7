"""What the two packing scenes (``triaxial``, ``biaxial``) share: their common parameters
(:class:`PackingParams`) and checks (body sizes, time step), body templates, the loose initial
assembly and the deck's body files. Their measurements (solid fraction in a region,
body-to-body contacts, coordination) are in :mod:`lmpdem.measure`.

Pure numpy/scipy; nothing here runs LAMMPS or writes files.

* Bodies are sized by their solid: ``d_eq`` is the volume-equivalent diameter (3D) or the
  area-equivalent diameter (2D) of the solid a body stands for (sphere, spheroid, disk,
  regular polygon), so spheres and clumps of one size class hold the same solid.
* The initial assembly is random sequential addition: bodies (largest first) get a random
  centre and orientation inside the initial container until no sphere overlaps another body
  or a wall; a body that finds no place in ``max_tries`` makes the assembly fail with an
  :class:`~lmpdem.errors.InputError` (lower the initial solid fraction).

Example:
    >>> [round(d * 1e3, 2) for d, _ in size_classes("AC-16", 0.1)][:2]
    [6.72, 11.2]
"""

from __future__ import annotations

import logging
import math
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from ..clumps import Clump, ellipsoid_clump, polygon_clump
from ..clumps.lammps_io import molecule_text, rigid_infile_text
from ..clumps.massprops import MassProperties, ellipsoid_mass_properties
from ..contact import restitution_damping, wall_effective_modulus
from ..errors import InputError
from ..materials import load_materials
from ..params import Params, param
from ..specimen.gradation import builtin, coarse_groups
from ..timestep import (
    Limit,
    TimestepChoice,
    damping_rate_limit,
    hertz_limit,
    hertz_wall_limit,
    propose,
    rayleigh_limit,
)

log = logging.getLogger(__name__)

GRADATIONS = ("mono", "AC-16", "AC-20", "AC-25")
#: Gauss-Legendre nodes of the lens-area and chord quadratures (error < 1e-9 of a sphere).
_LIMESTONE = load_materials().limestone


@dataclass(frozen=True)
class PackingParams(Params):
    """Parameters both packing scenes share (sizes, material, servo, equilibrium)."""

    gradation: str = param("mono", doc="size classes: one size (diameter_m) or the coarse groups "
                           "of a built-in gradation", choices=GRADATIONS)
    diameter_m: float = param(0.01, unit="m", doc="volume-equivalent body diameter (mono)",
                              lo=0.0, lo_open=True, hi=0.05)
    initial_solid_fraction: float = param(0.2, doc="solid share of the initial loose assembly",
                                          lo=0.05, hi=0.35)
    confining_pressure_Pa: float = param(1e7, unit="Pa", doc="servo target on the side wall and "
                                         "the top platen", lo=0.0, lo_open=True, hi=1e9)
    youngs_modulus_Pa: float = param(_LIMESTONE.E, unit="Pa", lo=1e6, hi=1e12,
                                     doc="particle Young's modulus (limestone, potentials/)")
    poisson: float = param(_LIMESTONE.nu, doc="particle Poisson's ratio (limestone, potentials/)",
                           lo=0.0, hi=0.5, hi_open=True)
    density_kg_m3: float = param(2700.0, unit="kg/m^3", doc="solid density (limestone)",
                                 lo=100.0, hi=20000.0)
    friction: float = param(0.5, doc="Coulomb friction coefficient (bodies and walls)", lo=0.0,
                            hi=10.0)
    restitution: float = param(0.5, doc="normal restitution (exact for Hertz, lmpdem.contact)",
                               lo=0.0, lo_open=True, hi=1.0)
    servo_strain_rate_per_s: float = param(10.0, unit="1/s", doc="largest strain rate of the "
                                           "servo (wall speed over wall distance)", lo=0.0,
                                           lo_open=True, hi=1000.0)
    approach_strain_rate_per_s: float | None = param(
        None, unit="1/s", doc="a faster strain rate of the walls for the loose approach, until "
        "the nominal solid fraction reaches approach_solid_fraction (default: none, the servo's "
        "rate from the start)", lo=0.0, lo_open=True, hi=1000.0)
    approach_solid_fraction: float = param(
        0.3, doc="nominal solid fraction (initial_solid_fraction times the initial over the "
        "enclosed volume) at which the approach hands over to the servo's rate", lo=0.05,
        hi=0.74)
    servo_band: float = param(0.5, doc="relative stress error at which the wall speed saturates",
                              lo=0.0, lo_open=True, hi=10.0)
    pressure_tolerance: float = param(0.02, doc="equilibrium: |stress/target - 1| below this",
                                      lo=0.0, lo_open=True, hi=0.5)
    unbalanced_force_ratio: float = param(0.01, doc="equilibrium: rms unbalanced body force over "
                                          "mean contact force below this", lo=0.0, lo_open=True,
                                          hi=1.0)
    max_time_s: float = param(0.3, unit="s", doc="cap on the simulated time", lo=0.0,
                              lo_open=True, hi=100.0)
    stall_time_s: float = param(
        0.05, unit="s", doc="stalled: both stresses within tolerance this long (simulated) "
        "without the unbalanced force falling below its bound stops the run, not in "
        "equilibrium; at the proposed step of polygon clumps the signature of a dashpot cycle "
        "(docs/packing.md): run again at half the step", lo=0.0, lo_open=True, hi=100.0)
    check_every: int = param(200, doc="steps between equilibrium checks and thermo lines",
                             lo=1, hi=1_000_000)
    wall_margin: float = param(2.0, doc="measurement region inset from the walls, in largest "
                               "body diameters", lo=0.0, hi=10.0)
    seed: int = param(12345, doc="seed of the initial assembly", lo=1, hi=900_000_000)
    timestep_s: float | None = param(None, unit="s", doc="time step (default: proposed from "
                                     "the Rayleigh and Hertz limits)", lo=0.0, lo_open=True)


@dataclass
class BodyTemplate:
    """One kind of body: its clump (body frame, COM at the origin), size and volume share."""

    clump: Clump
    d_eq_m: float
    share: float
    solid_m: float  # solid volume (3D) or area (2D) the body stands for

    @property
    def rigid(self) -> bool:
        """A clump of several spheres is a rigid body; a lone sphere or disk is not."""
        return self.clump.n_spheres > 1


def size_classes(gradation: str, diameter_m: float) -> list[tuple[float, float]]:
    """(d_eq in m, solid volume share) per size class.

    ``"mono"``: one class of ``diameter_m``. A built-in gradation: one class per coarse sieve
    group (> 4.75 mm), d_eq = geometric mean of its two sieves, share = its retained mass
    over the coarse mass (the fines are the mortar's, not the skeleton's).

    >>> [round(d * 1e3, 2) for d, _ in size_classes("AC-16", 0.01)]
    [6.72, 11.2, 14.53, 17.44]
    """
    if gradation == "mono":
        return [(float(diameter_m), 1.0)]
    groups = coarse_groups(builtin(gradation))
    total = sum(g["retained_pct"] for g in groups)
    return [(math.sqrt(g["lower_mm"] * g["upper_mm"]) * 1e-3, g["retained_pct"] / total)
            for g in groups]


def _sphere_clump(d: float, density: float, name: str) -> Clump:
    r = d / 2.0
    return Clump(np.zeros((1, 3)), np.array([r]), ellipsoid_mass_properties((r, r, r), density),
                 solid="sphere", family="sphere", name=name)


def _disk_clump(d: float, density: float, name: str) -> Clump:
    # a disk one diameter thick, like the polygon prisms of the polygon family
    r = d / 2.0
    t = d
    m = density * math.pi * r * r * t
    inertia = np.diag([m * (3 * r * r + t * t) / 12, m * (3 * r * r + t * t) / 12, m * r * r / 2])
    props = MassProperties(m, math.pi * r * r * t, np.zeros(3), inertia)
    return Clump(np.zeros((1, 3)), np.array([r]), props, solid="disk", family="disk", name=name)


def templates_3d(particle: str, sar: float, classes: list[tuple[float, float]],
                 density: float) -> list[BodyTemplate]:
    """Spheres, or the method's ellipsoid clumps (SAR -> sphere count), one per size class.

    >>> t = templates_3d("ellipsoid", 2.0, [(0.01, 1.0)], 2700.0)
    >>> t[0].clump.n_spheres, round(t[0].solid_m / (np.pi / 6 * 0.01**3), 9)
    (6, 1.0)
    """
    out = []
    for k, (d, share) in enumerate(classes):
        v = math.pi / 6.0 * d**3
        if particle == "sphere":
            c = _sphere_clump(d, density, f"sphere_{k}")
        else:
            b = 0.5 * d / sar ** (1.0 / 3.0)  # spheroid a = SAR b with a b^2 = (d/2)^3
            c = ellipsoid_clump(sar, thickness_m=2.0 * b, density_kg_m3=density)
            c.name = f"ellipsoid_{k}"
        out.append(BodyTemplate(c, d, share, v))
    return out


def templates_2d(particle: str, pgf: int, classes: list[tuple[float, float]],
                 density: float) -> list[BodyTemplate]:
    """Disks, or the method's regular-polygon disk clumps (PGF -> disk count), per size class.

    >>> t = templates_2d("polygon", 6, [(0.01, 1.0)], 2700.0)
    >>> t[0].clump.n_spheres
    19
    """
    out = []
    for k, (d, share) in enumerate(classes):
        area = math.pi / 4.0 * d * d
        if particle == "disk":
            c = _disk_clump(d, density, f"disk_{k}")
        else:
            circum = math.sqrt(area / (0.5 * pgf * math.sin(2.0 * math.pi / pgf)))
            c = polygon_clump(pgf, circumradius_m=circum, density_kg_m3=density)
            c.name = f"polygon_{k}"
            c.centres[:, 2] = 0.0  # the prism is symmetric about z = 0 (round-off only); 2D needs 0
            c.props = MassProperties(c.props.mass, c.props.volume,
                                     np.array([c.props.com[0], c.props.com[1], 0.0]),
                                     c.props.inertia)
        out.append(BodyTemplate(c, d, share, area))
    return out


def body_counts(templates: list[BodyTemplate], container_solid_m: float,
                solid_fraction: float) -> list[int]:
    """Bodies per template so the solid is ``solid_fraction`` of the container (at least 1)."""
    return [max(1, int(round(solid_fraction * container_solid_m * t.share / t.solid_m)))
            for t in templates]


#: the smallest container span over the largest body size: 3, the ratio below which
#: ``compaction`` warns, and the method's own AC-25 specimen (100 mm against the 26.5-31.5 mm
#: group, d_eq 28.9 mm: 3.46)
SPAN_OVER_BODY = 3.0
#: the longest body over the initial span: the compaction from the initial solid fraction 0.2
#: to about 0.6 shrinks each span by (0.2/0.6)^(1/3) = 0.69, and a body longer than the final
#: span could not lie across the specimen
LENGTH_OVER_SPAN = 0.69


def check_sizes(p: PackingParams, d_max: float, extent: float, span: float, what: str) -> None:
    """Refuse bodies (largest size ``d_max``, longest ``extent``) that do not fit a container
    span ``span`` (called ``what`` in the message): at most ``1/SPAN_OVER_BODY`` of it in size,
    ``LENGTH_OVER_SPAN`` of it in length."""
    if d_max > span / SPAN_OVER_BODY:
        raise InputError(
            f"bodies of {d_max * 1e3:.1f} mm (gradation = {p.gradation!r}, diameter_m = "
            f"{p.diameter_m}) are too large for the {what} of {span * 1e3:.0f} mm; allowed up to "
            f"a third of it ({span / SPAN_OVER_BODY * 1e3:.1f} mm).")
    if extent > LENGTH_OVER_SPAN * span:
        raise InputError(f"a body {extent * 1e3:.1f} mm long does not fit the {what} of "
                         f"{span * 1e3:.0f} mm (allowed up to {LENGTH_OVER_SPAN:g} of it, "
                         f"{LENGTH_OVER_SPAN * span * 1e3:.1f} mm, the span after compaction); "
                         "use smaller bodies or a larger specimen.")


def servo_stops(p: PackingParams, dt_s: float) -> dict[str, int]:
    """The servo stage's step counts at the step ``dt_s``: ``max_steps``, the cap
    ``max_time_s`` (a multiple of ``check_every``: the run's last thermo line falls on a window
    output), and ``stall_checks``, the checks in ``stall_time_s`` (at least one).

    >>> servo_stops(PackingParams(max_time_s=0.3, stall_time_s=0.05, check_every=200), 1e-6)
    {'max_steps': 300000, 'stall_checks': 250}
    """
    return {"max_steps": p.check_every * int(math.ceil(p.max_time_s / dt_s / p.check_every)),
            "stall_checks": max(1, math.ceil(round(p.stall_time_s / dt_s / p.check_every, 6)))}


def servo_end(thermo: dict[str, np.ndarray], max_steps: int) -> dict[str, bool]:
    """How the servo stage ended, from its last thermo line: ``equilibrated`` (stopped by the
    equilibrium check before the cap) or ``stalled`` (stopped by the stall check: both stresses
    on target for ``stall_time_s`` without balance); neither: it reached the cap. The deck's
    stall variable leaves the equilibrium out (the equilibrium check comes first and stops the
    run), so a line that meets both is equilibrated. A log without the stall column (written
    before it existed) did not stall.

    >>> line = {"Step": np.array([400]), "v_stalled": np.array([1.0]),
    ...         "v_equilibrium": np.array([0.0])}
    >>> servo_end(line, 1000)
    {'equilibrated': False, 'stalled': True}
    >>> servo_end({**line, "v_equilibrium": np.array([1.0])}, 1000)
    {'equilibrated': True, 'stalled': False}
    """
    stalled = ("v_stalled" in thermo and bool(thermo["v_stalled"][-1] > 0.5)
               and not bool(thermo["v_equilibrium"][-1] > 0.5))
    return {"equilibrated": not stalled and int(thermo["Step"][-1]) < max_steps,
            "stalled": stalled}


def warn_unsettled(scene: str, run_dir: Any, p: PackingParams, result: dict[str, Any],
                   dt_s: float) -> None:
    """Log why a packing run did not reach equilibrium and what to do about it."""
    if result["stalled"]:
        log.warning(
            "%s run in %s stalled: both stresses on target for stall_time_s = %g s without "
            "balance (unbalanced force ratio %.3g, bound %g); with polygon clumps the signature "
            "of a dashpot cycle at this step (docs/packing.md): run it again with timestep_s = "
            "%.4g (half the %.4g s used)", scene, run_dir, p.stall_time_s,
            result["unbalanced_force_ratio"], p.unbalanced_force_ratio, dt_s / 2.0, dt_s)
    elif not result["equilibrated"]:
        log.warning("%s run in %s reached max_time_s = %g s before equilibrium (pressure error "
                    "%.3g, unbalanced force ratio %.3g)", scene, run_dir, p.max_time_s,
                    result["pressure_error"], result["unbalanced_force_ratio"])


def servo_inertial_numbers(thermo: dict[str, np.ndarray], walls: list[str], p: PackingParams,
                           dt_s: float, classes: list[tuple[float, float]]) -> dict[str, float]:
    """:func:`inertial_numbers` of a packing run, with the bound of the servo's saturated rate
    at the target pressure (``inertial_number_servo_limit``) and the mean body size used."""
    d = mean_body_size(classes)
    out = inertial_numbers(thermo, walls, dt_s, d, p.density_kg_m3, p.confining_pressure_Pa)
    out["inertial_number_servo_limit"] = (p.servo_strain_rate_per_s * d
                                          * math.sqrt(p.density_kg_m3 / p.confining_pressure_Pa))
    out["inertial_number_d_m"] = d
    return out


def energy_balance(thermo: dict[str, np.ndarray]) -> dict[str, float]:
    """The energy balance the blow-up guard checks, from the thermo lines (``v_kinetic``, the
    bodies' kinetic energy, and ``v_work``, the work the walls have done on them): the largest
    kinetic energy, the walls' total work, and the largest ratio of the two once the work is
    1 % of its total (before, both are near zero). A physical run stays below 1; the guard
    stops a run above 2.

    >>> t = {"v_kinetic": np.array([0.0, 0.5, 0.2]), "v_work": np.array([0.0, 1.0, 10.0])}
    >>> energy_balance(t)["kinetic_over_work_max"]
    0.5
    """
    ke = np.asarray(thermo["v_kinetic"], float)
    work = np.asarray(thermo["v_work"], float)
    total = float(work[-1]) if len(work) else float("nan")
    sel = work >= 0.01 * total if total > 0 else np.zeros(len(work), bool)
    return {"kinetic_energy_max_J": float(ke.max()) if len(ke) else float("nan"),
            "wall_work_J": total,
            "kinetic_over_work_max": float((ke[sel] / work[sel]).max()) if sel.any()
            else float("nan")}


def mean_body_size(classes: list[tuple[float, float]]) -> float:
    """Solid-share weighted mean body size (m) of the size classes ``(d_eq, share)``.

    >>> mean_body_size([(0.01, 0.5), (0.02, 0.5)])
    0.015
    """
    return float(sum(d * s for d, s in classes) / sum(s for _, s in classes))


def inertial_numbers(thermo: dict[str, np.ndarray], walls: list[str], dt_s: float, d_m: float,
                     density_kg_m3: float, target_Pa: float) -> dict[str, float]:
    """Inertial number ``I = |strain rate| d sqrt(rho / p)`` of the servo stage from its thermo
    lines: per interval between lines, the largest wall strain rate ``|d ln L/dt|`` of the
    walls ``walls`` (thermo columns ``v_<wall>``), the mean stress ``p`` of the two wall
    windows (``f_window[1]``, ``f_window[2]``), ``d`` the mean body size. Reported: the largest
    ``I`` once ``p`` is at least half the target (the stage that forms the packing under
    load) and the ``I`` of the last interval.

    >>> t = {"Step": np.array([0, 100, 200]), "v_h": np.array([1.0, 0.99, 0.985]),
    ...      "f_window[1]": np.array([0.0, 6.0, 10.0]), "f_window[2]": np.array([0.0, 6.0, 10.0])}
    >>> out = inertial_numbers(t, ["h"], 1e-4, 0.01, 1.0, 10.0)
    >>> round(out["inertial_number_final"], 6), round(out["inertial_number_loaded_max"], 6)
    (0.001601, 0.004103)
    """
    steps = np.asarray(thermo["Step"], float)
    if len(steps) < 2:
        return {"inertial_number_loaded_max": float("nan"),
                "inertial_number_final": float("nan")}
    dt = np.diff(steps) * dt_s
    rate = np.zeros(len(dt))
    for w in walls:
        length = np.asarray(thermo[f"v_{w}"], float)
        rate = np.maximum(rate, np.abs(np.diff(np.log(length))) / dt)
    p = 0.5 * (np.asarray(thermo["f_window[1]"], float)
               + np.asarray(thermo["f_window[2]"], float))[1:]
    with np.errstate(divide="ignore", invalid="ignore"):
        inertial = np.where(p > 0, rate * d_m * np.sqrt(density_kg_m3 / np.maximum(p, 1e-300)),
                            np.inf)
    loaded = p >= 0.5 * target_Pa
    return {"inertial_number_loaded_max": float(inertial[loaded].max()) if loaded.any()
            else float("nan"),
            "inertial_number_final": float(inertial[-1])}


def approach_stage(p: PackingParams, volume_ratio: str) -> dict[str, Any] | None:
    """The deck's approach stage (``approach_strain_rate_per_s`` set), else None: the walls
    close at that rate while ``volume_ratio`` (a LAMMPS expression of the enclosed volume over
    the initial one) is above ``initial_solid_fraction / approach_solid_fraction``, then at the
    servo's. The structure forms once the bodies touch, so the rate that decides the packing
    is the one after the hand-over, and the loose approach (most of the walls' travel) is cut
    short.

    Raises:
        InputError: a hand-over fraction not above the initial one, or an approach rate not
            above the servo's.
    """
    if p.approach_strain_rate_per_s is None:
        return None
    if p.approach_solid_fraction <= p.initial_solid_fraction:
        raise InputError(
            f"approach_solid_fraction = {p.approach_solid_fraction} must be above "
            f"initial_solid_fraction = {p.initial_solid_fraction} (the approach runs from that "
            "fraction up to this one); allowed up to 0.74.")
    if p.approach_strain_rate_per_s <= p.servo_strain_rate_per_s:
        raise InputError(
            f"approach_strain_rate_per_s = {p.approach_strain_rate_per_s} /s must be above "
            f"servo_strain_rate_per_s = {p.servo_strain_rate_per_s} /s (allowed up to 1000), or "
            "left unset to run at the servo's rate from the start.")
    return {"rate_per_s": p.approach_strain_rate_per_s, "volume_ratio": volume_ratio,
            "switch": p.initial_solid_fraction / p.approach_solid_fraction}


def largest_strain_rate(p: PackingParams) -> float:
    """The walls' largest strain rate: the approach's, else the servo's (for the step)."""
    return max(p.servo_strain_rate_per_s, p.approach_strain_rate_per_s or 0.0)


def packing_timestep(templates: list[BodyTemplate], p: PackingParams,
                     wall_speed_m_s: float, extra: list[Limit] | None = None) -> TimestepChoice:
    """Rayleigh limit of the smallest sphere (material density: conservative for clumps,
    whose spheres carry more mass) and the Hertz limits of a sphere pair and of a sphere
    against the steel walls at the largest wall speed; ``extra``: the scene's own limits
    (``biaxial``: :func:`face_dashpot_limit` of its polygon clumps)."""
    r_min = min(float(t.clump.radii.min()) for t in templates)
    limits = [rayleigh_limit(r_min, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson),
              hertz_limit(r_min, p.density_kg_m3, p.youngs_modulus_Pa, p.poisson,
                          wall_speed_m_s),
              hertz_wall_limit(r_min, p.density_kg_m3,
                               wall_effective_modulus(p.youngs_modulus_Pa, p.poisson),
                               wall_speed_m_s)]
    return propose(limits + list(extra or []), p.timestep_s)


def face_dashpot(clump: Clump, load_N: float, pair_modulus_Pa: float, restitution: float, *,
                 wall_modulus_Pa: float | None = None, directions: int = 1440
                 ) -> tuple[float, int, float, float]:
    """The dashpots on the face contact of a 2D disk clump whose mode they damp fastest:
    ``(rate, disk pairs, overlap, eta)``; ``rate`` (1/s) the largest eigenvalue of ``M^-1 C``
    over the body's two translations and its rotation, ``eta`` (N s/m) the sum of the pairs'
    dashpots.

    For each outward direction ``n`` in the plane the clump's disks reach ``c.n + r``; a disk
    short of the extreme by ``g`` meets a flat counter-face at overlap ``delta - g``. Against
    a second clump of the same template at its most crowded face (``wall_modulus_Pa`` None)
    every pair of the two faces' disks is counted at overlap ``delta - g_i - g_j`` (a bound: it
    leaves out their offsets along the face); against a wall each disk at ``delta - g``. The
    overlap ``delta`` is the one at which the Hertz forces of the pairs carry ``load_N``, and
    each pair's dashpot is LAMMPS's ``damping coeff_restitution`` for the body masses
    (``lmpdem.contact``): ``d sqrt(m* F/delta)``, ``m*`` half the body mass between two
    clumps, the body mass against a wall. The decks' tangential dashpot is the normal one
    (``tangential mindlin NULL 1.0``), so a pair damps the velocity of its contact point
    ``c + r n`` in both directions: ``C = sum eta B^T B``, ``B = [[1, 0, -y], [0, 1, x]]``,
    ``M = diag(m, m, I_z)``. Between two clumps the rate is doubled: two equal free bodies that
    move or turn against each other double the contact point's relative velocity (against
    the wall ``eta / m`` is the rate, against a clump ``eta / (m / 2)``). The rotation damps
    fastest: the pairs sit on the face, at the apothem from the centre, and a polygon's
    ``I_z / m`` is smaller than the apothem squared (a PGF 5 face's rate is 2.7 times its
    translation's, docs/packing.md).
    """
    from scipy.optimize import brentq

    xy, r, m = clump.centres[:, :2], clump.radii, clump.mass_kg
    inertia = float(clump.props.inertia[2, 2])
    d = restitution_damping(restitution)
    if wall_modulus_Pa is None:
        e_eff, m_eff, factor = pair_modulus_Pa, m / 2.0, 2.0
        r_eff = r[:, None] * r[None, :] / (r[:, None] + r[None, :])
    else:
        e_eff, m_eff, r_eff, factor = wall_modulus_Pa, m, r, 1.0
    m_inv_sqrt = 1.0 / np.sqrt(np.array([m, m, inertia]))
    best = (0.0, 0, 0.0, 0.0)
    for a in np.linspace(0.0, 2.0 * math.pi, directions, endpoint=False):
        n = np.array([math.cos(a), math.sin(a)])
        reach = xy @ n + r
        g = reach.max() - reach
        gaps = g[:, None] + g[None, :] if wall_modulus_Pa is None else g

        def excess(delta: float, gaps: np.ndarray = gaps) -> float:
            ov = np.clip(delta - gaps, 0.0, None)
            return float((4.0 / 3.0 * e_eff * np.sqrt(r_eff) * ov**1.5).sum()) - load_N

        delta = brentq(excess, 1e-15, float(r.max()))
        ov = np.clip(delta - gaps, 0.0, None)
        eta_pairs = d * np.sqrt(m_eff * 4.0 / 3.0 * e_eff * np.sqrt(r_eff * ov))
        eta_disk = eta_pairs.sum(axis=1) if wall_modulus_Pa is None else eta_pairs
        pts = xy + r[:, None] * n[None, :]  # the contact points of this body's disks
        bmat = np.zeros((len(r), 2, 3))
        bmat[:, 0, 0] = bmat[:, 1, 1] = 1.0
        bmat[:, 0, 2], bmat[:, 1, 2] = -pts[:, 1], pts[:, 0]
        c = np.einsum("k,kij,kil->jl", eta_disk, bmat, bmat)
        rate = factor * float(np.linalg.eigvalsh(m_inv_sqrt[:, None] * c
                                                 * m_inv_sqrt[None, :]).max())
        if rate > best[0]:
            best = (rate, int((ov > 0.0).sum()), float(delta), float(eta_pairs.sum()))
    return best


def face_dashpot_limit(templates: list[BodyTemplate], p: PackingParams,
                       thickness_m: float) -> Limit | None:
    """:func:`lmpdem.timestep.damping_rate_limit` of the 2D polygon clumps on their face
    contact with the fastest damped mode (:func:`face_dashpot`: translations and rotation),
    with another clump of their template (two free bodies) and with a steel wall, each face
    loaded with the confining pressure over its side times ``thickness_m``; the smallest over
    the clump templates. None without clumps.

    The greedy disk cover of a square (PGF 4) is complete after 8 of its 25 disks; the other
    17 lie within 0.5 mm of its centre, each touching the faces near their middle, so one
    face contact between two squares engages up to 13 x 13 disk pairs, each with a dashpot
    sized for the whole body (docs/packing.md). For PGF 5-8 the rotation of two bodies on a
    face contact damps fastest: at the Rayleigh step two PGF 5 bodies on one face contact
    turned in a cycle that flips their torques every step (docs/packing.md).
    """
    e_pair = p.youngs_modulus_Pa / (2.0 * (1.0 - p.poisson**2))
    e_wall = wall_effective_modulus(p.youngs_modulus_Pa, p.poisson)
    out: Limit | None = None
    for t in templates:
        if not t.rigid:
            continue
        c = t.clump
        k = int(c.drawn.get("PGF", 0)) if c.drawn else 0
        if k < 3:
            continue
        side = 2.0 * float(c.drawn["circumradius_m"]) * math.sin(math.pi / k)
        load = p.confining_pressure_Pa * side * thickness_m
        for wall in (None, e_wall):
            rate, pairs, delta, eta = face_dashpot(c, load, e_pair, p.restitution,
                                                   wall_modulus_Pa=wall)
            where = "wall" if wall is not None else "clump"
            lim = damping_rate_limit("clump-dashpot", rate,
                                     what=f"; {c.name} (mass {c.mass_kg:.3g} kg) on a {where}, "
                                          f"face contact of {pairs} disk pairs at "
                                          f"{delta * 1e6:.3g} um, eta {eta:.3g} N s/m")
            if out is None or lim.dt_s < out.dt_s:
                out = lim
    return out


@dataclass
class Placed:
    """A body in the initial assembly: template index, COM position, rotation (body->space)."""

    template: int
    com: np.ndarray
    rot: np.ndarray


class _CellGrid:
    """Sphere centres hashed into cubic cells of side ``h`` (>= the largest contact distance)."""

    def __init__(self, h: float, dim: int) -> None:
        self.h, self.dim = h, dim
        self.cells: dict[tuple[int, ...], list[int]] = defaultdict(list)
        self.xyz: list[np.ndarray] = []
        self.r: list[float] = []
        offs = np.array(np.meshgrid(*[[-1, 0, 1]] * dim, indexing="ij")).reshape(dim, -1).T
        self.offsets = [tuple(o) for o in offs]

    def _key(self, p: np.ndarray) -> tuple[int, ...]:
        return tuple(int(v) for v in np.floor(p[: self.dim] / self.h))

    def overlaps(self, pts: np.ndarray, rad: np.ndarray, gap: float) -> bool:
        idx: set[int] = set()
        for p in pts:
            k = self._key(p)
            for o in self.offsets:
                idx.update(self.cells.get(tuple(a + b for a, b in zip(k, o, strict=True)), ()))
        if not idx:
            return False
        sel = np.fromiter(idx, dtype=int)
        q = np.asarray(self.xyz)[sel]
        rq = np.asarray(self.r)[sel]
        d = np.linalg.norm(pts[:, None, :] - q[None, :, :], axis=2)
        return bool((d < rad[:, None] + rq[None, :] + gap).any())

    def add(self, pts: np.ndarray, rad: np.ndarray) -> None:
        for p, r in zip(pts, rad, strict=True):
            self.cells[self._key(p)].append(len(self.xyz))
            self.xyz.append(p)
            self.r.append(float(r))


def random_assembly(templates: list[BodyTemplate], counts: list[int], *,
                    inside: Callable[[np.ndarray, np.ndarray], bool],
                    sample: Callable[[np.random.Generator, float], np.ndarray],
                    dim: int, seed: int, max_tries: int = 5000) -> list[Placed]:
    """Random sequential addition of ``counts[k]`` bodies of each template, largest first.

    ``inside(points, radii)`` says whether spheres lie inside the container; ``sample(rng,
    bounding_radius)`` draws a candidate centre. Rotations are uniform (3D) or about z (2D).
    """
    rng = np.random.default_rng(seed)
    r_max = max(float(t.clump.radii.max()) for t in templates)
    grid = _CellGrid(2.0 * r_max * 1.001, dim)
    order = sorted(range(len(templates)), key=lambda k: -templates[k].d_eq_m)
    gap = 1e-3 * min(float(t.clump.radii.min()) for t in templates)
    placed: list[Placed] = []
    for k in order:
        c = templates[k].clump
        rb = c.bounding_radius
        for n in range(counts[k]):
            for _ in range(max_tries):
                if dim == 3:
                    rot = Rotation.random(random_state=rng).as_matrix()
                else:
                    rot = Rotation.from_euler("z", rng.uniform(0, 2 * math.pi)).as_matrix()
                com = sample(rng, rb)
                pts = com + c.centres @ rot.T
                if inside(pts, c.radii) and not grid.overlaps(pts, c.radii, gap):
                    grid.add(pts, c.radii)
                    placed.append(Placed(k, com, rot))
                    break
            else:
                raise InputError(
                    f"the initial assembly found no free place for body {len(placed) + 1} "
                    f"({c.name}, {n + 1} of {counts[k]}) in {max_tries} tries: "
                    "initial_solid_fraction is too high for this container and these bodies; "
                    "lower it (0.2 fits when the container is 10 bodies wide) or make the "
                    "container larger.")
    return placed


def body_files(templates: list[BodyTemplate], placed: list[Placed], seed: int
               ) -> tuple[dict[str, str], str, str | None]:
    """Molecule files, the ``create_atoms`` include text and (for clumps) the rigid infile.

    LAMMPS places a template's geometric centre (mean of its sphere centres) at the point of
    ``create_atoms single``; the point is chosen so the solid's COM lands at ``com``. Each
    created body gets the next molecule ID (1, 2, ...), the IDs of the rigid infile.
    """
    files = {f"{t.clump.name}.mol": molecule_text(t.clump) for t in templates}
    lines = []
    bodies = []
    for i, b in enumerate(placed, start=1):
        c = templates[b.template].clump
        point = b.com + b.rot @ c.centres.mean(axis=0)
        rv = Rotation.from_matrix(b.rot).as_rotvec()
        ang = float(np.linalg.norm(rv))
        axis = rv / ang if ang > 1e-12 else np.array([0.0, 0.0, 1.0])
        x, y, z = (repr(float(v)) for v in point)
        ax, ay, az = (repr(float(v)) for v in axis)
        lines.append(f"create_atoms 0 single {x} {y} {z} mol {c.name} {seed + i} rotate "
                     f"{math.degrees(ang)!r} {ax} {ay} {az} units box")
        bodies.append((i, c, b.com, b.rot))
    include = "\n".join(lines) + "\n"
    rigid = rigid_infile_text(bodies) if any(t.rigid for t in templates) else None
    return files, include, rigid


# ---------------------------------------------------------------------------- measurement
