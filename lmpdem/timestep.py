"""Stable time-step estimates for DEM scenes.

Each contact model of a scene contributes one or more :class:`Limit`; the proposal is the
smallest limit and the manifest records which one was binding.

- Rayleigh: ``dt_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766)`` (the Rayleigh-wave time across
  the smallest particle; Li et al. 2005, Thornton 2015); the usual safe share is 10-30 %.
- Hertz: collision duration ``t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5)`` (Johnson 1985) at the
  largest expected impact speed; about 20 steps per collision resolve it.
- Springs and bonds (linear): the central-difference critical step ``2 sqrt(m/k)``; with
  a safety share.
- Dashpots of rigid clumps: ``2 m_rel / eta`` (:func:`dashpot_limit`), ``eta`` the sum of the
  dashpots of the disk or sphere pairs that one body contact engages: a clump whose spheres
  crowd one face puts many pairs, each damped for the whole body's mass, on one contact; with
  the body's rotation, ``2 / lambda`` (:func:`damping_rate_limit`), ``lambda`` the largest
  eigenvalue of ``M^-1 C`` over its translations and rotation (the dashpots' lever arms).
- Bonded lattices: ``2 / omega_max`` of the whole lattice of bonded spheres (every sphere's
  three translations and three rotations, normal, shear, bending and twisting springs to its
  nearest neighbours), from the eigenvalues of the lattice's dynamical matrix over the
  Brillouin zone (:func:`lattice_omega_max`), shortened for damping; with a safety share.
  Voids, free surfaces and heavier neighbours (rigid bodies) can only lower ``omega_max`` (a
  bond removed takes a positive semi-definite term out of the stiffness matrix), so the
  infinite lattice bounds the specimen.

Example:
    >>> lims = [rayleigh_limit(0.0025, 2700, 1e8, 0.3), spring_limit(1e-3, 1e5, name="bond")]
    >>> choice = propose(lims)
    >>> choice.binding
    'rayleigh'
"""

from __future__ import annotations

import logging
import math
from dataclasses import asdict, dataclass, field

import numpy as np

from .checks import check_number, check_positive
from .contact import restitution_damping
from .errors import InputError

log = logging.getLogger(__name__)

RAYLEIGH_SHARE = 0.2
HERTZ_STEPS_PER_COLLISION = 20.0
SPRING_SHARE = 0.2
#: share of the bonded lattice's critical step. On the method's 100 mm specimen the test blew up
#: at 0.71-0.74 of the bound (bench/timestep_limit.json), ran to 80 % post-peak at 0.48 and
#: 0.57, and its results at 0.38 are within the spread a 1e-5 change of the step causes, at
#: 0.48 up to 1.3x it (bench/errortime_dt100.json, docs/studies.md): 0.44, a margin of 1.6
LATTICE_SHARE = 0.44

#: overlap (share of the sphere diameter) at which contact stiffness is added to the bonds
CONTACT_OVERLAP_SHARE = 0.05

#: nearest-neighbour directions (unit vectors) and the cubic cell edge in neighbour distances
LATTICES: dict[str, tuple[np.ndarray, float]] = {
    "sc": (np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1]], float), 1.0),
    "bcc": (np.array([[1, 1, 1], [1, 1, -1], [1, -1, 1], [-1, 1, 1]], float) / math.sqrt(3.0),
            2.0 / math.sqrt(3.0)),
    "fcc": (np.array([[1, 1, 0], [1, -1, 0], [1, 0, 1], [1, 0, -1], [0, 1, 1], [0, 1, -1]],
                     float) / math.sqrt(2.0), math.sqrt(2.0)),
}


@dataclass(frozen=True)
class Limit:
    """One stability bound: ``dt_s`` is already the safe value (bound times its share)."""

    name: str
    dt_s: float
    bound_s: float
    rule: str


@dataclass(frozen=True)
class TimestepChoice:
    """The time step a scene runs with, where it came from, and the limits behind it."""

    dt_s: float
    binding: str
    proposed_s: float
    user_s: float | None = None
    limits: tuple[Limit, ...] = field(default_factory=tuple)

    def record(self) -> dict:
        """A plain dict for the manifest."""
        d = asdict(self)
        d["limits"] = [asdict(x) for x in self.limits]
        return d


