"""Reading aggregate photos and preparing them for segmentation.

Supported: PNG, JPEG, TIFF (and BMP), 8- or 16-bit, grey, colour or with an alpha channel.
Every image is turned into an 8-bit grey image (16-bit data are scaled by their own range so
a dim 12-bit camera frame keeps its contrast), then enhanced and de-noised: median filter,
linear percentile stretch, optional CLAHE (contrast-limited adaptive histogram equalisation;
Zuiderveld 1994), light Gaussian.

>>> import numpy as np
>>> g = to_grey(np.full((4, 4, 3), 200, np.uint8))
>>> g.dtype, g.shape
(dtype('uint8'), (4, 4))
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ImageError

log = logging.getLogger(__name__)

#: File suffixes read as images (lower case).
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".tif", ".tiff", ".bmp")


@dataclass(frozen=True)
class Enhancement:
    """Parameters of contrast enhancement and de-noising.

    stretch_percent: linear contrast stretch from this lower to (100 - it) upper percentile
        to 0..255 (negative switches it off).
    clahe_clip: CLAHE clip limit (0, the default, switches CLAHE off: it helps unevenly lit
        photos, but on evenly lit ones it amplifies background noise).
    clahe_tiles: CLAHE tile grid size (tiles per side).
    median_px: median filter aperture in pixels (odd; 0 or 1 switches it off); removes
        salt-and-pepper noise and isolated odd pixels.
    gauss_sigma_px: Gaussian smoothing sigma in pixels (0 switches it off).
    """

    stretch_percent: float = 0.5
    clahe_clip: float = 0.0
    clahe_tiles: int = 8
    median_px: int = 3
    gauss_sigma_px: float = 1.0


def _check_complete(path: Path, data: bytes) -> None:
    """Reject truncated PNG/JPEG files, which OpenCV may decode partly without an error."""
    suffix = path.suffix.lower()
    tail = data[-64:]
    if suffix == ".png" and b"IEND" not in tail:
        raise ImageError(f"{path}: PNG file is truncated (no IEND chunk); re-export the photo.")
    if suffix in (".jpg", ".jpeg") and b"\xff\xd9" not in data[-16:]:
        raise ImageError(
            f"{path}: JPEG file is truncated (no end-of-image marker); re-export the photo."
        )


def read_image(path: str | Path) -> np.ndarray:
    """Read an image file as stored (grey, colour or with alpha; 8- or 16-bit).

    Raises :class:`ImageError` naming the file if it is missing, empty, truncated or cannot be
    decoded.
    """
    import cv2

    p = Path(path)
    if not p.is_file():
        raise ImageError(f"{p}: image file not found.")
    data = p.read_bytes()
    if not data:
        raise ImageError(f"{p}: image file is empty (0 bytes).")
    _check_complete(p, data)
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_UNCHANGED)
    if img is None or img.size == 0:
        raise ImageError(
            f"{p}: cannot decode the image (unsupported or corrupt); use PNG, JPEG or TIFF."
        )
    if img.ndim == 3 and img.shape[2] not in (1, 3, 4):
        raise ImageError(f"{p}: {img.shape[2]} channels; expected grey, colour or colour+alpha.")
    return img


def to_grey(img: np.ndarray) -> np.ndarray:
    """Any stored image -> 8-bit single-channel grey.

    Colour is converted with the usual luma weights; alpha is dropped; 16-bit and float data
    are stretched from their min..max to 0..255 (an 8-bit image is left as it is).
    """
    import cv2

    a = np.asarray(img)
    if a.ndim == 3:
        if a.shape[2] == 4:
            a = cv2.cvtColor(a, cv2.COLOR_BGRA2GRAY)
        elif a.shape[2] == 3:
            a = cv2.cvtColor(a, cv2.COLOR_BGR2GRAY)
        else:
            a = a[:, :, 0]
    if a.dtype == np.uint8:
        return np.ascontiguousarray(a)
    f = a.astype(np.float64)
    lo, hi = float(f.min()), float(f.max())
    if hi <= lo:
        return np.zeros(a.shape, np.uint8)
    return np.round((f - lo) * (255.0 / (hi - lo))).astype(np.uint8)


def enhance(grey: np.ndarray, params: Enhancement | None = None) -> np.ndarray:
    """Contrast enhancement (CLAHE) and de-noising (median, Gaussian) of an 8-bit grey image."""
    import cv2

    p = params or Enhancement()
    out = grey
    if p.median_px and p.median_px > 1:
        k = int(p.median_px) | 1
        out = cv2.medianBlur(out, k)
    if p.stretch_percent >= 0:
        lo, hi = np.percentile(out, [p.stretch_percent, 100.0 - p.stretch_percent])
        if hi > lo:
            lut = np.clip((np.arange(256) - lo) * (255.0 / (hi - lo)), 0, 255).astype(np.uint8)
            out = cv2.LUT(out, lut)
    if p.clahe_clip > 0:
        clahe = cv2.createCLAHE(clipLimit=float(p.clahe_clip), tileGridSize=(p.clahe_tiles,) * 2)
        out = clahe.apply(out)
    if p.gauss_sigma_px > 0:
        out = cv2.GaussianBlur(out, (0, 0), float(p.gauss_sigma_px))
    return out


def list_images(folder: Path) -> list[Path]:
    """Image files directly inside ``folder`` (sorted by name)."""
    return sorted(
        q for q in folder.iterdir() if q.is_file() and q.suffix.lower() in IMAGE_SUFFIXES
    )
