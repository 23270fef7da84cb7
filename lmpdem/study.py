"""Studies over many runs: error against run time, and parameter sweeps with replicate seeds.

Pure Python over :func:`lmpdem.runner.run`; every study point is a normal run folder under the
study folder (``lmpdem status DIR`` lists them, ``lmpdem show DIR/POINT`` prints one), named
like the folders of ``lmpdem submit --sweep`` (``KEY-VALUE``), so a study can be written as
batch jobs (``write_only=True``), run on a cluster and summarised here afterwards
(``summarize_only=True``).

*Error against run time* (:func:`errortime`): each ladder varies one setting (e.g.
``rate_speedup``) while the others stay at the base values; the reference of a ladder is its
most expensive point (most atom-steps) unless one is named. For every point: wall time of the
LAMMPS run, atom-steps and atom-steps per second, and the relative deviation of each metric
(peak stress for ``uniaxial``, porosity for packing scenes) from the ladder's reference. The
recommended value of a ladder is the cheapest one for which it *and every more expensive
point* stay within the tolerance (5 %); the recommended setting combines the ladders'
recommendations, is run once more and compared to the most expensive run of the whole study.

*Sweeps* (:func:`sweep`): every combination of the varied values times ``seeds`` replicate
seeds; per combination the mean, standard deviation and 95 % confidence interval (Student t)
of each numeric result.

Example:
    >>> ladders = [parse_ladder("rate_speedup=1000,3000")]
    >>> ladders[0].values
    (1000, 3000)
    >>> st = errortime("uniaxial", ladders, {"diameter_m": 0.02, "height_m": 0.02},
    ...                out="runs/et")                                   # doctest: +SKIP
    >>> st.recommended                                                  # doctest: +SKIP
    {'rate_speedup': 3000}
"""

from __future__ import annotations

import csv
import hashlib
import io
import itertools
import json
import logging
import math
import re
import sys
import time
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

from .errors import ConfigError, EngineError, InputError, LmpdemError
from .runfolder import COMPLETE, MANIFEST, RunFolder, save_figure_atomic, write_atomic

log = logging.getLogger(__name__)

TOLERANCE = 0.05
DEFAULT_METRICS = {"uniaxial": ("peak_stress_Pa",), "triaxial": ("porosity",),
                   "biaxial": ("porosity",)}
FALLBACK_METRICS = ("peak_stress_Pa", "porosity")
SEED_KEYS = ("seed", "specimen_seed")
_LOOP = re.compile(r"^Loop time of \S+ on \d+ procs for (\d+) steps with (\d+) atoms", re.M)


# ----------------------------------------------------------------------------- input

def parse_value(raw: str) -> Any:
    """A command-line value read as TOML (numbers, booleans, quoted strings); else the text.

    >>> parse_value("1e3"), parse_value("AC-16"), parse_value("true")
    (1000.0, 'AC-16', True)
    """
    raw = raw.strip()
    try:
        return tomllib.loads(f"v = {raw}")["v"]
    except tomllib.TOMLDecodeError:
        return raw


def parse_overrides(pairs: Iterable[str], what: str = "--set") -> dict[str, Any]:
    """``KEY=VALUE`` pairs as a dict (values through :func:`parse_value`).

    >>> parse_overrides(["diameter_m=0.02", 'specimen="runs/s"'])
    {'diameter_m': 0.02, 'specimen': 'runs/s'}
    """
    out: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"{what} {pair!r} is not of the form KEY=VALUE.")
        key, raw = pair.split("=", 1)
        out[key.strip()] = parse_value(raw)
    return out


@dataclass(frozen=True)
class Ladder:
    """One setting and the values a study runs it at."""

    key: str
    values: tuple[Any, ...]


def parse_ladder(text: str, what: str = "--ladder", min_values: int = 2) -> Ladder:
    """``KEY=V1,V2,...`` as a :class:`Ladder`; rejects an empty or repeated list.

    >>> parse_ladder("mass_scale=1,10,100")
    Ladder(key='mass_scale', values=(1, 10, 100))
    """
    if "=" not in text:
        raise ConfigError(f"{what} {text!r} is not of the form KEY=V1,V2,...")
    key, raw = text.split("=", 1)
    key = key.strip()
    values = tuple(parse_value(v) for v in raw.split(",") if v.strip())
    if not key:
        raise ConfigError(f"{what} {text!r} names no parameter.")
    if len(values) < min_values:
        raise ConfigError(f"{what} {text!r} lists {len(values)} value(s); a study needs at "
                          f"least {min_values}.")
    if len(set(map(_fmt, values))) != len(values):
        raise ConfigError(f"{what} {text!r} repeats a value.")
    return Ladder(key, values)


