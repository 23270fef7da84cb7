"""A picture of a clump library: a grid of clumps seen from above and from the side.

Each cell shows one clump's spheres from above (xy, shaded by height: darker is lower) with
the polygon its measured PGF counts (:func:`~lmpdem.clumps.model.measure_pgf`: the hull of
the sphere centres, simplified), and a side view (xz) below it; the title gives the drawn
(target) and the measured PGF and SAR. ``lmpdem clumps generate`` writes it as
``gallery.png`` into the library folder.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..checks import check_number
from ..errors import InputError
from .geometry import max_feret, outline_2d, simplify_polygon
from .model import PGF_AREA_TOL_RF, measure_pgf, measure_sar

if TYPE_CHECKING:
    from collections.abc import Sequence

    from .model import Clump

#: File name of the gallery inside a library folder.
GALLERY_NAME = "gallery.png"


def _pgf_polygon(c: Clump) -> np.ndarray:
    r = float(c.radii.max())
    xy = c.centres[:, :2]
    hull = outline_2d(xy)
    if len(hull) < 3:
        return hull
    return simplify_polygon(hull, PGF_AREA_TOL_RF * r * (max_feret(xy) + 2.0 * r))


def write_gallery(clumps: Sequence[Clump], out: str | Path, *, max_clumps: int = 24,
                  title: str = "", cols: int = 6) -> Path:
    """Draw up to ``max_clumps`` clumps (the first ones) in a grid PNG at ``out``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import PatchCollection
    from matplotlib.patches import Circle

    n_max = int(check_number("gallery clumps", max_clumps, lo=1, hi=200, integer=True))
    if not clumps:
        raise InputError("no clumps to draw in a gallery; give at least one.")
    shown = list(clumps)[:n_max]
    cols = min(int(cols), len(shown))
    rows = math.ceil(len(shown) / cols)
    fig, axes = plt.subplots(2 * rows, cols, figsize=(2.3 * cols, 3.4 * rows),
                             gridspec_kw={"height_ratios": [3, 1] * rows}, squeeze=False)
    for k in range(rows * cols):
        top, side = axes[2 * (k // cols), k % cols], axes[2 * (k // cols) + 1, k % cols]
        for ax in (top, side):
            ax.set_axis_off()
            ax.set_aspect("equal")
        if k >= len(shown):
            continue
        c = shown[k]
        mm = c.centres * 1e3
        r = c.radii * 1e3 * np.ones(len(mm))
        z = mm[:, 2]
        shade = (z - z.min()) / max(float(np.ptp(z)), 1e-12)
        order = np.argsort(z)  # higher spheres drawn last, on top
        top.add_collection(PatchCollection(
            [Circle((mm[i, 0], mm[i, 1]), r[i]) for i in order],
            facecolor=plt.cm.Greys(0.85 - 0.6 * shade[order]), edgecolor="none"))
        poly = _pgf_polygon(c) * 1e3
        if len(poly) >= 3:
            top.plot(*np.vstack([poly, poly[:1]]).T, color="C3", lw=1.0)
        pad = float(r.max())
        top.set_xlim(mm[:, 0].min() - pad, mm[:, 0].max() + pad)
        top.set_ylim(mm[:, 1].min() - pad, mm[:, 1].max() + pad)
        order = np.argsort(mm[:, 1])
        side.add_collection(PatchCollection(
            [Circle((mm[i, 0], mm[i, 2]), r[i]) for i in order], facecolor="0.55",
            edgecolor="none"))
        side.set_xlim(mm[:, 0].min() - pad, mm[:, 0].max() + pad)
        side.set_ylim(mm[:, 2].min() - pad, mm[:, 2].max() + pad)
        d = c.drawn or {}
        tp = d.get("PGF")
        ts = d.get("SAR")
        t1 = f"PGF {tp if tp is not None else '-'} / {measure_pgf(c)}"
        t2 = f"SAR {ts:.2f} / {measure_sar(c):.2f}" if ts is not None else \
            f"SAR - / {measure_sar(c):.2f}"
        top.set_title(f"{c.name}\n{t1}\n{t2}", fontsize=7)
    fig.suptitle((title + "\n" if title else "") + "target / measured; top view shaded by "
                 "height (dark = low), red: the polygon the PGF counts; below: side view",
                 fontsize=8)
    fig.tight_layout()
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
