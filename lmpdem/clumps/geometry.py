"""Convex geometry for clumps: cut polyhedra, projected outlines, PGF/SAR, the virtual sieve.

Conventions: the clump's body frame has z up, the aggregate resting on its flat base, so the
"photograph from above" is the projection on the xy plane. Lengths in metres.

Virtual sieve criterion
-----------------------
A body passes a square opening of side ``s`` if, for some direction ``d`` and some rotation
about ``d``, its projection on the plane normal to ``d`` fits in an ``s x s`` square (it can
then be pushed straight through). The *passage size* of a body is the smallest such ``s``;
it passes a sieve if passage size <= opening and is retained if passage size > opening. For a
box a >= b >= c this is the b x c section (or the diagonal pass, ``(b + c)/sqrt(2)``, when
smaller). :func:`passage_size` searches directions (the body's axes and principal axes, a
hemisphere of 48 directions at 6-degree in-plane steps, then a local refinement of the
four best at 1 degree); being a search,
it can only over-estimate the true minimum, so "passes the upper sieve" is conservative and
"retained on the lower sieve" may err by the search resolution (about 0.5 % of the size).

>>> v = np.array([[x, y, z] for x in (0, 3) for y in (0, 2) for z in (0, 1)], float)
>>> round(passage_size(v), 3)
2.0
"""

from __future__ import annotations

import logging
import math

import numpy as np
from scipy.spatial import ConvexHull, HalfspaceIntersection, QhullError

from ..errors import GeometryError

log = logging.getLogger(__name__)

__all__ = [
    "halfspace_polytope",
    "hull_mesh",
    "outline_2d",
    "simplify_polygon",
    "polygon_edges",
    "max_feret",
    "passage_size",
    "clip_polytope",
]


def halfspace_polytope(
    normals: np.ndarray, offsets: np.ndarray, interior: np.ndarray
) -> np.ndarray:
    """Vertices of the convex polytope ``{x : normals @ x <= offsets}`` (a strictly interior
    point must be given). Raises :class:`GeometryError` if the set is empty or degenerate.
    """
    hs = np.hstack([np.asarray(normals, float), -np.asarray(offsets, float)[:, None]])
    try:
        pts = HalfspaceIntersection(hs, np.asarray(interior, float)).intersections
    except (QhullError, ValueError) as exc:
        raise GeometryError(f"cutting planes leave no solid ({exc.__class__.__name__}).") from exc
    return pts


def hull_mesh(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Outward-oriented triangle surface of the convex hull of ``points`` (vertices, faces)."""
    try:
        hull = ConvexHull(points)
    except (QhullError, ValueError) as exc:
        raise GeometryError(f"points span no volume ({exc.__class__.__name__}).") from exc
    v = hull.points[hull.vertices]
    remap = -np.ones(len(hull.points), dtype=np.int64)
    remap[hull.vertices] = np.arange(len(hull.vertices))
    f = remap[hull.simplices]
    # qhull's equations hold the outward normals: orient each triangle to match
    n = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    flip = np.einsum("ij,ij->i", n, hull.equations[:, :3]) < 0
    f[flip] = f[flip][:, [0, 2, 1]]
    return v, f


def outline_2d(xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex outline (hull vertices) of 2D points."""
    xy = np.asarray(xy, float)
    if len(xy) < 3:
        return xy.copy()
    if len(xy) <= _SMALL_HULL:
        idx = np.array(_monotone_chain(xy))
    else:
        try:
            idx = ConvexHull(xy).vertices  # qhull orders 2D hull vertices counter-clockwise
        except QhullError:
            return xy[[np.argmin(xy[:, 0]), np.argmax(xy[:, 0])]]
    # start at the lowest-x (then lowest-y) vertex, whichever way the hull was found
    h = xy[idx]
    return np.roll(h, -int(np.lexsort((h[:, 1], h[:, 0]))[0]), axis=0)


_SMALL_HULL = 64


def _monotone_chain(xy: np.ndarray) -> list[int]:
    """Indices of the counter-clockwise convex hull of a few 2D points (Andrew's monotone
    chain; collinear points dropped, like qhull), for the sizes where qhull's set-up cost
    dominates."""
    order = np.lexsort((xy[:, 1], xy[:, 0])).tolist()
    pts = xy.tolist()
    span = float(np.ptp(xy, axis=0).max())
    eps = 1e-12 * span * span  # turns below round-off count as collinear

    def half(seq: list[int]) -> list[int]:
        h: list[int] = []
        for i in seq:
            x, y = pts[i]
            while len(h) >= 2:
                ax, ay = pts[h[-2]]
                bx, by = pts[h[-1]]
                if (bx - ax) * (y - ay) - (by - ay) * (x - ax) > eps:
                    break
                h.pop()
            h.append(i)
        return h

    lower, upper = half(order), half(order[::-1])
    hull = lower[:-1] + upper[:-1]
    if len(hull) < 2:  # all points equal
        return order[:1]
    return hull


def _tri_area(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> np.ndarray:
    return 0.5 * np.abs((q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1])
                        - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0]))