def _fmt(v: Any) -> str:
    return f"{v:g}" if isinstance(v, float) else str(v)


def _folder_name(changes: dict[str, Any]) -> str:
    if not changes:
        return "base"
    name = "_".join(f"{k}-{_fmt(v)}" for k, v in changes.items())
    name = re.sub(r"[^\w.=+-]", "_", name)
    if len(name) > 80:
        name = name[:60] + "-" + hashlib.sha1(name.encode()).hexdigest()[:8]
    return name


def _check_keys(scene: Any, keys: Iterable[str], what: str) -> None:
    import dataclasses

    known = {f.name for f in dataclasses.fields(scene.Params)}
    for key in keys:
        if key not in known:
            raise ConfigError(f"{what} key {key!r} is not a parameter of scene {scene.name!r}; "
                              f"see `lmpdem params {scene.name}` (known: {', '.join(sorted(known))}).")


# ----------------------------------------------------------------------------- points

@dataclass
class Point:
    """One run of a study: its folder name, parameter overrides and what it varies."""

    name: str
    params: dict[str, Any]
    changes: dict[str, Any]
    ladder: str | None = None
    value: Any = None
    seed: int | None = None
    # filled after the run
    status: str = "pending"
    values: dict[str, Any] = field(default_factory=dict)
    wall_s: float = math.nan
    loop_s: float = math.nan
    steps: int = 0
    n_atoms: int = 0
    atom_steps: float = math.nan
    error: str = ""

    @property
    def atom_steps_per_s(self) -> float:
        return self.atom_steps / self.wall_s if self.wall_s and self.wall_s > 0 else math.nan

    def row(self, metrics: Sequence[str]) -> dict[str, Any]:
        """A flat record of the point (JSON/CSV)."""
        r: dict[str, Any] = {"folder": self.name, "ladder": self.ladder, "value": self.value,
                             "seed": self.seed, "changes": self.changes, "status": self.status,
                             "wall_s": self.wall_s, "lammps_loop_s": self.loop_s,
                             "steps": self.steps, "n_atoms": self.n_atoms,
                             "atom_steps": self.atom_steps,
                             "atom_steps_per_s": self.atom_steps_per_s, "error": self.error}
        for m in metrics:
            r[m] = self.values.get(m)
        for k in ("timestep_s", "inertial_number", "quasi_static", "post_peak_reached",
                  "warning"):
            if k in self.values:
                r[k] = self.values[k]
        return r


def _validate(scene: Any, params: dict[str, Any], where: str, prepare: bool) -> None:
    from .runner import make_params

    try:
        p = make_params(scene, params)
        if prepare:
            scene.prepare(p)
    except LmpdemError as exc:
        raise type(exc)(f"study point {where}: {exc}") from exc
    except (TypeError, ValueError) as exc:
        raise InputError(f"study point {where}: {exc}") from exc


def _sig(full: dict[str, Any]) -> str:
    """A run's identity: every parameter, numbers compared by value (1000 == 1000.0)."""
    return json.dumps({k: _fmt(v) for k, v in full.items()}, sort_keys=True)


def _resolved(scene: Any, params: dict[str, Any], where: str) -> dict[str, Any]:
    """All parameters of a point, defaults filled in (two points are the same run when equal)."""
    from .runner import make_params

    try:
        return make_params(scene, params).to_dict()
    except LmpdemError as exc:
        raise type(exc)(f"study point {where}: {exc}") from exc


def _loop_counts(log_path: Path) -> tuple[int, int, float]:
    """(steps, largest atom count, atom-steps) summed over the log's ``run`` commands."""
    try:
        text = log_path.read_text(errors="replace")
    except OSError:
        return 0, 0, math.nan
    steps = atoms = 0
    atom_steps = 0.0
    for n, m in _LOOP.findall(text):
        steps += int(n)
        atoms = max(atoms, int(m))
        atom_steps += int(n) * int(m)
    return steps, atoms, atom_steps


