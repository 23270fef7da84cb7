"""Touching particles split (lmpdem.shape.split), realistic synthetic photos, bad photos,
reference disk, overlay (docs/shape.md)."""

from __future__ import annotations

import csv
import json

import cv2
import numpy as np
import pytest

from lmpdem.errors import ImageError, InputError
from lmpdem.shape.batch import AnalysisParams, PhotoJob, analyze_batch, analyze_image
from lmpdem.shape.polygon import fit_polygon
from lmpdem.shape.segment import SegmentParams, segment
from lmpdem.shape.split import SplitParams, split_object
from lmpdem.shape.synth import polygon_photo, random_convex_polygon
from lmpdem.shape.synth_real import Realism, cluster_photo, match_particles


def test_two_squares_joined_by_a_narrow_neck_are_split_and_one_is_not():
    m = np.zeros((200, 400), np.uint8)
    m[40:160, 40:160] = 1
    m[40:160, 200:320] = 1
    m[90:110, 160:200] = 1  # a neck 20 px wide, inscribed radius of a square 60 px
    # concave-corner cuts: four concave corners, three convex pieces (the neck is one)
    lab = split_object(m)
    assert lab.max() == 3
    sizes = np.sort(np.bincount(lab.ravel())[1:])
    assert sizes[0] < 1000 and abs(sizes[1] - sizes[2]) < 0.05 * sizes[2]
    # watershed: the neck goes to the squares
    lab = split_object(m, SplitParams(method="watershed"))
    assert lab.max() == 2
    sizes = np.bincount(lab.ravel())[1:]
    assert abs(sizes[0] - sizes[1]) < 0.1 * sizes.max()
    assert split_object(m, SplitParams(enabled=False)).max() == 1
    single = np.zeros((200, 400), np.uint8)
    single[40:160, 40:320] = 1  # an elongated convex particle: no concave corner, one ridge
    assert split_object(single).max() == 1
    assert split_object(single, SplitParams(method="watershed")).max() == 1


def test_touching_pairs_recovered_and_flagged():
    """Pairs of touching convex polygons, 150 px: most recovered one each, split flagged;
    without splitting every pair stays merged. (The full measurement is in
    bench/shape_accuracy.json.)"""
    rng = np.random.default_rng(3)
    img, truth = cluster_photo([2, 2, 2, 2], rng, size_px=150)
    assert all(t.extra["neighbours"] == 1 for t in truth)
    assert all(0 <= t.extra["contact_frac"] <= 1 / 3 + 1e-9 for t in truth)
    seg = segment(img)
    ms = match_particles(seg.particles, truth, img.shape)
    one = [m for m in ms if m.outcome == "one"]
    assert len(one) >= 6, [m.outcome for m in ms]
    assert all(seg.particles[m.blob].split for m in one)
    assert seg.n_split_objects >= 3
    seg0 = segment(img, SegmentParams(split=SplitParams(enabled=False)))
    assert all(m.outcome != "one" for m in match_particles(seg0.particles, truth, img.shape))