def simplify_polygon(poly: np.ndarray, min_area: float, min_vertices: int = 3) -> np.ndarray:
    """Visvalingam-Whyatt simplification of a closed polygon: repeatedly drop the vertex whose
    triangle with its neighbours has the smallest area, while that area is below ``min_area``.

    The method's measurement replaces the curved boundary by polygon area (it cites
    Visvalingam and Whyatt); this is that step, with the tolerance as an area.

    >>> sq = np.array([[0, 0], [1, 0], [1, 0.5], [1.001, 1], [0, 1]], float)
    >>> len(simplify_polygon(sq, 0.01))
    4
    """
    pts = [tuple(p) for p in np.asarray(poly, float)]
    while len(pts) > min_vertices:
        a = np.array(pts)
        area = _tri_area(np.roll(a, 1, axis=0), a, np.roll(a, -1, axis=0))
        i = int(np.argmin(area))
        if area[i] >= min_area:
            break
        del pts[i]
    return np.array(pts)


def polygon_edges(poly: np.ndarray) -> np.ndarray:
    """Edge lengths of a closed polygon."""
    return np.linalg.norm(np.roll(poly, -1, axis=0) - poly, axis=1)


def max_feret(xy: np.ndarray) -> float:
    """Largest distance between two of the 2D points (the maximum axis length)."""
    h = outline_2d(xy)
    d = h[:, None, :] - h[None, :, :]
    return float(np.sqrt((d * d).sum(-1)).max())


def _fibonacci_hemisphere(n: int) -> np.ndarray:
    i = np.arange(n) + 0.5
    z = i / n  # z in (0, 1): upper hemisphere (a direction and its opposite are equivalent)
    phi = math.pi * (3.0 - math.sqrt(5.0)) * i
    s = np.sqrt(1 - z * z)
    return np.stack([s * np.cos(phi), s * np.sin(phi), z], axis=1)


_HEMI = _fibonacci_hemisphere(48)
_COARSE = np.linspace(0.0, 0.5 * math.pi, 15, endpoint=False)  # 6 degrees
_FINE = np.radians(np.arange(-6.0, 6.5, 1.0))  # 1 degree around the coarse best


