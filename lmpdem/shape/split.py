"""Splitting touching particles: cuts between concave corners of the outline (default), or
distance transform and watershed (``method="watershed"``).

**Concave-corner cuts** (``method="defects"``, default). Two convex polygons that touch along
a segment make an outline with a concave corner at each end of the contact, and the straight
line between them is the contact; at an end where a corner of one meets a corner of the other
the outline has a convex corner (or none, if the two angles add up to about 180 deg) and the
contact continues the straight edge that leaves the concave corner. So, per object:

1. concave corners: outline points where the chord between the points ``concave_arm_px``
   (10) along the outline either side passes outside the object, at least
   ``concave_depth_px`` (2.5 px: a turn of about 30 deg) from the point, the deepest within
   the arm (an isolated convex particle, rough or not, has none); convex corners likewise
   with the chord inside;
2. candidate cuts: every pair of concave corners; from each concave corner, the straight
   edge leaving it (the longest straight stretch, line-fitted) continued to a convex corner
   within ``ray_tol_px`` (3 px) of the line, if the object's solidity is at most
   ``solidity_corner_ray`` (0.95), or to where the line leaves the object, if it is at most
   ``solidity_free_ray`` (0.93) (a notched single particle has one concave corner and a
   solidity of 0.956-0.997 on the tuning set, seed 7, so it is not cut);
3. a cut is drawn exactly along the pixel line between its two ends (the line's pixels go to
   the nearest piece), so it becomes one straight edge of each piece; it must leave two
   pieces of at least ``min_part_px`` and lower the hull deficiency (hull area - area,
   summed over the pieces) to at most ``gain`` (0.85) x the object's;
4. the ``beam`` (3) cuts with the lowest deficiency + ``cut_cost`` x length are tried, each
   piece decomposed the same way (clusters of 3-5), and the decomposition with the lowest
   total (deficiency of the final pieces + ``cut_cost`` x the total cut length, a cut that
   ends nowhere in particular counted ``free_ray_factor`` x its length) wins, the uncut
   object included: the shortest set of straight cuts that leaves convex pieces.

Every threshold was tuned on seed 7 of ``bench/shape_accuracy.py``'s photos; the accuracy
reported in docs/shape.md is measured on seed 500.

**Watershed** (``method="watershed"``; Vincent and Soille 1991, Beucher and Meyer 1993 for
marker control; lmpdem's merging criterion):

1. distance transform of the object (``cv2.distanceTransform``, exact Euclidean);
2. every local maximum (3 x 3) is a marker; the watershed of the negated distance from those
   markers cuts the object into basins (flooding from the top in steps of 0.5 px, the pixels
   of each level taken by geodesic growth of the basins already there, so a pixel goes to
   the nearest basin on its level);
3. two adjacent basins are merged while the pass between them (the largest distance on
   their common boundary: half the width of the neck) is at least ``neck_ratio`` x the
   smaller of their two peaks (the inscribed radius of the smaller part): a neck that is not
   clearly narrower than the smaller particle is not a contact. Highest ratio first.
4. what is left of more than one basin is split; each cut is then straightened: of the
   chords between the outline's concave points near the cut (and the cut's own two ends on
   the outline) the one that leaves the two pieces most convex (area-weighted solidity)
   replaces the cut, if it beats the watershed cut. Parts smaller than ``min_part_px`` go
   back to their neighbour (step 3).

``neck_ratio`` 0.85: the pass of two convex polygons touching along a contact of length c is
at most c / 2, so a contact is split only while c < 1.7 x the smaller inradius; long contacts
stay merged, which is why it is no longer the default (docs/shape.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_choice, check_number


@dataclass(frozen=True)
class SplitParams:
    """Parameters of :func:`split_object` (module docstring)."""

    enabled: bool = True
    method: str = "defects"
    min_part_px: int = 200
    # concave-corner cuts
    concave_arm_px: int = 10
    concave_depth_px: float = 2.5
    ray_tol_px: float = 3.0
    solidity_corner_ray: float = 0.95
    solidity_free_ray: float = 0.93
    gain: float = 0.85
    cut_cost: float = 3.0
    free_ray_factor: float = 1.5
    straight_px: int = 25
    beam: int = 3
    max_depth: int = 6
    # watershed
    neck_ratio: float = 0.85
    straighten: bool = True

    def validate(self) -> SplitParams:
        """Check ranges; returns self."""
        check_choice("method", self.method, ("defects", "watershed"))
        check_number("neck_ratio", self.neck_ratio, lo=0.0, lo_open=True, hi=1.0)
        check_number("min_part_px", self.min_part_px, lo=1, integer=True, unit="px")
        check_number("concave_arm_px", self.concave_arm_px, lo=2, hi=200, integer=True, unit="px")
        check_number("concave_depth_px", self.concave_depth_px, lo=0.0, lo_open=True, unit="px")
        check_number("ray_tol_px", self.ray_tol_px, lo=0.0, unit="px")
        check_number("solidity_corner_ray", self.solidity_corner_ray, lo=0.0, hi=1.0)
        check_number("solidity_free_ray", self.solidity_free_ray, lo=0.0, hi=1.0)
        check_number("gain", self.gain, lo=0.0, lo_open=True, hi=1.0)
        check_number("cut_cost", self.cut_cost, lo=0.0, unit="px")
        check_number("free_ray_factor", self.free_ray_factor, lo=1.0)
        check_number("straight_px", self.straight_px, lo=10, hi=500, integer=True, unit="px")
        check_number("beam", self.beam, lo=1, hi=10, integer=True)
        check_number("max_depth", self.max_depth, lo=1, hi=20, integer=True)
        return self


def _basins(mask: np.ndarray, dist: np.ndarray) -> tuple[np.ndarray, int]:
    """Watershed of -dist from its local maxima, inside ``mask`` (0 outside)."""
    import cv2
    from scipy import ndimage

    peak = (dist >= cv2.dilate(dist, np.ones((3, 3), np.uint8))) & (mask > 0) & (dist > 1.0)
    markers, n = ndimage.label(peak, structure=np.ones((3, 3)))
    if n <= 1:
        return (mask > 0).astype(np.int32), 1
    # flooding level by level (steps of 0.5 px of distance), each level's new pixels taken
    # by geodesic growth of the basins already there: ties go to the nearest basin
    lab = markers.astype(np.int32)
    inside = mask > 0
    for t in np.arange(float(dist.max()), -0.5, -0.5):
        _grow_labels(lab, inside & (dist >= t) & (lab == 0))
    return lab, n


def _grow_labels(lab: np.ndarray, allowed: np.ndarray) -> None:
    """Grow the labels of ``lab`` (in place) one 8-connected pixel ring at a time into the
    ``allowed`` pixels, until no allowed pixel touches a label."""
    import cv2

    k3 = np.ones((3, 3), np.uint8)
    allowed = allowed.copy()
    while allowed.any():
        grown = cv2.dilate(lab.astype(np.float32), k3).astype(np.int32)
        new = allowed & (grown > 0)
        if not new.any():
            break
        lab[new] = grown[new]
        allowed &= ~new


def _passes(lab: np.ndarray, dist: np.ndarray) -> dict[tuple[int, int], float]:
    """Pass height between each pair of adjacent labels: the largest min(dist) of two
    neighbouring pixels, one in each."""
    out: dict[tuple[int, int], float] = {}
    for a, b, da, db in ((lab[:, :-1], lab[:, 1:], dist[:, :-1], dist[:, 1:]),
                         (lab[:-1], lab[1:], dist[:-1], dist[1:]),
                         (lab[:-1, :-1], lab[1:, 1:], dist[:-1, :-1], dist[1:, 1:]),
                         (lab[:-1, 1:], lab[1:, :-1], dist[:-1, 1:], dist[1:, :-1])):
        m = (a != b) & (a > 0) & (b > 0)
        if not m.any():
            continue
        i, j = np.minimum(a[m], b[m]), np.maximum(a[m], b[m])
        h = np.minimum(da[m], db[m])
        key = i.astype(np.int64) * (int(lab.max()) + 1) + j
        order = np.argsort(key)
        key, h, i, j = key[order], h[order], i[order], j[order]
        first = np.r_[True, key[1:] != key[:-1]]
        idx = np.flatnonzero(first)
        hmax = np.maximum.reduceat(h, idx)
        for ii, jj, hh in zip(i[idx], j[idx], hmax, strict=True):
            k = (int(ii), int(jj))
            out[k] = max(out.get(k, 0.0), float(hh))
    return out


def _merge(lab: np.ndarray, dist: np.ndarray, ratio: float, min_part_px: int) -> np.ndarray:
    """Merge basins across wide necks (and parts under ``min_part_px``); relabel 1..n."""
    from scipy import ndimage

    n = int(lab.max())
    ids = np.arange(1, n + 1)
    peak = dict(zip(ids.tolist(), ndimage.maximum(dist, lab, ids).tolist(), strict=True))
    area = dict(zip(ids.tolist(), np.bincount(lab.ravel(), minlength=n + 1)[1:].tolist(),
                    strict=True))
    passes = _passes(lab, dist)
    parent = {i: i for i in ids.tolist()}

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    while True:
        best, best_key = -1.0, None
        for (i, j), h in passes.items():
            small = min(area[i], area[j]) < min_part_px
            r = 2.0 if small else h / max(min(peak[i], peak[j]), 1e-9)
            if r > best:
                best, best_key = r, (i, j)
        if best_key is None or best < ratio:
            break
        i, j = best_key
        parent[j] = i
        peak[i] = max(peak[i], peak[j])
        area[i] += area[j]
        new: dict[tuple[int, int], float] = {}
        for (a, b), h in passes.items():
            a2, b2 = (i if a == j else a), (i if b == j else b)
            if a2 == b2:
                continue
            k = (min(a2, b2), max(a2, b2))
            new[k] = max(new.get(k, 0.0), h)
        passes = new
    roots = sorted({find(i) for i in ids.tolist()})
    lut = np.zeros(n + 1, np.int32)
    for i in ids.tolist():
        lut[i] = roots.index(find(i)) + 1
    return lut[lab]


def _concave_points(mask: np.ndarray, step: int = 6) -> np.ndarray:
    """Outline points (x, y) at the bottom of a concavity: the midpoint of the chord to the
    points ``step`` along the outline either side lies outside the object, and it is the
    deepest such point within ``step`` either side."""
    import cv2

    cs, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    out = []
    h, w = mask.shape
    for c in cs:
        pts = c.reshape(-1, 2).astype(float)
        if len(pts) < 4 * step:
            continue
        mid = 0.5 * (np.roll(pts, step, axis=0) + np.roll(pts, -step, axis=0))
        mx = np.clip(np.round(mid[:, 0]).astype(int), 0, w - 1)
        my = np.clip(np.round(mid[:, 1]).astype(int), 0, h - 1)
        depth = np.where(mask[my, mx] == 0, np.hypot(*(pts - mid).T), 0.0)
        best = np.max([np.roll(depth, k) for k in range(-step, step + 1)], axis=0)
        keep = (depth >= 1.5) & (depth >= best)
        out.append(pts[keep])
    return np.concatenate(out) if out else np.zeros((0, 2))


def _solidity(piece: np.ndarray) -> float:
    import cv2

    cs, _ = cv2.findContours(piece.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return 0.0
    hull = float(cv2.contourArea(cv2.convexHull(np.concatenate(cs))))
    return float(piece.sum()) / hull if hull > 0 else 0.0


def _line_components(m: np.ndarray, p: np.ndarray, q: np.ndarray
                     ) -> tuple[np.ndarray, int, np.ndarray] | None:
    """``m`` cut by the 1-px line p-q drawn 3 px past both ends: its 4-connected components,
    their count (background included) and sizes (background 0); None when the line is under
    2 px or leaves one piece."""
    import cv2

    length = float(np.hypot(*(q - p)))
    if length < 2.0:
        return None
    u = (q - p) / length
    a0, b0 = p - 3.0 * u, q + 3.0 * u
    mm = m.astype(np.uint8)
    cv2.line(mm, (int(round(a0[0])), int(round(a0[1]))), (int(round(b0[0])), int(round(b0[1]))),
             0, 1, lineType=cv2.LINE_8)
    nc, comp = cv2.connectedComponents(mm, connectivity=4)
    if nc < 3:
        return None
    sizes = np.bincount(comp.ravel(), minlength=nc)
    sizes[0] = 0
    return comp, nc, sizes


def _cut_along(pair: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, int] | None:
    """Components (4-connected) of ``pair`` cut by the line p-q (drawn 3 px past both ends);
    None unless it falls into two pieces of at least 10 % of the pair each (small pieces are
    left for the caller)."""
    cut = _line_components(pair, p, q)
    if cut is None:
        return None
    comp, nc, sizes = cut
    if np.sort(sizes)[-2] < 0.1 * pair.sum():
        return None
    return comp, nc


def _straighten(lab: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Replace each cut between two parts by a straight chord between two concave points of
    the outline (or the cut's own ends), the one that leaves the two pieces most convex."""
    import cv2

    out = lab.copy()
    n = int(lab.max())
    k3 = np.ones((3, 3), np.uint8)
    inside = mask > 0
    outline = inside & (cv2.erode(inside.astype(np.uint8), k3) == 0)
    concave = _concave_points(inside)
    for i in range(1, n + 1):
        for j in range(i + 1, n + 1):
            di = cv2.dilate((out == i).astype(np.uint8), k3) > 0
            dj = cv2.dilate((out == j).astype(np.uint8), k3) > 0
            cut = di & dj & inside
            cpts = np.argwhere(cut)[:, ::-1].astype(float)  # x, y
            if len(cpts) < 3:
                continue
            ext = float(np.sqrt(((cpts - cpts.mean(0)) ** 2).sum(1)).max())
            cand = [c for c in concave if np.hypot(*(cpts - c).T).min() <= max(6.0, 0.3 * ext)]
            ends = np.argwhere(cut & outline)[:, ::-1].astype(float)
            if len(ends) >= 2:
                d = ((ends[:, None] - ends[None]) ** 2).sum(-1)
                e0, e1 = np.unravel_index(int(np.argmax(d)), d.shape)
                cand += [ends[e0], ends[e1]]
            pair = (out == i) | (out == j)
            best = (_solidity(out == i) * (out == i).sum() + _solidity(out == j) * (out == j).sum()
                    ) / pair.sum()
            best_cut = None
            for a in range(len(cand)):
                for b in range(a + 1, len(cand)):
                    got = _cut_along(pair, cand[a], cand[b])
                    if got is None:
                        continue
                    comp, nc = got
                    sizes = np.bincount(comp.ravel(), minlength=nc)
                    sizes[0] = 0
                    k0, k1 = np.argsort(sizes)[::-1][:2]
                    sol = (_solidity(comp == k0) * sizes[k0] + _solidity(comp == k1) * sizes[k1]
                           ) / (sizes[k0] + sizes[k1])
                    if sol > best + 1e-3:
                        best, best_cut = sol, (comp, k0, k1)
            if best_cut is None:
                continue
            comp, k0, k1 = best_cut
            s0, s1 = comp == k0, comp == k1
            li = i if (out[s0] == i).sum() >= (out[s0] == j).sum() else j
            new = np.zeros_like(out)
            new[s0], new[s1] = li, (j if li == i else i)
            rest = pair & (new == 0)  # the line and any small piece: to the nearest part
            for _ in range(8):
                if not rest.any():
                    break
                grown = cv2.dilate(new.astype(np.float32), k3).astype(np.int32)
                take = rest & (grown > 0)
                new[take] = grown[take]
                rest &= ~take
            out[pair] = np.where(new[pair] > 0, new[pair], out[pair])
    return out


