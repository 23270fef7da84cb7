"""Template families of the packing study (docs/method.md s. 5) and a general sphere filler.

* :func:`ellipsoid_clump`: a prolate spheroid of aspect ``SAR = a / b`` filled with spheres
  centred on its long axis, each the largest sphere inside the spheroid at its centre
  (``r(x)^2 = b^2 (1 - x^2 / (a^2 - b^2))``), the end spheres ``ratio`` times the middle one.
  Default counts by SAR: 1.5 -> 3, 2.0 -> 6, 2.5 -> 8, 3.0 -> 9, 3.5 -> 11 (the method's).
  Solid: the spheroid (analytic mass properties).
* :func:`polygon_clump`: a regular ``PGF``-gon filled with disks (spheres in the plane z = 0,
  for 2D runs), greedy: each new disk is the one, among disks inscribed in the polygon with
  radius between ``ratio`` and 1 times the inradius, that covers the most uncovered area.
  Default counts by PGF: 4 -> 25, 5 -> 21, 6 -> 19, 7 -> 22, 8 -> 17. Solid: the polygonal
  prism of thickness one disk diameter (its mass is per that thickness).
* :func:`fill_mesh`: any closed surface (trimesh, STL/OBJ/PLY): spheres inscribed in the
  surface (radius = depth below the surface, between ``ratio * r_max`` and ``r_max``) added
  greedily by uncovered volume until every point deeper than the smoothness depth
  ``h = r_min (1 - sin(smoothness / 2))`` that an allowed sphere can reach is covered (the
  dip between two spheres whose surfaces meet at the smoothness angle is ``h``). Reports the
  volume match (union of spheres / solid). Solid: the mesh.

>>> c = ellipsoid_clump(2.0)
>>> c.n_spheres, round(c.drawn["SAR"], 1)
(6, 2.0)
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
from scipy import sparse
from scipy.spatial import cKDTree

from ..checks import check_number, check_positive
from ..errors import GeometryError, InputError
from .massprops import (
    LIMESTONE_DENSITY_KG_M3,
    MassProperties,
    ellipsoid_mass_properties,
    mesh_mass_properties,
)
from .model import Clump

log = logging.getLogger(__name__)

__all__ = [
    "ELLIPSOID_SPHERES", "POLYGON_DISKS", "ellipsoid_clump", "ellipsoid_family",
    "polygon_clump", "polygon_family", "fill_mesh", "load_mesh",
]

#: The method's sphere counts of the ellipsoid clumps by SAR.
ELLIPSOID_SPHERES: dict[float, int] = {1.5: 3, 2.0: 6, 2.5: 8, 3.0: 9, 3.5: 11}
#: The method's disk counts of the regular-polygon clumps by PGF.
POLYGON_DISKS: dict[int, int] = {4: 25, 5: 21, 6: 19, 7: 22, 8: 17}


def ellipsoid_clump(
    sar: float,
    n_spheres: int | None = None,
    *,
    thickness_m: float = 10e-3,
    ratio: float = 0.5,
    density_kg_m3: float = LIMESTONE_DENSITY_KG_M3,
) -> Clump:
    """Spheroid clump of aspect ``sar`` (long axis along x, thickness ``thickness_m``)."""
    sar = check_number("SAR", sar, lo=1.0, lo_open=True, hi=10.0)
    if n_spheres is None:
        key = min(ELLIPSOID_SPHERES, key=lambda k: abs(k - sar))
        n_spheres = ELLIPSOID_SPHERES[key] if abs(key - sar) < 1e-9 else max(
            2, int(round(np.interp(sar, list(ELLIPSOID_SPHERES), list(ELLIPSOID_SPHERES.values()))))
        )
    n = int(check_number("n_spheres", n_spheres, lo=2, integer=True))
    ratio = check_number("ratio", ratio, lo=0.0, lo_open=True, hi=1.0, hi_open=True)
    b = 0.5 * check_positive("thickness_m", thickness_m, unit="m")
    a = sar * b
    c2 = a * a - b * b
    # end spheres: r(x_e) = ratio * b
    x_e = math.sqrt((1 - ratio**2) * c2)
    x = np.linspace(-x_e, x_e, n)
    r = b * np.sqrt(np.clip(1 - x * x / c2, 0, None))
    centres = np.stack([x, np.zeros(n), np.zeros(n)], axis=1)
    props = ellipsoid_mass_properties((a, b, b), density_kg_m3)
    name = f"ellipsoid_sar{sar:g}".replace(".", "p")
    return Clump(centres, r, props, solid="ellipsoid", family="ellipsoid", name=name,
                 drawn={"SAR": sar, "semi_axes_m": [a, b, b], "ratio": ratio, "n_spheres": n})


def ellipsoid_family(**kw: Any) -> list[Clump]:
    """The five ellipsoid clumps of the method (SAR 1.5-3.5)."""
    return [ellipsoid_clump(s, n, **kw) for s, n in ELLIPSOID_SPHERES.items()]


def _greedy_cover(
    samples: np.ndarray, depth: np.ndarray, r_lo: float, r_hi: float, *, count: int | None,
    required: np.ndarray | None = None, max_spheres: int = 500,
) -> tuple[np.ndarray, np.ndarray]:
    """Greedy inscribed-sphere cover of sample points (see module docstring)."""
    cand = np.flatnonzero(depth >= r_lo - 1e-12)
    if len(cand) == 0:
        raise GeometryError(
            f"no sphere of radius >= {r_lo:g} m fits inside the surface; lower the ratio."
        )
    rad = np.minimum(depth[cand], r_hi)
    tree = cKDTree(samples)
    rows, cols = [], []
    for j, (p, r) in enumerate(zip(samples[cand], rad, strict=True)):
        idx = tree.query_ball_point(p, r + 1e-12)
        rows.extend([j] * len(idx))
        cols.extend(idx)
    a = sparse.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(cand), len(samples)))
    # points no allowed sphere reaches are not required
    reach = np.asarray(a.sum(axis=0)).ravel() > 0
    need = reach if required is None else reach & required
    uncovered = need.astype(float)
    chosen: list[int] = []
    limit = count if count is not None else max_spheres
    while len(chosen) < limit:
        gain = a @ uncovered
        j = int(np.argmax(gain))
        if gain[j] <= 0 and count is None:
            break
        if gain[j] <= 0:  # fixed count: spread the rest over the largest remaining disks
            gain = rad * (~np.isin(np.arange(len(cand)), chosen))
            j = int(np.argmax(gain))
        chosen.append(j)
        uncovered[a[j].indices] = 0.0
    return samples[cand[chosen]], rad[chosen]


def polygon_clump(
    pgf: int,
    n_disks: int | None = None,
    *,
    circumradius_m: float = 5e-3,
    ratio: float = 0.5,
    density_kg_m3: float = LIMESTONE_DENSITY_KG_M3,
    grid: int = 64,
) -> Clump:
    """Regular ``pgf``-gon of disks in the plane z = 0 (module docstring)."""
    k = int(check_number("PGF", pgf, lo=3, hi=64, integer=True))
    if n_disks is None:
        n = POLYGON_DISKS.get(k, 20)
    else:
        n = int(check_number("n_disks", n_disks, lo=1, integer=True))
    R = check_positive("circumradius_m", circumradius_m, unit="m")
    ratio = check_number("ratio", ratio, lo=0.0, lo_open=True, hi=1.0)
    ang = 2 * math.pi * np.arange(k) / k + math.pi / k * (k % 2 == 0) + math.pi / 2 * (k % 2)
    verts = R * np.stack([np.cos(ang), np.sin(ang)], axis=1)
    inr = R * math.cos(math.pi / k)
    g = np.linspace(-R, R, grid)
    xy = np.stack(np.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    normals_ang = ang + math.pi / k
    nrm = np.stack([np.cos(normals_ang), np.sin(normals_ang)], axis=1)
    depth = inr - xy @ nrm.T
    d = depth.min(axis=1)
    inside = d > 0
    xy, d = xy[inside], d[inside]
    c2, r = _greedy_cover(xy, d, ratio * inr, inr, count=n)
    centres = np.hstack([c2, np.zeros((len(c2), 1))])
    thick = 2 * float(r.max())
    v3 = np.vstack([np.hstack([verts, np.full((k, 1), -thick / 2)]),
                    np.hstack([verts, np.full((k, 1), thick / 2)])])
    from .geometry import hull_mesh

    v, f = hull_mesh(v3)
    props = mesh_mass_properties(v, f, density_kg_m3)
    centres = centres - props.com
    v = v - props.com
    props = props.translated(-props.com)
    return Clump(centres, r, props, solid="polygon-prism", family="polygon",
                 name=f"polygon_pgf{k}", solid_vertices=v, solid_faces=f,
                 drawn={"PGF": k, "circumradius_m": R, "ratio": ratio, "n_disks": n,
                        "prism_thickness_m": thick})


def polygon_family(**kw: Any) -> list[Clump]:
    """The five regular-polygon disk clumps of the method (PGF 4-8)."""
    return [polygon_clump(p, n, **kw) for p, n in POLYGON_DISKS.items()]


def load_mesh(mesh: Any, source: str | None = None):
    """A closed :class:`trimesh.Trimesh` from a trimesh object or an STL/OBJ/PLY path."""
    import trimesh

    where = source or (str(mesh) if isinstance(mesh, (str, Path)) else "the mesh given")
    if isinstance(mesh, (str, Path)):
        p = Path(mesh)
        if not p.is_file():
            raise InputError(f"mesh file {p} does not exist.")
        try:
            mesh = trimesh.load(p, force="mesh")
        except Exception as exc:  # trimesh raises many kinds
            raise GeometryError(f"cannot read mesh {p}: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise GeometryError(f"{where} holds no triangle surface.")
    if not mesh.is_watertight:
        raise GeometryError(
            f"{where} is not closed (watertight = False, {len(mesh.faces)} faces): a clump "
            "needs a closed surface; repair it (e.g. trimesh.repair.fill_holes) first."
        )
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def fill_mesh(
    mesh: Any,
    *,
    ratio: float = 0.5,
    smoothness_deg: float = 150.0,
    resolution: int = 28,
    max_spheres: int = 400,
    density_kg_m3: float = LIMESTONE_DENSITY_KG_M3,
    name: str = "filled_mesh",
) -> Clump:
    """Pack spheres into a closed surface (module docstring). Mesh units are metres.

    The volume match (union of spheres / solid) is in ``clump.drawn["volume_match"]``.
    """
    import trimesh

    m = load_mesh(mesh)
    ratio = check_number("ratio", ratio, lo=0.0, lo_open=True, hi=1.0)
    smooth = check_number("smoothness_deg", smoothness_deg, lo=0.0, hi=180.0, hi_open=True,
                          unit="deg")
    lo, hi = m.bounds
    h = float((hi - lo).max()) / resolution
    axes = [np.arange(lo[k] + h / 2, hi[k], h) for k in range(3)]
    pts = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
    depth = trimesh.proximity.signed_distance(m, pts)  # > 0 inside
    inside = depth > 0
    pts, depth = pts[inside], depth[inside]
    if len(pts) < 4:
        raise GeometryError(f"the mesh is too thin for resolution {resolution}; raise it.")
    r_max = float(depth.max())
    r_min = ratio * r_max
    h_s = r_min * (1 - math.sin(math.radians(smooth) / 2))
    centres, radii = _greedy_cover(pts, depth, r_min, r_max, count=None,
                                   required=depth >= h_s, max_spheres=max_spheres)
    props: MassProperties = mesh_mass_properties(m.vertices, m.faces, density_kg_m3)
    com = props.com
    c = Clump(centres - com, radii, props.translated(-com), solid="mesh", family="filled-mesh",
              name=name, solid_vertices=np.asarray(m.vertices) - com,
              solid_faces=np.asarray(m.faces))
    match = c.volume_match()
    c.drawn = {"ratio": ratio, "smoothness_deg": smooth, "smoothness_depth_m": h_s,
               "r_max_m": r_max, "resolution": resolution, "volume_match": match}
    log.info("filled mesh %s: %d spheres, union/solid volume = %.3f", name, len(radii), match)
    return c
