"""Splitting touching particles: distance transform, watershed, merging across wide necks.

A convex particle's distance-to-background map has a single maximum (the distance function
of a convex set is concave), so every extra maximum of a segmented object comes from a
neck between particles, from a concave notch or from pixel noise on a ridge. The rule
(Vincent and Soille 1991 for the watershed, Beucher and Meyer 1993 for marker control;
lmpdem's merging criterion below):

1. distance transform of the object (``cv2.distanceTransform``, exact Euclidean);
2. every local maximum (3 x 3) is a marker; the watershed of the negated distance from those
   markers cuts the object into basins (flooding from the top in steps of 0.5 px, the pixels
   of each level taken by geodesic growth of the basins already there, so a pixel goes to
   the nearest basin on its level);
3. two adjacent basins are merged while the pass between them (the largest distance on
   their common boundary: half the width of the neck) is at least ``neck_ratio`` x the
   smaller of their two peaks (the inscribed radius of the smaller part): a neck that is not
   clearly narrower than the smaller particle is not a contact. Highest ratio first.
4. what is left of more than one basin is split; each cut is then straightened: a cut
   between basins is a valley of the distance map, which ends in the concave corners where
   two stones meet; of the chords between the outline's concave points near the cut (and
   the cut's own two ends on the outline) the one that leaves the two pieces most convex
   (area-weighted solidity) replaces the cut, if it beats the watershed cut (two touching
   stones meet along a line, and a wavy cut would add corners to both polygons). Parts
   smaller than ``min_part_px`` go back to their neighbour (step 3).

``neck_ratio`` 0.85 (default): the pass of two convex polygons touching along a contact of
length c is at most c / 2, so a contact is split while c < 1.7 x the smaller inradius (a
regular pentagon 150 px across has an inradius of 64 px and edges of 93 px: every
edge-to-edge contact of it is split). A convex particle alone has one maximum, and the
passes that pixel noise makes on its ridge are within a few per cent of the peak, so it is
never split; a notched one can be (bench/shape_accuracy.json, docs/shape.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..checks import check_number


@dataclass(frozen=True)
class SplitParams:
    """Parameters of :func:`split_object` (module docstring)."""

    enabled: bool = True
    neck_ratio: float = 0.85
    min_part_px: int = 200
    straighten: bool = True

    def validate(self) -> SplitParams:
        """Check ranges; returns self."""
        check_number("neck_ratio", self.neck_ratio, lo=0.0, lo_open=True, hi=1.0)
        check_number("min_part_px", self.min_part_px, lo=1, integer=True, unit="px")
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
    k3 = np.ones((3, 3), np.uint8)
    inside = mask > 0
    for t in np.arange(float(dist.max()), -0.5, -0.5):
        allowed = inside & (dist >= t) & (lab == 0)
        while allowed.any():
            grown = cv2.dilate(lab.astype(np.float32), k3).astype(np.int32)
            new = allowed & (grown > 0)
            if not new.any():
                break
            lab[new] = grown[new]
            allowed &= ~new
    return lab, n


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


def _cut_along(pair: np.ndarray, p: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, int] | None:
    """Components (4-connected) of ``pair`` cut by the line p-q (drawn 3 px past both ends);
    None unless it falls into two pieces of at least 10 % of the pair each (small pieces are
    left for the caller)."""
    import cv2

    length = float(np.hypot(*(q - p)))
    if length < 2.0:
        return None
    u = (q - p) / length
    a0, b0 = p - 3.0 * u, q + 3.0 * u
    m = pair.astype(np.uint8)
    cv2.line(m, (int(round(a0[0])), int(round(a0[1]))), (int(round(b0[0])), int(round(b0[1]))),
             0, 1, lineType=cv2.LINE_8)
    nc, comp = cv2.connectedComponents(m, connectivity=4)
    if nc < 3:
        return None
    sizes = np.bincount(comp.ravel(), minlength=nc)
    sizes[0] = 0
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


def split_object(mask: np.ndarray, params: SplitParams | None = None) -> np.ndarray:
    """Label image (0 background, 1..n particles) of one object's 0/255 or 0/1 mask."""
    import cv2

    p = (params or SplitParams()).validate()
    m = (np.asarray(mask) > 0).astype(np.uint8)
    if not p.enabled:
        return m.astype(np.int32)
    pad = np.pad(m, 1)
    dist = cv2.distanceTransform(pad, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    lab, n = _basins(pad, dist)
    if n > 1:
        lab = _merge(lab, dist, p.neck_ratio, p.min_part_px)
        if lab.max() > 1 and p.straighten:
            lab = _straighten(lab, pad)
    return lab[1:-1, 1:-1]
