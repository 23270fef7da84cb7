"""The coarse skeleton as LAMMPS sees it: data and infile text from a delivery, and the bodies'
poses read back from a dump (pure numpy).

Per-atom masses: each body's solid mass split equally over its DEM spheres (the per-atom
``density`` column), so that gravity (applied per atom) and the kinetic energy of the atoms add
up to the body's; LAMMPS takes the body mass, centre and inertia from the infile.

>>> import numpy as np
>>> c = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
>>> rot = np.array([[0.0, -1, 0], [1, 0, 0], [0, 0, 1]])
>>> r, t = fit_pose(c, c @ rot.T + [1, 2, 3])
>>> bool(np.allclose(r, rot)), bool(np.allclose(t, [1, 2, 3]))
(True, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..clumps import rigid_infile_text
from .datafile import data_text
from .delivery import Delivery

__all__ = ["SkeletonFiles", "skeleton_files", "fit_pose", "read_poses"]


@dataclass
class SkeletonFiles:
    """Data file and infile text of a delivered skeleton, and the atom -> body map."""

    data: str
    rigid: str
    body_of_atom: np.ndarray  # 0-based body index per atom, in atom-ID order
    n_atoms: int
    max_radius_m: float
    min_radius_m: float
    max_bound_m: float
    atom_mass_by_type: dict[int, float]  # mean atom mass per atom type (type = sieve group)


def skeleton_files(d: Delivery, box: tuple[tuple[float, float], ...]) -> SkeletonFiles:
    """The ``bpm/sphere`` data file (molecule ID = body number from 1) and the
    ``fix rigid/small ... infile`` text (true mass, centre and inertia of each solid)."""
    xyz, rad, den, mol, typ, am = [], [], [], [], [], []
    group_type = {g: i + 1 for i, g in enumerate(sorted({p.group_mm for p in d.placed}))}
    for k, p in enumerate(d.placed):
        c = d.dem_spheres(k)
        r_k = float(p.clump.radii.max())
        xyz.append(p.sphere_centres(c))
        rad.append(np.full(len(c), r_k))
        den.append(np.full(len(c), p.mass_kg / len(c) / (4.0 / 3.0 * math.pi * r_k**3)))
        mol.append(np.full(len(c), k + 1))
        typ.append(np.full(len(c), group_type[p.group_mm]))
        am.append(np.full(len(c), p.mass_kg / len(c)))
    x, r, rho, m, t, a = (np.concatenate(v) for v in (xyz, rad, den, mol, typ, am))
    data = data_text(x, r, rho, mol=m.astype(int), types=t.astype(int),
                     n_types=len(group_type), box=box,
                     title="lmpdem coarse skeleton (atom type = sieve group, ascending)")
    mass_by_type = {int(k): float(a[t == k].mean()) for k in np.unique(t)}
    rigid = rigid_infile_text([(k + 1, p.clump, p.com_m, p.rotation)
                               for k, p in enumerate(d.placed)])
    return SkeletonFiles(data, rigid, m.astype(int) - 1, len(r), float(r.max()), float(r.min()),
                         max(p.clump.bounding_radius for p in d.placed), mass_by_type)


def fit_pose(body: np.ndarray, world: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rotation ``R`` and translation ``t`` with ``world ~ body @ R.T + t`` (Kabsch)."""
    bm, wm = body.mean(0), world.mean(0)
    h = (body - bm).T @ (world - wm)
    u, _, vt = np.linalg.svd(h)
    dfix = np.sign(np.linalg.det(vt.T @ u.T))
    rot = vt.T @ np.diag([1.0, 1.0, dfix]) @ u.T
    return rot, wm - rot @ bm


def read_poses(d: Delivery, ids: np.ndarray, xyz: np.ndarray) -> dict[str, Any]:
    """Update every placed clump of ``d`` to its pose in a dump (atoms sorted by ID, in the
    order :func:`skeleton_files` wrote them); returns the largest fit residual (m)."""
    order = np.argsort(ids)
    xyz = xyz[order]
    start, worst = 0, 0.0
    for k, p in enumerate(d.placed):
        c = d.dem_spheres(k)
        world = xyz[start:start + len(c)]
        start += len(c)
        rot, t = fit_pose(c, world)
        worst = max(worst, float(np.abs(c @ rot.T + t - world).max()))
        p.rotation, p.com_m = rot, t
    if start != len(xyz):
        raise ValueError(f"dump has {len(xyz)} atoms, the skeleton {start}")
    return {"max_fit_residual_m": worst}
