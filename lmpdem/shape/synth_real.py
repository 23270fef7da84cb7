"""Synthetic photos with what real ones have: touching particles, notches, rough edges, light.

:func:`cluster_photo` lays out clusters of 1-5 convex polygons (:func:`~lmpdem.shape.synth.
random_convex_polygon`) that touch edge to edge: each new particle is placed against an
existing member, one of its edges on the line of one of the member's edges, antiparallel,
the two edges overlapping by the contact length (drawn uniform in ``contact_frac`` x the
smaller particle's perimeter, and at most the shorter of the two edges: two convex polygons
that touch without overlapping share at most one edge each). The overlap is staggered (it
starts at an end of one edge and ends at an end of the other), so the union has a concave
corner at each end of the contact. Other members stay at least ``gap_px`` away, so each
particle's neighbour count is exactly its number of contacts.

:class:`Realism` adds, per particle, a concave notch (a triangular cut into one free edge)
and rough edges (fractal noise on the outline: a random Fourier series with amplitudes
falling as ``k^-(hurst + 0.5)``, its RMS a fraction of the size), and per photo uneven
lighting (a linear gain ramp across the frame), a shadow side on every particle (its
brightness falls linearly across it away from the light) and a cast shadow (the silhouette
shifted away from the light, darker than the background).

>>> img, truth = cluster_photo([2], np.random.default_rng(0), size_px=60)
>>> [t.extra["neighbours"] for t in truth]
[1, 1]
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..checks import check_number
from ..errors import InputError
from .synth import _SS, SyntheticParticle, _feret_max, finish_image, random_convex_polygon

if TYPE_CHECKING:
    from collections.abc import Sequence


@dataclass(frozen=True)
class Realism:
    """What is added to the ideal silhouettes (all off by default).

    notch_prob: probability that a particle gets a triangular notch in one free edge.
    notch_depth: notch depth range, fraction of the particle's Feret max.
    rough_frac: RMS of the fractal outline noise, fraction of the Feret max (0.005 = 0.75 px
        at 150 px).
    rough_hurst: spectral exponent of that noise (amplitude of harmonic k ~ k^-(hurst+0.5)).
    lighting: gain ramp across the frame: the gain goes from 1 - lighting to 1 + lighting.
    shade: brightness lost on each particle's shadow side, fraction of the contrast.
    shadow_px: cast-shadow offset in pixels (0: none); shadow_depth its darkening as a
        fraction of the background level.
    light_deg: direction the light comes from (image coordinates, 0 = from +x).
    """

    notch_prob: float = 0.0
    notch_depth: tuple[float, float] = (0.06, 0.15)
    rough_frac: float = 0.0
    rough_hurst: float = 0.7
    lighting: float = 0.0
    shade: float = 0.0
    shadow_px: float = 0.0
    shadow_depth: float = 0.5
    light_deg: float = 135.0

    def validate(self) -> Realism:
        """Check the ranges; returns self."""
        check_number("notch_prob", self.notch_prob, lo=0.0, hi=1.0)
        check_number("notch_depth min", self.notch_depth[0], lo=0.0, hi=0.4)
        check_number("notch_depth max", self.notch_depth[1], lo=self.notch_depth[0], hi=0.4)
        check_number("rough_frac", self.rough_frac, lo=0.0, hi=0.05)
        check_number("rough_hurst", self.rough_hurst, lo=0.0, hi=2.0)
        check_number("lighting", self.lighting, lo=0.0, hi=0.9)
        check_number("shade", self.shade, lo=0.0, hi=0.9)
        check_number("shadow_px", self.shadow_px, lo=0.0, hi=100.0, unit="px")
        check_number("shadow_depth", self.shadow_depth, lo=0.0, hi=1.0)
        return self


def _rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def _perimeter(v: np.ndarray) -> float:
    return float(np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1).sum())


def _separation(a: np.ndarray, b: np.ndarray) -> float:
    """Largest gap between two convex polygons along their edge normals (< 0: overlap)."""
    best = -math.inf
    for p, q in ((a, b), (b, a)):
        e = np.roll(p, -1, axis=0) - p
        n = np.c_[e[:, 1], -e[:, 0]] / np.linalg.norm(e, axis=1)[:, None]
        # CCW polygon: outward normal is (ey, -ex) for y up; sign-agnostic via both checks
        for k in range(len(p)):
            pa, pb = p @ n[k], q @ n[k]
            best = max(best, pb.min() - pa.max(), pa.min() - pb.max())
    return best


def _place(member: np.ndarray, new: np.ndarray, contact: float, rng: np.random.Generator,
           ) -> tuple[np.ndarray, float] | None:
    """``new`` (centred, any rotation) moved so one of its edges lies on one of ``member``'s
    edges, antiparallel and outside, overlapping by ``contact`` (capped by the edges)."""
    n_m = len(member)
    i = int(rng.integers(n_m))
    a0, a1 = member[i], member[(i + 1) % n_m]
    ua = (a1 - a0) / np.linalg.norm(a1 - a0)
    la = float(np.linalg.norm(a1 - a0))
    ln = np.linalg.norm(np.roll(new, -1, axis=0) - new, axis=1)
    ok = np.flatnonzero(ln >= min(contact, la))
    j = int(rng.choice(ok)) if len(ok) else int(np.argmax(ln))
    b0, b1 = new[j], new[(j + 1) % len(new)]
    ub = (b1 - b0) / ln[j]
    # rotate new so that its edge j points along -ua
    ang = math.atan2(-ua[1], -ua[0]) - math.atan2(ub[1], ub[0])
    v = new @ _rot(ang).T
    b0, b1 = v[j], v[(j + 1) % len(v)]  # b0 -> b1 runs along -ua
    lb = float(ln[j])
    c = min(contact, la, lb)
    # staggered overlap: the new edge's end b1 sits at a0 + (la - c) ua (overlap at a's end)
    # or its start b0 at a0 + c ua (overlap at a's start)
    if rng.uniform() < 0.5:
        shift = a0 + (la - c) * ua - b1
    else:
        shift = a0 + c * ua - b0
    v = v + shift
    # it must lie outside the member (the shared line separates them)
    if _separation(member, v) < -1e-6 * la:
        return None
    return v, c


def _notch(v: np.ndarray, rng: np.random.Generator, depth: float, avoid: set[int]
           ) -> tuple[np.ndarray, int] | None:
    """Cut a triangular notch of ``depth`` into the middle of a free edge; returns the new
    vertices and the edge index used."""
    n = len(v)
    ln = np.linalg.norm(np.roll(v, -1, axis=0) - v, axis=1)
    free = [k for k in range(n) if k not in avoid and ln[k] > 2.5 * depth]
    if not free:
        return None
    k = int(rng.choice(free))
    a, b = v[k], v[(k + 1) % n]
    u = (b - a) / ln[k]
    inward = np.array([-u[1], u[0]])
    if np.dot(v.mean(0) - a, inward) < 0:
        inward = -inward
    w = rng.uniform(0.8, 1.4) * depth  # half width of the notch mouth
    t = rng.uniform(0.35, 0.65) * ln[k]
    pts = [a + (t - w) * u, a + t * u + depth * inward, a + (t + w) * u]
    return np.insert(v, k + 1, pts, axis=0), k


def _rough(v: np.ndarray, rng: np.random.Generator, rms_px: float, hurst: float,
           step_px: float = 0.5) -> np.ndarray:
    """Outline points every ``step_px`` along the polygon, displaced along the normal by a
    random Fourier series (fractal noise) of RMS ``rms_px``."""
    n = len(v)
    seg = np.roll(v, -1, axis=0) - v
    ln = np.linalg.norm(seg, axis=1)
    per = float(ln.sum())
    m = max(int(per / step_px), 8 * n)
    s = np.linspace(0.0, per, m, endpoint=False)
    cum = np.concatenate([[0.0], np.cumsum(ln)])
    k = np.clip(np.searchsorted(cum, s, side="right") - 1, 0, n - 1)
    frac = (s - cum[k]) / ln[k]
    p = v[k] + frac[:, None] * seg[k]
    # normals of the edges (outward for a CCW polygon in x-right, y-down is sign-free here)
    nrm = np.c_[seg[k, 1], -seg[k, 0]] / ln[k][:, None]
    if np.mean(np.einsum("ij,ij->i", p - v.mean(0), nrm)) < 0:
        nrm = -nrm
    harm = np.arange(2, max(int(per / 4.0), 3))
    amp = harm ** -(hurst + 0.5)
    phase = rng.uniform(0, 2 * np.pi, len(harm))
    d = (amp[:, None] * np.sin(2 * np.pi * harm[:, None] * s[None] / per + phase[:, None])
         ).sum(0)
    d *= rms_px / max(float(np.sqrt((d**2).mean())), 1e-12)
    return p + d[:, None] * nrm


@dataclass
class _Cluster:
    polys: list[np.ndarray]
    edges: list[int]
    neighbours: list[int]
    contacts: list[list[float]]
    fracs: list[list[float]]
    contact_edges: list[set[int]]


def _make_cluster(k: int, rng: np.random.Generator, size_px: float, edges: tuple[int, int],
                  regular_fraction: float, contact_frac: tuple[float, float], gap_px: float,
                  size_spread: float, max_tries: int = 200) -> _Cluster:
    def new_poly() -> tuple[np.ndarray, int]:
        n = int(rng.integers(edges[0], edges[1] + 1))
        p = random_convex_polygon(n, rng, regular=bool(rng.uniform() < regular_fraction))
        p = p @ _rot(rng.uniform(0, 2 * np.pi)).T
        s = size_px * rng.uniform(1.0 - size_spread, 1.0 + size_spread)
        p = p * (s / _feret_max(p))
        return p - p.mean(0), n

    p0, n0 = new_poly()
    cl = _Cluster([p0], [n0], [0], [[]], [[]], [set()])
    for _ in range(k - 1):
        for _try in range(max_tries):
            q, nq = new_poly()
            i = int(rng.integers(len(cl.polys)))
            p_small = min(_perimeter(cl.polys[i]), _perimeter(q))
            contact = rng.uniform(*contact_frac) * p_small
            got = _place(cl.polys[i], q, contact, rng)
            if got is None:
                continue
            v, c = got
            if any(_separation(o, v) < gap_px for j, o in enumerate(cl.polys) if j != i):
                continue
            cl.polys.append(v)
            cl.edges.append(nq)
            cl.neighbours[i] += 1
            cl.neighbours.append(1)
            cl.contacts[i].append(c)
            cl.contacts.append([c])
            cl.fracs[i].append(c / p_small)
            cl.fracs.append([c / p_small])
            # the edges in contact (by nearest edge midpoint) must not be notched
            for idx, poly in ((i, cl.polys[i]), (len(cl.polys) - 1, v)):
                other = v if idx == i else cl.polys[i]
                mid = 0.5 * (poly + np.roll(poly, -1, axis=0))
                dist = [float(np.min(np.linalg.norm(other - m, axis=1))) for m in mid]
                if idx == len(cl.contact_edges):
                    cl.contact_edges.append(set())
                cl.contact_edges[idx].add(int(np.argmin(dist)))
            break
        else:
            raise InputError(f"could not place particle {len(cl.polys) + 1} of a cluster of {k} "
                             f"in {max_tries} tries; lower the contact fraction.")
    return cl


def cluster_photo(
    cluster_sizes: Sequence[int],
    rng: np.random.Generator,
    *,
    size_px: float = 150.0,
    edges: tuple[int, int] = (3, 10),
    regular_fraction: float = 0.5,
    contact_frac: tuple[float, float] = (0.0, 1.0 / 3.0),
    gap_px: float = 6.0,
    size_spread: float = 0.1,
    realism: Realism | None = None,
    blur_sigma_px: float = 1.0,
    noise_sigma: float = 5.0,
    background: int = 40,
    foreground: int = 200,
) -> tuple[np.ndarray, list[SyntheticParticle]]:
    """A photo of clusters of touching convex polygons (module docstring).

    ``cluster_sizes``: particles per cluster (1 = isolated, 2-5 touching). Truth ``extra``:
    ``cluster``, ``neighbours`` (touching particles), ``contacts_px`` (contact lengths),
    ``contact_frac`` (longest contact over the smaller perimeter of the pair), ``notched``,
    ``area_px`` (area of the drawn polygon, notch included).
    """
    import cv2

    re = (realism or Realism()).validate()
    check_number("size_px", size_px, lo=20.0, hi=2000.0, unit="px")
    check_number("contact_frac max", contact_frac[1], lo=contact_frac[0], hi=0.5)
    sizes = [int(check_number("cluster size", k, lo=1, hi=8, integer=True)) for k in cluster_sizes]
    if not sizes:
        raise InputError("cluster_sizes is empty; give at least one cluster.")
    clusters = [_make_cluster(k, rng, size_px, edges, regular_fraction, contact_frac, gap_px,
                              size_spread) for k in sizes]
    # lay the clusters out in rows, each in a cell of its bounding box plus a margin
    margin = 0.35 * size_px + re.shadow_px
    boxes = [(np.concatenate(c.polys).min(0), np.concatenate(c.polys).max(0)) for c in clusters]
    cols = max(1, math.ceil(math.sqrt(len(clusters))))
    offsets, x, y, row_h, width = [], margin, margin, 0.0, 0.0
    for n, (lo, hi) in enumerate(boxes):
        if n and n % cols == 0:
            x, y, row_h = margin, y + row_h + margin, 0.0
        offsets.append(np.array([x, y]) - lo)
        x += float(hi[0] - lo[0]) + margin
        row_h = max(row_h, float(hi[1] - lo[1]))
        width = max(width, x)
    shape_hw = (int(y + row_h + margin), int(width))
    canvas = np.zeros((shape_hw[0] * _SS, shape_hw[1] * _SS), np.float32)
    shadow = np.zeros_like(canvas, dtype=np.uint8)
    light = np.array([math.cos(math.radians(re.light_deg)), math.sin(math.radians(re.light_deg))])
    truth: list[SyntheticParticle] = []
    for ci, (cl, off) in enumerate(zip(clusters, offsets, strict=True)):
        for pi, (v0, n) in enumerate(zip(cl.polys, cl.edges, strict=True)):
            v = v0 + off
            notched = False
            if re.notch_prob > 0 and rng.uniform() < re.notch_prob:
                got = _notch(v, rng, rng.uniform(*re.notch_depth) * size_px, cl.contact_edges[pi])
                if got is not None:
                    v, notched = got[0], True
            outline = v
            if re.rough_frac > 0:
                outline = _rough(v, rng, re.rough_frac * size_px, re.rough_hurst)
            pts = np.round(outline * _SS * 16).astype(np.int32)
            x0, y0 = (np.floor(outline.min(0)) * _SS).astype(int) - 2
            x1, y1 = (np.ceil(outline.max(0)) * _SS).astype(int) + 2
            mask = np.zeros((y1 - y0, x1 - x0), np.uint8)
            cv2.fillPoly(mask, [pts], 1, lineType=cv2.LINE_8, shift=4,
                         offset=(-int(x0) * 16, -int(y0) * 16))
            sub = canvas[y0:y1, x0:x1]
            bright: np.ndarray | np.float32 = np.float32(1.0)
            if re.shade > 0:  # linear fall-off across the particle, away from the light
                c = outline.mean(0)
                half = max(float(np.abs((outline - c) @ light).max()), 1e-6)
                yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32) / _SS
                ramp = ((xx - c[0]) * light[0] + (yy - c[1]) * light[1]) / half
                bright = (1.0 - re.shade * 0.5 * (1.0 - np.clip(ramp, -1.0, 1.0))
                          ).astype(np.float32)
            sub[...] = np.where(mask > 0, bright, sub)
            if re.shadow_px > 0:
                d = np.round(-light * re.shadow_px * _SS).astype(int)
                sy0, sx0 = y0 + d[1], x0 + d[0]
                shadow[sy0 : sy0 + mask.shape[0], sx0 : sx0 + mask.shape[1]] |= mask
            a_px = 0.5 * abs(float(np.dot(v[:, 0], np.roll(v[:, 1], -1))
                                   - np.dot(v[:, 1], np.roll(v[:, 0], -1))))
            truth.append(SyntheticParticle(
                v, n, _feret_max(v), (float(v0.mean(0)[0] + off[0]),
                                      float(v0.mean(0)[1] + off[1])),
                {"cluster": ci, "neighbours": cl.neighbours[pi], "contacts_px": cl.contacts[pi],
                 "contact_frac": max(cl.fracs[pi], default=0.0), "notched": notched,
                 "area_px": a_px, "cluster_size": len(cl.polys)}))
    if re.shadow_px > 0:  # the shadow darkens the background only
        bg_level = -re.shadow_depth * background / max(foreground - background, 1)
        canvas = np.where((shadow > 0) & (canvas == 0), np.float32(bg_level), canvas)
    gain = None
    if re.lighting > 0:
        h, w = shape_hw
        gy, gx = np.mgrid[0:h, 0:w].astype(np.float32)
        t = ((gx - w / 2) * light[0] + (gy - h / 2) * light[1]) / (0.5 * math.hypot(w, h))
        gain = 1.0 + re.lighting * t
    img = finish_image(canvas, rng, blur_sigma_px=blur_sigma_px, noise_sigma=noise_sigma,
                       background=background, foreground=foreground, gain=gain)
    return img, truth


@dataclass
class Match:
    """How one drawn particle was recovered (:func:`match_particles`).

    ``outcome``: ``one`` (exactly one blob, mostly this particle, covering most of it),
    ``merged`` (its blob also holds a large part of another particle), ``over_split`` (two or
    more blobs are mostly this particle), ``lost`` (no blob is mostly this particle).
    """

    truth: SyntheticParticle
    outcome: str
    blob: int | None  # index into the blob list when outcome == "one"
    coverage: float


def match_particles(blobs: Sequence, truth: Sequence[SyntheticParticle],
                    shape_hw: tuple[int, int], *, purity: float = 0.8,
                    coverage: float = 0.8) -> list[Match]:
    """Match segmented blobs (``.contour``) to the drawn particles by pixel overlap.

    A blob belongs to the particle it overlaps most; a particle is recovered as ``one`` when
    exactly one blob belongs to it, at least ``purity`` of that blob is the particle and the
    blob covers at least ``coverage`` of it.
    """
    import cv2

    h, w = shape_hw
    tl = np.zeros((h, w), np.int32)
    for k, t in enumerate(truth, start=1):
        cv2.fillPoly(tl, [np.round(t.vertices_px * 16).astype(np.int32)], k, shift=4)
    t_area = np.bincount(tl.ravel(), minlength=len(truth) + 1)
    owned: dict[int, list[tuple[int, float, float]]] = {}
    mixed: set[int] = set()
    for bi, b in enumerate(blobs):
        m = np.zeros((h, w), np.uint8)
        cv2.drawContours(m, [np.asarray(b.contour, np.int32).reshape(-1, 1, 2)], -1, 1, -1)
        ov = np.bincount(tl[m > 0], minlength=len(truth) + 1)
        ov[0] = 0
        k = int(np.argmax(ov))
        if k == 0:
            continue
        pur = ov[k] / max(int(m.sum()), 1)
        owned.setdefault(k, []).append((bi, float(pur), float(ov[k] / max(t_area[k], 1))))
        if pur < purity:
            mixed.update(int(j) for j in np.flatnonzero(ov > 0.2 * t_area.clip(1)) if j != k)
            mixed.add(k)
    out = []
    for k, t in enumerate(truth, start=1):
        own = owned.get(k, [])
        cov = max((c for _, _, c in own), default=0.0)
        if k in mixed:
            out.append(Match(t, "merged", None, cov))
        elif len(own) >= 2:
            out.append(Match(t, "over_split", None, cov))
        elif len(own) == 1 and own[0][1] >= purity and own[0][2] >= coverage:
            out.append(Match(t, "one", own[0][0], cov))
        elif len(own) == 1:
            out.append(Match(t, "merged" if own[0][1] < purity else "lost", None, cov))
        else:
            # not the main particle of any blob: swallowed by a neighbour's blob, or lost
            out.append(Match(t, "merged" if t_area[k] > 0 and k in mixed else "lost", None, cov))
    return out
