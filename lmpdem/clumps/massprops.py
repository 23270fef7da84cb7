"""Rigid-body properties of the solid a clump stands for.

The solid is a closed, outward-oriented triangle surface (the cut polyhedron of a generated
aggregate, the mesh of an ellipsoid, a polygonal prism or a scanned aggregate) or an analytic
ellipsoid. Mass, centre of mass and inertia tensor come from an exact integration over the
surface (divergence theorem: the solid is split into signed tetrahedra, one per triangle,
with the origin as apex), never from a sum over the overlapping spheres, which counts every
overlap twice.

The union of the clump's spheres (what actually collides in the DEM) is measured separately on
a voxel grid by :func:`sphere_union_volume`, to report how well the spheres fill the solid.

>>> import numpy as np
>>> v, f = box_mesh((2.0, 1.0, 1.0))
>>> mp = mesh_mass_properties(v, f, density=1.0)
>>> round(mp.mass, 6), round(float(mp.inertia[0, 0]), 6)
(2.0, 0.333333)
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_positive
from ..errors import GeometryError

log = logging.getLogger(__name__)

#: Default density of the coarse aggregate, kg/m^3. Crushed limestone: the apparent specific
#: gravity of limestone coarse aggregate is commonly 2.65-2.75 (e.g. the JTG E42 / ASTM C127
#: test range for limestone); the method gives no density, 2700 is the middle of that range.
LIMESTONE_DENSITY_KG_M3 = 2700.0

__all__ = [
    "MassProperties",
    "mesh_mass_properties",
    "ellipsoid_mass_properties",
    "box_mesh",
    "sphere_union_volume",
    "LIMESTONE_DENSITY_KG_M3",
]


@dataclass(frozen=True)
class MassProperties:
    """Mass ``mass`` (kg), volume (m^3), centre of mass ``com`` (m) and the inertia tensor
    ``inertia`` (kg m^2, 3x3, about the centre of mass, axes of the frame it was computed in).
    """

    mass: float
    volume: float
    com: np.ndarray
    inertia: np.ndarray

    @property
    def principal(self) -> tuple[np.ndarray, np.ndarray]:
        """Principal moments (ascending) and the rotation whose columns are the principal axes."""
        w, v = np.linalg.eigh(self.inertia)
        if np.linalg.det(v) < 0:
            v[:, 2] *= -1.0
        return w, v

    def lammps6(self) -> tuple[float, float, float, float, float, float]:
        """Inertia as LAMMPS orders it: Ixx Iyy Izz Ixy Ixz Iyz."""
        i = self.inertia
        return (i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2])

    def translated(self, shift: np.ndarray) -> MassProperties:
        """The same body moved by ``shift`` (the tensor about the COM does not change)."""
        return MassProperties(self.mass, self.volume, self.com + shift, self.inertia.copy())

    def rotated(self, rot: np.ndarray) -> MassProperties:
        """The body rotated by ``rot`` (3x3) about the origin."""
        return MassProperties(self.mass, self.volume, rot @ self.com, rot @ self.inertia @ rot.T)


def mesh_mass_properties(
    vertices: np.ndarray, faces: np.ndarray, density: float = LIMESTONE_DENSITY_KG_M3
) -> MassProperties:
    """Exact mass properties of a closed triangle surface of uniform ``density`` (kg/m^3).

    Each triangle (a, b, c) and the origin span a signed tetrahedron; volume, first and second
    moments are summed over them (the second moment of a tetrahedron with a vertex at the
    origin is ``det/120 * (sum_i v_i v_i^T + (sum_i v_i)(sum_i v_i)^T)``). Faces must be
    oriented outward; a negative volume (inward orientation) is flipped, a zero one rejected.

    >>> v, f = box_mesh((1.0, 1.0, 1.0))
    >>> round(mesh_mass_properties(v, f, 2700.0).mass, 6)
    2700.0
    """
    density = check_positive("density", density, unit="kg/m^3")
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=np.int64)
    # Work about a point inside the body: far from the origin, the tetrahedra are long and
    # the sums lose digits.
    ref = v.mean(axis=0)
    a, b, c = (v[f[:, k]] - ref for k in range(3))
    det = np.einsum("ij,ij->i", a, np.cross(b, c))
    vol = det.sum() / 6.0
    if not np.isfinite(vol) or abs(vol) < 1e-300:
        raise GeometryError(
            f"the surface encloses no volume (volume = {vol!r} m^3); give a closed mesh."
        )
    s = a + b + c
    first = (det[:, None] * s).sum(axis=0) / 24.0
    second = (
        np.einsum("i,ij,ik->jk", det, a, a)
        + np.einsum("i,ij,ik->jk", det, b, b)
        + np.einsum("i,ij,ik->jk", det, c, c)
        + np.einsum("i,ij,ik->jk", det, s, s)
    ) / 120.0
    if vol < 0:
        vol, first, second = -vol, -first, -second
    com_rel = first / vol
    # second moment about the centre of mass
    c2 = second - vol * np.outer(com_rel, com_rel)
    inertia = density * (np.trace(c2) * np.eye(3) - c2)
    return MassProperties(
        float(density * vol), float(vol), com_rel + ref, 0.5 * (inertia + inertia.T)
    )


def ellipsoid_mass_properties(
    semi_axes: tuple[float, float, float], density: float = LIMESTONE_DENSITY_KG_M3
) -> MassProperties:
    """Analytic properties of a solid ellipsoid with semi-axes (a, b, c) along x, y, z.

    >>> mp = ellipsoid_mass_properties((1.0, 1.0, 1.0), 1.0)
    >>> round(mp.mass, 6), round(float(mp.inertia[2, 2]), 6)
    (4.18879, 1.675516)
    """
    a, b, c = (check_positive("semi-axis", x, unit="m") for x in semi_axes)
    vol = 4.0 / 3.0 * math.pi * a * b * c
    m = density * vol
    inertia = np.diag([m * (b * b + c * c), m * (a * a + c * c), m * (a * a + b * b)]) / 5.0
    return MassProperties(m, vol, np.zeros(3), inertia)


def box_mesh(size: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """Outward triangle surface of the box [0, sx] x [0, sy] x [0, sz] (for tests and cuboids)."""
    sx, sy, sz = size
    v = np.array(
        [[x, y, z] for x in (0.0, sx) for y in (0.0, sy) for z in (0.0, sz)], dtype=float
    )
    # vertex index = 4 ix + 2 iy + iz
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    f = []
    for q in quads:
        f.append((q[0], q[1], q[2]))
        f.append((q[0], q[2], q[3]))
    return v, np.array(f, dtype=np.int64)


def sphere_union_volume(
    centres: np.ndarray,
    radii: np.ndarray,
    *,
    voxels_per_radius: int = 6,
    max_voxels: int = 8_000_000,
) -> float:
    """Volume (m^3) of the union of overlapping spheres, counted on a voxel grid.

    Voxel centres inside any sphere are counted; the grid spacing is the smallest radius over
    ``voxels_per_radius`` (6 gives about 1 % on a single sphere, error shrinking with overlap).

    >>> v = sphere_union_volume(np.zeros((1, 3)), np.array([1.0]), voxels_per_radius=10)
    >>> abs(v / (4 / 3 * np.pi) - 1) < 0.02
    True
    """
    c = np.asarray(centres, dtype=float).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(c),))
    h = float(r.min()) / voxels_per_radius
    lo = (c - r[:, None]).min(axis=0)
    hi = (c + r[:, None]).max(axis=0)
    n = np.ceil((hi - lo) / h).astype(int) + 1
    if int(np.prod(n)) > max_voxels:
        h *= (np.prod(n) / max_voxels) ** (1 / 3)
        n = np.ceil((hi - lo) / h).astype(int) + 1
    grid = np.zeros(tuple(n), dtype=bool)
    ax = [lo[k] + h * np.arange(n[k]) for k in range(3)]
    for ci, ri in zip(c, r, strict=True):
        sl = []
        for k in range(3):
            i0 = max(int(math.floor((ci[k] - ri - lo[k]) / h)), 0)
            i1 = min(int(math.ceil((ci[k] + ri - lo[k]) / h)) + 1, n[k])
            sl.append(slice(i0, i1))
        dx = (ax[0][sl[0]] - ci[0])[:, None, None]
        dy = (ax[1][sl[1]] - ci[1])[None, :, None]
        dz = (ax[2][sl[2]] - ci[2])[None, None, :]
        grid[sl[0], sl[1], sl[2]] |= dx * dx + dy * dy + dz * dz <= ri * ri
    return float(grid.sum()) * h**3