def _outline(m: np.ndarray) -> np.ndarray:
    """The longest external outline of a boolean mask, (N, 2) float x, y."""
    import cv2

    cs, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return np.zeros((0, 2))
    return max(cs, key=len).reshape(-1, 2).astype(float)


def _corners(m: np.ndarray, ol: np.ndarray, arm: int, depth: float, concave: bool
             ) -> tuple[np.ndarray, np.ndarray]:
    """Concave (or convex) corners of outline ``ol``: points whose chord to the points ``arm``
    along either side passes outside (inside) the object at least ``depth`` away, the
    deepest within ``arm``; one per corner. Returns the points and their outline indices."""
    n = len(ol)
    if n < 4 * arm:
        return np.zeros((0, 2)), np.zeros(0, int)
    mid = 0.5 * (np.roll(ol, arm, axis=0) + np.roll(ol, -arm, axis=0))
    h, w = m.shape
    mx = np.clip(np.round(mid[:, 0]).astype(int), 0, w - 1)
    my = np.clip(np.round(mid[:, 1]).astype(int), 0, h - 1)
    outside = ~m[my, mx]
    sag = np.where(outside == concave, np.hypot(*(ol - mid).T), 0.0)
    best = np.max([np.roll(sag, k) for k in range(-arm, arm + 1)], axis=0)
    idx: list[int] = []
    for i in np.flatnonzero((sag >= depth) & (sag >= best)).tolist():
        if not idx or i - idx[-1] > arm:
            idx.append(i)
    if len(idx) > 1 and idx[0] + n - idx[-1] <= arm:
        idx.pop()
    out = np.array(idx, int)
    return ol[out], out


