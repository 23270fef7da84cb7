"""The built-in mortar cylinder: a mortar-only specimen for tests and calibration.

Example:
    >>> spec = mortar_cylinder(0.02, 0.02, 0.0025, seed=1)
    >>> spec.n_atoms > 0 and spec.n_bonds > spec.n_atoms
    True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from ..checks import check_number, check_positive
from ..errors import InputError
from .datafile import data_text
from .folder import DENSITY_KEY, SpecimenFiles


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
            "fill_diameter_m": d, DENSITY_KEY: density_kg_m3, "void_fraction": vf,
            "spheres_removed": n_remove, "seed": seed, "n_atoms": n, "n_bonds": int(len(pairs)),
            "n_bodies": 0, "atom_types": {"1": "mortar", "2": "aggregate"},
            "bond_types": {"1": "mortar-mortar", "2": "aggregate-mortar"}}
    return SpecimenFiles(text, meta, None)