def _collect(point: Point, run_dir: Path) -> None:
    from .runner import Result

    res = Result.load(run_dir)
    point.values = res.values
    t = res.manifest.get("timings_s", {})
    point.wall_s = float(t.get("lammps", math.nan))
    point.loop_s = float(t.get("lammps_loop", math.nan))
    point.steps, point.n_atoms, point.atom_steps = _loop_counts(run_dir / "log.lammps")
    point.status = COMPLETE


def folder_status(run_dir: Path) -> str:
    """The status in ``run_dir``'s manifest (``"?"`` if it has none), ``"missing"`` without one."""
    if not (run_dir / MANIFEST).is_file():
        return "missing"
    return str(RunFolder.open(run_dir).manifest.get("status", "?"))


def run_points(scene: str, points: list[Point], out: str | Path, *, np: int = 1,
               reuse: bool = True, write_only: bool = False, summarize_only: bool = False,
               progress: bool | None = None, config: str | Path | None = None) -> list[Point]:
    """Run (or write, or only read back) every point into ``out/<point.name>``.

    A complete folder is read back instead of rerun when ``reuse``; a failed run (LAMMPS
    error, blow-up) is recorded in its point (``status``, ``error``) and the study goes on.
    """
    from tqdm import tqdm

    from . import runner

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    enabled = progress if progress is not None else sys.stderr.isatty()
    bar = tqdm(points, desc="study", unit="run", disable=not enabled)
    for pt in bar:
        bar.set_postfix_str(pt.name)
        run_dir = out / pt.name
        status = folder_status(run_dir)
        if status == COMPLETE and (reuse or summarize_only):
            _collect(pt, run_dir)
            log.info("%s: complete, read back", run_dir)
            continue
        if summarize_only:
            pt.status = status
            continue
        if write_only:
            runner.write_deck(scene, pt.params, out=run_dir, config=config, overwrite=True,
                              command=sys.argv)
            pt.status = "incomplete"
            continue
        t0 = time.perf_counter()
        try:
            runner.run(scene, pt.params, out=run_dir, config=config, np=np, overwrite=True,
                       progress=False, command=sys.argv)
        except (EngineError, InputError) as exc:
            pt.status = "failed"
            pt.error = str(exc)
            pt.wall_s = time.perf_counter() - t0
            log.warning("%s failed: %s", run_dir, str(exc).splitlines()[0])
            continue
        _collect(pt, run_dir)
        log.info("%s: %.1f s", pt.name, pt.wall_s)
    return points