def _arm_line(ol: np.ndarray, i: int, side: int, min_px: int, tol: float = 1.2
              ) -> tuple[np.ndarray, np.ndarray] | None:
    """The straight outline stretch leaving point ``i`` on one side (from 5 px on, grown
    while no point is more than ``tol`` from its fitted line, at least ``min_px``): a point
    on the line and its direction, pointing from the stretch towards ``i``."""
    n = len(ol)
    best = None
    for k in sorted({min_px + 5, 25, 35, 50, 70, 100}):
        if k < min_px + 5:
            continue
        if k >= n // 3:
            break
        q = ol[(i + side * np.arange(5, k)) % n]
        c = q.mean(0)
        d = np.linalg.svd(q - c, full_matrices=False)[2][0]
        if np.abs((q - c) @ np.array([-d[1], d[0]])).max() > tol:
            break
        best = (c, d)
    if best is None:
        return None
    c, d = best
    return c, (d if d @ (ol[i] - c) >= 0 else -d)


def _hull_deficiency(m: np.ndarray) -> tuple[float, float]:
    """Solidity and hull area - area (px) of a boolean mask."""
    import cv2

    cs, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return 0.0, 0.0
    hull = float(cv2.contourArea(cv2.convexHull(np.concatenate(cs))))
    a = float(m.sum())
    return (a / hull if hull > 0 else 0.0), max(hull - a, 0.0)


