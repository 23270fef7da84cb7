"""Gradation check of a generated skeleton: volume share per coarse group against the design,
the method's R^2, and pass/fail per sieve against the specification band.

R^2 (stated): with ``s_i`` the design volume share of coarse group ``i`` (its retained mass
over the coarse mass; one density, so mass share = volume share) and ``g_i`` the generated
share (solid volume of the group's clumps over all coarse clumps),
``R^2 = 1 - sum_i (g_i - s_i)^2 / sum_i (s_i - mean(s))^2``, the coefficient of determination of
the generated shares as predictions of the design shares over the groups that retain
something (five for AC-20, as in the method's 99.45 %).

Band check: the generated passing curve combines the generated coarse masses with the
design fines (everything below 4.75 mm is mortar in the model, so it is the design by
construction): ``P(d) = 100 (M_fine + sum_{groups below d} M_i) / (M_fine + sum M_i)``; each
coarse sieve passes when ``P(d)`` lies inside ``[lower, upper]`` of the band. Sieves below
4.75 mm are reported with the design value (``"fines": true``).

>>> from lmpdem.specimen.gradation import builtin, mass_targets
>>> g = builtin("AC-20")
>>> t = mass_targets(g)
>>> rep = gradation_check(g, {x["lower_mm"]: x["volume_m3"] for x in t["groups"]})
>>> rep["r2"], rep["all_in_band"]
(1.0, True)
"""

from __future__ import annotations

import logging
from typing import Any

import numpy as np

from ..errors import InputError
from .coarse import COARSE_LIMIT_MM, coarse_groups
from .gradation import Gradation

log = logging.getLogger(__name__)

__all__ = ["r_squared", "gradation_check", "check_table", "check_figure"]


def r_squared(design: np.ndarray, generated: np.ndarray) -> float:
    """``1 - SS_res / SS_tot`` of ``generated`` against ``design`` (see the module docstring).

    >>> r_squared(np.array([0.2, 0.3, 0.5]), np.array([0.2, 0.3, 0.5]))
    1.0
    """
    s = np.asarray(design, float)
    g = np.asarray(generated, float)
    ss_tot = float(((s - s.mean()) ** 2).sum())
    ss_res = float(((g - s) ** 2).sum())
    if ss_tot == 0.0:
        return 1.0 if ss_res == 0.0 else float("-inf")
    return 1.0 - ss_res / ss_tot


def gradation_check(g: Gradation, generated_volume_m3: dict[float, float],
                    design_coarse_volume_m3: float | None = None) -> dict[str, Any]:
    """Compare the generated coarse volumes per group (keyed by lower sieve, mm) with ``g``.

    ``design_coarse_volume_m3`` (the coarse solid volume the mass targets asked for) puts the
    design fines in proportion to it for the passing curve; without it the generated coarse
    total is taken as the design one (shares only).

    Returns a JSON-ready dict: ``groups`` (design and generated shares), ``r2``, ``sieves``
    (generated % passing, band, pass/fail) and ``all_in_band``.
    """
    groups = [x for x in coarse_groups(g) if x["retained_pct"] > 0]
    if not groups:
        raise InputError(f"gradation {g.name!r} retains nothing on the coarse sieves.")
    known = {round(float(k), 6) for k in generated_volume_m3}
    extra = known - {round(x["lower_mm"], 6) for x in coarse_groups(g)}
    if extra:
        raise InputError(f"generated volumes for sieve groups {sorted(extra)} mm that gradation "
                         f"{g.name!r} does not have.")
    vol = {round(float(k), 6): float(v) for k, v in generated_volume_m3.items()}
    gen = np.array([vol.get(round(x["lower_mm"], 6), 0.0) for x in groups])
    des = np.array([x["retained_pct"] for x in groups])
    if gen.sum() <= 0:
        raise InputError("the generated skeleton holds no coarse aggregate.")
    s_des, s_gen = des / des.sum(), gen / gen.sum()
    r2 = r_squared(s_des, s_gen)
    # generated passing curve: coarse masses as generated, fines as designed
    fines_pct = g.passing_at(COARSE_LIMIT_MM)
    coarse_pct = 100.0 - fines_pct
    # fines in the same volume unit as the clumps: design fines for the design coarse total
    design_total = gen.sum() if design_coarse_volume_m3 is None else float(design_coarse_volume_m3)
    fines_vol = design_total * fines_pct / coarse_pct
    total = fines_vol + gen.sum()
    sieves = []
    for i, s in enumerate(g.sieves_mm):
        design_p = g.passing_pct[i]
        if s < COARSE_LIMIT_MM - 1e-9:
            p, fines = design_p, True
        else:
            below = sum(v for v, x in zip(gen, groups, strict=True) if x["upper_mm"] <= s + 1e-9)
            p, fines = min(100.0, 100.0 * (fines_vol + below) / total), False
        row: dict[str, Any] = {"sieve_mm": s, "design_pct": design_p, "generated_pct": p,
                               "fines": fines}
        if g.has_band:
            lo, hi = g.band_lo_pct[i], g.band_hi_pct[i]  # type: ignore[index]
            row.update(band_pct=[lo, hi], in_band=bool(lo - 1e-9 <= p <= hi + 1e-9))
        sieves.append(row)
    rows = [{"lower_mm": x["lower_mm"], "upper_mm": x["upper_mm"], "design_share": float(a),
             "generated_share": float(b), "generated_volume_m3": float(v)}
            for x, a, b, v in zip(groups, s_des, s_gen, gen, strict=True)]
    return {
        "gradation": g.name,
        "r2": r2,
        "r2_formula": "1 - sum (g_i - s_i)^2 / sum (s_i - mean s)^2 over coarse groups",
        "groups": rows,
        "sieves": sieves,
        "all_in_band": bool(all(r.get("in_band", True) for r in sieves)) if g.has_band else None,
    }