def rayleigh_limit(radius_m: float, density_kg_m3: float, youngs_Pa: float, poisson: float,
                   share: float = RAYLEIGH_SHARE) -> Limit:
    """Rayleigh time step of the smallest sphere, times ``share``."""
    r = check_positive("radius_m", radius_m, unit="m")
    rho = check_positive("density_kg_m3", density_kg_m3, unit="kg/m^3")
    e = check_positive("youngs_Pa", youngs_Pa, unit="Pa")
    nu = check_number("poisson", poisson, lo=-1.0, hi=0.5, lo_open=True, hi_open=True)
    g = e / (2.0 * (1.0 + nu))
    bound = math.pi * r * math.sqrt(rho / g) / (0.1631 * nu + 0.8766)
    return Limit("rayleigh", share * bound, bound,
                 f"pi R sqrt(rho/G)/(0.1631 nu + 0.8766) x {share}")


def hertz_limit(radius_m: float, density_kg_m3: float, youngs_Pa: float, poisson: float,
                impact_speed_m_s: float, steps: float = HERTZ_STEPS_PER_COLLISION) -> Limit:
    """Hertz collision duration of two equal spheres at ``impact_speed_m_s``, over ``steps``."""
    r = check_positive("radius_m", radius_m, unit="m")
    rho = check_positive("density_kg_m3", density_kg_m3, unit="kg/m^3")
    e = check_positive("youngs_Pa", youngs_Pa, unit="Pa")
    v = check_positive("impact_speed_m_s", impact_speed_m_s, unit="m/s")
    m = rho * 4.0 / 3.0 * math.pi * r**3
    m_eff, r_eff = m / 2.0, r / 2.0
    e_eff = e / (2.0 * (1.0 - poisson**2))
    t_c = 2.87 * (m_eff**2 / (r_eff * e_eff**2 * v)) ** 0.2
    return Limit("hertz", t_c / steps, t_c, f"2.87 (m*^2/(R* E*^2 v))^(1/5) / {steps:g}")


def hertz_wall_limit(radius_m: float, density_kg_m3: float, wall_modulus_Pa: float,
                     impact_speed_m_s: float, steps: float = HERTZ_STEPS_PER_COLLISION) -> Limit:
    """Hertz collision duration of a sphere against a wall of effective modulus
    ``wall_modulus_Pa`` (:func:`lmpdem.contact.wall_effective_modulus`; ``m* = m``, ``R* = R``) at
    ``impact_speed_m_s``, over ``steps``. Against a steel wall it is shorter than the
    sphere-sphere one (:func:`hertz_limit`): about 0.87 of it for a soft particle."""
    r = check_positive("radius_m", radius_m, unit="m")
    rho = check_positive("density_kg_m3", density_kg_m3, unit="kg/m^3")
    e_eff = check_positive("wall_modulus_Pa", wall_modulus_Pa, unit="Pa")
    v = check_positive("impact_speed_m_s", impact_speed_m_s, unit="m/s")
    m = rho * 4.0 / 3.0 * math.pi * r**3
    t_c = 2.87 * (m**2 / (r * e_eff**2 * v)) ** 0.2
    return Limit("hertz-wall", t_c / steps, t_c,
                 f"2.87 (m^2/(R E*_wall^2 v))^(1/5) / {steps:g}")


def spring_limit(mass_kg: float, stiffness_N_m: float, *, name: str = "spring",
                 share: float = SPRING_SHARE) -> Limit:
    """Central-difference bound ``2 sqrt(m/k)`` of a linear spring, times ``share``."""
    m = check_positive("mass_kg", mass_kg, unit="kg")
    k = check_positive("stiffness_N_m", stiffness_N_m, unit="N/m")
    bound = 2.0 * math.sqrt(m / k)
    return Limit(name, share * bound, bound, f"2 sqrt(m/k) x {share}")


