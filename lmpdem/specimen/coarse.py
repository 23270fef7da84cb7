"""The coarse sieve groups of a gradation and the mass of each in a specimen.

Coarse sieve groups are the intervals between consecutive coarse sieves (4.75 mm and above),
named by their lower sieve as in the shape statistics: 4.75-9.5, 9.5-13.2, 13.2-16, 16-19,
19-26.5 and 26.5-31.5 mm. A user curve that skips one of these sieves is interpolated there
(linear in % passing against log sieve size, the usual semi-log reading of a grading curve).

Mass per group (:func:`mass_targets`), step by step and recorded in the returned dict:

1. specimen volume ``V = pi/4 D^2 H``;
2. theoretical maximum density (no binder absorption, so the effective aggregate density is
   the aggregate's own): ``rho_max = 1 / (P_s/rho_agg + P_b/rho_b)`` with ``P_b`` the asphalt
   content by mass of mixture and ``P_s = 1 - P_b``;
3. bulk density at the target air voids ``VV``: ``rho_mix = rho_max (1 - VV)``;
4. mixture mass ``M = rho_mix V``, aggregate mass ``M_s = P_s M``;
5. mass retained in group ``[d_i, d_i+1)``: ``M_i = M_s (P(d_i+1) - P(d_i)) / 100``;
   its solid volume ``V_i = M_i / rho_agg``.

Densities (assumptions, stated): limestone aggregate 2700 kg/m^3 (the clump density of
:mod:`lmpdem.clumps`, middle of the 2.65-2.75 apparent specific gravity range of limestone
coarse aggregate); asphalt binder 1030 kg/m^3 (relative density of paving grade binders at
25 C is 1.01-1.05, JTG E20 T0603 reports about 1.03 for 70# binder). The method gives
neither; both are parameters.

>>> from lmpdem.specimen.gradation import builtin
>>> t = mass_targets(builtin("AC-20"))
>>> [round(x["mass_kg"] * 1e3) for x in t["groups"]][:2]
[361, 181]
"""

from __future__ import annotations

import math
from itertools import pairwise
from typing import TYPE_CHECKING, Any

from ..checks import check_number, check_positive
from ..errors import InputError

if TYPE_CHECKING:
    from .gradation import Gradation

__all__ = ["COARSE_LIMIT_MM", "COARSE_SIEVES_MM", "AGGREGATE_DENSITY_KG_M3",
           "BINDER_DENSITY_KG_M3", "coarse_groups", "mass_targets"]

#: Coarse means larger than 4.75 mm (docs/method.md section 1).
COARSE_LIMIT_MM = 4.75
#: The sieves bounding the coarse groups of the shape statistics (lower sieves + 31.5).
COARSE_SIEVES_MM = (31.5, 26.5, 19.0, 16.0, 13.2, 9.5, 4.75)
#: Limestone aggregate density, kg/m^3 (see the module docstring).
AGGREGATE_DENSITY_KG_M3 = 2700.0
#: Asphalt binder density, kg/m^3 (see the module docstring).
BINDER_DENSITY_KG_M3 = 1030.0


def coarse_groups(g: Gradation) -> list[dict[str, float]]:
    """The coarse sieve groups of ``g`` (ascending), each with its % retained by mass of
    aggregate. Groups above the maximum size are left out (they retain nothing).

    >>> from lmpdem.specimen.gradation import builtin
    >>> [x["lower_mm"] for x in coarse_groups(builtin("AC-20"))]
    [4.75, 9.5, 13.2, 16.0, 19.0]
    """
    mx = g.max_size_mm
    out = []
    sieves = sorted(COARSE_SIEVES_MM)
    for lo, hi in pairwise(sieves):
        if lo >= mx - 1e-9:
            break
        p_hi = 100.0 if hi >= mx - 1e-9 else g.passing_at(hi)
        p_lo = g.passing_at(lo)
        out.append({"lower_mm": lo, "upper_mm": hi, "passing_upper_pct": p_hi,
                    "passing_lower_pct": p_lo, "retained_pct": p_hi - p_lo})
    return out


