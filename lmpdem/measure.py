"""Measurements on particle configurations: exact sphere volume in slabs, porosity,
coordination, overlaps. Pure numpy/scipy.

Example:
    >>> import numpy as np
    >>> round(sphere_volume_in_slab(np.array([0.0]), np.array([1.0]), 0.0, 5.0)[0], 6)
    2.094395
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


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