def _segment_inside(m: np.ndarray, p: np.ndarray, q: np.ndarray) -> bool:
    """Every pixel of the segment p-q, 2 px from its ends on, lies in the object."""
    length = float(np.hypot(*(q - p)))
    t = np.linspace(0.0, 1.0, max(int(length), 2) + 1)
    t = t[(t * length > 2.0) & ((1.0 - t) * length > 2.0)]
    pts = p[None] + t[:, None] * (q - p)[None]
    return bool(m[np.round(pts[:, 1]).astype(int), np.round(pts[:, 0]).astype(int)].all())


def _cut_two(m: np.ndarray, p: np.ndarray, q: np.ndarray, min_px: int
             ) -> tuple[np.ndarray, np.ndarray] | None:
    """The two pieces of ``m`` cut along the pixel line p-q (drawn 3 px past both ends, its
    pixels then given to the nearest piece); None unless it makes exactly two pieces of at
    least ``min_px`` and 5 % of the object (crumbs under 1 % are given back)."""

    cut = _line_components(m, p, q)
    if cut is None:
        return None
    comp, nc, sizes = cut
    o = np.argsort(sizes)[::-1]
    total = float(m.sum())
    if sizes[o[1]] < max(min_px, 0.05 * total) or (nc > 3 and sizes[o[2]] > 0.01 * total):
        return None
    lab = np.zeros(m.shape, np.int32)
    lab[comp == o[0]] = 1
    lab[comp == o[1]] = 2
    _grow_labels(lab, m & (lab == 0))
    return lab == 1, lab == 2


