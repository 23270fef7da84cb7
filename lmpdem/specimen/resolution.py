"""The two resolutions of a delivered clump: the spheres of its shape and those of its contacts.

As :func:`~lmpdem.specimen.delivery.deliver` uses them (docs/specimen.md): the shapes come
from the generator at its default rule (``r_e = mean opening / size_over_r_e``, 10: every
sieve passes the PGF/SAR round trip); for the compaction each solid is re-meshed
(:func:`remesh`) with spheres of radius ``mean opening / dem_size_over_r`` (5: about 35
spheres per clump in every group). With ``shell_only`` the spheres buried inside the lattice
(all six lattice neighbours present) are dropped (:func:`shell_spheres`), since they never
touch anything. ``sphere_ratio`` given: the old single rule ``r_e = sphere_ratio * lower``
for shape and contacts. The mass, centre and inertia of each body are the solid's (the
infile), never the spheres'.

>>> from lmpdem.clumps import CuboidCutGenerator
>>> c = CuboidCutGenerator(9.5, seed=1).clump(0)  # shape resolution: mean opening / 10
>>> dem = remesh(c, 0.5e-3 * (9.5 + 13.2) / DEFAULT_DEM_SIZE_OVER_R)
>>> dem.n_spheres < c.n_spheres, dem.mass_kg == c.mass_kg
(True, True)
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import cKDTree

from ..clumps import Clump
from ..errors import InputError

__all__ = ["DEFAULT_SIZE_OVER_R_E", "DEFAULT_DEM_SIZE_OVER_R", "shell_spheres", "remesh"]

#: Shape resolution: the solids come from the clump generator at its own default rule
#: (r_e = mean sieve opening / 10: every sieve passes the PGF/SAR round trip, docs/clumps.md).
DEFAULT_SIZE_OVER_R_E = 10.0
#: Contact resolution of the compaction: each solid re-meshed with spheres of radius mean
#: opening / 5 (about five radii across every clump, ~50 spheres; 1.425 mm for 4.75-9.5 mm,
#: as the old 0.3 x lower sieve); docs/specimen.md gives the cost and the round trip numbers.
DEFAULT_DEM_SIZE_OVER_R = 5.0


def shell_spheres(clump: Clump) -> np.ndarray:
    """The clump's spheres that are not buried: fewer than six lattice neighbours at one
    lattice spacing (the generator's lattice spacing is the sphere radius).

    >>> import numpy as np
    >>> from lmpdem.clumps import CuboidCutGenerator
    >>> c = CuboidCutGenerator(19.0, r_e_m=2e-3, seed=1).clump(0)
    >>> 0 < len(shell_spheres(c)) < c.n_spheres
    True
    """
    c, r = clump.centres, float(clump.radii.max())
    if len(c) < 27:
        return c
    tree = cKDTree(c)
    counts = np.array([len(x) for x in tree.query_ball_point(c, 1.01 * r)]) - 1
    keep = counts < 6
    return c[keep] if keep.any() else c


def remesh(clump: Clump, r: float, inset_r: float = 0.75) -> Clump:
    """The clump's solid re-meshed with spheres of radius ``r`` on a cubic lattice of spacing
    ``r`` centred on the solid's box, centres at least ``inset_r * r`` inside every face (the
    generator's convention); a solid too thin for that gets the inset halved until one point
    fits. A solid that still holds fewer than two points gets two, on its longest principal
    axis through its vertices' mean, as far apart as the solid allows (LAMMPS refuses a rigid
    body of one particle). Mass properties, solid and drawn values are kept.

    >>> from lmpdem.clumps import CuboidCutGenerator
    >>> c = CuboidCutGenerator(9.5, seed=1).clump(0)
    >>> coarse = remesh(c, 2.27e-3)
    >>> coarse.n_spheres < c.n_spheres and coarse.mass_kg == c.mass_kg
    True
    """
    from dataclasses import replace

    from scipy.spatial import ConvexHull

    v = clump.solid_vertices
    if v is None:
        raise InputError("remesh needs a clump with its solid (solid_vertices).")
    eq = ConvexHull(v).equations
    lo, hi = v.min(0), v.max(0)
    inset = inset_r * r
    pts = np.zeros((0, 3))
    for _ in range(8):
        axes = []
        for k in range(3):
            n = int(math.floor(max(hi[k] - lo[k] - 2 * inset, 0.0) / r + 1e-9)) + 1
            axes.append(0.5 * (lo[k] + hi[k]) + (np.arange(n) - 0.5 * (n - 1)) * r)
        g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        pts = g[(g @ eq[:, :3].T + eq[:, 3] <= -inset + 1e-12 * r).all(1)]
        if len(pts):
            break
        inset *= 0.5
    if len(pts) < 2:
        pts = _two_points(v, eq)
    out = replace(clump, centres=pts, radii=np.full(len(pts), r),
                  drawn={**clump.drawn, "dem_r_m": r, "shape_r_e_m": float(clump.radii.max())})
    return out


def _two_points(v: np.ndarray, eq: np.ndarray) -> np.ndarray:
    """Two points inside the convex solid (vertices ``v``, facet equations ``eq``): on the
    longest principal axis through the vertices' mean, each half-way from the mean to where the
    axis leaves the solid (the nearer side's distance)."""
    c0 = v.mean(0)
    u = np.linalg.svd(v - c0, full_matrices=False)[2][0]
    # the largest t with c0 +- t u inside: each facet n.x + d <= 0 bounds t by -(n.c0 + d)/|n.u|
    slack = -(eq[:, :3] @ c0 + eq[:, 3])
    t = float(np.min(slack / np.maximum(np.abs(eq[:, :3] @ u), 1e-300)))
    return np.array([c0 - 0.5 * t * u, c0 + 0.5 * t * u])