def test_isolated_particles_never_split():
    rng = np.random.default_rng(7)
    polys = [random_convex_polygon(n, rng, regular=bool(n % 2)) for n in range(3, 11)]
    centres = [(110 + 220 * (i % 4), 110 + 220 * (i // 4)) for i in range(8)]
    img, truth = polygon_photo(polys, centres, 160, (440, 880), rng, noise_sigma=10.0)
    seg = segment(img)
    assert len(seg.particles) == 8 and seg.n_split_objects == 0
    assert not any(b.split for b in seg.particles)


def test_realistic_photo_isolated_notched_rough_not_over_split():
    rng = np.random.default_rng(11)
    re = Realism(notch_prob=1.0, rough_frac=0.004, lighting=0.25, shade=0.3, shadow_px=6)
    img, truth = cluster_photo([1] * 9, rng, size_px=150, realism=re)
    assert sum(t.extra["notched"] for t in truth) >= 6
    ms = match_particles(segment(img).particles, truth, img.shape)
    assert sum(m.outcome == "one" for m in ms) >= 8
    assert not any(m.outcome == "over_split" for m in ms)


def test_realism_checks_ranges():
    with pytest.raises(InputError, match="lighting"):
        Realism(lighting=1.5).validate()
    with pytest.raises(InputError, match="neck_ratio"):
        SplitParams(neck_ratio=0.0).validate()
    with pytest.raises(InputError, match="method"):
        SplitParams(method="hough").validate()


def test_bad_photos_get_a_message_and_the_folder_goes_on(tmp_path):
    root = tmp_path / "ph" / "9.5"
    root.mkdir(parents=True)
    rng = np.random.default_rng(2)
    good, _ = cluster_photo([1, 2], rng, size_px=150)
    cv2.imwrite(str(root / "a_good.png"), good)
    big, _ = polygon_photo([random_convex_polygon(6, rng)], [(150, 150)], 420, (300, 300), rng)
    cv2.imwrite(str(root / "b_fills_frame.png"), big)
    cv2.imwrite(str(root / "c_none.png"), np.full((300, 300), 40, np.uint8))
    heap = np.full((300, 300), 40, np.uint8)  # all particles merged into one heap
    cv2.ellipse(heap, (150, 150), (140, 135), 0, 0, 360, 200, -1)
    cv2.imwrite(str(root / "d_merged.png"), heap)
    res = analyze_batch(tmp_path / "ph", tmp_path / "s.json", AnalysisParams(pixel_size_mm=0.1),
                        plots_dir=tmp_path / "plots", progress=False)
    bad = {e["image"]: e["error"] for e in res.errors}
    assert set(bad) == {"9.5/b_fills_frame.png", "9.5/c_none.png", "9.5/d_merged.png"}
    assert "filling the frame" in bad["9.5/b_fills_frame.png"]
    assert "no particle" in bad["9.5/c_none.png"]
    assert "% of the photo" in bad["9.5/d_merged.png"]
    doc = json.loads(res.out_json.read_text())
    (img,) = doc["images"]
    assert img["n_particles"] == 3 and img["n_split_particles"] == 2
    assert img["n_split_objects"] == 1
    rows = list(csv.DictReader(res.particles_csv.open()))
    assert sorted(r["split"] for r in rows) == ["False", "True", "True"]
    ov = tmp_path / "plots" / "9.5__a_good.overlay.png"
    assert ov.is_file() and cv2.imread(str(ov)).shape[:2] == good.shape[:2]


def test_reference_disk_gives_the_pixel_size(tmp_path):
    rng = np.random.default_rng(4)
    t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    disk = np.c_[np.cos(t), np.sin(t)]
    shapes = [random_convex_polygon(5, rng), disk, random_convex_polygon(7, rng)]
    img, truth = polygon_photo(shapes, [(130, 130), (360, 130), (590, 130)], [150, 120, 150],
                               (260, 720), rng)
    p = tmp_path / "a.png"
    cv2.imwrite(str(p), img)
    res = analyze_image(PhotoJob(p, "a.png", 9.5, 13.2), AnalysisParams(reference_disk_mm=24.0))
    assert len(res.rows) == 2 and [r.pgf for r in res.rows] == [5, 7]
    assert abs(res.pixel_size_mm / (24.0 / 120.0) - 1) < 0.01
    with pytest.raises(InputError, match="one scale"):
        AnalysisParams(pixel_size_mm=0.1, reference_disk_mm=24.0).validate()
    noref, _ = polygon_photo(shapes[::2], [(130, 130), (360, 130)], 150, (260, 500), rng)
    cv2.imwrite(str(p), noref)
    with pytest.raises(ImageError, match="no reference disk"):
        analyze_image(PhotoJob(p, "a.png", 9.5, 13.2), AnalysisParams(reference_disk_mm=24.0))


def test_split_parts_keep_their_pgf():
    """Two squares touching along part of an edge: after the split each is a quadrilateral."""
    sq = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], float)
    img, _ = polygon_photo([sq, sq], [(150, 150), (150 + 140, 150 + 60)], 140 * np.sqrt(2),
                           (400, 500), np.random.default_rng(0), rotate=False)
    seg = segment(img)
    assert len(seg.particles) == 2 and all(b.split for b in seg.particles)
    assert [fit_polygon(b.contour).n_vertices for b in seg.particles] == [4, 4]


def test_clusters_split_along_their_contacts():
    """Clusters of 3-5 touching convex polygons: every particle one, each with its own
    number of edges (the cuts are straight edges of both pieces)."""
    rng = np.random.default_rng(21)
    img, truth = cluster_photo([3, 4, 5], rng, size_px=150)
    seg = segment(img)
    ms = match_particles(seg.particles, truth, img.shape)
    one = [m for m in ms if m.outcome == "one"]
    assert len(one) >= 11, [m.outcome for m in ms]
    exact = [fit_polygon(seg.particles[m.blob].contour).pgf == m.truth.n_edges for m in one]
    assert sum(exact) >= len(one) - 1
