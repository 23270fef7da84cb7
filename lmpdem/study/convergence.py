"""Convergence checks of a study: the noise floor of a reference and the zero limit of a
ladder.

Noise floor. A granular test is chaotic: a perturbation of no physical meaning moves its
result. After the ladder, the reference of every ladder is run ``noise_runs`` more times
(default 2) with its ``timestep_factor`` multiplied by ``1 + k 1e-5``, k = +1, -1, +2, -2, ...
(folders ``noise_<the reference's changes>_timestep_factor-<value>``, reused like every other
point; a scene without ``timestep_factor``, or a point whose ``timestep_s`` is set, perturbs
``timestep_s`` the same way, and a scene with neither is refused before any run). Per metric
the noise floor is the largest ``|relative deviation|`` of those runs from the reference
(:func:`noise_floor`; also the standard deviation over the reference and its noise runs).

Zero limit (Richardson). For a ladder over ``rate_speedup`` (or ``timestep_factor``,
``timestep_s``) each metric is fitted with ``f(r) = f0 + c r^p`` through the three smallest
values of the ladder (``p`` solved from the two differences, any spacing), or, with only two
points, a straight line (``p = 1`` assumed); the estimate ``f0`` of the r -> 0 limit gives the
reference's own error ``(f_ref - f0) / f0`` (:func:`zero_limit`). It is "not resolved" (with the
reason, no number) when a difference between neighbouring points is within the noise floor, the
points are not monotone, ``p`` falls outside [0.25, 4] or ``f0`` changes sign.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from ..errors import ConfigError
from ..runfolder import COMPLETE
from .points import Point, folder_name, resolved_params

NOISE_RUNS = 2           # extra runs of each ladder's reference (0: no noise floor)
MAX_NOISE_RUNS = 20
NOISE_STEP = 1e-5        # the noise runs' time step factor x (1 + k NOISE_STEP)
#: ladders whose -> 0 limit is exact
ZERO_LIMIT_KEYS = ("rate_speedup", "timestep_factor", "timestep_s")
P_RANGE = (0.25, 4.0)    # powers p believed in a zero-limit fit (viscous 1, inertial 2)


@dataclass
class NoiseFloor:
    """The noise runs of one reference point and, per metric, the spread they show."""

    reference: str                       # the reference's folder
    key: str                             # the perturbed parameter
    runs: list[Point]
    floor: dict[str, float | None] = field(default_factory=dict)  # max |rel. deviation|
    std: dict[str, float | None] = field(default_factory=dict)    # rel. std incl. reference
    deviations: dict[str, dict[str, float | None]] = field(default_factory=dict)  # per run

    def measure(self, ref: Point, metrics: Sequence[str]) -> None:
        """Fill ``floor``, ``std`` and ``deviations`` from the finished runs."""
        done = [p for p in self.runs if p.status == COMPLETE]
        for p in done:
            self.deviations[p.name] = {m: _rel(p.values.get(m), ref.values.get(m))
                                       for m in metrics}
        for m in metrics:
            self.floor[m], self.std[m] = noise_floor(ref.values.get(m),
                                                     [p.values.get(m) for p in done])

    def to_dict(self, metrics: Sequence[str]) -> dict[str, Any]:
        return {"reference": self.reference, "perturbed": self.key, "step": NOISE_STEP,
                "complete": sum(p.status == COMPLETE for p in self.runs),
                "floor": self.floor, "std": self.std,
                "runs": [{"folder": p.name, "k": p.value, self.key: p.params[self.key],
                          "status": p.status, "wall_s": p.wall_s,
                          "values": {m: p.values.get(m) for m in metrics},
                          "deviation": self.deviations.get(p.name)} for p in self.runs]}


# ----------------------------------------------------------------------------- noise floor

def noise_ks(n: int) -> list[int]:
    """The k of ``n`` noise runs: +1, -1, +2, -2, ...

    >>> noise_ks(3)
    [1, -1, 2]
    """
    return [(i // 2 + 1) * (1 if i % 2 == 0 else -1) for i in range(n)]


def noise_key(scene: Any, full: dict[str, Any]) -> str:
    """The parameter the noise runs of a point perturb: ``timestep_factor``, or ``timestep_s``
    when the point sets the step itself (then the factor is not used) or the scene has no
    factor. A :class:`ConfigError` naming ``--noise-runs`` when the scene has neither."""
    known = {f.name for f in dataclasses.fields(scene.Params)}
    if "timestep_factor" in known and full.get("timestep_s") is None:
        return "timestep_factor"
    if "timestep_s" in known and full.get("timestep_s") is not None:
        return "timestep_s"
    how = ("set its time step (--set timestep_s=S, e.g. the `timestep` line of a run's in.lmp) "
           "so the noise runs perturb that" if "timestep_s" in known else
           "it has no time-step parameter either")
    raise ConfigError(f"--noise-runs: the noise runs multiply the reference's timestep_factor by "
                      f"(1 + k {NOISE_STEP:g}), a perturbation of no physical meaning; scene "
                      f"{scene.name!r} has no timestep_factor: {how}, or give --noise-runs 0.")


def plan_noise(scene: str, ref: Point, n: int) -> list[Point]:
    """The ``n`` noise runs of ``ref``: its parameters with the time step factor (or the
    step, :func:`noise_key`) x (1 + k 1e-5), k from :func:`noise_ks`; each run's folder is
    ``noise_`` + the usual name of its changes, its ``value`` is k. Checked against the
    parameter ranges.

    >>> [p.name for p in plan_noise("uniaxial", Point("base", {}, {}), 2)]
    ['noise_timestep_factor-1.00001', 'noise_timestep_factor-0.99999']
    """
    from ..scenes import get_scene

    sc = get_scene(scene)
    key = noise_key(sc, resolved_params(sc, ref.params, ref.name))
    v0 = float(resolved_params(sc, ref.params, ref.name)[key])
    pts = []
    for k in noise_ks(n):
        v = v0 * (1.0 + k * NOISE_STEP)
        params, changes = {**ref.params, key: v}, {**ref.changes, key: v}
        pt = Point("noise_" + folder_name(changes), params, changes, "noise", k)
        resolved_params(sc, params, f"noise run {pt.name}")  # in range (e.g. factor <= 10)
        pts.append(pt)
    if len({p.name for p in pts}) != len(pts):
        raise ConfigError(f"--noise-runs {n}: the perturbed values of {key} around {v0!r} give "
                          "the same folder name twice; give fewer noise runs.")
    return pts


def noise_floor(ref_value: Any, noise_values: Sequence[Any]) -> tuple[float | None,
                                                                      float | None]:
    """``(floor, std)`` of one metric: the largest ``|relative deviation|`` of the noise runs
    from the reference, and the sample standard deviation of the reference and the noise runs
    over ``|reference|``; ``(None, None)`` without a comparable value.

    >>> f, s = noise_floor(100.0, [101.0, 98.0]); round(f, 6), round(s, 6)
    (0.02, 0.015275)
    """
    devs = [d for d in (_rel(v, ref_value) for v in noise_values) if d is not None]
    if not devs:
        return None, None
    xs = [0.0, *devs]
    mean = sum(xs) / len(xs)
    return max(abs(d) for d in devs), math.sqrt(sum((x - mean) ** 2 for x in xs) / (len(xs) - 1))


# ----------------------------------------------------------------------------- zero limit

def _power_ratio(p: float, a: float, b: float) -> float:
    """``(r3^p - r2^p) / (r2^p - r1^p)`` with ``a = ln(r3/r2)``, ``b = ln(r2/r1)``."""
    if abs(p) < 1e-12:
        return a / b
    return math.exp(p * b) * math.expm1(p * a) / math.expm1(p * b)


def _solve_power(x: Sequence[float], q: float, lo: float = -20.0, hi: float = 50.0
                 ) -> float | None:
    """The p with ``(x3^p - x2^p) / (x2^p - x1^p) = q`` (increasing in p), by bisection;
    None when outside [lo, hi]."""
    a, b = math.log(x[2] / x[1]), math.log(x[1] / x[0])
    if not (_power_ratio(lo, a, b) <= q <= _power_ratio(hi, a, b)):
        return None
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _power_ratio(mid, a, b) < q:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def zero_limit(xs: Sequence[float], fs: Sequence[float], *, noise_floor: float | None = None,
               reference_value: float | None = None, key: str = "x") -> dict[str, Any]:
    """Richardson estimate of the ``x -> 0`` limit ``f0`` of ``f(x) = f0 + c x^p``.

    Through the three smallest ``xs`` (any spacing; ``p`` solved from the ratio of the two
    differences), or a straight line through two (``p = 1`` assumed). ``resolved`` is False,
    with the ``reason`` and no number, when a difference of neighbouring points is within
    ``noise_floor`` (relative to ``reference_value``, default the smallest x's value), the
    points are not monotone, ``p`` is outside :data:`P_RANGE`, or ``f0`` has another sign than
    the points. ``reference_error = (reference_value - f0) / |f0|``.

    >>> r = zero_limit([1, 2, 4], [3.0 + 0.5 * x**2 for x in (1, 2, 4)])
    >>> round(r["f0"], 9), round(r["p"], 6), r["method"]
    (3.0, 2.0, 'three points, p solved')
    >>> zero_limit([1, 2, 4], [3.0, 4.0, 3.5])["reason"]
    'not monotone in x: f = 3, 4, 3.5 at x = 1, 2, 4'
    """
    pts = sorted((float(x), float(f)) for x, f in zip(xs, fs, strict=True))[:3]
    x, f = [a for a, _ in pts], [b for _, b in pts]
    rec: dict[str, Any] = {"limit": f"{key} -> 0", "x": x, "f": f, "resolved": False,
                           "reason": None, "method": None, "f0": None, "p": None, "c": None,
                           "reference_error": None, "noise_floor": noise_floor,
                           "noise_checked": noise_floor is not None}

    def refuse(reason: str) -> dict[str, Any]:
        rec["reason"] = reason
        return rec

    if len(pts) < 2:
        return refuse(f"{len(pts)} complete point(s); the fit needs two or more")
    if not all(math.isfinite(v) for v in (*x, *f)) or x[0] <= 0 or len(set(x)) < len(x):
        return refuse(f"{key} values must be distinct and positive, values finite")
    ref = reference_value if reference_value is not None and math.isfinite(reference_value) \
        else None
    scale = abs(ref if ref else f[0])
    if scale == 0.0:
        return refuse("the reference value is 0: no relative error")
    diffs = [f[i + 1] - f[i] for i in range(len(f) - 1)]
    xs_text, fs_text = ", ".join(f"{v:g}" for v in x), ", ".join(f"{v:.4g}" for v in f)
    if noise_floor is not None:
        for i, d in enumerate(diffs):
            if abs(d) / scale <= noise_floor:
                return refuse(f"{key} {x[i]:g} and {x[i + 1]:g} differ by "
                              f"{100 * abs(d) / scale:.3g} %, within the noise floor "
                              f"{100 * noise_floor:.3g} %: the dependence on {key} is not "
                              "resolved above the noise")
    if len(pts) == 2:
        if diffs[0] == 0.0:
            return refuse(f"f is the same at {key} = {xs_text}: nothing to extrapolate")
        p, method = 1.0, "two points, p = 1 assumed (linear)"
    else:
        if diffs[0] == 0.0 or diffs[1] == 0.0 or (diffs[0] > 0) != (diffs[1] > 0):
            return refuse(f"not monotone in {key}: f = {fs_text} at {key} = {xs_text}")
        solved = _solve_power(x, diffs[1] / diffs[0])
        if solved is None or not (P_RANGE[0] <= solved <= P_RANGE[1]):
            got = "beyond [-20, 50]" if solved is None else f"{solved:.3g}"
            why = (" (not positive: the differences do not shrink towards the limit)"
                   if solved is not None and solved <= 0 else "")
            return refuse(f"the fitted power p = {got}{why} is outside "
                          f"[{P_RANGE[0]:g}, {P_RANGE[1]:g}] (f = {fs_text} at {key} = "
                          f"{xs_text})")
        p, method = solved, "three points, p solved"
    c = diffs[0] / (x[1] ** p - x[0] ** p)
    f0 = f[0] - c * x[0] ** p
    if f0 == 0.0 or (f0 > 0) != (f[0] > 0):
        return refuse(f"the extrapolated f0 = {f0:.4g} has another sign than the points "
                      f"(f = {fs_text} at {key} = {xs_text})")
    rec.update(resolved=True, method=method, f0=f0, p=p, c=c)
    if ref is not None:
        rec["reference_error"] = (ref - f0) / abs(f0)
    return rec


# ----------------------------------------------------------------------------- the study


def _rel(value: Any, ref: Any) -> float | None:
    try:
        v, r = float(value), float(ref)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(v) and math.isfinite(r)) or r == 0.0:
        return None
    return (v - r) / abs(r)