def _frames(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors spanning the plane normal to each (unit) direction of ``d``."""
    helper = np.where(np.abs(d[:, [0]]) < 0.9, [[1.0, 0, 0]], [[0, 1.0, 0]])
    e1 = _cross(d, helper)
    e1 /= np.sqrt((e1 * e1).sum(axis=1))[:, None]
    return e1, _cross(d, e1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (n, 3) arrays (np.cross without its per-call overhead)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


def _uv(e1: np.ndarray, e2: np.ndarray, ang: np.ndarray) -> np.ndarray:
    """(3, n * 2 * m) projection axes: for each direction, the m rotated u then the m v."""
    c, s = np.cos(ang)[..., None], np.sin(ang)[..., None]
    u = c * e1[:, None, :] + s * e2[:, None, :]
    v = -s * e1[:, None, :] + c * e2[:, None, :]
    return np.concatenate([u, v], axis=1).reshape(-1, 3).T


def _widths(points: np.ndarray, uv: np.ndarray, n: int, m: int) -> np.ndarray:
    proj = points @ uv
    return (proj.max(axis=0) - proj.min(axis=0)).reshape(n, 2, m).max(axis=1)


def _square_sizes(
    points: np.ndarray, dirs: np.ndarray, angles: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For each direction (n, 3) and its in-plane angles ((m,) or (n, m)), the smallest
    square side holding the projection, and the angle that gave it."""
    d = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    e1, e2 = _frames(d)
    ang = np.broadcast_to(angles, (len(d), np.shape(angles)[-1]))
    width = _widths(points, _uv(e1, e2, ang), len(d), ang.shape[1])
    k = width.argmin(axis=1)
    rows = np.arange(len(d))
    return width[rows, k], ang[rows, k]


# The fixed part of the search, computed once: the body axes and the hemisphere at the coarse
# angles, and the perturbations of the two refinements (a fixed seed: the measure must be
# deterministic; same numbers as drawing them from default_rng(0) at every call).
_FIXED_DIRS = np.vstack([np.eye(3), _HEMI])
_FIXED_UV = _uv(*_frames(_FIXED_DIRS), np.broadcast_to(_COARSE, (len(_FIXED_DIRS), len(_COARSE))))
_rng0 = np.random.default_rng(0)
_PERT = [(sigma, sigma * _rng0.standard_normal((4, 12, 3))) for sigma in (0.06, 0.015)]
for _s, _p in _PERT:
    _p[:, 0] = 0.0
del _rng0, _s, _p


_COS_FINE, _SIN_FINE = np.cos(_FINE), np.sin(_FINE)
_EYE_UV = _FIXED_UV[:, : 3 * 2 * len(_COARSE)]
_HEMI_UV = _FIXED_UV[:, 3 * 2 * len(_COARSE):]


def passage_size(points: np.ndarray, pad: float = 0.0) -> float:
    """Passage size (m) of the convex hull of ``points`` dilated by ``pad`` (sphere radius):
    the side of the smallest square opening it goes through (module docstring).
    """
    p = np.asarray(points, float)
    if len(p) > 12:
        try:
            p = p[ConvexHull(p).vertices]
        except QhullError:
            pass
    # a fixed order (the search breaks ties by position): the result depends on the hull only
    p = p[np.lexsort(p.T[::-1])]
    p = p - p.mean(axis=0)
    _, axes = np.linalg.eigh(p.T @ p + 1e-30 * np.eye(3))
    # directions in the order: body axes, principal axes, hemisphere; one projection
    nc = len(_COARSE)
    uv = np.hstack([_EYE_UV, _uv(*_frames(axes.T), np.broadcast_to(_COARSE, (3, nc))), _HEMI_UV])
    proj = p @ uv
    width = (proj.max(axis=0) - proj.min(axis=0)).reshape(-1, 2, nc).max(axis=1)
    dirs = np.vstack([np.eye(3), axes.T, _HEMI])
    k = width.argmin(axis=1)
    size, ang = width[np.arange(len(dirs)), k], _COARSE[k]
    # refine twice: perturb the four best directions, 1-degree angles around their best angle
    nf = len(_FINE)
    for _sigma, pert in _PERT:
        best = np.argsort(size)[:4]
        trial = (dirs[best][:, None, :] + pert).reshape(-1, 3)
        e1, e2 = _frames(trial / np.sqrt((trial * trial).sum(axis=1))[:, None])
        # in-plane angles a + f (a: best coarse angle of the parent, f: the fine steps)
        a = np.repeat(ang[best], 12)
        base = a[:, None] + _FINE[None, :]
        c, s = np.cos(base)[..., None], np.sin(base)[..., None]
        u = c * e1[:, None, :] + s * e2[:, None, :]
        v = c * e2[:, None, :] - s * e1[:, None, :]
        proj = p @ np.concatenate([u, v], axis=1).reshape(-1, 3).T
        w2 = (proj.max(axis=0) - proj.min(axis=0)).reshape(-1, 2, nf).max(axis=1)
        k = w2.argmin(axis=1)
        rows = np.arange(len(trial))
        dirs = np.vstack([dirs[best], trial])
        size = np.concatenate([size[best], w2[rows, k]])
        ang = np.concatenate([ang[best], base[rows, k]])
    return float(size.min()) + 2.0 * pad


def clip_polytope(
    verts: np.ndarray, incidence: np.ndarray, normal: np.ndarray, offset: float, plane_id: int,
    tol: float = 1e-12,
) -> tuple[np.ndarray, np.ndarray] | None:
    """Cut a *simple* convex polytope (every vertex on exactly three planes) by the half-space
    ``normal . x <= offset``: the vertices beyond the plane are dropped and every edge that
    crosses it gives a new vertex. ``incidence`` (n, 3) holds the ids of the three planes
    through each vertex (two vertices share an edge iff they share two planes); the new
    vertices get ``plane_id``. Returns (vertices, incidence), or ``None`` when a vertex lies on
    the plane within ``tol`` times the body size (a degenerate cut; the caller draws another).
    Equivalent to :func:`halfspace_polytope` of all the planes, without qhull.

    >>> v = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    >>> inc = np.array([[0 if x > 0 else 1, 2 if y > 0 else 3, 4 if z > 0 else 5]
    ...                 for x, y, z in v])
    >>> v2, _ = clip_polytope(v, inc, np.array([1.0, 1.0, 0]) / 2**0.5, 0.5 ** 0.5, 6)
    >>> len(v2)
    10
    """
    s = verts @ normal - offset
    size = float(np.ptp(verts, axis=0).max())
    if np.any(np.abs(s) <= tol * size):
        return None
    out = s > 0
    if not out.any():
        return verts, incidence
    if out.all():
        return None
    ia, ib = np.nonzero(out)[0], np.nonzero(~out)[0]
    eq = incidence[ia][:, None, :, None] == incidence[ib][None, :, None, :]
    a, b = np.nonzero(eq.sum(axis=(2, 3)) == 2)
    if len(a) < 3:
        return None
    pa, pb = ia[a], ib[b]
    t = s[pa] / (s[pa] - s[pb])
    new_v = verts[pa] + t[:, None] * (verts[pb] - verts[pa])
    shared = incidence[pa][eq[a, b].any(axis=2)].reshape(-1, 2)
    new_inc = np.hstack([shared, np.full((len(a), 1), plane_id, dtype=incidence.dtype)])
    return np.vstack([verts[ib], new_v]), np.vstack([incidence[ib], new_inc])
