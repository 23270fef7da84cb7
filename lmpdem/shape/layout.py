"""The inputs of a batch: the photos folder and its sieve groups, the sieve map and the
thickness table.

Layout: ``PHOTOS_DIR/<sieve>/*.png`` with one subfolder per sieve group, its name the lower
sieve in mm, optionally with the upper one (``4.75``, ``4.75mm``, ``4.75-9.5``,
``9.5_13.2mm``); or any layout with a CSV (``image,lower_mm[,upper_mm]``, image paths
relative to PHOTOS_DIR) given as ``sieve_map``.

A thickness table is a CSV ``image,particle,thickness_mm`` (``image`` the file name or the path
relative to PHOTOS_DIR; ``particle`` the 1-based number of :mod:`lmpdem.shape.segment`);
:mod:`lmpdem.shape.batch` says how thickness is used.

>>> parse_sieve_name("9.5_13.2mm")
(9.5, 13.2)
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import InputError
from .image import list_images

__all__ = ["STANDARD_SIEVES_MM", "parse_sieve_name", "PhotoJob", "discover",
           "read_thickness_table"]

#: Standard sieves (mm) of the method; a group's upper sieve defaults to the next one.
STANDARD_SIEVES_MM = (4.75, 9.5, 13.2, 16.0, 19.0, 26.5, 31.5)

_NUM = r"(\d+(?:[.,]\d+)?)"
_SIEVE_RE = re.compile(rf"^\s*{_NUM}\s*(?:mm)?\s*(?:[-_~ ]+\s*{_NUM}\s*(?:mm)?)?\s*$", re.I)


def parse_sieve_name(name: str, *, source: str | None = None) -> tuple[float, float | None]:
    """Sieve folder name -> (lower_mm, upper_mm or None).

    >>> parse_sieve_name("4.75-9.5mm")
    (4.75, 9.5)
    >>> parse_sieve_name("13.2")
    (13.2, 16.0)
    """
    m = _SIEVE_RE.match(name)
    where = f" ({source})" if source else ""
    if not m:
        raise InputError(
            f"sieve folder name {name!r}{where} is not a sieve size; name it by its lower "
            "sieve in mm, e.g. '9.5' or '9.5-13.2', or give a --sieve-map CSV."
        )
    lo = float(m.group(1).replace(",", "."))
    hi = float(m.group(2).replace(",", ".")) if m.group(2) else None
    if not lo > 0 or (hi is not None and not hi > lo):
        raise InputError(
            f"sieve folder name {name!r}{where}: sizes must satisfy 0 < lower < upper."
        )
    if hi is None:
        bigger = [s for s in STANDARD_SIEVES_MM if s > lo + 1e-9]
        if any(abs(s - lo) < 1e-9 for s in STANDARD_SIEVES_MM) and bigger:
            hi = bigger[0]
    return lo, hi


@dataclass(frozen=True)
class PhotoJob:
    """One photo with its sieve group."""

    path: Path
    rel: str
    lower_mm: float
    upper_mm: float | None


def discover(photos_dir: str | Path, sieve_map: str | Path | None = None) -> list[PhotoJob]:
    """List the photos of a batch with their sieve groups (module docstring)."""
    root = Path(photos_dir)
    if not root.exists():
        raise InputError(f"photos folder {root} does not exist.")
    if not root.is_dir():
        raise InputError(f"photos folder {root} is not a folder.")
    jobs: list[PhotoJob] = []
    if sieve_map is not None:
        for rec in _read_csv(Path(sieve_map), ("image", "lower_mm")):
            lo = _csv_float(rec, "lower_mm", sieve_map)
            hi = _csv_float(rec, "upper_mm", sieve_map) if rec.get("upper_mm") else None
            p = root / rec["image"]
            jobs.append(PhotoJob(p, rec["image"], lo, hi))
    else:
        subdirs = sorted(d for d in root.iterdir() if d.is_dir())
        if not subdirs and list_images(root):
            raise InputError(
                f"photos folder {root} holds images but no sieve subfolders; put each sieve "
                "group's photos in a subfolder named by its lower sieve in mm (e.g. '9.5'), "
                "or give a --sieve-map CSV (image,lower_mm[,upper_mm])."
            )
        for d in subdirs:
            lo, hi = parse_sieve_name(d.name, source=str(d))
            for p in list_images(d):
                jobs.append(PhotoJob(p, str(p.relative_to(root)), lo, hi))
    if not jobs:
        raise InputError(f"photos folder {root} holds no images (.png, .jpg, .tif).")
    return jobs


def _read_csv(path: Path, required: tuple[str, ...]) -> list[dict[str, str]]:
    if not path.is_file():
        raise InputError(f"CSV file {path} not found.")
    with path.open(newline="", encoding="utf-8-sig") as fh:
        reader = csv.DictReader(fh)
        cols = [c.strip() for c in (reader.fieldnames or [])]
        missing = [c for c in required if c not in cols]
        if missing:
            raise InputError(
                f"{path}: missing column(s) {', '.join(missing)}; expected header "
                f"{','.join(required)}."
            )
        return [{k.strip(): (v or "").strip() for k, v in r.items() if k} for r in reader]


def _csv_float(rec: dict[str, str], key: str, path: Any) -> float:
    try:
        v = float(rec[key])
    except (KeyError, ValueError):
        raise InputError(f"{path}: {key} = {rec.get(key)!r} is not a number (row {rec}).") from None
    if not (math.isfinite(v) and v > 0):
        raise InputError(f"{path}: {key} = {v!r} must be a positive number (row {rec}).")
    return v


def read_thickness_table(path: str | Path) -> dict[tuple[str, int], float]:
    """Thickness CSV -> {(image name, particle number): thickness_mm}."""
    out: dict[tuple[str, int], float] = {}
    for rec in _read_csv(Path(path), ("image", "particle", "thickness_mm")):
        try:
            k = int(rec["particle"])
        except ValueError:
            raise InputError(
                f"{path}: particle = {rec['particle']!r} is not a whole number."
            ) from None
        out[(rec["image"], k)] = _csv_float(rec, "thickness_mm", path)
    return out