def hertz_mindlin_tangent(e_eff_Pa: float, g_eff_Pa: float, r_eff_m: float,
                          overlap_m: float) -> tuple[float, float]:
    """Tangent stiffnesses (N/m) of a Hertz normal contact ``dF/d(delta) = 2 E* sqrt(R* delta)``
    and its Mindlin tangential spring ``8 G* sqrt(R* delta)`` at ``overlap_m``.

    >>> hertz_mindlin_tangent(1e9, 4e8, 1e-3, 1e-5)
    (200000.0, 320000.0)
    """
    a = math.sqrt(check_positive("r_eff_m", r_eff_m, unit="m")
                  * check_positive("overlap_m", overlap_m, unit="m"))
    return 2.0 * e_eff_Pa * a, 8.0 * g_eff_Pa * a


def contact_damping_ratio(restitution: float, k_contact: float, k_total: float) -> float:
    """Damping ratio the contact dashpot of restitution ``e`` gives a mode of stiffness
    ``k_total`` when the Hertz contact's tangent stiffness is ``k_contact``. The decks' dashpot
    (``damping coeff_restitution``, :mod:`lmpdem.contact`) is ``d(e) sqrt(m F_n/delta)``, and
    ``F_n/delta = (2/3) dF_n/d(delta)`` for Hertz: the ratio is
    ``d(e) sqrt(2/3) / 2 sqrt(k_contact/k_total)``.

    >>> round(contact_damping_ratio(0.5, 1.0, 1.0), 4)
    0.1967
    """
    d = restitution_damping(restitution)
    return 0.5 * d * math.sqrt(2.0 / 3.0) * math.sqrt(k_contact / k_total)


def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


def bond_stiffness_matrix(n: np.ndarray, kn: float, ks: float, kb: float, kt: float,
                          lever_a: float, lever_b: float) -> np.ndarray:
    """12 x 12 stiffness of one bond along unit vector ``n`` (from sphere a to b), on
    ``[u_a, theta_a, u_b, theta_b]``: normal spring ``kn`` on ``n.(u_b - u_a)``, shear spring ``ks``
    on the tangential displacement of the contact point (lever arms ``lever_a``, ``lever_b``),
    bending ``kb`` and twisting ``kt`` springs on the relative rotation."""
    n = np.asarray(n, float)
    tang = np.eye(3) - np.outer(n, n)
    zero, one = np.zeros((3, 3)), np.eye(3)
    normal = np.concatenate([-n, np.zeros(3), n, np.zeros(3)])[None, :]
    # contact points: a at +lever_a n, b at -lever_b n; theta x (l n) = -l [n]x theta
    shear = tang @ np.hstack([-one, lever_a * _skew(n), one, lever_b * _skew(n)])
    rot = np.hstack([zero, -one, zero, one])
    bend, twist = tang @ rot, n[None, :] @ rot
    return (kn * normal.T @ normal + ks * shear.T @ shear + kb * bend.T @ bend
            + kt * twist.T @ twist)


def lattice_omega_max(lattice: str, kn: float, ks: float, kb: float, kt: float, mass: float,
                      inertia: float, lever: float, grid: int = 17) -> float:
    """Highest angular frequency (rad/s) of an infinite lattice of equal bonded spheres.

    Bloch waves ``u_j = U exp(i q.R_j)``: the 6 x 6 dynamical matrix ``sum_e (K_aa + K_ab
    exp(i q.a_e))`` over the neighbour vectors ``a_e``, scaled by mass and moment of inertia,
    has eigenvalues ``omega**2``; ``q`` runs over a ``grid``-point cube that holds the Brillouin
    zone and its corner and face points.

    >>> w = lattice_omega_max("sc", 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.5)
    >>> round(w, 6)  # a chain per axis: omega_max = 2 sqrt(k/m)
    2.0
    """
    if lattice not in LATTICES:
        raise ValueError(f"lattice = {lattice!r} is not one of: {', '.join(LATTICES)}")
    dirs, cell = LATTICES[lattice]
    kaa = np.zeros((6, 6))
    terms = []
    for sign in (1.0, -1.0):
        for n in dirs:
            k = bond_stiffness_matrix(sign * n, kn, ks, kb, kt, lever, lever)
            kaa += k[:6, :6]
            terms.append((sign * n, k[:6, 6:]))
    axis = np.linspace(-2.0 * math.pi / cell, 2.0 * math.pi / cell, grid)
    q = np.stack(np.meshgrid(axis, axis, axis, indexing="ij"), -1).reshape(-1, 3)
    dyn = np.broadcast_to(kaa.astype(complex), (len(q), 6, 6)).copy()
    for a, kab in terms:
        dyn += np.exp(1j * (q @ a))[:, None, None] * kab
    scale = 1.0 / np.sqrt(np.array([mass] * 3 + [inertia] * 3))
    dyn *= scale[None, :, None] * scale[None, None, :]
    return float(math.sqrt(max(np.linalg.eigvalsh(dyn).max(), 0.0)))


