"""LAMMPS files for clumps: molecule templates, template libraries, ``fix rigid/small`` infiles.

Where LAMMPS takes a rigid body's mass and inertia from (docs/engine.md, checked):

* bodies inserted by ``fix pour`` / ``fix deposit ... mol T rigid FIX``: the molecule file's
  header (``mass``, ``com``, ``inertia``), written by :func:`write_molecule`;
* bodies built from atoms already in place (``create_atoms ... mol T``, ``read_data``): the
  atoms (sum of sphere masses and inertias, overlaps counted twice) unless
  ``fix rigid/small molecule infile FILE`` lists them: :func:`write_rigid_infile`.

Files are in the units of the deck (SI here: ``units si``). Per-atom masses are the body mass
split equally over the spheres so that the sum matches the header.

>>> import numpy as np, tempfile, pathlib
>>> from lmpdem.clumps.templates import ellipsoid_clump
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> p = write_molecule(ellipsoid_clump(2.0), d / "e.mol")
>>> "inertia" in p.read_text()
True
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import GeometryError, InputError, RunFolderError
from ..runfolder import write_atomic
from .model import Clump

log = logging.getLogger(__name__)

__all__ = [
    "scale_infile_masses",
    "molecule_text", "write_molecule", "write_library", "read_index", "rigid_infile_text",
    "write_rigid_infile", "INDEX_NAME",
]

INDEX_NAME = "index.json"
_F = "{:.12g}"


def _check_clump(c: Clump) -> None:
    bad = (
        not np.isfinite(c.centres).all() or not np.isfinite(c.radii).all()
        or not (c.radii > 0).all() or not np.isfinite(c.props.inertia).all()
        or not c.props.mass > 0 or c.n_spheres == 0
    )
    if bad:
        raise GeometryError(
            f"clump {c.name!r} has no spheres, a non-positive mass or non-finite values; "
            "it cannot become a LAMMPS template."
        )
    if np.linalg.eigvalsh(c.props.inertia).min() <= 0:
        raise GeometryError(f"clump {c.name!r}: inertia tensor not positive definite.")


def molecule_text(clump: Clump, atom_type: int = 1) -> str:
    """The LAMMPS molecule file of ``clump`` (Coords, Types, Diameters, Masses; header lines
    ``M mass``, ``x y z com``, ``Ixx Iyy Izz Ixy Ixz Iyz inertia`` about the centre of mass)."""
    _check_clump(clump)
    n = clump.n_spheres
    m_atom = clump.mass_kg / n
    lines = [
        f"# lmpdem clump {clump.name} family={clump.family} solid={clump.solid} (SI units)",
        "",
        f"{n} atoms",
        "",
        # header lines are "values keyword"
        _F.format(clump.mass_kg) + " mass",
        " ".join(_F.format(x) for x in clump.props.com) + " com",
        " ".join(_F.format(x) for x in clump.props.lammps6()) + " inertia",
        "",
        "Coords",
        "",
    ]
    lines += [f"{i + 1} " + " ".join(_F.format(x) for x in p) for i, p in enumerate(clump.centres)]
    lines += ["", "Types", ""] + [f"{i + 1} {int(atom_type)}" for i in range(n)]
    lines += ["", "Diameters", ""]
    lines += [f"{i + 1} " + _F.format(2 * r) for i, r in enumerate(clump.radii)]
    lines += ["", "Masses", ""] + [f"{i + 1} " + _F.format(m_atom) for i in range(n)]
    return "\n".join(lines) + "\n"


def write_molecule(clump: Clump, path: str | Path, atom_type: int = 1) -> Path:
    """Write one molecule template (atomically: a temp file renamed into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, molecule_text(clump, atom_type))
    return path


