"""Per-particle shape indices from an outline (pixels) and, if known, a thickness.

Definitions (references in ``docs/shape.md``):

* ``area``: pixel count of the filled outline x pixel area.
* ``equivalent_diameter = sqrt(4 area / pi)`` (ISO 9276-6).
* ``feret_max``, ``feret_min``: largest and smallest caliper widths of the outline (rotating
  calipers on the convex hull), plus one pixel: outline points are pixel centres, the edge
  lies half a pixel further out on both sides.
* ``aspect_ratio = feret_min / feret_max``; ``elongation = 1 - aspect_ratio`` (ISO 9276-6).
* ``circularity = 4 pi area / perimeter^2``; ``solidity = area / hull area`` (ISO 9276-6).
* ``form2d = sum_theta |R(theta + 4deg) - R(theta)| / R(theta)`` over theta = 0..356 deg, R the
  centroid-to-outline radius (AIMS Form2D, Masad et al. 2007); 0 for a circle.
* ``angularity`` (radius method, Masad et al. 2001): ``sum_theta |R(theta) - R_EE(theta)| /
  R_EE(theta)`` over theta = 0..355 deg in 5 deg steps, R_EE the radius of the equivalent
  ellipse (same area and second moments); 0 for an ellipse.
* ``gradient_angularity`` (AIMS GA, Masad 2004): ``sum_i |theta_i - theta_(i+3)| / (n/3 - 1)``
  of the outline direction at n points resampled every pixel, degrees.
* ``max_axis``: the maximum axis length, the largest vertex distance of the fitted polygon
  with sub-pixel vertices (:func:`lmpdem.shape.polygon.refine_vertices`: edges refitted by
  least squares, corners restored by intersecting them); ``feret_max`` when the outline is
  smooth (PGF = infinity) or when the polygon is shorter than ``feret_max``.
  ``max_axis_source`` says which (``polygon`` or ``feret``).
* ``sar = max_axis / thickness`` (the method's section aspect ratio: maximum axis length over
  cross-section height); ``fe_ratio`` is the same longest-over-thickness ratio of ASTM D4791,
  and ``fe_2``, ``fe_3``, ``fe_5`` flag ratios above 2, 3, 5 (flat-and-elongated at 1:2, 1:3,
  1:5).

>>> import numpy as np
>>> sq = np.array([[0, 0], [99, 0], [99, 99], [0, 99]], float)
>>> fmax, fmin = feret(sq, pixel_correction=0.0)
>>> round(fmax, 1), round(fmin, 1)
(140.0, 99.0)
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np


def _hull(points: np.ndarray) -> np.ndarray:
    import cv2

    pts = np.asarray(points, np.float32).reshape(-1, 1, 2)
    return cv2.convexHull(pts).reshape(-1, 2).astype(float)


def feret(points: np.ndarray, *, pixel_correction: float = 1.0) -> tuple[float, float]:
    """(Feret max, Feret min) in pixels of a point set, plus ``pixel_correction``."""
    h = _hull(points)
    if len(h) < 3:
        d = float(np.ptp(h, axis=0).max()) if len(h) else 0.0
        return d + pixel_correction, pixel_correction
    d = h[:, None, :] - h[None, :, :]
    fmax = float(np.sqrt((d**2).sum(-1)).max())
    e = np.roll(h, -1, axis=0) - h
    n = np.c_[-e[:, 1], e[:, 0]]
    n /= np.linalg.norm(n, axis=1, keepdims=True) + 1e-30
    proj = h @ n.T  # (points, edges)
    fmin = float((proj.max(0) - proj.min(0)).min())
    return fmax + pixel_correction, fmin + pixel_correction


def _radius_profile(points: np.ndarray, centre: np.ndarray, thetas_deg: np.ndarray) -> np.ndarray:
    rel = np.asarray(points, float) - centre
    ang = np.degrees(np.arctan2(rel[:, 1], rel[:, 0])) % 360.0
    r = np.hypot(rel[:, 0], rel[:, 1])
    order = np.argsort(ang)
    return np.interp(thetas_deg, ang[order], r[order], period=360.0)


def form2d(points: np.ndarray, centre: np.ndarray, step_deg: float = 4.0) -> float:
    """AIMS Form2D of an outline about ``centre``."""
    th = np.arange(0.0, 360.0, step_deg)
    r = _radius_profile(points, centre, th)
    return float(np.sum(np.abs(np.roll(r, -1) - r) / r))


def radius_angularity(points: np.ndarray, step_deg: float = 5.0) -> float:
    """Radius angularity index against the equivalent ellipse (Masad et al. 2001)."""
    p = np.asarray(points, float)
    c = p.mean(0)
    import cv2

    m = cv2.moments(p.astype(np.float32).reshape(-1, 1, 2))
    if m["m00"] == 0:
        return 0.0
    cx, cy = m["m10"] / m["m00"], m["m01"] / m["m00"]
    c = np.array([cx, cy])
    mu20, mu02, mu11 = m["mu20"] / m["m00"], m["mu02"] / m["m00"], m["mu11"] / m["m00"]
    cov = np.array([[mu20, mu11], [mu11, mu02]])
    evals, evecs = np.linalg.eigh(cov)
    evals = np.clip(evals, 1e-12, None)
    # ellipse with these second moments has semi-axes 2 sqrt(lambda)
    a, b = 2.0 * math.sqrt(evals[1]), 2.0 * math.sqrt(evals[0])
    phi = math.atan2(evecs[1, 1], evecs[0, 1])
    th = np.radians(np.arange(0.0, 360.0, step_deg))
    t = th - phi
    r_ee = a * b / np.sqrt((b * np.cos(t)) ** 2 + (a * np.sin(t)) ** 2)
    r = _radius_profile(p, c, np.degrees(th))
    return float(np.sum(np.abs(r - r_ee) / r_ee))


def gradient_angularity(points: np.ndarray) -> float:
    """AIMS-style gradient angularity: mean absolute direction change over 3 samples, deg."""
    p = np.asarray(points, float)
    seg = np.linalg.norm(np.diff(np.vstack([p, p[:1]]), axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = s[-1]
    n = int(total)
    if n < 9:
        return 0.0
    closed = np.vstack([p, p[:1]])
    q = np.c_[np.interp(np.arange(n), s, closed[:, 0]), np.interp(np.arange(n), s, closed[:, 1])]
    d = np.roll(q, -1, axis=0) - q
    th = np.degrees(np.arctan2(d[:, 1], d[:, 0]))
    dd = (np.roll(th, -3) - th + 180.0) % 360.0 - 180.0
    return float(np.abs(dd).sum() / (n / 3.0 - 1.0))


@dataclass
class ParticleShape:
    """Every per-particle value written to the CSV (lengths in mm, areas in mm^2)."""

    image: str
    particle: int
    sieve_lower_mm: float
    sieve_upper_mm: float | None
    pgf: float  # vertex count, or math.inf for a smooth outline (written "inf" in the CSV)
    pgf_polygon: int
    pgf_stable: bool
    smooth_rms_px: float
    dp_eps_px: float
    area_mm2: float
    perimeter_mm: float
    equivalent_diameter_mm: float
    feret_max_mm: float
    feret_min_mm: float
    max_axis_mm: float
    max_axis_source: str
    aspect_ratio: float
    elongation: float
    circularity: float
    solidity: float
    form2d: float
    angularity: float
    gradient_angularity: float
    thickness_mm: float | None
    thickness_source: str
    sar: float | None
    fe_ratio: float | None
    fe_2: bool | None
    fe_3: bool | None
    fe_5: bool | None
    centroid_x_px: float
    centroid_y_px: float
    split: bool = False  # cut out of an object of touching particles (lmpdem.shape.split)

    def row(self) -> dict:
        """Dict for ``csv.DictWriter``."""
        return asdict(self)


def solidity(contour_px: np.ndarray) -> float:
    """Outline area over its convex hull's area (1 for a convex outline)."""
    import cv2

    pts = np.asarray(contour_px, np.float32).reshape(-1, 1, 2)
    hull = float(cv2.contourArea(cv2.convexHull(pts)))
    return float(cv2.contourArea(pts)) / hull if hull > 0 else 1.0


