"""Batch analysis: a folder of aggregate photos -> per-particle CSV and per-sieve statistics.

Layout: ``PHOTOS_DIR/<sieve>/*.png``, one subfolder per sieve group named by its sieves, or
any layout with a ``sieve_map`` CSV; :mod:`lmpdem.shape.layout` finds the photos and reads
the CSVs (its names are re-exported here).

Thickness (for SAR and flat-and-elongated ratios), in order of preference:

* a thickness table CSV ``image,particle,thickness_mm`` (``image`` the file name or the path
  relative to PHOTOS_DIR; ``particle`` the 1-based number of :mod:`lmpdem.shape.segment`);
* a side-view folder holding, for each top photo, a photo with the same relative path taken
  from the side (camera axis parallel to the base plane and perpendicular to the top photo's
  y axis, same pixel size): particles are matched left to right, the height is the vertical
  extent of each side silhouette;
* none: SAR is left empty. Every row says which source was used (``thickness_source``).

Writing is safe: the CSV is rewritten through a temporary file and ``os.replace`` after every
image, the JSON at the end, so an interrupted batch keeps every image already analysed. A bad
image is reported (logged, listed in the JSON under ``errors``) and skipped.
"""

from __future__ import annotations

import csv
import json
import logging
import sys
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..checks import check_number, check_positive
from ..errors import ImageError, InputError
from ..runfolder import write_atomic
from .gauss import MIN_STABLE_SAMPLE, GaussFit, fit_gauss
from .image import read_image
from .indices import ParticleShape, feret, max_axis, measure, thickness_indices
from .indices import solidity as measure_solidity
from .layout import (
    STANDARD_SIEVES_MM,
    PhotoJob,
    discover,
    parse_sieve_name,
    read_thickness_table,
)
from .polygon import DPParams, fit_polygon
from .segment import Blob, SegmentParams, segment
from .stats import PUBLISHED_SOURCE, published_statistics

log = logging.getLogger(__name__)

__all__ = [
    "AnalysisParams", "ImageResult", "BatchResult", "analyze_image", "analyze_batch",
    "find_reference_disk", "find_scale_bar", "histogram_pgf", "histogram_sar", "sieve_statistics",
    # from .layout
    "STANDARD_SIEVES_MM", "PhotoJob", "discover", "parse_sieve_name", "read_thickness_table",
]


def find_reference_disk(blobs: list[Blob], min_aspect: float = 0.95,
                        params: DPParams | None = None) -> Blob | None:
    """The largest round object: a smooth outline (disk rule, PGF = inf) whose Feret min /
    Feret max is at least ``min_aspect``; a coin or a printed disk of known diameter."""
    best = None
    for b in blobs:
        fmax, fmin = feret(b.contour)
        if fmin / fmax >= min_aspect and fit_polygon(b.contour, params).smooth:
            if best is None or b.area_px > best.area_px:
                best = b
    return best


def find_scale_bar(blobs: list[Blob], min_ratio: float = 8.0) -> Blob | None:
    """The longest thin object (Feret max / Feret min >= ``min_ratio``), taken as the bar."""
    best, best_len = None, 0.0
    for b in blobs:
        fmax, fmin = feret(b.contour)
        if fmax / fmin >= min_ratio and fmax > best_len:
            best, best_len = b, fmax
    return best


@dataclass(frozen=True)
class AnalysisParams:
    """Everything that controls the analysis of one photo."""

    pixel_size_mm: float | None = None
    scale_bar_mm: float | None = None
    reference_disk_mm: float | None = None
    max_foreground: float = 0.6
    segment: SegmentParams = field(default_factory=SegmentParams)
    dp: DPParams = field(default_factory=DPParams)

    def validate(self) -> AnalysisParams:
        """Check the scale: a positive pixel size, a scale bar or a reference disk (one)."""
        given = [k for k, v in (("--pixel-size", self.pixel_size_mm),
                                ("--scale-bar-mm", self.scale_bar_mm),
                                ("--reference-disk-mm", self.reference_disk_mm)) if v is not None]
        if not given:
            raise InputError("give the pixel size in mm per pixel (--pixel-size), a scale bar "
                             "length in mm (--scale-bar-mm) or the diameter of a reference disk "
                             "in mm (--reference-disk-mm).")
        if len(given) > 1:
            raise InputError(f"give one scale, not {' and '.join(given)}.")
        if self.reference_disk_mm is not None:
            check_positive("reference disk diameter", self.reference_disk_mm, unit="mm",
                           source="--reference-disk-mm")
        check_number("max_foreground", self.max_foreground, lo=0.0, lo_open=True, hi=1.0)
        if self.pixel_size_mm is not None:
            check_positive("pixel size", self.pixel_size_mm, unit="mm/px", source="--pixel-size")
        if self.scale_bar_mm is not None:
            check_positive(
                "scale bar length", self.scale_bar_mm, unit="mm", source="--scale-bar-mm"
            )
        self.dp.validate()
        return self