def write_library(
    clumps: Sequence[Clump],
    out_dir: str | Path,
    *,
    meta: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write one ``<name>.mol`` per clump plus ``index.json`` into ``out_dir``.

    Everything is written into a temporary folder beside ``out_dir`` and renamed into place at
    the end, so an error (a bad clump, a full disk) leaves no half-written library.
    ``index.json`` lists each template's file, mass properties, sizes and drawn values, and
    ``meta`` (the generator's parameters).
    """
    out = Path(out_dir)
    if not clumps:
        raise InputError(f"no clumps to write to {out}; give at least one.")
    if out.exists() and not overwrite:
        raise RunFolderError(
            f"{out} exists; pass overwrite=True (CLI: --overwrite) or pick another folder."
        )
    names = [c.name for c in clumps]
    if len(set(names)) != len(names):
        raise InputError(f"clump names must be unique for a library in {out}.")
    for c in clumps:
        _check_clump(c)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.", suffix=".tmp"))
    try:
        entries = []
        for c in clumps:
            fname = f"{c.name}.mol"
            (tmp / fname).write_text(molecule_text(c))
            entries.append({"file": fname, **c.summary()})
        index = {"format": "lmpdem-clump-library/1", "units": "si", "count": len(entries),
                 "meta": meta or {}, "templates": entries}
        (tmp / INDEX_NAME).write_text(json.dumps(index, indent=1))
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            shutil.rmtree(old, ignore_errors=True)
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    log.info("wrote %d clump templates to %s", len(entries), out)
    return out


def read_index(lib_dir: str | Path) -> dict[str, Any]:
    """The ``index.json`` of a library folder."""
    p = Path(lib_dir) / INDEX_NAME
    if not p.is_file():
        raise InputError(f"{lib_dir} is not a clump library: {INDEX_NAME} is missing.")
    return json.loads(p.read_text())


def rigid_infile_text(
    bodies: Iterable[tuple[int, Clump, Sequence[float] | np.ndarray, np.ndarray | None]],
) -> str:
    """``fix rigid/small ... infile`` text for bodies already in place.

    Each body is ``(molecule_id, clump, com_position_m, rotation)`` where ``rotation`` (3x3,
    body to space; ``None`` = identity) and ``com_position_m`` is where the solid's centre
    of mass is in the box. A line: ID masstotal xcm ycm zcm ixx iyy izz ixy ixz iyz
    vxcm vycm vzcm lx ly lz ixcm iycm izcm (inertia in the space frame, zero velocity,
    angular momentum and image flags); the first line is the count.
    """
    rows = []
    for mol_id, c, pos, rot in bodies:
        _check_clump(c)
        r = np.eye(3) if rot is None else np.asarray(rot, float)
        i = r @ c.props.inertia @ r.T
        vals = [c.mass_kg, *np.asarray(pos, float), i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2],
                i[1, 2]]
        rows.append(f"{int(mol_id)} " + " ".join(_F.format(v) for v in vals) + " 0 0 0 0 0 0 0 0 0")
    return "# lmpdem rigid bodies: mass, com, inertia of the solid each clump stands for\n" + (
        f"{len(rows)}\n" + "\n".join(rows) + "\n"
    )


def write_rigid_infile(
    bodies: Iterable[tuple[int, Clump, Sequence[float] | np.ndarray, np.ndarray | None]],
    path: str | Path,
) -> Path:
    """Write :func:`rigid_infile_text` atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_atomic(path, rigid_infile_text(list(bodies)))
    return path


def placed_com(clump: Clump, point: Sequence[float], rot: np.ndarray | None = None) -> np.ndarray:
    """Centre of mass of the solid when ``create_atoms ... single x y z mol T`` puts the
    template's geometric centre (mean of its sphere centres) at ``point`` (LAMMPS places
    the geometric centre, not the header ``com``)."""
    r = np.eye(3) if rot is None else np.asarray(rot, float)
    return np.asarray(point, float) + r @ (clump.props.com - clump.centres.mean(axis=0))


def scale_infile_masses(text: str, factor: float) -> str:
    """A ``fix rigid/small`` infile with every body's mass and inertia times ``factor``
    (mass scaling); centres, velocities and image flags unchanged."""
    out = []
    for line in text.splitlines():
        toks = line.split()
        if line.lstrip().startswith("#") or len(toks) < 11:
            out.append(line)
            continue
        vals = [float(t) for t in toks[1:11]]
        vals[0] *= factor
        vals[4:10] = [v * factor for v in vals[4:10]]
        out.append(" ".join([toks[0], *(repr(v) for v in vals), *toks[11:]]))
    return "\n".join(out) + "\n"