# ----------------------------------------------------------------------------- errortime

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
    deviations: dict[str, dict[str, float]] = field(default_factory=dict)  # folder -> metric
    recommended: dict[str, Any] = field(default_factory=dict)
    recommended_estimate: dict[str, float] = field(default_factory=dict)
    verification: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    require_quasi_static: bool = True

    def to_dict(self) -> dict[str, Any]:
        rows = []
        for key in (lad.key for lad in self.ladders):
            for name, value in zip(self._ladder_names[key], self._ladder_values[key]):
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
    from .scenes import get_scene

    sc = get_scene(scene)
    base = dict(base or {})
    if not ladders:
        raise ConfigError("an error-against-run-time study needs at least one --ladder.")
    keys = [lad.key for lad in ladders]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"a ladder key is given twice: {', '.join(keys)}.")
    _check_keys(sc, keys, "--ladder")
    _check_keys(sc, base, "--set")
    base_full = _resolved(sc, base, "base")
    by_params: dict[str, Point] = {}
    names: dict[str, list[str]] = {}
    for lad in ladders:
        names[lad.key] = []
        for v in lad.values:
            params = {**base, lad.key: v}
            full = _resolved(sc, params, f"{lad.key} = {_fmt(v)}")
            changes = {k: val for k, val in full.items() if _fmt(base_full[k]) != _fmt(val)}
            sig = _sig(full)
            if sig not in by_params:
                _validate(sc, params, f"{lad.key} = {_fmt(v)}", prepare)
                by_params[sig] = Point(_folder_name(changes), params, changes, lad.key, v)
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

    >>> errortime("uniaxial", [Ladder("no_such_key", (1, 2))], out="runs/x")
    Traceback (most recent call last):
    ...
    lmpdem.errors.ConfigError: --ladder key 'no_such_key' is not a parameter of scene 'uniaxial'; ...
    """
    if not (0.0 < tolerance < 1.0):
        raise InputError(f"tolerance = {tolerance!r} is outside (0, 1); give e.g. 0.05 for 5 %.")
    reference = dict(reference or {})
    base = dict(base or {})
    for key, v in reference.items():
        lad = next((lad for lad in ladders if lad.key == key), None)
        if lad is None:
            raise ConfigError(f"--reference {key}={_fmt(v)}: {key!r} is not one of the ladders "
                              f"({', '.join(lad.key for lad in ladders)}).")
        if _fmt(v) not in map(_fmt, lad.values):
            raise ConfigError(f"--reference {key}={_fmt(v)} is not on the ladder "
                              f"{key}={','.join(map(_fmt, lad.values))}.")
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
        pts = [(st._by_name[n], v) for n, v in zip(st._ladder_names[key], lad.values)]
        ok = [(p, v) for p, v in pts if p.status == COMPLETE]
        failed = [f"{key}={_fmt(v)} ({p.status}: {p.error.splitlines()[0] if p.error else ''})"
                  for p, v in pts if p.status != COMPLETE]
        if failed:
            st.notes.append("not complete: " + "; ".join(failed))
        if not ok:
            continue
        if key in reference:
            ref = next(((p, v) for p, v in ok if _fmt(v) == _fmt(reference[key])), None)
            if ref is None:
                st.notes.append(f"reference {key}={_fmt(reference[key])} did not complete; "
                                "no deviations for this ladder")
                continue
        else:
            ref = max(ok, key=lambda pv: pv[0].atom_steps)
        st.references[key] = ref[0].name
        for p, v in ok:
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
                   if _fmt(st.recommended.get(k)) != _fmt(order[0])]
        if not movable:
            st.notes.append("the combined setting misses the tolerance even at the references")
            return
        worst = max(movable, key=lambda k: _chosen_deviation(st, k))
        order = [_fmt(v) for v in st._order[worst]]
        i = order.index(_fmt(st.recommended[worst]))
        st.recommended[worst] = st._order[worst][i - 1]
        st.notes.append(f"combined setting missed the tolerance ({_dev_text(dev)}); "
                        f"{worst} moved back to {_fmt(st.recommended[worst])}")


def _chosen_deviations(st: ErrorTimeStudy, key: str) -> dict[str, float | None]:
    """Deviations of the ladder point now recommended for ``key``."""
    values = [_fmt(v) for v in st._ladder_values[key]]
    name = st._ladder_names[key][values.index(_fmt(st.recommended[key]))]
    return st.deviations[f"{key}:{name}"]


def _chosen_deviation(st: ErrorTimeStudy, key: str) -> float:
    """Largest |deviation| of the ladder point now recommended for ``key``."""
    return max(abs(d or 0.0) for d in _chosen_deviations(st, key).values())


def _dev_text(dev: dict[str, float | None]) -> str:
    return ", ".join(f"{m} {100 * d:+.2f} %" if d is not None else f"{m} -"
                     for m, d in dev.items())


def _combined_point(st: ErrorTimeStudy, out: str | Path, *, np: int, reuse: bool,
                    progress: bool | None) -> Point:
    from .scenes import get_scene

    sc = get_scene(st.scene)
    params = {**st.base, **st.recommended}
    full = _resolved(sc, params, "recommended")
    sig = _sig(full)
    for p in st.points:
        if _sig(_resolved(sc, p.params, p.name)) == sig:
            if p.status == COMPLETE or p.name.startswith("recommended"):
                return p
    base_full = _resolved(sc, st.base, "base")
    changes = {k: v for k, v in full.items() if _fmt(base_full[k]) != _fmt(v)}
    pt = Point("recommended_" + _folder_name(changes), params, changes, None, None)
    _validate(sc, params, "recommended", True)
    run_points(st.scene, [pt], out, np=np, reuse=reuse, progress=progress)
    st.points.append(pt)
    st._by_name[pt.name] = pt
    return pt


def write_errortime(st: ErrorTimeStudy, out: str | Path, stem: str = "errortime") -> dict[str, Path]:
    """Write ``<stem>.json``, ``<stem>.csv`` and ``<stem>.png`` into ``out``."""
    out = Path(out)
    data = st.to_dict()
    paths = {"json": out / f"{stem}.json", "csv": out / f"{stem}.csv", "png": out / f"{stem}.png"}
    write_atomic(paths["json"], json.dumps(data, indent=2, default=_json_default) + "\n")
    write_atomic(paths["csv"], _csv(data["rows"], st.metrics))
    plot_errortime(st, paths["png"])
    return paths


def _json_default(o: Any) -> Any:
    if isinstance(o, float) and not math.isfinite(o):
        return None
    try:
        return float(o)
    except (TypeError, ValueError):
        return str(o)


def _csv(rows: list[dict[str, Any]], metrics: Sequence[str]) -> str:
    cols = ["ladder", "value", "folder", "status", "reference", "wall_s", "atom_steps",
            "atom_steps_per_s", "steps", "n_atoms", "timestep_s", *metrics,
            *[f"deviation_{m}" for m in metrics], "inertial_number", "quasi_static"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        flat = dict(r)
        for m in metrics:
            flat[f"deviation_{m}"] = (r.get("deviation") or {}).get(m)
        w.writerow(["" if flat.get(c) is None else (f"{flat[c]:.6g}" if isinstance(flat[c], float)
                                                     else flat[c]) for c in cols])
    return buf.getvalue()


def plot_errortime(st: ErrorTimeStudy, path: Path) -> None:
    """Deviation (%) against LAMMPS wall time, one panel per ladder, the tolerance band shaded."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = max(1, len(st.ladders))
    from matplotlib.ticker import NullFormatter

    fig, axes = plt.subplots(1, n, figsize=(max(6.0, 4.2 * n), 4.0), squeeze=False)
    for ax, lad in zip(axes[0], st.ladders):
        xs, ys, labels = [], [], []
        for name, v in zip(st._ladder_names[lad.key], lad.values):
            p = st._by_name[name]
            dev = st.deviations.get(f"{lad.key}:{name}", {}).get(st.metrics[0])
            if p.status != COMPLETE or dev is None:
                continue
            xs.append(p.wall_s)
            ys.append(100 * dev)
            labels.append(_fmt(v))
        ax.axhspan(-100 * st.tolerance, 100 * st.tolerance, color="0.9", zorder=0)
        ax.plot(xs, ys, "o-", color="k")
        for x, y, lab in zip(xs, ys, labels):
            mark = " *" if _fmt(st.recommended.get(lad.key)) == lab else ""
            ax.annotate(lab + mark, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=8)
        if xs and min(xs) > 0:
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())  # minor labels overlap on short spans
            ax.set_xticks(xs, [f"{x:.3g}" for x in xs])  # ticks at the measured run times
        ax.set_title(lad.key, fontsize=10)
        ax.set_xlabel("LAMMPS wall time (s)")
        ax.set_ylabel(f"deviation of {st.metrics[0]} (%)")
    fig.suptitle(f"{st.scene}: error against run time\n(grey band: +/-{100 * st.tolerance:g} %, "
                 "* recommended)", fontsize=10)
    fig.tight_layout()
    save_figure_atomic(fig, path)


