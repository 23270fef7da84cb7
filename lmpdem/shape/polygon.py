"""Modified Douglas-Peucker polygon fit with an iterated tolerance; PGF = vertex count.

The method fits a polygon to each outline with a Douglas-Peucker algorithm (Douglas and
Peucker 1973; Ramer 1972) whose tolerance is found by iteration so that single odd pixels do
not add vertices, judging the fit by polygon area in place of the curved boundary. lmpdem's
reading of that rule, with every knob in :class:`DPParams`:

1. Tolerances ``eps_k = eps_start_px * eps_step**k`` are tried, up to
   ``eps_stop_frac * Feret_max``.
2. For each, the closed outline is simplified with Douglas-Peucker (``cv2.approxPolyDP``),
   then cleaned: vertices whose turning angle is below ``min_turn_deg`` are removed one at a
   time (flattest first), since such a vertex is a kink of a straight edge (odd pixels), and
   edges shorter than ``min_edge_frac * Feret_max`` are collapsed into one corner at the
   intersection of their neighbouring edges, since a blurred corner is an arc on which
   Douglas-Peucker may put two vertices.
3. The vertex count ``n(eps)`` is recorded with the area error
   ``|A_polygon - A_outline| / A_outline``.
4. The answer is the *first* (smallest-tolerance) vertex count that stays unchanged while the
   tolerance grows by at least the factor ``plateau_ratio`` and whose polygon keeps the area
   error below ``max_area_error``. Noise vertices disappear at small tolerances; a real corner
   survives a range of tolerances (a plateau); a tolerance so large that real corners are cut
   changes the area. If no count qualifies, the longest run is used and the result is
   flagged ``stable=False``.

Two further steps use the chosen polygon (parameters also in :class:`DPParams`):

* **Smooth outlines, PGF = infinity** (:func:`smooth_residual_px`). The method gives a disk
  PGF = infinity; Douglas-Peucker alone returns some large, unstable count. The outline is
  smoothed along its length (Gaussian, ``smooth_sigma_pts`` points, which removes the pixel
  staircase but not the polygon's corners), an ellipse is fitted to it
  (``cv2.fitEllipseDirect``, Fitzgibbon et al. 1999) and the RMS radial distance of the
  smoothed outline from that ellipse is taken. If it is at most ``smooth_rms_px`` (0.35 px)
  the outline has no corners a polygon could account for: PGF = ``math.inf``. Disks and
  ellipses (aspect up to 3) give 0.07-0.22 px at every size from 60 to 300 px; a regular
  10-gon, the roundest polygon of the judged set, gives 0.014 x its equivalent radius
  (0.54 px at 100 px across, 1.0 px at 150 px), so the rule separates them from about
  100 px across; smaller 10-gons (60 px: 0.23-0.32 px) read as smooth.
* ``convex_hull=True`` fits the convex hull of the outline (resampled every pixel) instead
  of the outline: the convention of :func:`lmpdem.clumps.measure_pgf`, for projections of
  sphere clumps whose lattice leaves steps and scallops in the outline. Off by default.
* **Sub-pixel vertices** (:func:`refine_vertices`), for the maximum axis length: every edge
  is refitted by total least squares to the outline pixels nearest to it, leaving out the
  ``refine_trim`` (20 %) of its length at each end (where blur and the opening round the
  corner), moved outwards by half a pixel (outline points are the centres of the boundary
  pixels, the edge lies half a pixel further out), and adjacent lines are intersected. This
  restores corners that blur retracts, sharp tips most of all.

>>> import numpy as np
>>> sq = np.array([[0, 0], [100, 0], [100, 100], [0, 100]])
>>> outline = np.concatenate([np.linspace(sq[i], sq[(i + 1) % 4], 50, endpoint=False)
...                           for i in range(4)]).round().astype(np.int32)
>>> fit_polygon(outline).n_vertices
4
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np

from ..checks import check_number

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class DPParams:
    """Parameters of the iterated-tolerance Douglas-Peucker fit (module docstring)."""

    eps_start_px: float = 1.0
    eps_step: float = 1.08
    eps_stop_frac: float = 0.2
    min_turn_deg: float = 12.0
    min_edge_frac: float = 0.1
    plateau_ratio: float = 2.5
    max_area_error: float = 0.05
    smooth_rms_px: float = 0.35
    smooth_sigma_pts: float = 2.0
    refine_trim: float = 0.2
    refine_offset_px: float = 0.5
    convex_hull: bool = False

    def validate(self) -> DPParams:
        """Check ranges; returns self."""
        check_number("eps_start_px", self.eps_start_px, lo=0.0, lo_open=True, unit="px")
        check_number("eps_step", self.eps_step, lo=1.0, lo_open=True)
        check_number("eps_stop_frac", self.eps_stop_frac, lo=0.0, lo_open=True, hi=1.0)
        check_number("min_turn_deg", self.min_turn_deg, lo=0.0, hi=90.0, unit="deg")
        check_number("min_edge_frac", self.min_edge_frac, lo=0.0, hi=0.5)
        check_number("plateau_ratio", self.plateau_ratio, lo=1.0)
        check_number("max_area_error", self.max_area_error, lo=0.0, lo_open=True)
        check_number("smooth_rms_px", self.smooth_rms_px, lo=0.0, unit="px")
        check_number("smooth_sigma_pts", self.smooth_sigma_pts, lo=0.0)
        check_number("refine_trim", self.refine_trim, lo=0.0, hi=0.45)
        check_number("refine_offset_px", self.refine_offset_px, lo=-1.0, hi=1.0, unit="px")
        return self


@dataclass
class PolygonFit:
    """Result of :func:`fit_polygon`.

    ``vertices`` (n, 2): the Douglas-Peucker polygon (outline points, pixels); ``refined``:
    the same polygon with sub-pixel vertices (:func:`refine_vertices`); ``smooth`` and
    ``smooth_rms_px``: the disk rule (module docstring).
    """

    vertices: np.ndarray
    eps_px: float
    area_error: float
    stable: bool
    trace: list[tuple[float, int]] = field(default_factory=list)
    refined: np.ndarray | None = None
    smooth: bool = False
    smooth_rms_px: float = math.nan

    @property
    def n_vertices(self) -> int:
        """The number of vertices (= edges) of the Douglas-Peucker polygon."""
        return int(len(self.vertices))

    @property
    def pgf(self) -> float:
        """PGF: ``math.inf`` for a smooth outline (disk rule), else :attr:`n_vertices`."""
        return math.inf if self.smooth else float(self.n_vertices)

    @property
    def max_axis_px(self) -> float:
        """Maximum axis length of the refined polygon (largest vertex distance), pixels."""
        v = self.refined if self.refined is not None else self.vertices
        if len(v) < 2:
            return 0.0
        d = v[:, None, :] - v[None, :, :]
        return float(np.sqrt((d**2).sum(-1)).max())


def turning_angles_deg(v: np.ndarray) -> np.ndarray:
    """Signed turning angle at each vertex of a closed polygon, degrees (CCW positive)."""
    v = np.asarray(v, float)
    nxt = np.concatenate([v[1:], v[:1]])
    e_out = nxt - v
    e_in = np.concatenate([e_out[-1:], e_out[:-1]])
    a = np.arctan2(e_out[:, 1], e_out[:, 0]) - np.arctan2(e_in[:, 1], e_in[:, 0])
    return np.degrees((a + np.pi) % (2 * np.pi) - np.pi)


def _polygon_area(v: np.ndarray) -> float:
    x, y = v[:, 0], v[:, 1]
    x1, y1 = np.concatenate([x[1:], x[:1]]), np.concatenate([y[1:], y[:1]])
    return 0.5 * abs(float(np.dot(x, y1) - np.dot(y, x1)))


def _merge_flat(v: np.ndarray, min_turn_deg: float) -> np.ndarray:
    """Remove the flattest vertex while its |turn| < min_turn_deg (keeping >= 3)."""
    v = np.asarray(v, float)
    while len(v) > 3:
        t = np.abs(turning_angles_deg(v))
        i = int(np.argmin(t))
        if t[i] >= min_turn_deg:
            break
        v = np.delete(v, i, axis=0)
    return v


def _line_intersection(p1, p2, p3, p4) -> np.ndarray | None:
    """Intersection of line p1-p2 with line p3-p4, None if (nearly) parallel."""
    d1, d2 = p2 - p1, p4 - p3
    den = d1[0] * d2[1] - d1[1] * d2[0]
    if abs(den) < 1e-9 * (np.linalg.norm(d1) * np.linalg.norm(d2) + 1e-30):
        return None
    t = ((p3[0] - p1[0]) * d2[1] - (p3[1] - p1[1]) * d2[0]) / den
    return p1 + t * d1


def _collapse_short(v: np.ndarray, min_edge_px: float, min_turn_deg: float) -> np.ndarray:
    """Collapse edges shorter than ``min_edge_px`` into one corner.

    A blurred corner is an arc; Douglas-Peucker may put two vertices on it, joined by a short
    edge. The two are replaced by the intersection of the neighbouring edges' lines (their
    midpoint if those are parallel or the intersection lies far away).
    """
    v = _merge_flat(v, min_turn_deg)
    while len(v) > 3:
        d = np.concatenate([v[1:], v[:1]]) - v
        e = np.hypot(d[:, 0], d[:, 1])
        i = int(np.argmin(e))
        if e[i] >= min_edge_px:
            break
        n = len(v)
        a, b = v[i], v[(i + 1) % n]
        q = _line_intersection(v[(i - 1) % n], a, b, v[(i + 2) % n])
        mid = 0.5 * (a + b)
        if q is None or np.linalg.norm(q - mid) > 2.0 * min_edge_px:
            q = mid
        v = v.copy()
        v[i] = q
        v = np.delete(v, (i + 1) % n, axis=0)
        v = _merge_flat(v, min_turn_deg)
    return v


def refine_vertices(
    outline: np.ndarray, vertices: np.ndarray, *, trim: float = 0.2, offset_px: float = 0.5,
    max_shift_frac: float = 0.15,
) -> np.ndarray:
    """Sub-pixel polygon vertices: refit every edge to its outline pixels, intersect.

    Each outline point is assigned to its nearest polygon edge; the points whose projection
    falls in the middle ``1 - 2 trim`` of that edge are fitted with a line by total least
    squares, the line is moved ``offset_px`` outwards (away from the centroid), and each
    vertex becomes the intersection of its two edges' lines. An edge with fewer than 4 such
    points keeps its Douglas-Peucker line; a vertex whose intersection is missing (parallel
    lines) or lies more than ``max_shift_frac`` x the longest edge from the Douglas-Peucker
    vertex is kept.

    >>> sq = np.array([[0, 0], [99, 0], [99, 99], [0, 99]], float)
    >>> outline = np.concatenate([np.linspace(sq[i], sq[(i + 1) % 4], 99, endpoint=False)
    ...                           for i in range(4)])
    >>> rounded = sq + [[2, 2], [-2, 2], [-2, -2], [2, -2]]  # corners retracted by blur
    >>> np.round(refine_vertices(outline, rounded, offset_px=0.0), 6).tolist()[0]
    [0.0, 0.0]
    """
    p = np.asarray(outline, float).reshape(-1, 2)
    v = np.asarray(vertices, float).reshape(-1, 2)
    n = len(v)
    if n < 3 or len(p) < 3 * n:
        return v.copy()
    a, d = v, np.roll(v, -1, axis=0) - v
    ln2 = (d**2).sum(1)
    ln = np.sqrt(ln2)
    if not (ln > 0).all():
        return v.copy()
    t = np.einsum("pnk,nk->pn", p[:, None, :] - a[None], d) / ln2[None]
    q = a[None] + np.clip(t, 0.0, 1.0)[..., None] * d[None]
    near = np.linalg.norm(p[:, None, :] - q, axis=-1).argmin(1)
    centre = p.mean(0)
    lines = []
    for i in range(n):
        m = (near == i) & (t[:, i] > trim) & (t[:, i] < 1.0 - trim)
        pts = p[m]
        if len(pts) >= 4:
            p0 = pts.mean(0)
            u = np.linalg.svd(pts - p0, full_matrices=False)[2][0]
        else:
            p0, u = a[i] + 0.5 * d[i], d[i] / ln[i]
        nrm = np.array([-u[1], u[0]])
        if float(np.dot(p0 - centre, nrm)) < 0:
            nrm = -nrm
        lines.append((p0 + offset_px * nrm, u))
    out = v.copy()
    for i in range(n):
        (p1, u1), (p2, u2) = lines[i - 1], lines[i]
        x = _line_intersection(p1, p1 + u1, p2, p2 + u2)
        if x is not None and np.linalg.norm(x - v[i]) <= max_shift_frac * ln.max():
            out[i] = x
    return out


def smooth_residual_px(outline: np.ndarray, sigma_pts: float = 2.0) -> float:
    """RMS radial distance (pixels) of the smoothed outline from its fitted ellipse.

    >>> t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    >>> disk = np.c_[60 + 50 * np.cos(t), 60 + 30 * np.sin(t)].round()
    >>> smooth_residual_px(disk) < 0.35
    True
    """
    import cv2
    from scipy.ndimage import gaussian_filter1d

    p = np.asarray(outline, float).reshape(-1, 2)
    if len(p) < 6:
        return math.inf
    if sigma_pts > 0:
        p = gaussian_filter1d(p, sigma_pts, axis=0, mode="wrap")
    (cx, cy), (w, h), ang = cv2.fitEllipseDirect(p.astype(np.float32).reshape(-1, 1, 2))
    a, b = 0.5 * w, 0.5 * h
    if not (a > 0 and b > 0 and math.isfinite(a) and math.isfinite(b)):
        return math.inf
    th = math.radians(ang)
    rel = p - np.array([cx, cy])
    x = rel[:, 0] * math.cos(th) + rel[:, 1] * math.sin(th)
    y = -rel[:, 0] * math.sin(th) + rel[:, 1] * math.cos(th)
    rho = np.sqrt((x / a) ** 2 + (y / b) ** 2)
    dev = np.hypot(x, y) * (1.0 - 1.0 / np.maximum(rho, 1e-12))
    return float(np.sqrt((dev**2).mean()))


def hull_outline(outline: np.ndarray) -> np.ndarray:
    """Convex hull of an outline, resampled about every pixel along its edges (N, 2).

    >>> len(hull_outline(np.array([[0, 0], [10, 0], [5, 2], [10, 10], [0, 10]])))
    40
    """
    import cv2

    h = cv2.convexHull(np.asarray(outline, np.float32).reshape(-1, 1, 2)).reshape(-1, 2)
    h = h.astype(float)
    out = []
    for i in range(len(h)):
        a, b = h[i], h[(i + 1) % len(h)]
        n = max(int(math.ceil(float(np.linalg.norm(b - a)))), 1)
        out.append(a + (b - a) * (np.arange(n)[:, None] / n))
    return np.concatenate(out) if out else h


def fit_polygon(outline: np.ndarray, params: DPParams | None = None) -> PolygonFit:
    """Fit the polygon to a closed outline (N, 2) in pixels; see the module docstring."""
    import cv2

    p = (params or DPParams()).validate()
    if p.convex_hull:
        outline = hull_outline(outline)
    pts = np.asarray(outline, np.float32).reshape(-1, 1, 2)
    a_out = abs(float(cv2.contourArea(pts)))
    hull = cv2.convexHull(pts).reshape(-1, 2)
    d = hull[:, None, :] - hull[None, :, :]
    feret = float(np.sqrt((d**2).sum(-1)).max()) if len(hull) > 1 else 0.0
    eps_stop = max(p.eps_stop_frac * feret, p.eps_start_px)
    n_steps = int(math.floor(math.log(eps_stop / p.eps_start_px) / math.log(p.eps_step))) + 1
    trace: list[tuple[float, int]] = []
    polys: list[np.ndarray] = []
    errs: list[float] = []
    ratio_needed = math.log(p.plateau_ratio) / math.log(p.eps_step)
    chosen: tuple[int, int] | None = None
    run_start = 0
    for k in range(n_steps):
        eps = p.eps_start_px * p.eps_step**k
        v = cv2.approxPolyDP(pts, eps, True).reshape(-1, 2).astype(float)
        if len(v) >= 3:
            v = _collapse_short(v, p.min_edge_frac * feret, p.min_turn_deg)
        trace.append((eps, len(v)))
        polys.append(v)
        errs.append(abs(_polygon_area(v) - a_out) / a_out if a_out > 0 else math.inf)
        if k > 0 and len(v) != trace[k - 1][1]:
            run_start = k
        # the first plateau long enough and faithful in area ends the search
        mid = (run_start + k) // 2
        if len(v) >= 3 and k - run_start >= ratio_needed - 1e-9 and errs[mid] <= p.max_area_error:
            chosen = (run_start, k)
            break
    if chosen is None:
        runs: list[tuple[int, int]] = []  # (start, end) inclusive indices
        s = 0
        for k in range(1, len(trace) + 1):
            if k == len(trace) or trace[k][1] != trace[s][1]:
                runs.append((s, k - 1))
                s = k
        ok = [r for r in runs if trace[r[0]][1] >= 3] or runs
        best = max(ok, key=lambda r: r[1] - r[0])
    else:
        best = chosen
    stable = chosen is not None
    a, b = best
    mid = (a + b) // 2
    v = polys[mid]
    refined = refine_vertices(outline, v, trim=p.refine_trim, offset_px=p.refine_offset_px)
    rms = smooth_residual_px(outline, p.smooth_sigma_pts)
    return PolygonFit(v, trace[mid][0], errs[mid], stable, trace, refined,
                      bool(rms <= p.smooth_rms_px), rms)
