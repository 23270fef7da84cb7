"""Error against run time: ladders of one setting each, deviation from the ladder's reference.

Each ladder varies one setting (e.g. ``rate_speedup``) while the others stay at the base
values; the reference of a ladder is its most expensive point (most atom-steps) unless one is
named. For every point: wall time of the LAMMPS run, atom-steps and atom-steps per second, and
the relative deviation of each metric (peak stress for ``uniaxial``, porosity for packing
scenes) from the ladder's reference. The recommended value of a ladder is the cheapest one for
which it *and every more expensive point* stay within the tolerance (5 %); the recommended
setting combines the ladders' recommendations, is run once more and compared to the most
expensive run of the whole study (:func:`errortime`, verification).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, InputError
from ..runfolder import COMPLETE
from .points import (
    Ladder,
    Point,
    check_keys,
    fmt_value,
    folder_name,
    param_signature,
    resolved_params,
    run_points,
    validate_point,
)

TOLERANCE = 0.05
DEFAULT_METRICS = {"uniaxial": ("peak_stress_Pa",), "triaxial": ("porosity",),
                   "biaxial": ("porosity",)}
FALLBACK_METRICS = ("peak_stress_Pa", "porosity")


@dataclass
class ErrorTimeStudy:
    """Result of :func:`errortime`: the points, per-ladder references and recommendations."""

    scene: str
    base: dict[str, Any]
    ladders: list[Ladder]
    metrics: tuple[str, ...]
    tolerance: float
    points: list[Point]
    references: dict[str, str] = field(default_factory=dict)  # ladder key -> folder
    # "ladder:folder" -> metric -> relative deviation (None: not comparable)
    deviations: dict[str, dict[str, float | None]] = field(default_factory=dict)
    recommended: dict[str, Any] = field(default_factory=dict)
    recommended_estimate: dict[str, float] = field(default_factory=dict)
    verification: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    require_quasi_static: bool = True

    def to_dict(self) -> dict[str, Any]:
        rows = []
        for key in (lad.key for lad in self.ladders):
            for name, value in zip(self._ladder_names[key], self._ladder_values[key],
                                   strict=False):
                p = self._by_name[name]
                r = p.row(self.metrics)
                r.update(ladder=key, value=value, reference=(self.references.get(key) == name),
                         deviation={m: self.deviations.get(f"{key}:{name}", {}).get(m)
                                    for m in self.metrics})
                rows.append(r)
        return {"scene": self.scene, "base": self.base, "metrics": list(self.metrics),
                "tolerance": self.tolerance,
                "ladders": [{"key": lad.key, "values": list(lad.values)} for lad in self.ladders],
                "references": self.references, "rows": rows,
                "recommended": self.recommended,
                "recommended_estimated_deviation": self.recommended_estimate,
                "verification": self.verification, "notes": self.notes}

    def ladder_points(self, key: str) -> list[Point]:
        """The points of ladder ``key`` in the ladder's order (a point shared by two ladders,
        such as ``base``, appears in both)."""
        return [self._by_name[n] for n in self._ladder_names[key]]

    # set by errortime()
    _by_name: dict[str, Point] = field(default_factory=dict, repr=False)
    _ladder_names: dict[str, list[str]] = field(default_factory=dict, repr=False)
    _ladder_values: dict[str, list[Any]] = field(default_factory=dict, repr=False)
    _order: dict[str, list[Any]] = field(default_factory=dict, repr=False)  # costliest first


def plan_errortime(scene: str, ladders: Sequence[Ladder], base: dict[str, Any] | None = None,
                   *, prepare: bool = True) -> tuple[list[Point], dict[str, list[str]]]:
    """The distinct runs of the ladders (a point equal to another is run once), validated.

    Every point's parameters are checked against the scene (unknown key, out-of-range value,
    and the scene's own ``prepare`` checks when ``prepare``) before anything runs.
    """
    from ..scenes import get_scene

    sc = get_scene(scene)
    base = dict(base or {})
    if not ladders:
        raise ConfigError("an error-against-run-time study needs at least one --ladder.")
    keys = [lad.key for lad in ladders]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"a ladder key is given twice: {', '.join(keys)}.")
    check_keys(sc, keys, "--ladder")
    check_keys(sc, base, "--set")
    base_full = resolved_params(sc, base, "base")
    by_params: dict[str, Point] = {}
    names: dict[str, list[str]] = {}
    for lad in ladders:
        names[lad.key] = []
        for v in lad.values:
            params = {**base, lad.key: v}
            full = resolved_params(sc, params, f"{lad.key} = {fmt_value(v)}")
            changes = {k: val for k, val in full.items()
                       if fmt_value(base_full[k]) != fmt_value(val)}
            sig = param_signature(full)
            if sig not in by_params:
                validate_point(sc, params, f"{lad.key} = {fmt_value(v)}", prepare)
                by_params[sig] = Point(folder_name(changes), params, changes, lad.key, v)
            names[lad.key].append(by_params[sig].name)
    return list(by_params.values()), names


def default_metrics(scene: str, values: dict[str, Any] | None = None) -> tuple[str, ...]:
    """The metrics whose deviation a study reports for ``scene``."""
    if scene in DEFAULT_METRICS:
        return DEFAULT_METRICS[scene]
    found = tuple(m for m in FALLBACK_METRICS if values and m in values)
    return found or ("peak_stress_Pa",)


def errortime(scene: str, ladders: Sequence[Ladder], base: dict[str, Any] | None = None, *,
              out: str | Path, reference: dict[str, Any] | None = None,
              tolerance: float = TOLERANCE, metrics: Sequence[str] | None = None, np: int = 1,
              reuse: bool = True, verify: bool = True, write_only: bool = False,
              summarize_only: bool = False, progress: bool | None = None) -> ErrorTimeStudy:
    """Run the ladders, compare each point with its ladder's reference, recommend a setting.

    Args:
        ladders: one :class:`Ladder` per setting (others stay at ``base``).
        reference: ``{key: value}``: the reference point of that ladder (default: the point
            with the most atom-steps, i.e. the most expensive).
        tolerance: largest relative deviation of every metric accepted (0.05 = 5 %).
        verify: run the combined recommendation once and compare it with the most expensive
            run of the study.

    Raises:
        ConfigError / InputError: unknown key, empty ladder, value out of range, a reference
            value not on its ladder — before any run.

    >>> errortime("uniaxial", [Ladder("no_such_key", (1, 2))], out="runs/x")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    lmpdem.errors.ConfigError: --ladder key 'no_such_key' is not a parameter of scene ...
    """
    if not (0.0 < tolerance < 1.0):
        raise InputError(f"tolerance = {tolerance!r} is outside (0, 1); give e.g. 0.05 for 5 %.")
    reference = dict(reference or {})
    base = dict(base or {})
    for key, v in reference.items():
        lad = next((lad for lad in ladders if lad.key == key), None)
        if lad is None:
            raise ConfigError(f"--reference {key}={fmt_value(v)}: {key!r} is not one of the "
                              f"ladders ({', '.join(lad.key for lad in ladders)}).")
        if fmt_value(v) not in map(fmt_value, lad.values):
            raise ConfigError(f"--reference {key}={fmt_value(v)} is not on the ladder "
                              f"{key}={','.join(map(fmt_value, lad.values))}.")
    points, names = plan_errortime(scene, ladders, base, prepare=not summarize_only)
    run_points(scene, points, out, np=np, reuse=reuse, write_only=write_only,
               summarize_only=summarize_only, progress=progress)
    by_name = {p.name: p for p in points}
    done = [p for p in points if p.status == COMPLETE]
    mets = tuple(metrics) if metrics else default_metrics(scene, done[0].values if done else None)
    st = ErrorTimeStudy(scene, base, list(ladders), mets, tolerance, points,
                        _by_name=by_name, _ladder_names=names,
                        _ladder_values={lad.key: list(lad.values) for lad in ladders})
    if write_only:
        st.notes.append("decks written only; run the folders (e.g. `lmpdem submit`), then "
                        "summarise with summarize_only / --summarize-only")
        return st
    _analyse(st, reference)
    if verify and st.recommended and not summarize_only:
        _verify(st, out, np=np, reuse=reuse, progress=progress)
        st.recommended_estimate = {m: sum(abs(_chosen_deviations(st, k).get(m) or 0.0)
                                          for k in st.recommended) for m in st.metrics}
    return st


def _analyse(st: ErrorTimeStudy, reference: dict[str, Any]) -> None:
    for lad in st.ladders:
        key = lad.key
        pts = list(zip(st.ladder_points(key), lad.values, strict=False))
        ok = [(p, v) for p, v in pts if p.status == COMPLETE]
        failed = [f"{key}={fmt_value(v)} ({p.status}: {p.error.splitlines()[0] if p.error else ''})"
                  for p, v in pts if p.status != COMPLETE]
        if failed:
            st.notes.append("not complete: " + "; ".join(failed))
        if not ok:
            continue
        if key in reference:
            ref = next(((p, v) for p, v in ok if fmt_value(v) == fmt_value(reference[key])), None)
            if ref is None:
                st.notes.append(f"reference {key}={fmt_value(reference[key])} did not complete; "
                                "no deviations for this ladder")
                continue
        else:
            ref = max(ok, key=lambda pv: pv[0].atom_steps)
        st.references[key] = ref[0].name
        for p, _ in ok:
            st.deviations[f"{key}:{p.name}"] = {m: _rel(p.values.get(m), ref[0].values.get(m))
                                                for m in st.metrics}
        # cheapest value whose error and the error of every costlier point stay in tolerance
        ordered = sorted(ok, key=lambda pv: -pv[0].atom_steps)
        chosen = ref
        for p, v in ordered:
            if _acceptable(st, key, p):
                chosen = (p, v)
            else:
                break
        st._order[key] = [v for _, v in ordered]
        st.recommended[key] = chosen[1]
        for m in st.metrics:
            d = st.deviations[f"{key}:{chosen[0].name}"][m]
            st.recommended_estimate[m] = st.recommended_estimate.get(m, 0.0) + abs(d or 0.0)


def _acceptable(st: ErrorTimeStudy, key: str, p: Point) -> bool:
    """Within tolerance on every metric, and quasi-static when the scene reports it."""
    dev = st.deviations[f"{key}:{p.name}"]
    if not all(d is not None and abs(d) <= st.tolerance for d in dev.values()):
        return False
    return not (st.require_quasi_static and p.values.get("quasi_static") is False)


def _rel(value: Any, ref: Any) -> float | None:
    try:
        v, r = float(value), float(ref)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(v) and math.isfinite(r)) or r == 0.0:
        return None
    return (v - r) / abs(r)


def _verify(st: ErrorTimeStudy, out: str | Path, *, np: int, reuse: bool,
            progress: bool | None) -> None:
    """Run the combined recommendation; while it misses the tolerance, move the ladder whose
    chosen point deviates most one step towards its reference and run again."""
    done = [p for p in st.points if p.status == COMPLETE]
    ref = max(done, key=lambda p: p.atom_steps)
    tried: list[dict[str, Any]] = []
    for _ in range(sum(len(v) for v in st._order.values()) + 1):
        pt = _combined_point(st, out, np=np, reuse=reuse, progress=progress)
        dev = {m: _rel(pt.values.get(m), ref.values.get(m)) for m in st.metrics}
        ok = pt.status == COMPLETE and all(d is not None and abs(d) <= st.tolerance
                                           for d in dev.values()) and not (
            st.require_quasi_static and pt.values.get("quasi_static") is False)
        tried.append({"setting": dict(st.recommended), "folder": pt.name, "status": pt.status,
                      "deviation": dev, "quasi_static": pt.values.get("quasi_static"),
                      "within_tolerance": ok})
        st.verification = {
            "folder": pt.name, "setting": dict(st.recommended), "status": pt.status,
            "reference_folder": ref.name, "wall_s": pt.wall_s, "atom_steps": pt.atom_steps,
            "speedup_vs_reference": (ref.atom_steps / pt.atom_steps
                                     if pt.atom_steps and pt.atom_steps > 0 else None),
            "wall_speedup_vs_reference": (ref.wall_s / pt.wall_s
                                          if pt.wall_s and pt.wall_s > 0 else None),
            "deviation": dev, "values": {m: pt.values.get(m) for m in st.metrics},
            "within_tolerance": ok, "tried": tried}
        if ok:
            return
        movable = [k for k, order in st._order.items()
                   if fmt_value(st.recommended.get(k)) != fmt_value(order[0])]
        if not movable:
            st.notes.append("the combined setting misses the tolerance even at the references")
            return
        worst = max(movable, key=lambda k: _chosen_deviation(st, k))
        order = [fmt_value(v) for v in st._order[worst]]
        i = order.index(fmt_value(st.recommended[worst]))
        st.recommended[worst] = st._order[worst][i - 1]
        st.notes.append(f"combined setting missed the tolerance ({_dev_text(dev)}); "
                        f"{worst} moved back to {fmt_value(st.recommended[worst])}")


def _chosen_deviations(st: ErrorTimeStudy, key: str) -> dict[str, float | None]:
    """Deviations of the ladder point now recommended for ``key``."""
    values = [fmt_value(v) for v in st._ladder_values[key]]
    name = st._ladder_names[key][values.index(fmt_value(st.recommended[key]))]
    return st.deviations[f"{key}:{name}"]


def _chosen_deviation(st: ErrorTimeStudy, key: str) -> float:
    """Largest |deviation| of the ladder point now recommended for ``key``."""
    return max(abs(d or 0.0) for d in _chosen_deviations(st, key).values())


def _dev_text(dev: dict[str, float | None]) -> str:
    return ", ".join(f"{m} {100 * d:+.2f} %" if d is not None else f"{m} -"
                     for m, d in dev.items())


def _combined_point(st: ErrorTimeStudy, out: str | Path, *, np: int, reuse: bool,
                    progress: bool | None) -> Point:
    from ..scenes import get_scene

    sc = get_scene(st.scene)
    params = {**st.base, **st.recommended}
    full = resolved_params(sc, params, "recommended")
    sig = param_signature(full)
    for p in st.points:
        if param_signature(resolved_params(sc, p.params, p.name)) == sig:
            if p.status == COMPLETE or p.name.startswith("recommended"):
                return p
    base_full = resolved_params(sc, st.base, "base")
    changes = {k: v for k, v in full.items() if fmt_value(base_full[k]) != fmt_value(v)}
    pt = Point("recommended_" + folder_name(changes), params, changes, None, None)
    validate_point(sc, params, "recommended", True)
    run_points(st.scene, [pt], out, np=np, reuse=reuse, progress=progress)
    st.points.append(pt)
    st._by_name[pt.name] = pt
    return pt