def errortime_table(st: ErrorTimeStudy) -> str:
    """A plain-text table of the study (one line per ladder point)."""
    m0 = st.metrics
    head = f"{'ladder':<16} {'value':>8} {'status':<9} {'wall s':>8} {'atom-steps/s':>13} " + \
        " ".join(f"{m:>16} {'dev %':>7}" for m in m0)
    lines = [head, "-" * len(head)]
    for lad in st.ladders:
        for name, v in zip(st._ladder_names[lad.key], lad.values):
            p = st._by_name[name]
            ref = " (ref)" if st.references.get(lad.key) == name else ""
            rec = " <- recommended" if _fmt(st.recommended.get(lad.key)) == _fmt(v) else ""
            cells = []
            for m in m0:
                val = p.values.get(m)
                dev = st.deviations.get(f"{lad.key}:{name}", {}).get(m)
                cells.append(f"{_num(val):>16} {(f'{100 * dev:+.2f}' if dev is not None else '-'):>7}")
            lines.append(f"{lad.key:<16} {_fmt(v):>8} {p.status:<9} {_num(p.wall_s):>8} "
                         f"{_num(p.atom_steps_per_s):>13} " + " ".join(cells) + ref + rec)
    if st.recommended:
        lines.append(f"recommended (error <= {100 * st.tolerance:g} % per ladder): "
                     + ", ".join(f"{k}={_fmt(v)}" for k, v in st.recommended.items()))
        est = ", ".join(f"{m} {100 * d:.2f} %" for m, d in st.recommended_estimate.items())
        lines.append(f"  summed deviations of the chosen points: {est}")
    if st.verification:
        v = st.verification
        dev = ", ".join(f"{m} {100 * d:+.2f} %" if d is not None else f"{m} -"
                        for m, d in v["deviation"].items())
        lines.append(f"  verification run {v['folder']} ({v['status']}): {dev} against "
                     f"{v['reference_folder']}; {_num(v['wall_s'])} s, "
                     f"{_num(v['speedup_vs_reference'])}x fewer atom-steps")
    lines += [f"note: {n}" for n in st.notes]
    return "\n".join(lines)


