"""Parameter sweeps with replicate seeds: statistics over seeds per combination of settings.

Every combination of the varied values times ``seeds`` replicate seeds is a point
(:func:`plan_sweep`); per combination the mean, standard deviation and 95 % confidence
interval (Student t, :func:`replicate_stats`) of each numeric result
(:func:`summarize_groups`).

    >>> sweep("uniaxial", [parse_ladder("rate_speedup=1000,3000")], 3,
    ...       {"diameter_m": 0.02, "height_m": 0.02}, out="runs/sw")    # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..errors import ConfigError, InputError
from ..runfolder import COMPLETE
from .points import Ladder, Point, check_keys, folder_name, run_points, validate_point

SEED_KEYS = ("seed", "specimen_seed")


def t_quantile_975(dof: int) -> float:
    """Two-sided 95 % Student-t quantile for ``dof`` degrees of freedom.

    >>> round(t_quantile_975(2), 3)
    4.303
    """
    from scipy.stats import t

    return float(t.ppf(0.975, dof))


def replicate_stats(values: Sequence[float]) -> dict[str, Any]:
    """Mean, sample standard deviation and 95 % confidence half-width of the mean.

    >>> s = replicate_stats([1.0, 2.0, 3.0])
    >>> s["mean"], s["std"], round(s["ci95"], 3)
    (2.0, 1.0, 2.484)
    """
    xs = [float(v) for v in values if v is not None and math.isfinite(float(v))]
    n = len(xs)
    if n == 0:
        return {"n": 0, "mean": None, "std": None, "ci95": None, "values": []}
    mean = sum(xs) / n
    if n == 1:
        return {"n": 1, "mean": mean, "std": None, "ci95": None, "values": xs}
    std = math.sqrt(sum((x - mean) ** 2 for x in xs) / (n - 1))
    return {"n": n, "mean": mean, "std": std, "ci95": t_quantile_975(n - 1) * std / math.sqrt(n),
            "values": xs}


@dataclass
class SweepStudy:
    """Result of :func:`sweep`: the points and per-combination statistics."""

    scene: str
    base: dict[str, Any]
    vary: list[Ladder]
    seeds: list[int]
    seed_key: str
    points: list[Point]
    groups: list[dict[str, Any]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {"scene": self.scene, "base": self.base, "seed_key": self.seed_key,
                "seeds": self.seeds,
                "vary": [{"key": v.key, "values": list(v.values)} for v in self.vary],
                "groups": self.groups,
                "runs": [p.row(sorted({k for k, v in p.values.items() if _is_num(v)}))
                         for p in self.points]}


def _is_num(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def seed_key_of(scene: str) -> str:
    """The seed parameter of a scene (``seed`` or ``specimen_seed``)."""
    from ..scenes import get_scene

    sc = get_scene(scene)
    names = {f.name for f in dataclasses.fields(sc.Params)}
    for k in SEED_KEYS:
        if k in names:
            return k
    raise ConfigError(f"scene {scene!r} has no seed parameter ({' or '.join(SEED_KEYS)}); "
                      "give --seed-key.")


def plan_sweep(scene: str, vary: Sequence[Ladder], seeds: int | Sequence[int],
               base: dict[str, Any] | None = None, *, seed_key: str | None = None,
               prepare: bool = True) -> tuple[list[Point], list[int], str]:
    """Every combination of ``vary`` values x seeds as points, validated before any run."""
    from ..scenes import get_scene

    sc = get_scene(scene)
    base = dict(base or {})
    seed_list = list(range(1, seeds + 1)) if isinstance(seeds, int) else list(seeds)
    if isinstance(seeds, int) and (isinstance(seeds, bool) or seeds < 1):
        raise InputError(f"seeds = {seeds!r} is outside the allowed range [1, ...]; "
                         "give 1 or more.")
    if not seed_list:
        raise InputError("a sweep needs at least one seed.")
    key = seed_key or seed_key_of(scene)
    check_keys(sc, [v.key for v in vary] + [key], "--vary")
    check_keys(sc, base, "--set")
    if key in [v.key for v in vary]:
        raise ConfigError(f"--vary {key} is the seed key; use --seeds instead.")
    points = []
    combos = list(itertools.product(*[v.values for v in vary])) if vary else [()]
    for combo in combos:
        changes = {v.key: c for v, c in zip(vary, combo, strict=False)}
        for s in seed_list:
            params = {**base, **changes, key: s}
            name = folder_name({**changes, key: s})
            validate_point(sc, params, name, prepare and s == seed_list[0])
            points.append(Point(name, params, {**changes}, None, combo, s))
    return points, seed_list, key


def sweep(scene: str, vary: Sequence[Ladder], seeds: int | Sequence[int] = 5,
          base: dict[str, Any] | None = None, *, out: str | Path, seed_key: str | None = None,
          np: int = 1, reuse: bool = True, write_only: bool = False,
          summarize_only: bool = False, progress: bool | None = None,
          include_unfinished: bool = False) -> SweepStudy:
    """A parameter study with replicate seeds; statistics per combination of the varied values
    (runs that did not reach their stopping criterion left out unless ``include_unfinished``).

    >>> sweep("uniaxial", [parse_ladder("rate_speedup=1000,3000")], 3,
    ...       {"diameter_m": 0.02, "height_m": 0.02}, out="runs/sw")    # doctest: +SKIP
    """
    points, seed_list, key = plan_sweep(scene, vary, seeds, base, seed_key=seed_key,
                                        prepare=not summarize_only)
    run_points(scene, points, out, np=np, reuse=reuse, write_only=write_only,
               summarize_only=summarize_only, progress=progress)
    st = SweepStudy(scene, dict(base or {}), list(vary), seed_list, key, points)
    st.groups = summarize_groups(points, [v.key for v in vary],
                                 include_unfinished=include_unfinished)
    return st


def reached_stop(p: Point) -> bool:
    """Whether a complete run reached its scene's stopping criterion (a compression test its
    post-peak drop; a run without that criterion counts as reached)."""
    return bool(p.values.get("post_peak_reached", True))


def summarize_groups(points: Sequence[Point], keys: Sequence[str], *,
                     include_unfinished: bool = False) -> list[dict[str, Any]]:
    """Per combination of ``keys`` values: replicate statistics of every numeric result.

    A run that did not reach its stopping criterion (e.g. a compression test that ended at
    its strain cap before the post-peak drop: its "peak" is the cap's stress) is left out of
    the statistics and named in ``unfinished_seeds``, unless ``include_unfinished``."""
    groups: dict[str, list[Point]] = {}
    for p in points:
        groups.setdefault(json.dumps([p.changes.get(k) for k in keys], default=str), []).append(p)
    out = []
    for sig, pts in groups.items():
        complete = [p for p in pts if p.status == COMPLETE]
        unfinished = [p for p in complete if not reached_stop(p)]
        done = complete if include_unfinished else [p for p in complete if reached_stop(p)]
        names = sorted({k for p in done for k, v in p.values.items() if _is_num(v)})
        stats = {k: replicate_stats([p.values[k] for p in done if _is_num(p.values.get(k))])
                 for k in names}
        stats["wall_s"] = replicate_stats([p.wall_s for p in done])
        out.append({"setting": dict(zip(keys, json.loads(sig), strict=False)), "runs": len(pts),
                    "complete": len(complete), "in_statistics": len(done),
                    "seeds": [p.seed for p in done],
                    "unfinished_seeds": [p.seed for p in unfinished],
                    "unfinished_included": include_unfinished, "stats": stats})
    return out

