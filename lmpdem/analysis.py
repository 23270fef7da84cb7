"""A run's particle dumps opened with MDAnalysis, so its analysis tools (selections, distances,
radial distribution functions, contact analysis) work on lmpdem's runs.

MDAnalysis's LAMMPS dump reader shifts positions by the box's lower corner, stores float32 and
needs a constant atom count (docs/engine.md, "Reading dumps"); :func:`universe` shifts the
positions back, so they are the deck's own SI coordinates, and gives every extra dump column
(``radius``, ``mol``, ``c_coord`` ...) per frame in ``u.trajectory.ts.data``. For exact
float64 values use :func:`lmpdem.logparse.read_dump_frames`.

Example:
    >>> u = universe("runs/p1/final.dump")                     # doctest: +SKIP
    >>> u.trajectory.ts.data["radius"][:3]                     # doctest: +SKIP
"""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

#: dump columns MDAnalysis reads itself (the rest become per-frame data)
_OWN = {"id", "type", "x", "y", "z", "xs", "ys", "zs", "xu", "yu", "zu", "ix", "iy", "iz",
        "vx", "vy", "vz", "fx", "fy", "fz"}


def _header(path: Path) -> tuple[np.ndarray, list[str]]:
    """The first frame's box lower corner and column names."""
    lo: list[float] = []
    with open(path) as fh:
        for line in fh:
            if line.startswith("ITEM: BOX BOUNDS"):
                lo = [float(next(fh).split()[0]) for _ in range(3)]
            elif line.startswith("ITEM: ATOMS"):
                return np.array(lo), line.split()[2:]
    raise InputError(f"{path} is not a LAMMPS text dump (no 'ITEM: ATOMS' line).")


def universe(dump: str | Path) -> Any:
    """An MDAnalysis ``Universe`` of a ``dump custom`` text file, positions in box coordinates.

    Raises:
        InputError: the file is missing or not a LAMMPS text dump.
    """
    import MDAnalysis as mda
    from MDAnalysis.transformations import translate

    path = Path(dump)
    if not path.is_file():
        raise InputError(f"dump file {path} does not exist.")
    lo, cols = _header(path)
    extra = [c for c in cols if c not in _OWN]
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Guessed all Masses")
        warnings.filterwarnings("ignore", message="Reader has no dt information")
        u = mda.Universe(str(path), format="LAMMPSDUMP", lammps_coordinate_convention="unscaled",
                         additional_columns=extra)
    u.trajectory.add_transformations(translate(lo))
    if "mass" in extra:
        u.atoms.masses = u.trajectory.ts.data["mass"]
    return u