@dataclass
class ImageResult:
    """Particles of one photo and what was excluded."""

    rows: list[ParticleShape]
    n_border_excluded: int
    n_dust: int
    pixel_size_mm: float
    polygons: list[np.ndarray]
    blobs: list[Blob]
    n_split_objects: int = 0
    warnings: list[str] = field(default_factory=list)


def _side_heights_mm(side_path: Path, n: int, params: AnalysisParams, px_mm: float) -> list[float]:
    seg = segment(read_image(side_path), params.segment)
    if len(seg.particles) != n:
        raise ImageError(
            f"{side_path}: side view shows {len(seg.particles)} particles, the top view {n}; "
            "the views must show the same particles, none touching the border."
        )
    return [b.bbox[3] * px_mm for b in seg.particles]  # already sorted left to right


def analyze_image(
    job: PhotoJob,
    params: AnalysisParams,
    *,
    thickness: dict[tuple[str, int], float] | None = None,
    side_view_dir: Path | None = None,
) -> ImageResult:
    """Segment one photo, fit polygons, measure every particle (rows in mm)."""
    img = read_image(job.path)
    seg = segment(img, params.segment)
    if seg.foreground_fraction > params.max_foreground:
        raise ImageError(
            f"{job.path}: particles cover {100 * seg.foreground_fraction:.0f} % of the photo "
            f"(more than {100 * params.max_foreground:.0f} %): one particle fills the frame, the "
            "particles lie in a heap, or the background is not separated from them; photograph "
            "fewer particles with gaps on a plain background of contrasting colour."
        )
    blobs = list(seg.particles)
    px_mm = params.pixel_size_mm
    if params.scale_bar_mm is not None:
        bar = find_scale_bar(blobs + seg.other)
        if bar is None:
            raise ImageError(f"{job.path}: no scale bar found (a thin object, length/width >= 8).")
        px_mm = params.scale_bar_mm / feret(bar.contour)[0]
        blobs = [b for b in blobs if b is not bar]
    if params.reference_disk_mm is not None:
        disk = find_reference_disk(blobs, params=params.dp)
        if disk is None:
            raise ImageError(f"{job.path}: no reference disk found (a round object, Feret "
                             "min/max >= 0.95, not touching the border or another object).")
        px_mm = params.reference_disk_mm / float(np.sqrt(4.0 * disk.area_px / np.pi))
        blobs = [b for b in blobs if b is not disk]
    for i, b in enumerate(blobs, start=1):
        b.id = i
    assert px_mm is not None
    if not blobs:
        big = sum(b.area_px for b in seg.other) / float(np.prod(seg.shape_hw))
        why = (f"; what touches the border covers {100 * big:.0f} % of the frame: a particle "
               "filling the frame (or one so large that the background at the border was "
               "read as particles)? Leave background all round every particle"
               if seg.n_border_excluded else "")
        raise ImageError(
            f"{job.path}: no particle found ({seg.n_border_excluded} touching the border, "
            f"{seg.n_dust} smaller than {params.segment.min_area_px} px){why}; check contrast, "
            "lighting and framing."
        )
    warnings = []
    for b in blobs:
        s = float(measure_solidity(b.contour))
        if s < 0.75:
            warnings.append(f"particle {b.id} has solidity {s:.2f} (< 0.75): probably touching "
                            "particles left together or a broken outline; check the overlay")
    for w in warnings:
        log.warning("%s: %s", job.path, w)
    heights: list[float] | None = None
    source = "none"
    if side_view_dir is not None:
        sp = Path(side_view_dir) / job.rel
        if sp.is_file():
            heights = _side_heights_mm(sp, len(blobs), params, px_mm)
            source = "side_view"
    rows, polys = [], []
    for i, b in enumerate(blobs):
        fit = fit_polygon(b.contour, params.dp)
        m = measure(b.contour, b.area_px, px_mm)
        ax_px, ax_src = max_axis(m["feret_max_mm"] / px_mm, fit.max_axis_px, fit.smooth)
        t: float | None = None
        src = "none"
        if thickness is not None:
            t = thickness.get((job.rel, b.id), thickness.get((job.path.name, b.id)))
            src = "table" if t is not None else "none"
        if t is None and heights is not None:
            t, src = heights[i], source
        rows.append(ParticleShape(
            image=job.rel, particle=b.id, sieve_lower_mm=job.lower_mm, sieve_upper_mm=job.upper_mm,
            pgf=fit.pgf if fit.smooth else fit.n_vertices, pgf_polygon=fit.n_vertices,
            pgf_stable=fit.stable, smooth_rms_px=fit.smooth_rms_px, dp_eps_px=fit.eps_px,
            max_axis_mm=ax_px * px_mm, max_axis_source=ax_src,
            thickness_mm=t, thickness_source=src,
            centroid_x_px=b.centroid_px[0], centroid_y_px=b.centroid_px[1], split=b.split,
            **m, **thickness_indices(ax_px * px_mm, t),  # type: ignore[arg-type]
        ))
        polys.append(fit.vertices)
    return ImageResult(rows, seg.n_border_excluded, seg.n_dust, px_mm, polys, blobs,
                       seg.n_split_objects, warnings)


