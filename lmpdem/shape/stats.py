"""Shape statistics of the method: the published Tables 1 and 2, and statistics files.

Each sieve group has a PGF and a SAR fit of the method's Gauss peak form; the form, the fits
and what sampling from a fit means are in :mod:`lmpdem.shape.gauss` (its names are
re-exported here: ``GaussFit``, ``fit_gauss``, ``fit_samples``, ``sample_pgf``, ...).
:func:`published_statistics` gives the method's tables, :func:`load_statistics` the output
of ``lmpdem shape analyze`` (or :class:`SieveStatistics` rows) with the published rows
filling the groups without a fit.

Missing SAR row for 4.75-9.5 mm
-------------------------------
Table 2 has no 4.75 mm row. :func:`published_statistics` fills it with a copy of the nearest
sieve group's row (9.5-13.2 mm): the SAR fits do not follow a monotonic trend with size
(xc = 2.076, 1.989, 2.099, 1.955, 1.858 from 9.5 to 26.5 mm), so extrapolating is not
justified, and the nearest group is the closest measured material. ``R`` is ``None`` for the
filled row and its ``source`` says where it came from.

>>> import numpy as np
>>> stats = published_statistics()
>>> round(stats[26.5].pgf.xc, 3)
5.577
>>> rng = np.random.default_rng(1)
>>> k = sample_pgf(stats[26.5].pgf, 5, rng)
>>> bool(((k >= 3) & (k <= 10)).all())
True
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..errors import InputError
from .gauss import (
    MIN_STABLE_SAMPLE,
    GaussFit,
    fit_gauss,
    fit_samples,
    gauss_peak,
    sample_pgf,
    sample_sar,
)

log = logging.getLogger(__name__)

__all__ = [
    "GaussFit",
    "SieveStatistics",
    "published_statistics",
    "load_statistics",
    "sample_pgf",
    "sample_sar",
    "fit_gauss",
    "fit_samples",
    "gauss_peak",
    "MIN_STABLE_SAMPLE",
    "PUBLISHED_SOURCE",
    "SAR_FILL_FROM_MM",
]

PUBLISHED_SOURCE = ("published Table 1 (PGF) and Table 2 (SAR) of the method "
                    "(docs/method.md section 3)")


@dataclass(frozen=True)
class SieveStatistics:
    """PGF and SAR fits of one sieve group, named by its lower sieve ``lower_mm``."""

    lower_mm: float
    upper_mm: float
    pgf: GaussFit
    sar: GaussFit
    source: str

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return {
            "lower_mm": self.lower_mm, "upper_mm": self.upper_mm,
            "pgf": self.pgf.to_dict(), "sar": self.sar.to_dict(), "source": self.source,
        }


#: A published row: y0, xc, w, A, R.
_Row = tuple[float, float, float, float, float]

# lower sieve mm -> (upper mm, PGF row, SAR row or None)
_TABLES: dict[float, tuple[float, _Row, _Row | None]] = {
    26.5: (31.5, (0.084, 5.577, 1.160, 0.584, 0.998), (0.049, 1.858, 0.670, 0.378, 0.991)),
    19.0: (26.5, (0.057, 5.585, 1.929, 0.743, 0.999), (-0.235, 1.955, 2.077, 1.450, 0.990)),
    16.0: (19.0, (0.093, 5.393, 1.365, 0.557, 0.999), (0.055, 2.099, 0.941, 0.376, 0.991)),
    13.2: (16.0, (0.080, 5.532, 1.445, 0.623, 1.000), (0.043, 1.989, 1.167, 0.420, 0.960)),
    9.5: (13.2, (0.053, 5.436, 1.878, 0.766, 0.999), (-0.004, 2.076, 1.255, 0.542, 0.987)),
    4.75: (9.5, (0.080, 5.498, 1.279, 0.609, 0.981), None),
}

#: Which published SAR row fills the missing 4.75 mm row.
SAR_FILL_FROM_MM = 9.5


def _row_fit(row: _Row) -> GaussFit:
    y0, xc, w, A, R = row
    return GaussFit(y0=y0, xc=xc, w=w, A=A, R=R)


def published_statistics() -> dict[float, SieveStatistics]:
    """The method's Tables 1 and 2 as :class:`SieveStatistics`, keyed by lower sieve in mm.

    The 4.75 mm SAR row is a copy of the 9.5 mm row (see the module docstring); its ``R`` is
    ``None`` and ``source`` says so.

    >>> sorted(published_statistics())
    [4.75, 9.5, 13.2, 16.0, 19.0, 26.5]
    >>> published_statistics()[4.75].sar.xc
    2.076
    """
    out: dict[float, SieveStatistics] = {}
    for lower, (upper, pgf_row, sar_row) in _TABLES.items():
        pgf = _row_fit(pgf_row)
        source = PUBLISHED_SOURCE
        if sar_row is None:
            fill = _TABLES[SAR_FILL_FROM_MM][2]
            assert fill is not None
            sar = replace(_row_fit(fill), R=None)
            source += (
                f"; SAR row missing in Table 2, filled with the {SAR_FILL_FROM_MM:g} mm row "
                "(nearest sieve group)"
            )
        else:
            sar = _row_fit(sar_row)
        out[lower] = SieveStatistics(lower, upper, pgf, sar, source)
    return dict(sorted(out.items()))



def load_statistics(path: str | Path, *, fill_from_published: bool = True
                    ) -> dict[float, SieveStatistics]:
    """Sieve statistics from a JSON file: the output of ``lmpdem shape analyze`` (its
    ``sieves`` table with ``pgf.fit`` / ``sar.fit``) or a list/dict of
    :meth:`SieveStatistics.to_dict` rows.

    A sieve whose photos gave no fit (too few particles), or a coarse sieve group the file
    has no row for, takes the published row when ``fill_from_published`` (logged, and named
    in its ``source``); otherwise a missing fit is an error.
    A file that is missing or of neither form is an :class:`~lmpdem.errors.InputError`.

    >>> import json, tempfile, os
    >>> f = os.path.join(tempfile.mkdtemp(), "s.json")
    >>> _ = open(f, "w").write(json.dumps([published_statistics()[9.5].to_dict()]))
    >>> load_statistics(f)[9.5].pgf.xc
    5.436
    """
    import json

    p = Path(path)
    if not p.is_file():
        raise InputError(f"shape statistics file {p} does not exist; write one with "
                         "`lmpdem shape analyze PHOTOS --out FILE`.")
    try:
        raw = json.loads(p.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"shape statistics file {p} is not JSON: {exc}.") from None
    rows = raw.get("sieves", raw) if isinstance(raw, dict) else raw
    if not isinstance(rows, (dict, list)) or not all(isinstance(r, dict) for r in
                                                      (rows.values() if isinstance(rows, dict)
                                                       else rows)):
        raise InputError(f"shape statistics file {p} holds {type(rows).__name__} values, not "
                         "sieve rows; expected the output of `lmpdem shape analyze` (a 'sieves' "
                         "table) or a list of SieveStatistics rows.")
    rows = list(rows.values()) if isinstance(rows, dict) else list(rows)
    published = published_statistics()
    out: dict[float, SieveStatistics] = {}
    for r in rows:
        try:
            lower, upper = float(r["lower_mm"]), float(r["upper_mm"])
            fits: dict[str, GaussFit | None] = {}
            for what in ("pgf", "sar"):
                d = r[what]
                d = d.get("fit", d) if isinstance(d, dict) and ("fit" in d or "x" in d) else d
                fits[what] = GaussFit.from_dict(d) if d else None
        except (KeyError, TypeError, ValueError) as exc:
            raise InputError(f"shape statistics file {p}: a sieve row lacks {exc}; expected the "
                             "output of `lmpdem shape analyze` or SieveStatistics rows.") from None
        source = str(r.get("source", p))
        resolved: dict[str, GaussFit] = {}
        for what in ("pgf", "sar"):
            fit = fits[what]
            if fit is None:
                if not (fill_from_published and lower in published):
                    raise InputError(
                        f"shape statistics file {p}: sieve {lower:g} mm has no "
                        f"{what.upper()} fit (too few particles) and no published row.")
                fit = getattr(published[lower], what)
                source += f"; {what.upper()} from the published table (no fit from photos)"
                log.warning(
                    "sieve %g mm: %s fit taken from the published table", lower, what.upper())
            resolved[what] = fit
        out[lower] = SieveStatistics(lower, upper, resolved["pgf"], resolved["sar"], source)
    if not out:
        raise InputError(f"shape statistics file {p} holds no sieve.")
    absent = sorted(set(published) - set(out))
    if absent and fill_from_published:
        # a file from photos of some sieves only: the other coarse groups keep the published
        # fits, so a graded specimen (which needs every group) can still be built from it
        for lower in absent:
            st = published[lower]
            out[lower] = SieveStatistics(st.lower_mm, st.upper_mm, st.pgf, st.sar,
                                         st.source + f"; sieve not in {p}")
        log.warning("shape statistics %s has no row for sieve(s) %s mm: the published fits are "
                    "used there", p, ", ".join(f"{x:g}" for x in absent))
    return dict(sorted(out.items()))