def _candidate_cuts(m: np.ndarray, p: SplitParams, solidity: float
                    ) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """(end, end, free): pairs of concave corners, and rays from concave corners along the
    straight edge leaving them to a convex corner or (free) to where they leave the object."""
    ol = _outline(m)
    cc, ci = _corners(m, ol, p.concave_arm_px, p.concave_depth_px, concave=True)
    # a contact's end is a corner between straight edges (not two arcs: a clump of spheres)
    lines = [[_arm_line(ol, int(i), side, p.straight_px) for side in (1, -1)] for i in ci]
    keep = [k for k in range(len(cc)) if lines[k][0] is not None or lines[k][1] is not None]
    cc, ci, lines = cc[keep], ci[keep], [lines[k] for k in keep]
    cuts = [(cc[a], cc[b], False) for a in range(len(cc)) for b in range(a + 1, len(cc))]
    if solidity > max(p.solidity_corner_ray, p.solidity_free_ray) or not len(cc):
        return cuts
    vx, _ = _corners(m, ol, p.concave_arm_px, p.concave_depth_px, concave=False)
    h, w = m.shape
    t = np.arange(3.0, float(h + w), 0.5)
    for a in range(len(cc)):
        for line in lines[a]:
            if line is None:
                continue
            c0, d = line
            if solidity <= p.solidity_free_ray:  # to where the line leaves the object
                ray = (c0 + d * float(d @ (cc[a] - c0)))[None] + t[:, None] * d[None]
                xi, yi = np.round(ray[:, 0]).astype(int), np.round(ray[:, 1]).astype(int)
                ok = (xi >= 0) & (yi >= 0) & (xi < w) & (yi < h)
                ins = np.zeros(len(t), bool)
                ins[ok] = m[yi[ok], xi[ok]]
                out = np.flatnonzero(~ins)
                if len(out) and out[0] > 10:
                    cuts.append((cc[a], ray[out[0] - 1], True))
            if solidity <= p.solidity_corner_ray:  # to a convex corner on the line
                for v in vx:
                    e = v - c0
                    if (np.hypot(*(v - cc[a])) >= 5.0 and d @ e > 0
                            and abs(d[0] * e[1] - d[1] * e[0]) <= p.ray_tol_px):
                        cuts.append((cc[a], v, False))
    return cuts