def mass_targets(
    g: Gradation,
    *,
    diameter_m: float = 0.1,
    height_m: float = 0.1,
    asphalt_content_pct: float | None = None,
    air_voids_pct: float = 4.0,
    aggregate_density_kg_m3: float = AGGREGATE_DENSITY_KG_M3,
    binder_density_kg_m3: float = BINDER_DENSITY_KG_M3,
) -> dict[str, Any]:
    """Mass and solid volume of each coarse group for a cylindrical specimen, with every step.

    The returned dict (JSON-ready, for the manifest) holds the inputs, each intermediate
    quantity with its formula, and ``groups``: one entry per coarse group with
    ``mass_kg`` and ``volume_m3``. See the module docstring for the steps.

    >>> from lmpdem.specimen.gradation import builtin
    >>> t = mass_targets(builtin("AC-16"))
    >>> round(t["steps"]["mixture_density_kg_m3"]["value"])
    2394
    """
    d = check_positive("diameter_m", diameter_m, unit="m")
    h = check_positive("height_m", height_m, unit="m")
    ac = asphalt_content_pct if asphalt_content_pct is not None else g.asphalt_content_pct
    if ac is None:
        raise InputError(f"gradation {g.name!r} has no asphalt content; give "
                         "asphalt_content_pct (% by mass of mixture).")
    pb = check_number("asphalt_content_pct", ac, lo=0.0, hi=20.0, lo_open=True, unit="%") / 100
    vv = check_number("air_voids_pct", air_voids_pct, lo=0.0, hi=30.0, unit="%") / 100
    ra = check_positive("aggregate_density_kg_m3", aggregate_density_kg_m3, unit="kg/m^3")
    rb = check_positive("binder_density_kg_m3", binder_density_kg_m3, unit="kg/m^3")
    vol = math.pi / 4.0 * d * d * h
    ps = 1.0 - pb
    rho_max = 1.0 / (ps / ra + pb / rb)
    rho_mix = rho_max * (1.0 - vv)
    m_mix = rho_mix * vol
    m_agg = ps * m_mix
    groups = []
    for grp in coarse_groups(g):
        m = m_agg * grp["retained_pct"] / 100.0
        groups.append({**grp, "mass_kg": m, "volume_m3": m / ra,
                       "volume_share_of_specimen": m / ra / vol})
    m_coarse = sum(x["mass_kg"] for x in groups)

    def step(value: float, formula: str, unit: str) -> dict[str, Any]:
        return {"value": value, "formula": formula, "unit": unit}

    return {
        "gradation": g.name,
        "inputs": {"diameter_m": d, "height_m": h, "asphalt_content_pct": 100 * pb,
                   "asphalt_content_basis": "by mass of mixture",
                   "air_voids_pct": 100 * vv, "aggregate_density_kg_m3": ra,
                   "binder_density_kg_m3": rb,
                   "density_sources": {
                       "aggregate": "limestone, 2700 kg/m^3 assumed (apparent specific gravity "
                                    "of limestone coarse aggregate 2.65-2.75)",
                       "binder": "1030 kg/m^3 assumed (paving binder at 25 C: 1.01-1.05)"}},
        "steps": {
            "specimen_volume_m3": step(vol, "V = pi/4 D^2 H", "m^3"),
            "max_density_kg_m3": step(rho_max, "rho_max = 1/((1-Pb)/rho_agg + Pb/rho_b), no "
                                      "absorption", "kg/m^3"),
            "mixture_density_kg_m3": step(rho_mix, "rho_mix = rho_max (1 - VV)", "kg/m^3"),
            "mixture_mass_kg": step(m_mix, "M = rho_mix V", "kg"),
            "aggregate_mass_kg": step(m_agg, "M_s = (1 - Pb) M", "kg"),
            "binder_mass_kg": step(pb * m_mix, "M_b = Pb M", "kg"),
            "coarse_mass_kg": step(m_coarse, "sum of M_i = M_s (P(upper) - P(lower))/100 over "
                                   "the coarse groups", "kg"),
            "coarse_volume_fraction": step(m_coarse / ra / vol, "sum V_i / V, V_i = M_i/rho_agg",
                                           "1"),
        },
        "groups": groups,
    }