# ---------------------------------------------------------------- statistics per sieve


def histogram_pgf(pgf: np.ndarray, lo: int = 3, hi: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of the polygonal particles (finite PGF) at each integer PGF in [lo, hi].

    Smooth outlines (PGF = inf) are left out of the fractions (and so of the Gauss fit);
    :func:`sieve_statistics` counts them.

    >>> histogram_pgf(np.array([4, 4, 5, np.inf]), 3, 5)[1].tolist()
    [0.0, 0.6666666666666666, 0.3333333333333333]
    """
    pgf = np.asarray(pgf, float)
    pgf = pgf[np.isfinite(pgf)]
    k = np.arange(lo, hi + 1)
    n = max(len(pgf), 1)
    return k.astype(float), np.array([(pgf == v).sum() / n for v in k])


def histogram_sar(
    sar: np.ndarray, bin_width: float = 0.25, lo: float = 1.0, hi: float = 3.5
) -> tuple[np.ndarray, np.ndarray]:
    """Fraction of particles per SAR bin of ``bin_width`` over [lo, hi] (bin centres, fractions)."""
    edges = np.arange(lo, hi + bin_width / 2, bin_width)
    counts, _ = np.histogram(sar, edges)
    return 0.5 * (edges[:-1] + edges[1:]), counts / max(len(sar), 1)


def _fit_or_none(
    x: np.ndarray, y: np.ndarray, n: int, what: str
) -> tuple[GaussFit | None, str | None]:
    if n == 0:
        return None, f"no {what} values"
    if np.count_nonzero(y) < 3:
        return None, f"{what} histogram has fewer than 3 non-empty bins; no Gauss fit"
    try:
        return fit_gauss(x, y, n=n), None
    except InputError as exc:
        return None, str(exc)


def sieve_statistics(
    rows: list[ParticleShape], *, sar_bin_width: float = 0.25
) -> dict[str, dict[str, Any]]:
    """Histograms, Gauss fits, counts and warnings per sieve group (JSON-ready)."""
    groups: dict[float, list[ParticleShape]] = {}
    for r in rows:
        groups.setdefault(r.sieve_lower_mm, []).append(r)
    published = published_statistics()
    out: dict[str, dict[str, Any]] = {}
    for lower in sorted(groups):
        rs = groups[lower]
        pgf_all = np.array([r.pgf for r in rs], float)
        n_inf = int(np.isinf(pgf_all).sum())
        pgf = pgf_all[np.isfinite(pgf_all)]
        sar = np.array([r.sar for r in rs if r.sar is not None], float)
        warnings: list[str] = []
        kx, ky = histogram_pgf(pgf)
        pfit, why = _fit_or_none(kx, ky, len(pgf), "PGF")
        if why:
            warnings.append(why)
        sx, sy = histogram_sar(sar, sar_bin_width)
        sfit, why = _fit_or_none(sx, sy, len(sar), "SAR")
        if why:
            warnings.append(why)
        for what, n in (("PGF", len(pgf)), ("SAR", len(sar))):
            if 0 < n < MIN_STABLE_SAMPLE:
                warnings.append(
                    f"{what}: {n} particles, fewer than the method's {MIN_STABLE_SAMPLE}; "
                    "the fit may be off by more than 10 %"
                )
        for w in warnings:
            log.warning("sieve %g mm: %s", lower, w)
        fe = [r for r in rs if r.fe_ratio is not None]
        pub = published.get(lower)
        out[f"{lower:g}"] = {
            "lower_mm": lower,
            "upper_mm": rs[0].sieve_upper_mm,
            "n_particles": len(rs),
            "n_sar": int(len(sar)),
            "pgf": {"x": kx.tolist(), "fraction": ky.tolist(), "n_polygonal": int(len(pgf)),
                    "below_3": int((pgf < 3).sum()), "above_10": int((pgf > 10).sum()),
                    "infinite": n_inf, "infinite_fraction": n_inf / len(rs),
                    "fit": pfit.to_dict() if pfit else None},
            "sar": {"x": sx.tolist(), "fraction": sy.tolist(), "bin_width": sar_bin_width,
                    "below_1": int((sar < 1.0).sum()), "above_3.5": int((sar > 3.5).sum()),
                    "fit": sfit.to_dict() if sfit else None},
            "flat_elongated_percent": {
                f"1:{k}": (100.0 * sum(bool(getattr(r, f"fe_{k}")) for r in fe) / len(fe))
                if fe else None for k in (2, 3, 5)
            },
            "means": {k: float(np.mean([getattr(r, k) for r in rs])) for k in (
                "equivalent_diameter_mm", "feret_max_mm", "feret_min_mm", "max_axis_mm",
                "elongation",
                "form2d", "angularity", "gradient_angularity", "circularity")},
            "published": pub.to_dict() if pub else None,
            "warnings": warnings,
        }
    return out


# ---------------------------------------------------------------- batch + safe writing


def _csv_text(rows: list[ParticleShape]) -> str:
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=[f.name for f in fields(ParticleShape)])
    w.writeheader()
    for r in rows:
        w.writerow(r.row())
    return buf.getvalue()


@dataclass
class BatchResult:
    """What :func:`analyze_batch` produced."""

    rows: list[ParticleShape]
    errors: list[dict[str, str]]
    stats: dict[str, dict[str, Any]]
    n_images: int
    out_json: Path
    particles_csv: Path


def analyze_batch(
    photos_dir: str | Path,
    out_json: str | Path,
    params: AnalysisParams,
    *,
    particles_csv: str | Path | None = None,
    sieve_map: str | Path | None = None,
    thickness_csv: str | Path | None = None,
    side_view_dir: str | Path | None = None,
    sar_bin_width: float = 0.25,
    plots_dir: str | Path | None = None,
    progress: bool | None = None,
) -> BatchResult:
    """Analyse every photo of a batch; write the per-particle CSV and the per-sieve JSON.

    ``progress=None`` shows a bar only when stderr is a terminal.

    >>> # analyze_batch("photos", "stats.json", AnalysisParams(pixel_size_mm=0.05))
    """
    from tqdm import tqdm

    params.validate()
    check_positive("SAR bin width", sar_bin_width, source="--sar-bin")
    jobs = discover(photos_dir, sieve_map)
    thickness = read_thickness_table(thickness_csv) if thickness_csv else None
    side = Path(side_view_dir) if side_view_dir else None
    if side is not None and not side.is_dir():
        raise InputError(f"side-view folder {side} does not exist.")
    out_json = Path(out_json)
    csv_path = Path(particles_csv) if particles_csv else out_json.with_suffix(".particles.csv")
    plots = Path(plots_dir) if plots_dir else None
    rows: list[ParticleShape] = []
    errors: list[dict[str, str]] = []
    per_image: list[dict[str, Any]] = []
    show = sys.stderr.isatty() if progress is None else progress
    for job in tqdm(jobs, desc="shape", unit="photo", disable=not show):
        try:
            res = analyze_image(job, params, thickness=thickness, side_view_dir=side)
        except ImageError as exc:
            log.warning("skipped %s: %s", job.path, exc)
            errors.append({"image": job.rel, "error": str(exc)})
            continue
        rows.extend(res.rows)
        per_image.append({"image": job.rel, "n_particles": len(res.rows),
                          "n_border_excluded": res.n_border_excluded, "n_dust": res.n_dust,
                          "n_split_objects": res.n_split_objects,
                          "n_split_particles": sum(r.split for r in res.rows),
                          "pixel_size_mm": res.pixel_size_mm, "warnings": res.warnings})
        write_atomic(csv_path, _csv_text(rows))
        if plots is not None:
            from .plots import overlay_png

            stem = Path(job.rel).with_suffix("").as_posix().replace("/", "__")
            overlay_png(job.path, res, plots / f"{stem}.overlay.png")
    if not rows:
        write_atomic(csv_path, _csv_text(rows))
    stats = sieve_statistics(rows, sar_bin_width=sar_bin_width)
    doc = {
        "photos_dir": str(photos_dir),
        "particles_csv": str(csv_path),
        "n_images": len(jobs),
        "n_images_analysed": len(per_image),
        "n_particles": len(rows),
        "thickness": ("table" if thickness else "") + ("+side_view" if side else "") or "none",
        "sampling_note": "fractions per bin; fits use the method's Gauss form with a free baseline",
        "published_source": PUBLISHED_SOURCE,
        "sieves": stats,
        "images": per_image,
        "errors": errors,
    }
    write_atomic(out_json, json.dumps(doc, indent=2))
    if plots is not None:
        from .plots import histogram_pngs

        histogram_pngs(stats, plots)
    return BatchResult(rows, errors, stats, len(jobs), out_json, csv_path)