def lattice_limit(name: str, lattice: str, kn: float, ks: float, kb: float, kt: float,
                  mass: float, inertia: float, lever: float, *, damping_ratio: float = 0.0,
                  share: float = LATTICE_SHARE) -> Limit:
    """The bonded lattice's critical step ``2 / omega_max`` (:func:`lattice_omega_max`), times
    ``sqrt(1 + zeta**2) - zeta`` for a damping ratio ``zeta`` (the central-difference bound of
    a damped oscillator), times ``share``.

    >>> lim = lattice_limit("bond", "sc", 1.0, 0.0, 0.0, 0.0, 1.0, 1.0, 0.5, share=0.5)
    >>> lim.bound_s, lim.dt_s
    (1.0, 0.5)
    """
    check_number("damping_ratio", damping_ratio, lo=0.0)
    w = lattice_omega_max(lattice, kn, ks, kb, kt, mass, inertia, lever)
    if w <= 0.0:
        raise ValueError("the lattice has no stiffness: give kn > 0")
    bound = 2.0 / w * (math.sqrt(1.0 + damping_ratio**2) - damping_ratio)
    return Limit(name, share * bound, bound,
                 f"2/omega_max of the {lattice} bonded lattice x (sqrt(1+z^2)-z), z = "
                 f"{damping_ratio:.3g}, x {share}")


#: share of the rigid bodies' contact bound (:func:`rigid_contact_limit`). The demo's AC-16 50 mm
#: specimen (contact_model=method, rate 1000) ran to 80 % post-peak at 0.5, 0.75 and 0.98 of
#: the bound (docs/contact_burgers.md): 0.75 keeps a margin of at least 1.3
RIGID_CONTACT_SHARE = 0.75


def rigid_contact_limit(name: str, masses: np.ndarray, inertias: np.ndarray,
                        lever_arms: list[np.ndarray], normals: list[np.ndarray], kn: float,
                        ks: float, share: float = RIGID_CONTACT_SHARE) -> Limit | None:
    """The critical step of rigid bodies on linear contacts: for each body, its six rigid
    modes (three translations, three rotations about its centre of mass) on the springs of its
    contacts with its neighbours held still, ``K = sum_c B_c^T k_c B_c`` with
    ``k_c = kn n n^T + ks (I - n n^T)`` and ``B_c = [I, -[r_c]x]`` (``r_c`` the contact point
    from the centre of mass), solved as ``K v = omega^2 M v`` with ``M = diag(m I, I_body)``.
    Two equal free bodies on one contact vibrate ``sqrt(2)`` faster than one body against a
    fixed neighbour, so the bound is ``2 / (sqrt(2) omega_max)``; with a safety share for the
    contacts that form during a test. None if no body has a contact.

    Args:
        masses: (n,) body masses, kg. inertias: (n, 3, 3) inertia tensors about the centres
            of mass, kg m^2. lever_arms, normals: per body an (n_c, 3) array of its contact
            points relative to its centre of mass and the contact normals.

    >>> lim = rigid_contact_limit("b", np.array([1e-3]), np.array([np.eye(3) * 1e-9]),
    ...                           [np.array([[1e-3, 0, 0]])], [np.array([[1.0, 0, 0]])], 1e6, 0.0)
    >>> round(lim.bound_s / (2 / math.sqrt(2e6 / 1e-3)), 12)
    1.0
    """
    import scipy.linalg

    k_n = check_positive("kn", kn, unit="N/m")
    k_s = check_number("ks", ks, lo=0.0)
    w2_max, worst = 0.0, -1
    for b, (r, n) in enumerate(zip(lever_arms, normals, strict=True)):
        if not len(r):
            continue
        K = np.zeros((6, 6))
        for rc, nc in zip(r, n, strict=True):
            kc = k_s * np.eye(3) + (k_n - k_s) * np.outer(nc, nc)
            B = np.hstack([np.eye(3), -_skew(rc)])
            K += B.T @ kc @ B
        M = np.zeros((6, 6))
        M[:3, :3] = masses[b] * np.eye(3)
        M[3:, 3:] = inertias[b]
        w2 = float(scipy.linalg.eigh(K, M, eigvals_only=True).max())
        if w2 > w2_max:
            w2_max, worst = w2, b
    if worst < 0:
        return None
    bound = 2.0 / (math.sqrt(2.0) * math.sqrt(w2_max))
    return Limit(name, share * bound, bound,
                 f"2/(sqrt(2) omega_max) of the stiffest body (mass {masses[worst]:.3g} kg, "
                 f"{len(lever_arms[worst])} contacts, kn {k_n:.3g} N/m) x {share}")


