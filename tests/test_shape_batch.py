"""Batch analyzer, CLI and bad input (lmpdem.shape.batch, lmpdem.shape.cli)."""

from __future__ import annotations

import argparse
import csv
import json

import cv2
import numpy as np
import pytest

from lmpdem.errors import ImageError, InputError
from lmpdem.shape import cli
from lmpdem.shape.batch import AnalysisParams, analyze_batch, discover, parse_sieve_name
from lmpdem.shape.image import read_image
from lmpdem.shape.synth import grid_photo


@pytest.fixture()
def photos(tmp_path):
    rng = np.random.default_rng(0)
    root = tmp_path / "photos"
    for sieve, n in (("9.5", 2), ("13.2-16mm", 1)):
        (root / sieve).mkdir(parents=True)
        for i in range(n):
            img, _ = grid_photo(9, rng, size_px=150)
            cv2.imwrite(str(root / sieve / f"p{i}.png"), img)
    return root


def _parser():
    ap = argparse.ArgumentParser()
    cli.add_parser(ap.add_subparsers(dest="command"))
    return ap


def test_batch_writes_csv_and_json(photos, tmp_path):
    out = tmp_path / "out" / "stats.json"
    thick = tmp_path / "t.csv"
    thick.write_text("image,particle,thickness_mm\n9.5/p0.png,1,5.0\np0.png,2,6.0\n")
    res = analyze_batch(photos, out, AnalysisParams(pixel_size_mm=0.1), thickness_csv=thick,
                        plots_dir=tmp_path / "plots", progress=False)
    doc = json.loads(out.read_text())
    assert doc["n_particles"] == 27 and doc["errors"] == []
    assert set(doc["sieves"]) == {"9.5", "13.2"}
    s = doc["sieves"]["9.5"]
    assert s["n_particles"] == 18 and s["upper_mm"] == 13.2
    assert any("fewer than the method's 100" in w for w in s["warnings"])
    assert s["pgf"]["fit"] is not None and s["published"]["pgf"]["xc"] == 5.436
    rows = list(csv.DictReader(res.particles_csv.open()))
    assert len(rows) == 27
    by = {(r["image"], r["particle"]): r for r in rows}
    assert by[("9.5/p0.png", "1")]["thickness_source"] == "table"
    assert float(by[("9.5/p0.png", "1")]["thickness_mm"]) == 5.0
    assert by[("9.5/p0.png", "3")]["sar"] == ""
    assert (tmp_path / "plots" / "hist_9.5mm.png").is_file()
    assert (tmp_path / "plots" / "9.5__p0.overlay.png").is_file()


def test_bad_image_is_skipped_rest_kept(photos, tmp_path):
    good = (photos / "9.5" / "p1.png").read_bytes()
    (photos / "9.5" / "p2_truncated.png").write_bytes(good[: len(good) // 2])
    (photos / "9.5" / "p3_garbage.jpg").write_bytes(b"not a jpeg at all" * 10)
    cv2.imwrite(str(photos / "9.5" / "p4_blank.png"), np.full((200, 200), 40, np.uint8))
    out = tmp_path / "stats.json"
    res = analyze_batch(photos, out, AnalysisParams(pixel_size_mm=0.1), progress=False)
    bad = {e["image"]: e["error"] for e in res.errors}
    assert set(bad) == {"9.5/p2_truncated.png", "9.5/p3_garbage.jpg", "9.5/p4_blank.png"}
    p2 = bad["9.5/p2_truncated.png"]
    assert "truncated" in p2 and "p2_truncated.png" in p2
    assert "truncated" in bad["9.5/p3_garbage.jpg"] or "decode" in bad["9.5/p3_garbage.jpg"]
    assert "no particle" in bad["9.5/p4_blank.png"]
    assert len(res.rows) == 27  # every good photo analysed
    assert len(list(csv.DictReader(res.particles_csv.open()))) == 27
    assert len(json.loads(out.read_text())["errors"]) == 3
    assert not list(tmp_path.glob("*.tmp"))


def test_missing_and_empty_folders(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        discover(tmp_path / "nope")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no images"):
        discover(tmp_path / "empty")
    (tmp_path / "flat").mkdir()
    cv2.imwrite(str(tmp_path / "flat" / "a.png"), np.zeros((10, 10), np.uint8))
    with pytest.raises(InputError, match="no sieve subfolders"):
        discover(tmp_path / "flat")


def test_bad_sieve_folder_name(tmp_path):
    (tmp_path / "photos" / "coarse").mkdir(parents=True)
    with pytest.raises(InputError, match="'coarse'.*not a sieve size"):
        discover(tmp_path / "photos")
    assert parse_sieve_name("9,5 mm") == (9.5, 13.2)
    assert parse_sieve_name("26.5_31.5") == (26.5, 31.5)
    assert parse_sieve_name("7") == (7.0, None)


@pytest.mark.parametrize("px", [0.0, -0.1, float("nan")])
def test_non_positive_pixel_size(photos, tmp_path, px):
    with pytest.raises(InputError, match="pixel size"):
        analyze_batch(photos, tmp_path / "s.json", AnalysisParams(pixel_size_mm=px), progress=False)
    with pytest.raises(InputError, match="pixel size"):
        AnalysisParams().validate()


def test_unreadable_image_names_file(tmp_path):
    with pytest.raises(ImageError, match="x.png.*not found"):
        read_image(tmp_path / "x.png")
    (tmp_path / "e.png").write_bytes(b"")
    with pytest.raises(ImageError, match="e.png.*empty"):
        read_image(tmp_path / "e.png")


def test_sieve_map(photos, tmp_path):
    m = tmp_path / "map.csv"
    m.write_text("image,lower_mm,upper_mm\n9.5/p0.png,19,26.5\n13.2-16mm/p0.png,19,26.5\n")
    res = analyze_batch(photos, tmp_path / "s.json", AnalysisParams(pixel_size_mm=0.1),
                        sieve_map=m, progress=False)
    assert set(res.stats) == {"19"} and res.stats["19"]["n_particles"] == 18


def test_cli(photos, tmp_path, capsys):
    ap = _parser()
    rc = cli.run(ap.parse_args(["shape", "analyze", str(photos), "--pixel-size", "0.1",
                                "--out", str(tmp_path / "s.json"), "--no-progress"]))
    assert rc == 0 and "27 particles" in capsys.readouterr().out
    rc = cli.run(ap.parse_args(["shape", "analyze", str(photos), "--pixel-size", "-1",
                                "--out", str(tmp_path / "s.json")]))
    err = capsys.readouterr().err  # errors go to stderr
    assert rc == 2 and "pixel size = -1" in err
    rc = cli.run(ap.parse_args(["shape", "published"]))
    out = capsys.readouterr().out
    assert rc == 0 and "5.577" in out and "filled" in out
    assert cli.run(ap.parse_args(["shape", "published", "--json"])) == 0
    assert json.loads(capsys.readouterr().out)["26.5"]["sar"]["xc"] == 1.858