def measure(
    contour_px: np.ndarray,
    area_px: int,
    pixel_size_mm: float,
) -> dict[str, float]:
    """Size and form indices of one outline; lengths in mm (see the module docstring)."""
    import cv2

    pts = np.asarray(contour_px, float)
    fmax, fmin = feret(pts)
    per_px = float(cv2.arcLength(pts.astype(np.float32).reshape(-1, 1, 2), True))
    hull_area = float(cv2.contourArea(_hull(pts).astype(np.float32).reshape(-1, 1, 2)))
    area_poly = float(cv2.contourArea(pts.astype(np.float32).reshape(-1, 1, 2)))
    s = pixel_size_mm
    area_mm2 = area_px * s * s
    return {
        "area_mm2": area_mm2,
        "perimeter_mm": per_px * s,
        "equivalent_diameter_mm": math.sqrt(4.0 * area_mm2 / math.pi),
        "feret_max_mm": fmax * s,
        "feret_min_mm": fmin * s,
        "aspect_ratio": fmin / fmax,
        "elongation": 1.0 - fmin / fmax,
        "circularity": 4.0 * math.pi * area_poly / per_px**2 if per_px > 0 else 0.0,
        "solidity": area_poly / hull_area if hull_area > 0 else 1.0,
        "form2d": form2d(pts, pts.mean(0)),
        "angularity": radius_angularity(pts),
        "gradient_angularity": gradient_angularity(pts),
    }


def max_axis(
    feret_max_px: float, polygon_max_axis_px: float, smooth: bool
) -> tuple[float, str]:
    """(maximum axis length in pixels, source): the polygon's unless the outline is smooth or
    the polygon is shorter than the pixel Feret max (module docstring).

    >>> max_axis(100.0, 102.5, False), max_axis(100.0, 99.0, False), max_axis(100.0, 101.0, True)
    ((102.5, 'polygon'), (100.0, 'feret'), (100.0, 'feret'))
    """
    if smooth or not polygon_max_axis_px >= feret_max_px:
        return float(feret_max_px), "feret"
    return float(polygon_max_axis_px), "polygon"


def thickness_indices(max_axis_mm: float, thickness_mm: float | None) -> dict[str, object]:
    """SAR and flat-and-elongated ratio/flags from the longest length and the thickness."""
    if thickness_mm is None or not thickness_mm > 0:
        return {"sar": None, "fe_ratio": None, "fe_2": None, "fe_3": None, "fe_5": None}
    r = max_axis_mm / thickness_mm
    return {"sar": r, "fe_ratio": r, "fe_2": r > 2.0, "fe_3": r > 3.0, "fe_5": r > 5.0}