#: share of the dashpot bound of :func:`dashpot_limit`. Measured on the 60 x 120 mm PGF 4 case
#: (docs/packing.md): at 1.23 of the bound its square clumps lock into the cycle that alternates
#: every step, at 0.62 and 0.5 they settle; PGF 5-8 run at 0.13-0.35 of it (mono 8 mm, AC-20)
DASHPOT_SHARE = 0.5


def dashpot_limit(name: str, mass_kg: float, dashpot_N_s_m: float, *, relative_mass_kg: float |
                  None = None, share: float = DASHPOT_SHARE, what: str = "") -> Limit:
    """The explicit dashpot bound ``2 m_rel / eta`` of a body on dashpots summing to ``eta``.

    LAMMPS computes the contact forces after the first half kick, so a dashpot reads the
    half-step velocity: on a pure dashpot velocity Verlet gives
    ``v(n+1/2) = (1 - eta dt / m_rel) v(n-1/2)``, which grows with alternating sign once
    ``eta dt / m_rel > 2``. Coulomb slip then caps it into a cycle of period two steps: the
    force flips sign every step, the whole-step velocity stays near zero and the body jitters
    in place by ``dt^2 F / (2 m)`` while the force it reports is that of the cycle, not of the
    packing. ``m_rel`` is ``m / 2`` for two equal free bodies on one contact (the default) and
    ``m`` against a wall.

    >>> lim = dashpot_limit("d", 1e-3, 1e3)
    >>> lim.bound_s, lim.dt_s
    (1e-06, 5e-07)
    """
    m = check_positive("mass_kg", mass_kg, unit="kg")
    eta = check_positive("dashpot_N_s_m", dashpot_N_s_m, unit="N s/m")
    m_rel = m / 2.0 if relative_mass_kg is None else check_positive(
        "relative_mass_kg", relative_mass_kg, unit="kg")
    bound = 2.0 * m_rel / eta
    return Limit(name, share * bound, bound,
                 f"2 m_rel / sum(eta) (m_rel {m_rel:.3g} kg, eta {eta:.3g} N s/m{what}) x {share}")


def damping_rate_limit(name: str, rate_per_s: float, *, share: float = DASHPOT_SHARE,
                       what: str = "") -> Limit:
    """The explicit dashpot bound ``2 / lambda`` of a mode whose dashpots damp it at the rate
    ``lambda`` (1/s): the largest eigenvalue of ``M^-1 C``, ``C`` the damping matrix of the
    body's translations and rotation (:func:`dashpot_limit` is its one-degree-of-freedom case,
    ``lambda = eta / m_rel``). Velocity Verlet on the half-step velocity is unstable above it.

    >>> damping_rate_limit("d", 2e6).bound_s
    1e-06
    """
    lam = check_positive("rate_per_s", rate_per_s, unit="1/s")
    bound = 2.0 / lam
    return Limit(name, share * bound, bound,
                 f"2 / max eig(M^-1 C) (rate {lam:.3g} 1/s{what}) x {share}")