def _num(x: Any) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    if not math.isfinite(x):
        return "-"
    return f"{x:.4g}"


# ----------------------------------------------------------------------------- sweep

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
    import dataclasses

    from .scenes import get_scene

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
    from .scenes import get_scene

    sc = get_scene(scene)
    base = dict(base or {})
    seed_list = list(range(1, seeds + 1)) if isinstance(seeds, int) else list(seeds)
    if isinstance(seeds, int) and (isinstance(seeds, bool) or seeds < 1):
        raise InputError(f"seeds = {seeds!r} is outside the allowed range [1, ...]; give 1 or more.")
    if not seed_list:
        raise InputError("a sweep needs at least one seed.")
    key = seed_key or seed_key_of(scene)
    _check_keys(sc, [v.key for v in vary] + [key], "--vary")
    _check_keys(sc, base, "--set")
    if key in [v.key for v in vary]:
        raise ConfigError(f"--vary {key} is the seed key; use --seeds instead.")
    points = []
    combos = list(itertools.product(*[v.values for v in vary])) if vary else [()]
    for combo in combos:
        changes = {v.key: c for v, c in zip(vary, combo)}
        for s in seed_list:
            params = {**base, **changes, key: s}
            name = _folder_name({**changes, key: s})
            _validate(sc, params, name, prepare and s == seed_list[0])
            points.append(Point(name, params, {**changes}, None, combo, s))
    return points, seed_list, key


def sweep(scene: str, vary: Sequence[Ladder], seeds: int | Sequence[int] = 5,
          base: dict[str, Any] | None = None, *, out: str | Path, seed_key: str | None = None,
          np: int = 1, reuse: bool = True, write_only: bool = False,
          summarize_only: bool = False, progress: bool | None = None) -> SweepStudy:
    """A parameter study with replicate seeds; statistics per combination of the varied values.

    >>> sweep("uniaxial", [parse_ladder("rate_speedup=1000,3000")], 3,
    ...       {"diameter_m": 0.02, "height_m": 0.02}, out="runs/sw")    # doctest: +SKIP
    """
    points, seed_list, key = plan_sweep(scene, vary, seeds, base, seed_key=seed_key,
                                        prepare=not summarize_only)
    run_points(scene, points, out, np=np, reuse=reuse, write_only=write_only,
               summarize_only=summarize_only, progress=progress)
    st = SweepStudy(scene, dict(base or {}), list(vary), seed_list, key, points)
    st.groups = summarize_groups(points, [v.key for v in vary])
    return st


