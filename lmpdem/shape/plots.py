"""Pictures of what was measured: polygon overlays on photos, histograms with the fitted curve."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import numpy as np

from .gauss import GaussFit
from .image import read_image, to_grey

log = logging.getLogger(__name__)


def overlay_png(photo: Path, result: Any, out: Path) -> Path:
    """The photo with, per particle, its outline (cyan; orange if it was split off touching
    particles), its fitted polygon (green) with the vertices (red) and ``number:PGF``; a
    header line gives the counts (particles, split, border, dust)."""
    import math

    import cv2

    grey = to_grey(read_image(photo))
    img = cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)
    for row, poly, blob in zip(result.rows, result.polygons, result.blobs, strict=True):
        colour = (0, 140, 255) if blob.split else (255, 220, 0)
        cv2.polylines(img, [np.asarray(blob.contour, np.int32).reshape(-1, 1, 2)], True,
                      colour, 1)
        pts = np.round(poly).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], True, (0, 200, 0), 2)
        for x, y in pts.reshape(-1, 2):
            cv2.circle(img, (int(x), int(y)), 4, (0, 0, 255), -1)
        pgf = "inf" if math.isinf(row.pgf) else f"{int(row.pgf)}"
        cv2.putText(img, f"{row.particle}:{pgf}", (int(row.centroid_x_px) - 20,
                    int(row.centroid_y_px)), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 80, 0), 2)
    n_split = sum(bool(b.split) for b in result.blobs)
    head = (f"{len(result.rows)} particles ({n_split} split off touching ones), "
            f"{result.n_border_excluded} on the border, {result.n_dust} dust")
    cv2.putText(img, head, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 4)
    cv2.putText(img, head, (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (255, 255, 255), 1)
    out.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(out), img):
        log.warning("could not write overlay %s", out)
    return out


def histogram_pngs(stats: dict[str, dict[str, Any]], out_dir: Path) -> list[Path]:
    """One PNG per sieve: PGF and SAR histograms, the fitted and the published Gauss curves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for key, s in stats.items():
        fig, axes = plt.subplots(1, 2, figsize=(9, 3.5))
        for ax, what, width in ((axes[0], "pgf", 1.0), (axes[1], "sar", s["sar"]["bin_width"])):
            h = s[what]
            ax.bar(h["x"], h["fraction"], width=0.9 * width, color="0.7", label="measured")
            xs = np.linspace(min(h["x"]) - width, max(h["x"]) + width, 200)
            if h["fit"]:
                f = GaussFit.from_dict(h["fit"])
                label = f"fit xc={f.xc:.2f} w={f.w:.2f} R={f.R or 0:.3f}"
                ax.plot(xs, f.pdf(xs), "C0", label=label)
            pub = (s.get("published") or {}).get(what)
            if pub:
                f = GaussFit.from_dict(pub)
                ax.plot(xs, f.pdf(xs), "C3--", label="published")
            ax.set_xlabel(what.upper())
            ax.set_ylabel("fraction per bin")
            ax.legend(fontsize=7)
        fig.suptitle(f"sieve {key} mm, n = {s['n_particles']}")
        fig.tight_layout()
        p = out_dir / f"hist_{key}mm.png"
        fig.savefig(p, dpi=100)
        plt.close(fig)
        paths.append(p)
    return paths