def propose(limits: list[Limit], user_dt_s: float | None = None) -> TimestepChoice:
    """The smallest safe limit, or the user's step (with a warning naming both when it is above).

    >>> propose([Limit("a", 1e-5, 5e-5, "")], user_dt_s=2e-5).dt_s
    2e-05
    """
    if not limits:
        raise ValueError("propose() needs at least one limit")
    best = min(limits, key=lambda lim: lim.dt_s)
    if user_dt_s is None:
        return TimestepChoice(best.dt_s, best.name, best.dt_s, None, tuple(limits))
    user = check_positive("timestep_s", user_dt_s, unit="s")
    if user > best.dt_s:
        log.warning(
            "time step %.3g s is above the stable estimate %.3g s (%s limit, %s); the run may "
            "blow up or lose accuracy", user, best.dt_s, best.name, best.rule)
    return TimestepChoice(user, "user", best.dt_s, user, tuple(limits))


#: a loading wall (platen, strip) may move at most this share of the smallest sphere's
#: diameter a step: beyond it the contact cannot resolve the impact (bench/stability.py: 1 % a
#: step at rate 1e6 runs; 11 % at rate 1e7 drove the 20 mm cylinder's stress to 146 MPa in 4
#: steps)
WALL_STEP_SHARE = 0.05


def check_wall_step(speed_m_s: float, dt_s: float, d_m: float, rate_speedup: float,
                    wall: str = "platen") -> None:
    """Refuse a loading wall that moves more than :data:`WALL_STEP_SHARE` of the smallest
    sphere's diameter ``d_m`` a step, naming the largest ``rate_speedup`` allowed.

    >>> check_wall_step(33.3, 8.4e-7, 0.0025, 1e6)
    >>> check_wall_step(333.0, 8.4e-7, 0.0025, 1e7)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    lmpdem.errors.InputError: rate_speedup = 1e+07 moves the platen 0.00028 m a step ...
    """
    jump = speed_m_s * dt_s
    if jump > WALL_STEP_SHARE * d_m:
        raise InputError(
            f"rate_speedup = {rate_speedup:g} moves the {wall} {jump:.3g} m a step at the time "
            f"step {dt_s:.3g} s, {jump / d_m:.1%} of the smallest sphere ({d_m:g} m); allowed up "
            f"to {WALL_STEP_SHARE:.0%}, i.e. rate_speedup up to "
            f"{rate_speedup * WALL_STEP_SHARE * d_m / jump:.3g}: lower rate_speedup (a contact "
            f"cannot follow a wall that jumps a tenth of a sphere a step).")


def scene_step(limits: list[Limit], timestep_s: float | None, timestep_factor: float,
               above_critical_step: bool) -> tuple[TimestepChoice, float, Limit]:
    """A scene's time step from its limits: the proposed step (:func:`propose`) times
    ``timestep_factor``, or the user's ``timestep_s``; returns (choice, step, binding limit).

    Raises:
        InputError: the step is above the smallest critical step and ``above_critical_step``
            is not set (stability studies set it), with the step, the bound, its rule and the
            proposed step.
    """
    ts = propose(limits, timestep_s)
    dt = ts.dt_s * (timestep_factor if timestep_s is None else 1.0)
    binding = min(limits, key=lambda lim: lim.bound_s)
    if dt > binding.bound_s and not above_critical_step:
        raise InputError(
            f"the time step {dt:.4g} s (timestep_factor = {timestep_factor:g}, timestep_s "
            f"= {timestep_s}) is above the critical step {binding.bound_s:.4g} s of the "
            f"{binding.name} ({binding.rule}); allowed up to {binding.bound_s:.4g} s, "
            f"proposed {ts.dt_s:.4g} s: lower timestep_factor or timestep_s (a stability "
            "study sets above_critical_step=true).")
    return ts, dt, binding
