"""Synthetic aggregate photos with known answers, for tests, benchmarks and demos.

Silhouettes of convex polygons (regular or irregular, 3-10 edges) are drawn with 4x
super-sampling (anti-aliased edges), then blurred and given Gaussian noise, on a plain
background. Orthographic projections of sphere clumps can be drawn the same way.

Irregular polygons are "visibly" polygonal by construction: every turning angle is at least
``min_turn_deg`` (default 20 deg, interior angle <= 160 deg) and every edge at least
``min_edge_frac`` (default 0.5) of the mean edge, so each vertex is a real corner; a corner
of 178 deg cannot be told from pixel noise by any method.

>>> rng = np.random.default_rng(0)
>>> v = random_convex_polygon(6, rng, regular=False)
>>> v.shape
(6, 2)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypedDict

import numpy as np

from ..checks import check_number
from ..errors import InputError

if TYPE_CHECKING:
    from collections.abc import Sequence

    from typing_extensions import Unpack

_SS = 4  # super-sampling factor


class FinishOptions(TypedDict, total=False):
    """The keyword arguments of :func:`finish_image` the photo makers pass on (``**finish``)."""

    blur_sigma_px: float
    noise_sigma: float
    background: int
    foreground: int
    bit_depth: int


def _turn_angles_deg(v: np.ndarray) -> np.ndarray:
    e = np.roll(v, -1, axis=0) - v
    ang = np.arctan2(e[:, 1], e[:, 0])
    d = np.diff(np.concatenate([ang, ang[:1]]))
    return np.degrees((d + np.pi) % (2 * np.pi) - np.pi)


def random_convex_polygon(
    n_edges: int,
    rng: np.random.Generator,
    *,
    regular: bool = False,
    min_turn_deg: float = 20.0,
    min_edge_frac: float = 0.5,
    max_tries: int = 10000,
) -> np.ndarray:
    """Vertices (n, 2) of a convex polygon on the unit circle scale (max radius 1), CCW.

    Regular: equal angles. Irregular: jittered vertex angles and radii, kept only if convex
    with every turning angle >= ``min_turn_deg`` and every edge >= ``min_edge_frac`` x mean.
    """
    n = int(check_number("n_edges", n_edges, lo=3, hi=64, integer=True))
    phase = rng.uniform(0, 2 * np.pi)
    if regular:
        t = phase + 2 * np.pi * np.arange(n) / n
        return np.c_[np.cos(t), np.sin(t)]
    for _ in range(max_tries):
        t = phase + 2 * np.pi * (np.arange(n) + rng.uniform(-0.3, 0.3, n)) / n
        t = np.sort(t)
        r = rng.uniform(0.8, 1.0, n)
        v = np.c_[r * np.cos(t), r * np.sin(t)]
        turns = _turn_angles_deg(v)
        edges = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
        if (turns > min_turn_deg).all() and (edges >= min_edge_frac * edges.mean()).all():
            return v / np.linalg.norm(v, axis=1).max()
    raise InputError(
        f"no irregular convex {n}-gon with turning angles >= {min_turn_deg} deg found in "
        f"{max_tries} tries; lower min_turn_deg."
    )


@dataclass
class SyntheticParticle:
    """Truth for one drawn particle: vertices in pixels, edge count, Feret max in pixels."""

    vertices_px: np.ndarray
    n_edges: int
    feret_max_px: float
    centre_px: tuple[float, float]
    extra: dict = field(default_factory=dict)


def _feret_max(v: np.ndarray) -> float:
    d = v[:, None, :] - v[None, :, :]
    return float(np.sqrt((d**2).sum(-1)).max())


def finish_image(
    canvas_ss: np.ndarray,
    rng: np.random.Generator,
    *,
    blur_sigma_px: float = 1.0,
    noise_sigma: float = 5.0,
    background: int = 40,
    foreground: int = 200,
    bit_depth: int = 8,
    gain: np.ndarray | None = None,
) -> np.ndarray:
    """Super-sampled 0/1 mask -> grey photo: downsample, blur, grey levels, noise.

    ``noise_sigma`` is in 8-bit grey levels; the contrast is ``foreground - background``.
    The mask may hold fractions (a darker particle side) or negative values (a shadow on the
    background); ``gain`` (one value per output pixel) multiplies the grey levels (uneven
    lighting) before the noise is added.
    """
    import cv2

    h, w = canvas_ss.shape[0] // _SS, canvas_ss.shape[1] // _SS
    cover = cv2.resize(canvas_ss.astype(np.float32), (w, h), interpolation=cv2.INTER_AREA)
    if blur_sigma_px > 0:
        cover = cv2.GaussianBlur(cover, (0, 0), blur_sigma_px)
    img = background + (foreground - background) * cover
    if gain is not None:
        img = img * gain
    if noise_sigma > 0:
        img = img + rng.normal(0.0, noise_sigma, img.shape)
    img = np.clip(img, 0, 255)
    if bit_depth == 16:
        return np.round(img * 257.0).astype(np.uint16)
    return np.round(img).astype(np.uint8)


def polygon_photo(
    polygons: list[np.ndarray],
    centres_px: list[tuple[float, float]],
    size_px: float | list[float],
    shape_hw: tuple[int, int],
    rng: np.random.Generator,
    *,
    rotate: bool = True,
    **finish: Unpack[FinishOptions],
) -> tuple[np.ndarray, list[SyntheticParticle]]:
    """Draw unit-scale polygons at ``centres_px`` with Feret max about ``size_px``.

    Returns the image and the truth per particle (vertices after rotation and scaling).
    """
    import cv2

    if np.isscalar(size_px):
        sizes = [float(size_px)] * len(polygons)  # type: ignore[arg-type]
    else:
        sizes = [float(s) for s in size_px]  # type: ignore[union-attr]
    canvas = np.zeros((shape_hw[0] * _SS, shape_hw[1] * _SS), np.uint8)
    truth = []
    for poly, c, s in zip(polygons, centres_px, sizes, strict=True):
        a = rng.uniform(0, 2 * np.pi) if rotate else 0.0
        rot = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        v = poly @ rot.T
        v = v * (float(s) / _feret_max(v))
        v = v + np.asarray(c, float)
        pts = np.round(v * _SS * 16).astype(np.int32)  # 4 fractional bits
        cv2.fillPoly(canvas, [pts], 1, lineType=cv2.LINE_8, shift=4)
        truth.append(SyntheticParticle(v, len(poly), _feret_max(v), (float(c[0]), float(c[1]))))
    return finish_image(canvas, rng, **finish), truth


def grid_photo(
    n_particles: int,
    rng: np.random.Generator,
    *,
    size_px: float = 150.0,
    edges: tuple[int, int] = (3, 10),
    regular_fraction: float = 0.5,
    margin: float = 1.25,
    edge_counts: Sequence[int] | np.ndarray | None = None,
    **finish: Unpack[FinishOptions],
) -> tuple[np.ndarray, list[SyntheticParticle]]:
    """A photo of ``n_particles`` random convex polygons laid out on a grid, none touching;
    their edge counts uniform in ``edges`` or given one per particle (``edge_counts``).

    >>> img, truth = grid_photo(4, np.random.default_rng(0), size_px=60)
    >>> img.shape[0] > 0 and len(truth) == 4
    True
    """
    n = int(check_number("n_particles", n_particles, lo=1, integer=True))
    cols = math.ceil(math.sqrt(n))
    rows = math.ceil(n / cols)
    cell = size_px * margin
    shape = (int(rows * cell + cell * 0.5), int(cols * cell + cell * 0.5))
    polys, centres = [], []
    if edge_counts is not None and len(edge_counts) != n:
        raise InputError(f"edge_counts has {len(edge_counts)} values for {n} particles.")
    for i in range(n):
        k = int(edge_counts[i]) if edge_counts is not None else int(rng.integers(edges[0],
                                                                                 edges[1] + 1))
        polys.append(random_convex_polygon(k, rng, regular=bool(rng.uniform() < regular_fraction)))
        r, c = divmod(i, cols)
        centres.append(((c + 0.75) * cell, (r + 0.75) * cell))
    return polygon_photo(polys, centres, size_px, shape, rng, **finish)


def clump_projection_photo(
    centres: np.ndarray,
    radii: np.ndarray | float,
    px_per_unit: float,
    rng: np.random.Generator,
    *,
    axis: int = 2,
    pad_px: int = 20,
    **finish: Unpack[FinishOptions],
) -> np.ndarray:
    """Orthographic projection of a sphere clump along ``axis`` (0=x, 1=y, 2=z) as a photo.

    ``centres`` (n, 3) and ``radii`` in any length unit; ``px_per_unit`` scales them.
    """
    import cv2

    c = np.asarray(centres, float)
    if c.ndim != 2 or c.shape[1] != 3:
        raise InputError(f"centres must have shape (n, 3), got {c.shape}.")
    r = np.broadcast_to(np.asarray(radii, float), (len(c),))
    keep = [i for i in range(3) if i != axis]
    xy = c[:, keep] * px_per_unit
    rp = r * px_per_unit
    lo = (xy - rp[:, None]).min(0) - pad_px
    hi = (xy + rp[:, None]).max(0) + pad_px
    xy = xy - lo
    w, h = (int(math.ceil(v)) for v in hi - lo)
    canvas = np.zeros((h * _SS, w * _SS), np.uint8)
    for (x, y), rr in zip(xy, rp, strict=True):
        cv2.circle(canvas, (int(x * _SS * 16), int(y * _SS * 16)), int(rr * _SS * 16), 1, -1,
                   lineType=cv2.LINE_8, shift=4)
    return finish_image(canvas, rng, **finish)