def check_table(rep: dict[str, Any]) -> str:
    """The check as a plain-text table (groups, then sieves).

    >>> from lmpdem.specimen.gradation import builtin, mass_targets
    >>> g = builtin("AC-16"); t = mass_targets(g)
    >>> vol = {x["lower_mm"]: x["volume_m3"] for x in t["groups"]}
    >>> "R^2" in check_table(gradation_check(g, vol))
    True
    """
    lines = [f"gradation {rep['gradation']}: R^2 = {rep['r2']:.4f}",
             "group mm      design share  generated share"]
    for r in rep["groups"]:
        lines.append(f"{r['lower_mm']:>5g}-{r['upper_mm']:<6g} {r['design_share']:>12.4f}"
                     f"  {r['generated_share']:>15.4f}")
    lines.append("sieve mm  design %  generated %  band %        pass")
    for r in rep["sieves"]:
        band = f"{r['band_pct'][0]:g}-{r['band_pct'][1]:g}" if "band_pct" in r else "-"
        ok = ("yes" if r["in_band"] else "NO") if "in_band" in r else "-"
        tag = " (fines: design)" if r["fines"] else ""
        lines.append(f"{r['sieve_mm']:>8g}  {r['design_pct']:>8.2f}  {r['generated_pct']:>11.2f}"
                     f"  {band:<12} {ok}{tag}")
    return "\n".join(lines) + "\n"


def check_figure(rep: dict[str, Any]) -> Any:
    """Two panels: volume share per group (design vs generated) and the passing curve with
    its band (semi-log); a matplotlib figure (the caller saves it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    labels = [f"{r['lower_mm']:g}-{r['upper_mm']:g}" for r in rep["groups"]]
    x = np.arange(len(labels))
    a.bar(x - 0.2, [r["design_share"] for r in rep["groups"]], 0.4, label="design")
    a.bar(x + 0.2, [r["generated_share"] for r in rep["groups"]], 0.4, label="generated")
    a.set_xticks(x, labels, rotation=30)
    a.set_xlabel("sieve group, mm")
    a.set_ylabel("share of coarse volume")
    a.set_title(f"{rep['gradation']}: R$^2$ = {rep['r2']:.4f}")
    a.legend()
    s = [r["sieve_mm"] for r in rep["sieves"]]
    if "band_pct" in rep["sieves"][0]:
        b.fill_between(s, [r["band_pct"][0] for r in rep["sieves"]],
                       [r["band_pct"][1] for r in rep["sieves"]], color="0.85", label="band")
    b.plot(s, [r["design_pct"] for r in rep["sieves"]], "k--", label="design")
    b.plot(s, [r["generated_pct"] for r in rep["sieves"]], "o-", label="generated")
    b.set_xscale("log")
    b.set_xlabel("sieve, mm")
    b.set_ylabel("% passing")
    b.legend()
    fig.tight_layout()
    return fig
