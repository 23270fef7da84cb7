"""Error against run time: ladders of one setting each, deviation from the ladder's reference.

Each ladder varies one setting (e.g. ``rate_speedup``) while the others stay at the base
values; the reference of a ladder is its most expensive point (most atom-steps) unless one is
named. For every point: wall time of the LAMMPS run, atom-steps and atom-steps per second, and
the relative deviation of each metric (peak stress for ``uniaxial``, porosity for packing
scenes) from the ladder's reference.

Recommendation. A point is acceptable when on every metric its deviation is within the
tolerance (5 %) and it is quasi-static when the scene reports it; the recommended value of a
ladder is the cheapest one for which it *and every more expensive point* are acceptable. The
recommended setting combines the ladders' recommendations, is run once more and compared with
the most expensive run of the whole study by the same rule (:func:`errortime`, verification).
The noise floor does not widen the tolerance: a point within it (``|dev| <= floor``) is
marked indistinguishable from the reference, and when a floor exceeds the tolerance a note
says the test cannot resolve the tolerance (more noise runs or replicate seeds are needed);
accepting such points would recommend the cheapest setting exactly when the test says least.

The noise floor and the zero limit are :mod:`lmpdem.study.convergence`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, InputError
from ..runfolder import COMPLETE
from .convergence import (
    MAX_NOISE_RUNS,
    NOISE_RUNS,
    ZERO_LIMIT_KEYS,
    NoiseFloor,
    _rel,
    noise_key,
    plan_noise,
    zero_limit,
)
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
    noise_runs: int = 0
    noise: dict[str, NoiseFloor] = field(default_factory=dict)  # ladder key -> its reference's
    # ladder key -> metric -> zero_limit() record (ladders over ZERO_LIMIT_KEYS)
    zero_limits: dict[str, dict[str, dict[str, Any]]] = field(default_factory=dict)

    def floor_of(self, key: str, metric: str) -> float | None:
        """The noise floor of ``metric`` on ladder ``key`` (None: not measured)."""
        nf = self.noise.get(key)
        return nf.floor.get(metric) if nf is not None else None

    def within_noise(self, key: str, name: str, metric: str) -> bool | None:
        """``|deviation| <= noise floor`` of point ``name`` on ladder ``key`` (None: unknown)."""
        d = self.deviations.get(f"{key}:{name}", {}).get(metric)
        f = self.floor_of(key, metric)
        return None if d is None or f is None else abs(d) <= f

    def deviation_over_noise(self, key: str, name: str, metric: str) -> float | None:
        """``|deviation| / noise floor`` (None: unknown, or a floor of 0)."""
        d = self.deviations.get(f"{key}:{name}", {}).get(metric)
        f = self.floor_of(key, metric)
        return None if d is None or not f else abs(d) / f

    def to_dict(self) -> dict[str, Any]:
        rows = []
        for key in (lad.key for lad in self.ladders):
            for name, value in zip(self._ladder_names[key], self._ladder_values[key],
                                   strict=False):
                p = self._by_name[name]
                r = p.row(self.metrics)
                r.update(ladder=key, value=value, reference=(self.references.get(key) == name),
                         deviation={m: self.deviations.get(f"{key}:{name}", {}).get(m)
                                    for m in self.metrics},
                         noise_floor={m: self.floor_of(key, m) for m in self.metrics},
                         deviation_over_noise={m: self.deviation_over_noise(key, name, m)
                                               for m in self.metrics},
                         within_noise={m: self.within_noise(key, name, m)
                                       for m in self.metrics})
                rows.append(r)
        return {"scene": self.scene, "base": self.base, "metrics": list(self.metrics),
                "tolerance": self.tolerance,
                "ladders": [{"key": lad.key, "values": list(lad.values)} for lad in self.ladders],
                "references": self.references, "rows": rows,
                "noise_runs": self.noise_runs,
                "noise": {k: nf.to_dict(self.metrics) for k, nf in self.noise.items()},
                "zero_limit": self.zero_limits,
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
              noise_runs: int = NOISE_RUNS, reuse: bool = True, verify: bool = True,
              write_only: bool = False, summarize_only: bool = False,
              progress: bool | None = None) -> ErrorTimeStudy:
    """Run the ladders, compare each point with its ladder's reference, recommend a setting.

    Args:
        ladders: one :class:`Ladder` per setting (others stay at ``base``).
        reference: ``{key: value}``: the reference point of that ladder (default: the point
            with the most atom-steps, i.e. the most expensive).
        tolerance: largest relative deviation of every metric accepted (0.05 = 5 %).
        noise_runs: extra runs of each ladder's reference with the time step factor x
            (1 + k 1e-5) (:func:`plan_noise`), after the ladder; their spread is the noise
            floor. 0: none. With ``write_only`` they are written for the ladders whose
            reference is known (named, or every point of the ladder complete already).
        verify: run the combined recommendation once and compare it with the most expensive
            run of the study.

    Raises:
        ConfigError / InputError: unknown key, empty ladder, value out of range, a reference
            value not on its ladder, noise runs the scene cannot perturb — before any run.

    >>> errortime("uniaxial", [Ladder("no_such_key", (1, 2))], out="runs/x")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    lmpdem.errors.ConfigError: --ladder key 'no_such_key' is not a parameter of scene ...
    """
    if not (0.0 < tolerance < 1.0):
        raise InputError(f"tolerance = {tolerance!r} is outside (0, 1); give e.g. 0.05 for 5 %.")
    if isinstance(noise_runs, bool) or not isinstance(noise_runs, int) or not (
            0 <= noise_runs <= MAX_NOISE_RUNS):
        raise InputError(f"noise_runs (--noise-runs) = {noise_runs!r} is outside the allowed "
                         f"range [0, {MAX_NOISE_RUNS}]; give e.g. 2, or 0 for no noise floor.")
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
    if noise_runs:  # any point may be a reference; cheap checks, before the scene's prepare()
        from ..scenes import get_scene

        check_keys(get_scene(scene), [lad.key for lad in ladders], "--ladder")
        check_keys(get_scene(scene), base, "--set")
    for lad in ladders if noise_runs else ():
        for v in lad.values:
            plan_noise(scene, Point(f"{lad.key}-{fmt_value(v)}", {**base, lad.key: v}, {}),
                       noise_runs)
    points, names = plan_errortime(scene, ladders, base, prepare=not summarize_only)
    run_points(scene, points, out, np=np, reuse=reuse, write_only=write_only,
               summarize_only=summarize_only, progress=progress)
    by_name = {p.name: p for p in points}
    done = [p for p in points if p.status == COMPLETE]
    mets = tuple(metrics) if metrics else default_metrics(scene, done[0].values if done else None)
    st = ErrorTimeStudy(scene, base, list(ladders), mets, tolerance, points,
                        noise_runs=noise_runs, _by_name=by_name, _ladder_names=names,
                        _ladder_values={lad.key: list(lad.values) for lad in ladders})
    run = dict(np=np, reuse=reuse, write_only=write_only, summarize_only=summarize_only,
               progress=progress)
    if write_only:
        if noise_runs:
            _noise(st, _known_references(st, reference), out, **run)
        st.notes.append("decks written only; run the folders (e.g. `lmpdem submit`), then "
                        "summarise with summarize_only / --summarize-only")
        return st
    _analyse(st, reference)
    if noise_runs:
        _noise(st, {k: by_name[n] for k, n in st.references.items()}, out, **run)
    _recommend(st)
    _zero_limits(st)
    if verify and st.recommended and not summarize_only:
        _verify(st, out, np=np, reuse=reuse, progress=progress)
        st.recommended_estimate = {m: sum(abs(_chosen_deviations(st, k).get(m) or 0.0)
                                          for k in st.recommended) for m in st.metrics}
    return st


def _known_references(st: ErrorTimeStudy, reference: dict[str, Any]) -> dict[str, Point]:
    """Before the runs (``write_only``): the references known already: named ones, and the
    costliest point of a ladder whose points are all complete; a note for the others."""
    refs: dict[str, Point] = {}
    for lad in st.ladders:
        pts = list(zip(st.ladder_points(lad.key), lad.values, strict=False))
        if lad.key in reference:
            refs[lad.key] = next(p for p, v in pts if fmt_value(v) == fmt_value(reference[lad.key]))
        elif all(p.status == COMPLETE for p, _ in pts):
            refs[lad.key] = max((p for p, _ in pts), key=lambda p: p.atom_steps)
        else:
            st.notes.append(f"noise runs of ladder {lad.key} not written: its reference (the "
                            "most expensive point) is known once its points ran; write again "
                            f"after they ran, or name it with --reference {lad.key}=V")
    return refs


def _noise(st: ErrorTimeStudy, refs: dict[str, Point], out: str | Path, **run: Any) -> None:
    """Plan, run (or write, or read back) the noise runs of each distinct reference in
    ``refs`` and measure their noise floor (once per reference shared by ladders)."""
    from ..scenes import get_scene

    by_ref: dict[str, NoiseFloor] = {}
    for key, ref in refs.items():
        if ref.name not in by_ref:
            runs = plan_noise(st.scene, ref, st.noise_runs)
            run_points(st.scene, runs, out, **run)
            sc = get_scene(st.scene)
            nf = NoiseFloor(ref.name, noise_key(sc, resolved_params(sc, ref.params, ref.name)),
                            runs)
            if not run.get("write_only"):
                nf.measure(ref, st.metrics)
                bad = [f"{p.name} ({p.status}{': ' + p.error.splitlines()[0] if p.error else ''})"
                       for p in runs if p.status != COMPLETE]
                if bad:
                    st.notes.append(f"noise runs of {ref.name} not complete: " + "; ".join(bad))
            by_ref[ref.name] = nf
        st.noise[key] = by_ref[ref.name]
    for key, nf in st.noise.items():
        for m, f in nf.floor.items():
            if f is None:
                st.notes.append(f"noise floor of {m} on ladder {key} not measured")
            elif f > st.tolerance:
                st.notes.append(f"the noise floor of {m} on ladder {key} ({100 * f:.3g} %) "
                                f"exceeds the tolerance ({100 * st.tolerance:g} %): the test "
                                "cannot resolve the tolerance (its recommendation rests on the "
                                "tolerance alone; more noise runs or replicate seeds are needed)")


def _analyse(st: ErrorTimeStudy, reference: dict[str, Any]) -> None:
    """Each ladder's reference and every point's deviation from it."""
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
        st._order[key] = [v for _, v in sorted(ok, key=lambda pv: -pv[0].atom_steps)]


def _recommend(st: ErrorTimeStudy) -> None:
    """Per ladder: the cheapest value whose point and every costlier point are acceptable."""
    for lad in st.ladders:
        key = lad.key
        if key not in st.references:
            continue
        by_value = {fmt_value(v): p for p, v in zip(st.ladder_points(key), lad.values,
                                                     strict=False)}
        chosen = next(v for v in lad.values if by_value[fmt_value(v)].name == st.references[key])
        for v in st._order[key]:  # costliest first
            if _acceptable(st, key, by_value[fmt_value(v)]):
                chosen = v
            else:
                break
        st.recommended[key] = chosen
        for m in st.metrics:
            d = st.deviations[f"{key}:{by_value[fmt_value(chosen)].name}"][m]
            st.recommended_estimate[m] = st.recommended_estimate.get(m, 0.0) + abs(d or 0.0)


def _zero_limits(st: ErrorTimeStudy) -> None:
    """The zero limit of every metric on the ladders over :data:`ZERO_LIMIT_KEYS`."""
    for lad in st.ladders:
        if lad.key not in ZERO_LIMIT_KEYS or lad.key not in st.references:
            continue
        ref = st._by_name[st.references[lad.key]]
        pts = [(float(v), p) for p, v in zip(st.ladder_points(lad.key), lad.values, strict=False)
               if p.status == COMPLETE and isinstance(v, (int, float)) and not isinstance(v, bool)]
        recs = {}
        for m in st.metrics:
            xy = [(x, float(p.values[m])) for x, p in pts if _finite(p.values.get(m))]
            rv: Any = ref.values.get(m)
            recs[m] = zero_limit([x for x, _ in xy], [y for _, y in xy],
                                 noise_floor=st.floor_of(lad.key, m),
                                 reference_value=float(rv) if _finite(rv) else None, key=lad.key)
        st.zero_limits[lad.key] = recs


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _within(dev: dict[str, float | None], tolerance: float) -> bool:
    """Every metric within the tolerance."""
    return all(d is not None and abs(d) <= tolerance for d in dev.values())


def _acceptable(st: ErrorTimeStudy, key: str, p: Point) -> bool:
    """Within tolerance on every metric, and quasi-static when the scene reports it."""
    if not _within(st.deviations[f"{key}:{p.name}"], st.tolerance):
        return False
    return not (st.require_quasi_static and p.values.get("quasi_static") is False)


def _verify(st: ErrorTimeStudy, out: str | Path, *, np: int, reuse: bool,
            progress: bool | None) -> None:
    """Run the combined recommendation; while it misses the tolerance, move the ladder whose
    chosen point deviates most one step towards its reference and run again."""
    done = [p for p in st.points if p.status == COMPLETE]
    ref = max(done, key=lambda p: p.atom_steps)
    # the noise floor of that run, when it is a ladder's reference with noise runs
    nf = next((nf for nf in st.noise.values() if nf.reference == ref.name), None)
    floors = dict(nf.floor) if nf is not None else {}
    tried: list[dict[str, Any]] = []
    for _ in range(sum(len(v) for v in st._order.values()) + 1):
        pt = _combined_point(st, out, np=np, reuse=reuse, progress=progress)
        dev = {m: _rel(pt.values.get(m), ref.values.get(m)) for m in st.metrics}
        ok = pt.status == COMPLETE and _within(dev, st.tolerance) and not (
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
            "noise_floor": floors, "within_tolerance": ok, "tried": tried}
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

