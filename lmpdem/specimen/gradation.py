"""Gradations: JTG F40-2004 dense-graded bands and user curves, checked on creation.

A gradation is a list of sieves (mm, descending) with the design % passing by mass and,
optionally, the specification band (lower/upper % passing) it is checked against. AC-16,
AC-20 and AC-25 are built in (docs/method.md section 1); their design curve is the middle of the
band. User curves come from TOML or CSV (:func:`load_gradation`).

Coarse sieve groups (4.75 mm and above, named by their lower sieve as in the shape
statistics) and the mass of each in a specimen (:func:`mass_targets`, with the densities it
assumes) are in :mod:`lmpdem.specimen.coarse`; their names are re-exported here.

>>> g = builtin("AC-20")
>>> g.passing_at(9.5)
61.0
>>> t = mass_targets(g)
>>> [round(x["mass_kg"] * 1e3) for x in t["groups"]][:2]
[361, 181]
"""

from __future__ import annotations

import csv
import logging
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..checks import check_number
from ..errors import InputError
from .coarse import (
    AGGREGATE_DENSITY_KG_M3,
    BINDER_DENSITY_KG_M3,
    COARSE_LIMIT_MM,
    COARSE_SIEVES_MM,
    coarse_groups,
    mass_targets,
)

log = logging.getLogger(__name__)

__all__ = [
    "Gradation", "BUILTIN", "OPTIMUM_ASPHALT_PCT", "COARSE_SIEVES_MM", "COARSE_LIMIT_MM",
    "AGGREGATE_DENSITY_KG_M3", "BINDER_DENSITY_KG_M3", "builtin", "load_gradation",
    "get_gradation", "coarse_groups", "mass_targets",
]

_SIEVES = (31.5, 26.5, 19.0, 16.0, 13.2, 9.5, 4.75, 2.36, 1.18, 0.6, 0.3, 0.15, 0.075)
_BANDS: dict[str, list[tuple[float, float] | None]] = {
    # JTG F40-2004 dense-graded bands (lower, upper % passing); None: sieve not used
    "AC-25": [(100, 100), (90, 100), (75, 90), (65, 83), (57, 76), (45, 65), (24, 52),
              (16, 42), (12, 33), (8, 24), (5, 17), (4, 13), (3, 7)],
    "AC-20": [None, (100, 100), (90, 100), (78, 92), (62, 80), (50, 72), (26, 56), (16, 44),
              (12, 33), (8, 24), (5, 17), (4, 13), (3, 7)],
    "AC-16": [None, None, (100, 100), (90, 100), (76, 92), (60, 80), (34, 62), (20, 48),
              (13, 36), (9, 26), (7, 18), (5, 14), (4, 8)],
}
#: Optimum asphalt content by mass of mixture, % (Marshall, docs/method.md section 1).
OPTIMUM_ASPHALT_PCT = {"AC-16": 5.1, "AC-20": 4.6, "AC-25": 4.0}


