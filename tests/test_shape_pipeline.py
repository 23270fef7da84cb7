"""Image pipeline on synthetic photos: PGF accuracy, SAR accuracy, formats, indices."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from lmpdem.shape.batch import AnalysisParams, PhotoJob, analyze_image
from lmpdem.shape.image import read_image, to_grey
from lmpdem.shape.indices import feret
from lmpdem.shape.polygon import fit_polygon
from lmpdem.shape.segment import segment
from lmpdem.shape.synth import grid_photo, polygon_photo, random_convex_polygon


def _match(blobs, truth):
    tc = np.array([t.centre_px for t in truth])
    return [truth[int(np.argmin(((tc - np.array(b.centroid_px)) ** 2).sum(1)))] for b in blobs]


@pytest.mark.parametrize("size_px,noise,blur", [(150, 5.0, 1.0), (200, 12.0, 1.5)])
def test_pgf_exact_on_95_percent(size_px, noise, blur):
    rng = np.random.default_rng(11)
    img, truth = grid_photo(64, rng, size_px=size_px, noise_sigma=noise, blur_sigma_px=blur)
    seg = segment(img)
    assert len(seg.particles) == 64 and seg.n_border_excluded == 0
    ok = sum(fit_polygon(b.contour).n_vertices == t.n_edges
             for b, t in zip(seg.particles, _match(seg.particles, truth), strict=True))
    assert ok / 64 >= 0.95


def test_every_edge_count_regular_and_irregular():
    rng = np.random.default_rng(5)
    for n in range(3, 11):
        for regular in (True, False):
            poly = random_convex_polygon(n, rng, regular=regular)
            img, truth = polygon_photo([poly], [(120, 120)], 160, (240, 240), rng)
            (b,) = segment(img).particles
            assert fit_polygon(b.contour).n_vertices == n, (n, regular)


def test_sar_within_3_percent_with_thickness_table(tmp_path):
    rng = np.random.default_rng(3)
    img, truth = grid_photo(36, rng, size_px=170, noise_sigma=6.0)
    px_mm = 0.05
    path = tmp_path / "p.png"
    seg = segment(img)
    tt = _match(seg.particles, truth)
    sar_true = rng.uniform(1.0, 3.5, len(tt))
    thick = {("p.png", b.id): t.feret_max_px * px_mm / s
             for b, t, s in zip(seg.particles, tt, sar_true, strict=True)}
    cv2.imwrite(str(path), img)
    res = analyze_image(PhotoJob(path, "p.png", 9.5, 13.2), AnalysisParams(pixel_size_mm=px_mm),
                        thickness=thick)
    got = np.array([r.sar for r in res.rows])
    assert all(r.thickness_source == "table" for r in res.rows)
    assert np.abs(got / sar_true - 1).max() < 0.03


def test_sar_from_side_view(tmp_path):
    """Top view: a row of rectangles; side view: the same particles seen from the side."""
    rng = np.random.default_rng(4)
    L = [160.0, 200.0, 180.0]
    W = [80.0, 120.0, 60.0]
    H = [50.0, 100.0, 70.0]
    xs = [150.0, 450.0, 750.0]
    centres = [(x, 200) for x in xs]

    def rect(a, b):
        return np.array([[-a / 2, -b / 2], [a / 2, -b / 2], [a / 2, b / 2], [-a / 2, b / 2]])

    top, _ = polygon_photo([rect(a, w) for a, w in zip(L, W, strict=True)], centres,
                           [np.hypot(a, w) for a, w in zip(L, W, strict=True)],
                           (400, 900), rng, rotate=False)
    side, _ = polygon_photo([rect(a, h) for a, h in zip(L, H, strict=True)], centres,
                            [np.hypot(a, h) for a, h in zip(L, H, strict=True)],
                            (400, 900), rng, rotate=False)
    (tmp_path / "top" / "9.5").mkdir(parents=True)
    (tmp_path / "side" / "9.5").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "top" / "9.5" / "a.png"), top)
    cv2.imwrite(str(tmp_path / "side" / "9.5" / "a.png"), side)
    job = PhotoJob(tmp_path / "top" / "9.5" / "a.png", "9.5/a.png", 9.5, 13.2)
    res = analyze_image(job, AnalysisParams(pixel_size_mm=0.1), side_view_dir=tmp_path / "side")
    sar_true = np.hypot(L, W) / np.array(H)  # max axis length of the top view / height
    got = np.array([r.sar for r in res.rows])
    assert [r.thickness_source for r in res.rows] == ["side_view"] * 3
    assert np.abs(got / sar_true - 1).max() < 0.03


@pytest.mark.parametrize("ext,bits,colour", [(".png", 8, False), (".png", 16, False),
                                              (".tif", 16, True), (".jpg", 8, True)])
def test_formats(tmp_path, ext, bits, colour):
    rng = np.random.default_rng(2)
    img, truth = grid_photo(4, rng, size_px=150, bit_depth=bits)
    if colour:
        img = cv2.merge([img, img, img])
    p = tmp_path / f"a{ext}"
    assert cv2.imwrite(str(p), img)
    raw = read_image(p)
    assert raw.dtype == (np.uint16 if bits == 16 else np.uint8)
    seg = segment(raw)
    assert len(seg.particles) == 4
    ok = sum(fit_polygon(b.contour).n_vertices == t.n_edges
             for b, t in zip(seg.particles, _match(seg.particles, truth), strict=True))
    assert ok >= 3  # JPEG artefacts allowed one miss in four
    assert to_grey(raw).dtype == np.uint8


def test_dark_particles_and_border_count():
    rng = np.random.default_rng(8)
    poly = random_convex_polygon(5, rng, regular=True)
    img, _ = polygon_photo([poly, poly], [(150, 150), (395, 150)], 160, (300, 420), rng,
                           background=220, foreground=30)
    seg = segment(img)
    assert seg.polarity == "dark"
    assert len(seg.particles) == 1 and seg.n_border_excluded == 1


def test_feret_and_indices_of_a_square():
    sq = np.array([[0, 0], [99, 0], [99, 99], [0, 99]], float)
    fmax, fmin = feret(sq)
    assert abs(fmax - (99 * np.sqrt(2) + 1)) < 1e-6 and abs(fmin - 100) < 1e-6


def test_scale_bar(tmp_path):
    rng = np.random.default_rng(9)
    poly = random_convex_polygon(6, rng, regular=True)
    bar = np.array([[-150, -6], [150, -6], [150, 6], [-150, 6]], float)
    img, truth = polygon_photo([poly, bar], [(150, 150), (250, 330)], [160, np.hypot(300, 12)],
                               (400, 500), rng, rotate=False)
    p = tmp_path / "a.png"
    cv2.imwrite(str(p), img)
    res = analyze_image(PhotoJob(p, "a.png", 9.5, 13.2), AnalysisParams(scale_bar_mm=30.0))
    assert len(res.rows) == 1
    # Feret max of the bar is about sqrt(300^2 + 12^2) + pixel -> 0.1 mm/px
    assert abs(res.pixel_size_mm / (30.0 / np.hypot(300, 12)) - 1) < 0.02


# ---------------------------------------------------------------- sub-pixel maximum axis


def _sharp_triangle(tip_deg):
    """Isosceles triangle with a tip of ``tip_deg`` (the case pixel Feret got wrong)."""
    h = 1.0 / np.tan(np.radians(tip_deg) / 2)
    v = np.array([[0.0, h], [-1.0, 0.0], [1.0, 0.0]])
    return v - v.mean(0)


def test_max_axis_restores_blurred_sharp_tips(tmp_path):
    """Triangles with 30-45 deg tips at 150 px, blur 1 px: the pixel Feret max loses up to
    ~4 %, the sub-pixel polygon's max axis stays within 3 % (SAR uses it)."""
    rng = np.random.default_rng(21)
    tips = np.linspace(30, 45, 16)
    polys = [_sharp_triangle(a) for a in tips]
    centres = [(110 + 220 * (i % 4), 110 + 220 * (i // 4)) for i in range(16)]
    img, truth = polygon_photo(polys, centres, 150, (880, 880), rng, noise_sigma=5.0)
    path = tmp_path / "t.png"
    cv2.imwrite(str(path), img)
    seg = segment(img)
    tt = _match(seg.particles, truth)
    thick = {("t.png", b.id): t.feret_max_px * 0.05 / 2.0
             for b, t in zip(seg.particles, tt, strict=True)}
    res = analyze_image(PhotoJob(path, "t.png", 9.5, 13.2), AnalysisParams(pixel_size_mm=0.05),
                        thickness=thick)
    assert len(res.rows) == 16 and all(r.pgf == 3 for r in res.rows)
    assert all(r.max_axis_source == "polygon" for r in res.rows)
    sar = np.array([r.sar for r in res.rows])
    assert np.abs(sar / 2.0 - 1).max() < 0.03
    # the pixel Feret stays reported, and is the shorter one on these tips
    true_len = np.array([t.feret_max_px * 0.05 for t in tt])
    feret_err = np.array([r.feret_max_mm for r in res.rows]) / true_len - 1
    max_axis = np.array([r.max_axis_mm for r in res.rows])
    assert (max_axis >= np.array([r.feret_max_mm for r in res.rows])).all()
    assert feret_err.min() < -0.015


def test_sar_within_3_percent_grid_150px():
    rng = np.random.default_rng(12)
    img, truth = grid_photo(64, rng, size_px=150, noise_sigma=10.0, blur_sigma_px=1.5)
    seg = segment(img)
    err = [fit_polygon(b.contour).max_axis_px / t.feret_max_px - 1
           for b, t in zip(seg.particles, _match(seg.particles, truth), strict=True)]
    assert len(err) == 64 and np.abs(err).max() < 0.03


# ---------------------------------------------------------------- smooth outlines: PGF = inf


def _disk(n=720):
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.c_[np.cos(t), np.sin(t)]


@pytest.mark.parametrize("size_px", [100, 150, 250])
def test_disks_and_ellipses_are_pgf_inf_polygons_are_not(size_px):
    rng = np.random.default_rng(size_px)
    smooth = [_disk(), _disk() * [1, 1 / 1.5], _disk() * [1, 0.5], _disk() * [1, 1 / 3]]
    polys = [random_convex_polygon(n, rng, regular=reg)
             for n in (8, 9, 10) for reg in (True, False)]
    shapes = smooth + polys
    cell = int(size_px * 1.4)
    centres = [(cell * (0.5 + i % 5), cell * (0.5 + i // 5)) for i in range(len(shapes))]
    img, truth = polygon_photo(shapes, centres, size_px, (cell * 2, cell * 5), rng,
                               noise_sigma=8.0, blur_sigma_px=1.2)
    seg = segment(img)
    assert len(seg.particles) == len(shapes)
    for b, t in zip(seg.particles, _match(seg.particles, truth), strict=True):
        f = fit_polygon(b.contour)
        if t.n_edges > 100:  # disk or ellipse
            assert f.pgf == np.inf and f.smooth_rms_px <= 0.35, (size_px, f.smooth_rms_px)
        else:
            assert np.isfinite(f.pgf) and f.smooth_rms_px > 0.45, (size_px, t.n_edges)
            if size_px >= 150:  # the judged range; at 100 px PGF is exact on ~95-100 %
                assert f.pgf == t.n_edges, (size_px, t.n_edges)


def test_pgf_inf_in_csv_json_and_fits(tmp_path):
    """A disk is stored as PGF "inf" in the CSV, counted in the JSON (`infinite`) and left
    out of the PGF fractions and the Gauss fit."""
    import csv
    import json

    from lmpdem.shape.batch import AnalysisParams, analyze_batch

    rng = np.random.default_rng(30)
    shapes = [_disk(), _disk() * [1, 0.5]]
    shapes += [random_convex_polygon(n, rng) for n in (4, 5, 5, 6, 6, 6, 7)]
    centres = [(110 + 220 * (i % 3), 110 + 220 * (i // 3)) for i in range(len(shapes))]
    img, _ = polygon_photo(shapes, centres, 150, (660, 660), rng, noise_sigma=5.0)
    (tmp_path / "ph" / "9.5").mkdir(parents=True)
    cv2.imwrite(str(tmp_path / "ph" / "9.5" / "a.png"), img)
    res = analyze_batch(tmp_path / "ph", tmp_path / "s.json", AnalysisParams(pixel_size_mm=0.1),
                        progress=False)
    rows = list(csv.DictReader(res.particles_csv.open()))
    assert sorted(r["pgf"] for r in rows).count("inf") == 2
    assert all(r["max_axis_source"] == "feret" for r in rows if r["pgf"] == "inf")
    doc = json.loads(res.out_json.read_text())  # strict JSON: no Infinity in it
    pg = doc["sieves"]["9.5"]["pgf"]
    assert pg["infinite"] == 2 and pg["n_polygonal"] == 7 and abs(sum(pg["fraction"]) - 1) < 1e-9
    assert pg["fit"]["n"] == 7
    assert "Infinity" not in res.out_json.read_text()


# ---------------------------------------------------------------- clump projections


def test_photo_pgf_of_clump_projections_vs_measure_pgf():
    """Round trip: generated clumps drawn from above (synth.clump_projection_photo, 200 px)
    and read by the photo pipeline on the convex hull of the outline agree with the clump
    generator's own measure_pgf within one edge for most clumps (numbers in docs/shape.md;
    bench/shape_accuracy.json clump_projection_pgf)."""
    from lmpdem.clumps import CuboidCutGenerator, measure_pgf
    from lmpdem.shape.polygon import DPParams
    from lmpdem.shape.synth import clump_projection_photo

    gen = CuboidCutGenerator(26.5, seed=1)
    d_pgf = []
    for i in range(12):
        c = gen.clump(i)
        xy = c.centres[:, :2]
        F = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)).max() + 2 * c.radii.max()
        img = clump_projection_photo(c.centres, c.radii, 200.0 / F, np.random.default_rng(i),
                                     noise_sigma=5.0, blur_sigma_px=1.0)
        (b,) = segment(img).particles
        d_pgf.append(fit_polygon(b.contour, DPParams(convex_hull=True)).pgf - measure_pgf(c))
    d_pgf = np.array(d_pgf)
    assert np.isfinite(d_pgf).all()
    assert (np.abs(d_pgf) <= 1).mean() >= 0.75 and abs(d_pgf.mean()) <= 0.8