def _decompose(m: np.ndarray, p: SplitParams, depth: int) -> tuple[float, list[np.ndarray]]:
    """(cost, pieces) of the best decomposition of boolean mask ``m`` (module docstring)."""
    solidity, d0 = _hull_deficiency(m)
    best: tuple[float, list[np.ndarray]] = (d0, [m])
    if depth >= p.max_depth:
        return best
    tried = []
    for a, b, free in _candidate_cuts(m, p, solidity):
        if not _segment_inside(m, a, b):
            continue
        got = _cut_two(m, a, b, p.min_part_px)
        if got is None:
            continue
        d = _hull_deficiency(got[0])[1] + _hull_deficiency(got[1])[1]
        if d <= p.gain * d0:
            length = float(np.hypot(*(b - a))) * (p.free_ray_factor if free else 1.0)
            tried.append((d + p.cut_cost * length, length, got))
    tried.sort(key=lambda x: x[0])
    for _, length, (s0, s1) in tried[: p.beam]:
        c0, p0 = _decompose(s0, p, depth + 1)
        c1, p1 = _decompose(s1, p, depth + 1)
        if c0 + c1 + p.cut_cost * length < best[0]:
            best = (c0 + c1 + p.cut_cost * length, p0 + p1)
    return best


def split_object(mask: np.ndarray, params: SplitParams | None = None) -> np.ndarray:
    """Label image (0 background, 1..n particles) of one object's 0/255 or 0/1 mask."""
    import cv2

    p = (params or SplitParams()).validate()
    m = (np.asarray(mask) > 0).astype(np.uint8)
    if not p.enabled:
        return m.astype(np.int32)
    pad = np.pad(m, 1)
    if p.method == "defects":
        lab = np.zeros(pad.shape, np.int32)
        for k, piece in enumerate(_decompose(pad > 0, p, 0)[1], start=1):
            lab[piece] = k
        return lab[1:-1, 1:-1]
    dist = cv2.distanceTransform(pad, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    lab, n = _basins(pad, dist)
    if n > 1:
        lab = _merge(lab, dist, p.neck_ratio, p.min_part_px)
        if lab.max() > 1 and p.straighten:
            lab = _straighten(lab, pad)
    return lab[1:-1, 1:-1]
