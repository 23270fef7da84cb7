"""Segmentation: every particle of a photo as an outline, border-touching ones excluded.

Steps: grey -> :func:`~lmpdem.shape.image.enhance` -> global Otsu threshold (Otsu 1979) ->
morphological opening (removes specks) -> holes filled -> touching particles split
(:mod:`lmpdem.shape.split`: straight cuts between concave corners; each part's ``split`` flag is
set) -> external outlines (``cv2.findContours``, every boundary pixel kept). The polarity
(bright particles on a dark background or the reverse) is detected from the image border,
which is background in a usable photo. Objects touching the image border are cut off by the
frame: they are excluded and counted. Objects smaller than ``min_area_px`` are dust and
are dropped and counted.

Particles are numbered 1..n left to right by centroid x (ties top to bottom): a thickness
table and a side view refer to these numbers, and the overlay image shows them.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field, replace

import numpy as np

from ..checks import check_choice, check_number
from .image import Enhancement, enhance, to_grey
from .split import SplitParams, split_object

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class SegmentParams:
    """Segmentation parameters.

    polarity: "auto" (from the image border), "bright" (particles lighter than background)
        or "dark".
    min_area_px: objects with fewer pixels are dust, dropped.
    open_px: size of the opening kernel in pixels (0 switches it off).
    enhancement: contrast enhancement and de-noising before thresholding.
    split: splitting of touching particles (``SplitParams(enabled=False)`` switches it off).
    """

    polarity: str = "auto"
    min_area_px: int = 200
    open_px: int = 3
    enhancement: Enhancement = field(default_factory=Enhancement)
    split: SplitParams = field(default_factory=SplitParams)


@dataclass
class Blob:
    """One segmented particle: outline (N, 2) int pixel centres, mask pixel count, bbox;
    ``split``: it was cut out of an object of touching particles."""

    id: int
    contour: np.ndarray
    area_px: int
    bbox: tuple[int, int, int, int]  # x, y, w, h
    centroid_px: tuple[float, float]
    split: bool = False


@dataclass
class Segmentation:
    """Result of :func:`segment`."""

    particles: list[Blob]
    n_border_excluded: int
    n_dust: int
    threshold: float
    polarity: str
    shape_hw: tuple[int, int]
    other: list[Blob] = field(default_factory=list)  # border-touching blobs (for scale bars)
    n_split_objects: int = 0  # objects cut into two or more particles
    foreground_fraction: float = 0.0  # share of the frame that is particle (after opening)


def binarize(grey8: np.ndarray, params: SegmentParams) -> tuple[np.ndarray, float, str]:
    """Enhanced 8-bit grey -> 0/255 mask of particles, the threshold and the polarity used."""
    import cv2

    check_choice("polarity", params.polarity, ("auto", "bright", "dark"))
    img = enhance(grey8, params.enhancement)
    thr, bw = cv2.threshold(img, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    polarity = params.polarity
    if polarity == "auto":
        border = np.concatenate([img[0], img[-1], img[:, 0], img[:, -1]])
        polarity = "bright" if float(np.median(border)) <= thr else "dark"
    if polarity == "dark":
        bw = 255 - bw
    if params.open_px and params.open_px > 1:
        k = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (params.open_px,) * 2)
        bw = cv2.morphologyEx(bw, cv2.MORPH_OPEN, k)
    return bw, float(thr), polarity


def segment(img: np.ndarray, params: SegmentParams | None = None) -> Segmentation:
    """Find every particle in a photo (any bit depth / colour) and return their outlines.

    >>> import numpy as np, cv2
    >>> a = np.zeros((100, 200), np.uint8)
    >>> _ = cv2.circle(a, (50, 50), 20, 255, -1); _ = cv2.circle(a, (195, 50), 20, 255, -1)
    >>> s = segment(a)
    >>> len(s.particles), s.n_border_excluded
    (1, 1)
    """
    import cv2

    p = params or SegmentParams()
    check_number("min_area_px", p.min_area_px, lo=1, integer=True)
    grey = to_grey(img)
    bw, thr, polarity = binarize(grey, p)
    contours, _ = cv2.findContours(bw, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    h, w = bw.shape
    inside: list[Blob] = []
    border: list[Blob] = []
    n_dust = 0
    n_split = 0
    for c in contours:
        x, y, bw_, bh = cv2.boundingRect(c)
        # the filled outline (holes filled): area without contour bias
        sub = np.zeros((bh, bw_), np.uint8)
        cv2.drawContours(sub, [c], -1, 255, -1, offset=(-x, -y))
        area = int(cv2.countNonZero(sub))
        if area < p.min_area_px:
            n_dust += 1
            continue
        parts: list[tuple[np.ndarray, np.ndarray]] = []  # (outline in the frame, part mask)
        if p.split.enabled and area >= 2 * p.min_area_px:
            lab = split_object(sub, replace(p.split, min_part_px=p.min_area_px))
            if lab.max() > 1:
                n_split += 1
                for k in range(1, int(lab.max()) + 1):
                    pm = (lab == k).astype(np.uint8) * 255
                    cs, _ = cv2.findContours(pm, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
                    cc = max(cs, key=cv2.contourArea)
                    one = np.zeros_like(pm)
                    cv2.drawContours(one, [cc], -1, 255, -1)
                    parts.append((cc + np.array([x, y], np.int32), one))
        if not parts:
            parts = [(c, sub)]
        for cc, pm in parts:
            px, py, pw, ph = cv2.boundingRect(cc)
            a = int(cv2.countNonZero(pm))
            if a < p.min_area_px:
                n_dust += 1
                continue
            m = cv2.moments(pm, binaryImage=True)
            cx, cy = x + m["m10"] / m["m00"], y + m["m01"] / m["m00"]
            blob = Blob(0, cc.reshape(-1, 2), a, (px, py, pw, ph), (float(cx), float(cy)),
                        split=len(parts) > 1)
            if px <= 0 or py <= 0 or px + pw >= w or py + ph >= h:
                border.append(blob)
            else:
                inside.append(blob)
    inside.sort(key=lambda b: (b.centroid_px[0], b.centroid_px[1]))
    for i, b in enumerate(inside, start=1):
        b.id = i
    log.debug(
        "segmented %d particles (%d on border, %d dust), threshold %.1f, %s",
        len(inside), len(border), n_dust, thr, polarity,
    )
    return Segmentation(inside, len(border), n_dust, thr, polarity, (h, w), border, n_split,
                        float(cv2.countNonZero(bw)) / float(h * w))
