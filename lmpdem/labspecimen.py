"""Specimen folders the virtual tests read, and a built-in mortar-only specimen.

A specimen folder (written by the specimen build, or by :func:`mortar_cylinder` here) holds:

- ``specimen.data``: a LAMMPS data file, ``atom_style bpm/sphere`` (``id mol type diameter
  density x y z``), atom type 1 = mortar sphere, 2 = aggregate sphere (molecule ID > 0 = its
  rigid body); bond type 1 = mortar-mortar, 2 = aggregate-mortar;
- ``bodies.infile`` when there are aggregate bodies (``fix rigid/small ... infile``: the true
  mass, centre and inertia of each aggregate);
- ``specimen.json``: the geometry (``diameter_m``, ``height_m``, ``z_bottom_m``, ``z_top_m``,
  ``fill_diameter_m``), the counts and what built it.

Example:
    >>> spec = mortar_cylinder(0.02, 0.02, 0.0025, seed=1)
    >>> spec.n_atoms > 0 and spec.n_bonds > spec.n_atoms
    True
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from .checks import check_number, check_positive
from .errors import InputError, RunFolderError

DATA, INFILE, META = "specimen.data", "bodies.infile", "specimen.json"


@dataclass
class SpecimenFiles:
    """A specimen in memory: the file texts and the description."""

    data: str
    meta: dict[str, Any]
    infile: str | None = None
    n_atoms: int = 0
    n_bonds: int = 0

    def files(self) -> dict[str, str]:
        out = {DATA: self.data, META: json.dumps(self.meta, indent=2, sort_keys=True) + "\n"}
        if self.infile is not None:
            out[INFILE] = self.infile
        return out


def load_specimen(folder: str | Path) -> SpecimenFiles:
    """Read a specimen folder (a complete specimen run folder or a folder of the three files)."""
    p = Path(folder)
    if not p.is_dir():
        raise RunFolderError(f"specimen folder {p} does not exist; build one first "
                             "(`lmpdem run specimen ...`) or leave `specimen` empty for the "
                             "built-in mortar cylinder.")
    man = p / "manifest.json"
    if man.exists() and json.loads(man.read_text()).get("status") != "complete":
        raise RunFolderError(f"specimen run {p} is not complete; finish or rerun it first.")
    for name in (DATA, META):
        if not (p / name).is_file():
            raise RunFolderError(f"specimen folder {p} has no {name}; it is not a specimen.")
    meta = json.loads((p / META).read_text())
    infile = (p / INFILE).read_text() if (p / INFILE).exists() else None
    return SpecimenFiles((p / DATA).read_text(), meta, infile, int(meta.get("n_atoms", 0)),
                         int(meta.get("n_bonds", 0)))


@dataclass(frozen=True)
class _Lattice:
    xyz: np.ndarray
    bonds: np.ndarray = field(repr=False)


def _cubic_cylinder(diameter_m: float, height_m: float, d: float) -> np.ndarray:
    r = diameter_m / 2.0
    nxy = int(np.floor((diameter_m - d) / d)) + 1
    nz = int(np.floor((height_m - d) / d)) + 1
    g = (np.arange(nxy) - (nxy - 1) / 2.0) * d
    z = d / 2.0 + np.arange(nz) * d
    x, y, zz = np.meshgrid(g, g, z, indexing="ij")
    keep = x**2 + y**2 <= (r - d / 2.0) ** 2 + 1e-15
    return np.column_stack([x[keep], y[keep], zz[keep]])


def _fcc_cylinder(diameter_m: float, height_m: float, d: float) -> np.ndarray:
    a = d * math.sqrt(2.0)  # cubic cell edge; nearest neighbours touch at distance d
    r = diameter_m / 2.0
    n = int(np.ceil(diameter_m / a)) + 1
    nz = int(np.ceil(height_m / a)) + 1
    basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    i, j, k = np.meshgrid(np.arange(-n, n + 1), np.arange(-n, n + 1), np.arange(nz + 1),
                          indexing="ij")
    cells = np.column_stack([i.ravel(), j.ravel(), k.ravel()]) * a
    pts = (cells[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    pts[:, 2] += d / 2.0
    keep = ((pts[:, 0] ** 2 + pts[:, 1] ** 2 <= (r - d / 2.0) ** 2 + 1e-15)
            & (pts[:, 2] <= height_m - d / 2.0 + 1e-12))
    return pts[keep]


LATTICES = {"sc": _cubic_cylinder, "fcc": _fcc_cylinder}


def mortar_cylinder(diameter_m: float, height_m: float, fill_diameter_m: float, *,
                    void_fraction: float = 0.04, density_kg_m3: float = 2350.0,
                    seed: int = 1, lattice: str = "fcc") -> SpecimenFiles:
    """A cylinder of mortar spheres on a regular lattice (``"fcc"``: 12 touching neighbours,
    or ``"sc"``: 6), each bonded to its touching neighbours, with spheres removed at random to
    ``void_fraction`` of the sphere count (the method's void removal). No aggregates: a
    mortar-only specimen for tests and calibration. The top and bottom layers are flat, so
    the platens touch a full layer."""
    D = check_positive("diameter_m", diameter_m, unit="m")
    H = check_positive("height_m", height_m, unit="m")
    d = check_positive("fill_diameter_m", fill_diameter_m, unit="m")
    vf = check_number("void_fraction", void_fraction, lo=0.0, hi=0.5, hi_open=True)
    if D < 4 * d or H < 4 * d:
        raise InputError(f"fill_diameter_m = {d} m is too large for a {D} x {H} m specimen; "
                         f"allowed up to a quarter of the smaller size ({min(D, H) / 4:g} m).")
    if lattice not in LATTICES:
        raise InputError(f"lattice = {lattice!r} is not one of: {', '.join(LATTICES)}.")
    xyz = LATTICES[lattice](D, H, d)
    rng = np.random.default_rng(seed)
    n_remove = int(round(vf * len(xyz)))
    keep = np.ones(len(xyz), bool)
    keep[rng.choice(len(xyz), n_remove, replace=False)] = False
    xyz = xyz[keep]
    pairs = cKDTree(xyz).query_pairs(1.001 * d, output_type="ndarray")
    from .specimen.datafile import data_text

    n = len(xyz)
    margin = 2.0 * d
    box = ((-D / 2 - margin, D / 2 + margin), (-D / 2 - margin, D / 2 + margin),
           (-margin, H + margin))
    text = data_text(xyz, np.full(n, d / 2), np.full(n, density_kg_m3), mol=np.zeros(n, int),
                     types=np.ones(n, int), box=box, n_types=2, bonds=pairs + 1,
                     bond_types=np.ones(len(pairs), int), n_bond_types=2,
                     title="lmpdem mortar cylinder")
    top = float(xyz[:, 2].max() + d / 2.0)
    meta = {"kind": f"mortar cylinder ({lattice} lattice, touching neighbours bonded)",
            "lattice": lattice,
            "diameter_m": D, "height_m": top, "z_bottom_m": 0.0, "z_top_m": top,
            "fill_diameter_m": d, "density_kg_m3": density_kg_m3, "void_fraction": vf,
            "spheres_removed": n_remove, "seed": seed, "n_atoms": n, "n_bonds": int(len(pairs)),
            "n_bodies": 0, "atom_types": {"1": "mortar", "2": "aggregate"},
            "bond_types": {"1": "mortar-mortar", "2": "aggregate-mortar"}}
    return SpecimenFiles(text, meta, None, n, int(len(pairs)))


def atoms_table(data: str) -> np.ndarray:
    """The Atoms section of a ``bpm/sphere`` data file: id, mol, type, diameter, density, x, y, z."""
    start = data.index("Atoms")
    body = data[start:].split("\n", 2)[2]
    end = body.find("\n\n", 1)
    block = body[: end if end > 0 else None].strip()
    return np.array(block.split(), dtype=float).reshape(-1, 8)


def largest_body_extent_m(data: str) -> float:
    """The largest distance between two sphere surfaces of one rigid body (0 without bodies):
    LAMMPS needs a ghost cut-off above it."""
    t = atoms_table(data)
    mol = t[:, 1].astype(int)
    best = 0.0
    for m in np.unique(mol[mol > 0]):
        pts = t[mol == m, 5:8]
        c = pts.mean(axis=0)
        reach = np.linalg.norm(pts - c, axis=1).max()
        best = max(best, 2.0 * reach + t[mol == m, 3].max())
    return float(best)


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


def mortar_density(meta: dict[str, Any], default_kg_m3: float) -> float:
    """The mortar spheres' density recorded by the specimen build (kg/m^3)."""
    return float(meta.get("mortar_density_kg_m3", meta.get("density_kg_m3", default_kg_m3)))


def describe(spec: SpecimenFiles) -> dict[str, Any]:
    """The specimen's description, for a test's manifest."""
    return {k: v for k, v in asdict(spec).items() if k in ("n_atoms", "n_bonds")} | spec.meta
