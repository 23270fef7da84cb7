"""Stable time-step estimates for DEM scenes.

Each contact model of a scene contributes one or more :class:`Limit`; the proposal is the
smallest limit and the manifest records which one was binding.

- Rayleigh: ``dt_R = pi R sqrt(rho/G) / (0.1631 nu + 0.8766)`` (the Rayleigh-wave time across
  the smallest particle; Li et al. 2005, Thornton 2015); the usual safe share is 10-30 %.
- Hertz: collision duration ``t_c = 2.87 (m*^2 / (R* E*^2 v))^(1/5)`` (Johnson 1985) at the
  largest expected impact speed; about 20 steps per collision resolve it.
- Springs and bonds (linear): the central-difference critical step ``2 sqrt(m/k)``; with
  a safety share.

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

from .checks import check_number, check_positive

log = logging.getLogger(__name__)

RAYLEIGH_SHARE = 0.2
HERTZ_STEPS_PER_COLLISION = 20.0
SPRING_SHARE = 0.2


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


def spring_limit(mass_kg: float, stiffness_N_m: float, *, name: str = "spring",
                 share: float = SPRING_SHARE) -> Limit:
    """Central-difference bound ``2 sqrt(m/k)`` of a linear spring, times ``share``."""
    m = check_positive("mass_kg", mass_kg, unit="kg")
    k = check_positive("stiffness_N_m", stiffness_N_m, unit="N/m")
    bound = 2.0 * math.sqrt(m / k)
    return Limit(name, share * bound, bound, f"2 sqrt(m/k) x {share}")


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