@dataclass(frozen=True)
class Gradation:
    """A grading curve: sieves (mm, descending), design % passing, optional band.

    Attributes:
        name: e.g. ``"AC-20"`` or the file stem of a user curve.
        sieves_mm: sieve openings, mm, strictly descending.
        passing_pct: design % passing by mass at each sieve.
        band_lo_pct, band_hi_pct: the specification band (same length) or ``None``.
        source: where it came from (built-in table or file path).
        asphalt_content_pct: the mixture's asphalt content by mass of mixture, if known.

    >>> builtin("AC-16").max_size_mm
    19.0
    """

    name: str
    sieves_mm: tuple[float, ...]
    passing_pct: tuple[float, ...]
    band_lo_pct: tuple[float, ...] | None = None
    band_hi_pct: tuple[float, ...] | None = None
    source: str = ""
    asphalt_content_pct: float | None = None

    def __post_init__(self) -> None:
        validate(self)

    @property
    def has_band(self) -> bool:
        """Whether a specification band is attached."""
        return self.band_lo_pct is not None

    @property
    def max_size_mm(self) -> float:
        """The smallest sieve that passes 100 % (the maximum aggregate size)."""
        full = [s for s, p in zip(self.sieves_mm, self.passing_pct, strict=True)
                if p >= 100.0 - 1e-9]
        return min(full)

    def passing_at(self, sieve_mm: float) -> float:
        """% passing at any sieve inside the curve's range (semi-log interpolation)."""
        s = float(sieve_mm)
        sv, pv = self.sieves_mm, self.passing_pct
        if s >= sv[0]:
            return 100.0 if pv[0] >= 100.0 - 1e-9 else _raise_range(self, s)
        for k in range(len(sv) - 1):
            hi, lo = sv[k], sv[k + 1]
            if math.isclose(s, hi, rel_tol=1e-9):
                return float(pv[k])
            if math.isclose(s, lo, rel_tol=1e-9):
                return float(pv[k + 1])
            if lo < s < hi:
                f = math.log(s / lo) / math.log(hi / lo)
                return float(pv[k + 1] + f * (pv[k] - pv[k + 1]))
        return _raise_range(self, s)

    def table(self) -> list[dict[str, Any]]:
        """Rows sieve / design / band, for reports."""
        rows = []
        for i, s in enumerate(self.sieves_mm):
            row: dict[str, Any] = {"sieve_mm": s, "passing_pct": self.passing_pct[i]}
            if self.has_band:
                row["band_pct"] = [self.band_lo_pct[i], self.band_hi_pct[i]]  # type: ignore[index]
            rows.append(row)
        return rows

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for the manifest."""
        return {"name": self.name, "source": self.source, "table": self.table(),
                "asphalt_content_pct": self.asphalt_content_pct}


def _raise_range(g: Gradation, s: float) -> float:
    raise InputError(
        f"sieve {s:g} mm is outside gradation {g.name!r} ({g.sieves_mm[-1]:g}-"
        f"{g.sieves_mm[0]:g} mm, from {g.source or 'the caller'}); give a curve that covers it.")


def validate(g: Gradation) -> None:
    """Check a gradation; every failure is an :class:`InputError` naming the value.

    Rules: at least two sieves; sieves positive and strictly descending; passing in
    [0, 100] and not increasing towards smaller sieves; the band (if any) of the same length,
    lower <= design <= upper; the curve reaches 100 % passing at some sieve (the maximum
    size) no larger than 31.5 mm (the largest group with shape statistics), and it reaches
    down to the coarse limit 4.75 mm.
    """
    where = f" in gradation {g.name!r}" + (f" ({g.source})" if g.source else "")
    sv, pv = g.sieves_mm, g.passing_pct
    if len(sv) < 2 or len(sv) != len(pv):
        raise InputError(f"gradation needs at least two sieves with one % passing each; got "
                         f"{len(sv)} sieves and {len(pv)} values{where}.")
    for s in sv:
        check_number("sieve_mm", s, lo=0.0, lo_open=True, unit="mm", source=where.strip())
    for k in range(len(sv) - 1):
        if not sv[k] > sv[k + 1]:
            raise InputError(f"sieves must be strictly descending: {sv[k]:g} mm is followed by "
                             f"{sv[k + 1]:g} mm{where}; list them from the largest down.")
    for s, p in zip(sv, pv, strict=True):
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p):
            raise InputError(f"% passing at {s:g} mm = {p!r}{where} is not a number.")
        if p > 100.0 + 1e-9:
            raise InputError(f"% passing at {s:g} mm = {p:g} %{where} is above 100 %; "
                             "allowed range [0, 100].")
        if p < 0.0:
            raise InputError(f"% passing at {s:g} mm = {p:g} %{where} is negative; "
                             "allowed range [0, 100].")
    for k in range(len(sv) - 1):
        if pv[k + 1] > pv[k] + 1e-9:
            raise InputError(
                f"gradation is not monotonic: {pv[k + 1]:g} % passing at {sv[k + 1]:g} mm is "
                f"more than {pv[k]:g} % at the larger sieve {sv[k]:g} mm{where}; % passing "
                "must not increase towards smaller sieves.")
    if pv[0] < 100.0 - 1e-9:
        raise InputError(
            f"gradation does not reach the coarse sieves: {pv[0]:g} % passes the largest sieve "
            f"{sv[0]:g} mm{where}, so the maximum size is unknown; add the sieve that passes "
            "100 %.")
    mx = min(s for s, p in zip(sv, pv, strict=True) if p >= 100.0 - 1e-9)
    if mx > COARSE_SIEVES_MM[0] + 1e-9:
        raise InputError(
            f"maximum size {mx:g} mm{where} is above 31.5 mm, the largest sieve with shape "
            "statistics (groups 4.75-31.5 mm); use a curve with 100 % passing at 31.5 mm or less.")
    if sv[-1] > COARSE_LIMIT_MM + 1e-9:
        raise InputError(
            f"gradation does not reach the coarse sieves: its smallest sieve is {sv[-1]:g} mm"
            f"{where}, above the coarse limit {COARSE_LIMIT_MM:g} mm; add the % passing at "
            f"{COARSE_LIMIT_MM:g} mm.")
    if mx <= COARSE_LIMIT_MM + 1e-9:
        raise InputError(f"maximum size {mx:g} mm{where} leaves no coarse aggregate "
                         f"(> {COARSE_LIMIT_MM:g} mm); a specimen needs coarse groups.")
    if (g.band_lo_pct is None) != (g.band_hi_pct is None):
        raise InputError(f"band needs both lower and upper % passing{where}.")
    if g.band_lo_pct is not None and g.band_hi_pct is not None:
        if len(g.band_lo_pct) != len(sv) or len(g.band_hi_pct) != len(sv):
            raise InputError(f"band has {len(g.band_lo_pct)}/{len(g.band_hi_pct)} values for "
                             f"{len(sv)} sieves{where}; give one lower and upper per sieve.")
        for s, lo, p, hi in zip(sv, g.band_lo_pct, pv, g.band_hi_pct, strict=True):
            if not (lo - 1e-9 <= p <= hi + 1e-9):
                raise InputError(f"design % passing at {s:g} mm = {p:g} % is outside its band "
                                 f"[{lo:g}, {hi:g}] %{where}.")
    if g.asphalt_content_pct is not None:
        check_number("asphalt_content_pct", g.asphalt_content_pct, lo=0.0, hi=20.0,
                     lo_open=True, unit="%", source=where.strip())


def builtin(name: str) -> Gradation:
    """A built-in JTG F40-2004 gradation (``AC-16``, ``AC-20``, ``AC-25``), band middle as design.

    >>> builtin("AC-25").passing_at(26.5)
    95.0
    """
    key = name.upper().replace("_", "-")
    if key not in _BANDS:
        raise InputError(f"gradation = {name!r} is not built in; choose one of "
                         f"{', '.join(_BANDS)} or give a TOML/CSV file.")
    rows = [(s, b) for s, b in zip(_SIEVES, _BANDS[key], strict=True) if b is not None]
    return Gradation(
        name=key,
        sieves_mm=tuple(s for s, _ in rows),
        passing_pct=tuple(0.5 * (b[0] + b[1]) for _, b in rows),
        band_lo_pct=tuple(float(b[0]) for _, b in rows),
        band_hi_pct=tuple(float(b[1]) for _, b in rows),
        source="JTG F40-2004 dense-graded band (docs/method.md section 1); design = band middle",
        asphalt_content_pct=OPTIMUM_ASPHALT_PCT[key],
    )


BUILTIN = tuple(_BANDS)


def load_gradation(path: str | Path) -> Gradation:
    """A user gradation from TOML or CSV.

    TOML: ``name`` (optional), ``sieves_mm = [...]``, ``passing_pct = [...]`` and optionally
    ``band_lo_pct``, ``band_hi_pct``, ``asphalt_content_pct``. CSV: a header with
    ``sieve_mm,passing_pct`` and optionally ``band_lo_pct,band_hi_pct``; one row per sieve.
    Rows may come in any order; they are sorted from the largest sieve down.

    >>> import tempfile, pathlib
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "g.csv"
    >>> _ = p.write_text("sieve_mm,passing_pct\\n19,100\\n9.5,60\\n4.75,40\\n")
    >>> load_gradation(p).max_size_mm
    19.0
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"gradation file {p} does not exist; give a .toml or .csv file or "
                         f"one of {', '.join(BUILTIN)}.")
    cols: dict[str, list[Any]]  # column name -> values, one per sieve
    if p.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(p.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise InputError(f"gradation file {p} is not valid TOML: {exc}.") from None
        unknown = set(data) - {"name", "sieves_mm", "passing_pct", "band_lo_pct", "band_hi_pct",
                               "asphalt_content_pct"}
        if unknown:
            raise InputError(f"unknown key(s) {sorted(unknown)} in gradation file {p}.")
        for k in ("sieves_mm", "passing_pct"):
            if k not in data:
                raise InputError(f"gradation file {p} lacks {k!r} (a list of numbers).")
        cols = {k: list(data[k]) for k in ("sieves_mm", "passing_pct", "band_lo_pct",
                                          "band_hi_pct") if k in data}
        name, ac = str(data.get("name", p.stem)), data.get("asphalt_content_pct")
    elif p.suffix.lower() == ".csv":
        with open(p, newline="") as fh:
            rows = list(csv.DictReader(fh))
        if not rows or not {"sieve_mm", "passing_pct"} <= set(rows[0]):
            raise InputError(f"gradation file {p} needs a header with sieve_mm,passing_pct "
                             "(optionally band_lo_pct,band_hi_pct).")
        cols = {}
        keys = [("sieve_mm", "sieves_mm"), ("passing_pct", "passing_pct"),
                ("band_lo_pct", "band_lo_pct"), ("band_hi_pct", "band_hi_pct")]
        for src, dst in keys:
            if src in rows[0]:
                try:
                    cols[dst] = [float(r[src]) for r in rows]
                except (TypeError, ValueError):
                    bad = next(r[src] for r in rows if not _is_float(r[src]))
                    raise InputError(f"{src} = {bad!r} in {p} is not a number.") from None
        name, ac = p.stem, None
    else:
        raise InputError(f"gradation file {p} must end in .toml or .csv.")
    n = len(cols["sieves_mm"])
    if any(len(v) != n for v in cols.values()):
        raise InputError(f"gradation file {p}: the columns have different lengths.")
    order = sorted(range(n), key=lambda i: -float(cols["sieves_mm"][i]))
    pick = {k: tuple(v[i] for i in order) for k, v in cols.items()}
    return Gradation(name=name, sieves_mm=pick["sieves_mm"], passing_pct=pick["passing_pct"],
                     band_lo_pct=pick.get("band_lo_pct"), band_hi_pct=pick.get("band_hi_pct"),
                     source=str(p), asphalt_content_pct=ac)


def _is_float(x: Any) -> bool:
    try:
        float(x)
        return True
    except (TypeError, ValueError):
        return False


def get_gradation(spec: str | Path | Gradation) -> Gradation:
    """A built-in name, a file path, or a :class:`Gradation` as it is."""
    if isinstance(spec, Gradation):
        return spec
    s = str(spec)
    if s.upper().replace("_", "-") in _BANDS:
        return builtin(s)
    return load_gradation(s)
