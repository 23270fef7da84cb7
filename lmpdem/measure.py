"""Measurements on particle configurations: exact sphere volume in slabs and in a cylinder,
disk area in a rectangle, the covered fraction of a region (voxel union), porosity, overlaps,
body-to-body contacts and coordination. Pure numpy/scipy.

The solid fraction of a region counts every point covered by at least one sphere once
(overlaps of a clump's own spheres counted once). Lone spheres and disks: exact (spherical
caps, and a lens-area quadrature for spheres cut by the measurement cylinder; a chord
quadrature for disks cut by the measurement rectangle). Clumps: a voxel (pixel) union.

Example:
    >>> import numpy as np
    >>> round(float(sphere_volume_in_slab(np.array([0.0]), np.array([1.0]), 0.0, 5.0)[0]), 6)
    2.094395
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy.spatial import cKDTree

#: Gauss-Legendre nodes and weights of the lens-area quadrature
_GAUSS = np.polynomial.legendre.leggauss(48)


def sphere_volume_in_slab(z: np.ndarray, r: np.ndarray, z_lo: float, z_hi: float) -> np.ndarray:
    """Exact volume of each sphere (centre height ``z``, radius ``r``) between two planes."""
    def below(h: np.ndarray) -> np.ndarray:
        # volume of the part of a sphere under the plane at height centre + h, h in [-r, r]
        h = np.clip(h, -r, r)
        cap = (r + h) ** 2 * (2 * r - h) * np.pi / 3.0
        return cap

    return below(z_hi - z) - below(z_lo - z)


def slab_packing_fraction(z: np.ndarray, r: np.ndarray, area_m2: float, z_lo: float,
                          z_hi: float) -> float:
    """Solid fraction of a slab of cross-section ``area_m2`` between ``z_lo`` and ``z_hi``;
    spheres that cross the planes count only with the part inside."""
    if z_hi <= z_lo:
        raise ValueError(f"slab is empty: z_lo = {z_lo} m >= z_hi = {z_hi} m")
    return float(sphere_volume_in_slab(z, r, z_lo, z_hi).sum() / (area_m2 * (z_hi - z_lo)))


def overlaps(xyz: np.ndarray, r: np.ndarray, body: np.ndarray | None = None) -> np.ndarray:
    """Overlap depth of every touching pair (m), found with a k-d tree; with ``body`` (a body
    index per sphere), pairs of spheres of one body are left out."""
    tree = cKDTree(xyz)
    pairs = tree.query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if body is not None and len(pairs):
        pairs = pairs[body[pairs[:, 0]] != body[pairs[:, 1]]]
    if len(pairs) == 0:
        return np.zeros(0)
    d = np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1)
    ov = r[pairs[:, 0]] + r[pairs[:, 1]] - d
    return ov[ov > 0]


def _lens_area(a: np.ndarray, big_r: float, rho: np.ndarray) -> np.ndarray:
    """Area of the intersection of a circle of radius ``a`` at distance ``rho`` from the centre
    of a circle of radius ``big_r``."""
    a = np.asarray(a, float)
    rho = np.broadcast_to(rho, a.shape)
    out = np.zeros_like(a)
    inner = rho <= np.abs(big_r - a)
    out[inner] = np.pi * np.minimum(a[inner], big_r) ** 2
    part = ~inner & (rho < a + big_r) & (a > 0)
    if part.any():
        aa, rr = a[part], rho[part]
        c1 = np.clip((rr**2 + aa**2 - big_r**2) / (2 * rr * aa), -1, 1)
        c2 = np.clip((rr**2 + big_r**2 - aa**2) / (2 * rr * big_r), -1, 1)
        k = (-rr + aa + big_r) * (rr + aa - big_r) * (rr - aa + big_r) * (rr + aa + big_r)
        out[part] = (aa**2 * np.arccos(c1) + big_r**2 * np.arccos(c2)
                     - 0.5 * np.sqrt(np.clip(k, 0, None)))
    return out


def sphere_volume_in_cylinder(xyz: np.ndarray, r: np.ndarray, radius_m: float, z_lo: float,
                              z_hi: float) -> np.ndarray:
    """Volume of each sphere inside the cylinder ``x^2 + y^2 < radius_m^2``, ``z_lo < z < z_hi``.

    Spheres inside the cylinder's side: exact caps. Spheres cut by the side: the exact lens
    area of each horizontal slice, integrated over z with 48-point Gauss-Legendre in the angle
    (``z = z_c + r sin t``).
    """
    xyz, r = np.asarray(xyz, float), np.asarray(r, float)
    rho = np.hypot(xyz[:, 0], xyz[:, 1])
    z = xyz[:, 2]
    t_lo = np.arcsin(np.clip((z_lo - z) / r, -1, 1))
    t_hi = np.arcsin(np.clip((z_hi - z) / r, -1, 1))
    vol = np.zeros(len(r))
    full = rho + r <= radius_m
    h_lo, h_hi = np.sin(t_lo) * r, np.sin(t_hi) * r

    def below(h: np.ndarray, rr: np.ndarray) -> np.ndarray:
        return (rr + h) ** 2 * (2 * rr - h) * np.pi / 3.0

    vol[full] = below(h_hi[full], r[full]) - below(h_lo[full], r[full])
    cut = ~full & (rho - r < radius_m) & (t_hi > t_lo)
    if cut.any():
        x, w = _GAUSS
        lo, hi, rr, rh = t_lo[cut], t_hi[cut], r[cut], rho[cut]
        half = 0.5 * (hi - lo)
        t = 0.5 * (hi + lo)[:, None] + half[:, None] * x[None, :]
        a = rr[:, None] * np.cos(t)
        area = _lens_area(a, radius_m, np.repeat(rh[:, None], len(x), axis=1))
        vol[cut] = (area * rr[:, None] * np.cos(t) * w[None, :]).sum(axis=1) * half
    return vol


def disk_area_in_rect(xy: np.ndarray, r: np.ndarray, x_lo: float, x_hi: float, y_lo: float,
                      y_hi: float) -> np.ndarray:
    """Area of each disk inside the rectangle: exact for disks inside, a chord quadrature
    (``x = x_c + r sin t``, 48-point Gauss-Legendre) for disks cut by its sides.

    >>> a = disk_area_in_rect(np.array([[0.0, 0.0]]), np.array([1.0]), 0, 5, -5, 5)
    >>> float(a[0]) * 2 / np.pi
    1.0
    """
    xy, r = np.asarray(xy, float), np.asarray(r, float)
    x, y = xy[:, 0], xy[:, 1]
    area = np.zeros(len(r))
    full = (x - r >= x_lo) & (x + r <= x_hi) & (y - r >= y_lo) & (y + r <= y_hi)
    area[full] = np.pi * r[full] ** 2
    cut = ~full & (x + r > x_lo) & (x - r < x_hi) & (y + r > y_lo) & (y - r < y_hi)
    if cut.any():
        g, w = _GAUSS
        xc, yc, rr = x[cut], y[cut], r[cut]
        lo = np.arcsin(np.clip((x_lo - xc) / rr, -1, 1))
        hi = np.arcsin(np.clip((x_hi - xc) / rr, -1, 1))
        half = 0.5 * (hi - lo)
        t = 0.5 * (hi + lo)[:, None] + half[:, None] * g[None, :]
        s = rr[:, None] * np.cos(t)
        top = np.minimum(yc[:, None] + s, y_hi)
        bot = np.maximum(yc[:, None] - s, y_lo)
        chord = np.clip(top - bot, 0, None)
        area[cut] = (chord * rr[:, None] * np.cos(t) * w[None, :]).sum(axis=1) * half
    return area


def union_fraction(xyz: np.ndarray, r: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                   region: Callable[[Sequence[np.ndarray]], np.ndarray], h: float) -> float:
    """Share of a region covered by the union of spheres (3D) or disks (2D, ``len(lo) == 2``)
    on a grid of spacing ``h``: each grid point covered by one or more spheres counts once.

    ``region(axes)`` takes the grid's coordinate arrays (broadcastable, one per axis) and
    returns the mask of points inside the measurement region.

    >>> f = union_fraction(np.zeros((2, 2)), np.ones(2), np.array([-1.0, -1]), np.array([1.0, 1]),
    ...                    lambda ax: np.ones(np.broadcast(*ax).shape, bool), 0.01)
    >>> round(f, 2) == round(np.pi / 4, 2)
    True
    """
    dim = len(lo)
    axes = [np.arange(lo[k] + h / 2, hi[k], h) for k in range(dim)]
    mesh = np.meshgrid(*axes, indexing="ij", sparse=True)
    mask = np.broadcast_to(region(mesh), [len(a) for a in axes])
    occ = np.zeros([len(a) for a in axes], dtype=bool)
    pts = np.asarray(xyz, float)[:, :dim]
    for p, rad in zip(pts, np.asarray(r, float), strict=True):
        i0 = [max(0, int(math.floor((p[k] - rad - lo[k]) / h))) for k in range(dim)]
        i1 = [min(len(axes[k]), int(math.ceil((p[k] + rad - lo[k]) / h)) + 1) for k in range(dim)]
        if any(a >= b for a, b in zip(i0, i1, strict=True)):
            continue
        sub = np.meshgrid(*[axes[k][i0[k]:i1[k]] - p[k] for k in range(dim)], indexing="ij",
                          sparse=True)
        d2 = sum(s * s for s in sub)
        sl = tuple(slice(a, b) for a, b in zip(i0, i1, strict=True))
        occ[sl] |= d2 <= rad * rad
    n = int(mask.sum())
    if n == 0:
        raise ValueError("the measurement region holds no grid point")
    return float((occ & mask).sum() / n)


def body_contacts(xyz: np.ndarray, r: np.ndarray, mol: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """Touching body pairs (unique molecule-ID pairs, sorted) and the deepest sphere overlap
    (m) of each; spheres of one body are never a contact.

    >>> p, ov = body_contacts(np.array([[0, 0, 0], [1.9, 0, 0], [3.8, 0, 0.0]]), np.ones(3),
    ...                       np.array([1, 1, 2]))
    >>> p.tolist(), [round(float(x), 3) for x in ov]
    ([[1, 2]], [0.1])
    """
    xyz, r, mol = np.asarray(xyz, float), np.asarray(r, float), np.asarray(mol, int)
    pairs = cKDTree(xyz).query_pairs(2.0 * float(r.max()), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros((0, 2), int), np.zeros(0)
    i, j = pairs[:, 0], pairs[:, 1]
    ov = r[i] + r[j] - np.linalg.norm(xyz[i] - xyz[j], axis=1)
    keep = (ov > 0) & (mol[i] != mol[j])
    a, b = mol[i][keep], mol[j][keep]
    key = np.stack([np.minimum(a, b), np.maximum(a, b)], axis=1)
    if len(key) == 0:
        return np.zeros((0, 2), int), np.zeros(0)
    uniq, inv = np.unique(key, axis=0, return_inverse=True)
    deepest = np.zeros(len(uniq))
    np.maximum.at(deepest, inv.ravel(), ov[keep])
    return uniq, deepest


def coordination(pairs: np.ndarray, bodies: np.ndarray) -> tuple[float, float]:
    """Mean number of body contacts of ``bodies`` (molecule IDs; contacts with any body count,
    walls do not), and the share of those bodies with fewer than two contacts (rattlers)."""
    if len(bodies) == 0:
        return float("nan"), float("nan")
    if len(pairs):
        ids, n = np.unique(pairs.ravel(), return_counts=True)
    else:
        ids, n = np.zeros(0, int), np.zeros(0, int)
    count = dict(zip(ids.tolist(), n.tolist(), strict=True))
    z = np.array([count.get(int(b), 0) for b in bodies], float)
    return float(z.mean()), float((z < 2).mean())


def body_centres(xyz: np.ndarray, mol: np.ndarray, mass: np.ndarray
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Molecule IDs and mass centres of the bodies of a dump frame (per-atom masses)."""
    mol = np.asarray(mol, int)
    ids, inv = np.unique(mol, return_inverse=True)
    w = np.asarray(mass, float)
    tot = np.bincount(inv, weights=w)
    cen = np.stack([np.bincount(inv, weights=w * xyz[:, k]) for k in range(xyz.shape[1])], 1)
    return ids, cen / tot[:, None]