def summarize_groups(points: Sequence[Point], keys: Sequence[str]) -> list[dict[str, Any]]:
    """Per combination of ``keys`` values: replicate statistics of every numeric result."""
    groups: dict[str, list[Point]] = {}
    for p in points:
        groups.setdefault(json.dumps([p.changes.get(k) for k in keys], default=str), []).append(p)
    out = []
    for sig, pts in groups.items():
        done = [p for p in pts if p.status == COMPLETE]
        names = sorted({k for p in done for k, v in p.values.items() if _is_num(v)})
        stats = {k: replicate_stats([p.values.get(k) for p in done if _is_num(p.values.get(k))])
                 for k in names}
        stats["wall_s"] = replicate_stats([p.wall_s for p in done])
        out.append({"setting": dict(zip(keys, json.loads(sig))), "runs": len(pts),
                    "complete": len(done), "seeds": [p.seed for p in done], "stats": stats})
    return out


def sweep_table(st: SweepStudy, metrics: Sequence[str] | None = None) -> str:
    """A plain-text table: one line per combination, mean +/- 95 % CI of each metric."""
    mets = list(metrics or default_metrics(st.scene, next(
        (p.values for p in st.points if p.status == COMPLETE), None)))
    lines = [f"{'setting':<32} {'n':>3} " + " ".join(f"{m + ' mean +/- CI95 (std)':>44}" for m in mets)]
    for g in st.groups:
        setting = ", ".join(f"{k}={_fmt(v)}" for k, v in g["setting"].items()) or "base"
        cells = []
        for m in mets:
            s = g["stats"].get(m, {})
            cells.append(f"{_num(s.get('mean')):>14} +/- {_num(s.get('ci95')):>10} "
                         f"({_num(s.get('std')):>10})")
        lines.append(f"{setting:<32} {g['complete']:>3} " + " ".join(f"{c:>44}" for c in cells))
    return "\n".join(lines)


def write_sweep(st: SweepStudy, out: str | Path, stem: str = "sweep",
                metrics: Sequence[str] | None = None) -> dict[str, Path]:
    """Write ``<stem>.json``, ``<stem>.csv`` (one line per run) and ``<stem>.png`` (error bars)."""
    out = Path(out)
    data = st.to_dict()
    mets = list(metrics or default_metrics(st.scene, next(
        (p.values for p in st.points if p.status == COMPLETE), None)))
    paths = {"json": out / f"{stem}.json", "csv": out / f"{stem}.csv", "png": out / f"{stem}.png"}
    write_atomic(paths["json"], json.dumps(data, indent=2, default=_json_default) + "\n")
    keys = [v.key for v in st.vary]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["folder", *keys, st.seed_key, "status", "wall_s", *mets])
    for p in st.points:
        w.writerow([p.name, *[p.changes.get(k) for k in keys], p.seed, p.status,
                    _num(p.wall_s), *[_num(p.values.get(m)) for m in mets]])
    write_atomic(paths["csv"], buf.getvalue())
    plot_sweep(st, paths["png"], mets[0])
    return paths


def plot_sweep(st: SweepStudy, path: Path, metric: str) -> None:
    """Mean and 95 % CI of ``metric`` for each combination (error bars)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels, means, cis, ns = [], [], [], []
    for g in st.groups:
        s = g["stats"].get(metric, {})
        if s.get("mean") is None:
            continue
        labels.append(", ".join(_fmt(v) for v in g["setting"].values()) or "base")
        means.append(s["mean"])
        cis.append(s["ci95"] or 0.0)
        ns.append(s["n"])
    fig, ax = plt.subplots(figsize=(max(4.0, 0.9 * len(labels) + 2), 3.6))
    ax.errorbar(range(len(means)), means, yerr=cis, fmt="o", color="k", capsize=4)
    for i, (m, n) in enumerate(zip(means, ns, strict=True)):  # runs behind each point
        ax.annotate(f"n={n}" + ("" if n > 1 else " (no CI)"), (i, m), textcoords="offset points",
                    xytext=(6, -3), fontsize=8)
    ax.set_xticks(range(len(labels)), labels, rotation=20, fontsize=8)
    ax.set_ylabel(f"{metric} (mean, 95 % CI)")
    ax.set_title(f"{st.scene}: {', '.join(v.key for v in st.vary) or 'replicates'} "
                 f"(seeds {', '.join(map(str, st.seeds))})", fontsize=10)
    fig.tight_layout()
    save_figure_atomic(fig, path)


def point_record(p: Point) -> dict[str, Any]:
    """The dataclass fields of a point as a dict (for scripts)."""
    return asdict(p)
