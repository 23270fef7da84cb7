"""Photos -> `lmpdem shape analyze` -> statistics file -> clumps drawn from those statistics."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest

from lmpdem.errors import InputError
from lmpdem.shape.stats import load_statistics, published_statistics
from lmpdem.shape.synth import grid_photo

LMPDEM = [sys.executable, "-m", "lmpdem.cli"]


def test_analyze_output_feeds_the_clump_generator(tmp_path):
    rng = np.random.default_rng(7)
    sieve = tmp_path / "photos" / "9.5"
    sieve.mkdir(parents=True)
    for i in range(4):  # 5-7 edges only: a narrower PGF distribution than the published one
        img, _ = grid_photo(16, rng, size_px=150, edges=(5, 7))
        cv2.imwrite(str(sieve / f"p{i}.png"), img)
    stats = tmp_path / "stats.json"
    r = subprocess.run([*LMPDEM, "shape", "analyze", str(tmp_path / "photos"), "--pixel-size",
                        "0.05", "--out", str(stats)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    loaded = load_statistics(stats)
    s = loaded[9.5]
    fit = json.loads(stats.read_text())["sieves"]["9.5"]["pgf"]["fit"]
    assert s.pgf.xc == fit["xc"] and s.pgf.w == fit["w"] and 5.0 <= s.pgf.xc <= 7.0
    assert s.pgf != published_statistics()[9.5].pgf
    # SAR needs thickness: none given here, so the SAR fit comes from the published table
    assert "SAR from the published table" in s.source and "PGF from" not in s.source
    out = tmp_path / "lib"
    g = subprocess.run([*LMPDEM, "clumps", "generate", "--sieve", "9.5", "--count", "20",
                        "--seed", "1", "--stats", str(stats), "--out", str(out)],
                       capture_output=True, text=True)
    assert g.returncode == 0, g.stderr
    index = json.loads((out / "index.json").read_text())
    assert index["count"] == 20
    assert index["meta"]["statistics"]["pgf"]["xc"] == fit["xc"]  # drawn from the photos' fit


def test_bad_statistics_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_statistics(tmp_path / "none.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match="not JSON"):
        load_statistics(bad)
    wrong = tmp_path / "wrong.json"
    wrong.write_text(json.dumps([{"lower_mm": 9.5}]))
    with pytest.raises(InputError, match="lacks"):
        load_statistics(wrong)


def test_shape_synth_writes_photos_per_sieve_and_refuses_a_full_folder(tmp_path):
    out = tmp_path / "ph"
    r = subprocess.run([*LMPDEM, "shape", "synth", str(out), "--sieve", "9.5", "13.2",
                        "--photos", "1", "--particles", "4"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir()) == ["13.2", "9.5", "thickness.csv"]
    assert (out / "9.5" / "photo1.png").stat().st_size > 0
    rows = (out / "thickness.csv").read_text().splitlines()
    assert rows[0] == "image,particle,thickness_mm" and len(rows) == 1 + 2 * 4  # every particle
    assert {r.split(",")[0] for r in rows[1:]} == {"9.5/photo1.png", "13.2/photo1.png"}
    again = subprocess.run([*LMPDEM, "shape", "synth", str(out)], capture_output=True, text=True)
    assert again.returncode == 2 and "not empty" in again.stdout + again.stderr


def test_specimen_statistics_from_a_file_and_shape_study_overrides(tmp_path):
    from lmpdem.scenes.compaction import CompactionParams, shape_statistics

    pub = published_statistics()
    assert shape_statistics(CompactionParams()) == pub
    moved = shape_statistics(CompactionParams(pgf_xc=7.0, sar_xc=1.75))
    for k, st in moved.items():
        assert st.pgf.xc == 7.0 and st.pgf.w == pub[k].pgf.w
        assert st.sar.xc == 1.75 and st.sar.w == pub[k].sar.w
        assert "PGF centre set to 7" in st.source
    f = tmp_path / "s.json"
    f.write_text(json.dumps([pub[9.5].to_dict()]))
    assert shape_statistics(CompactionParams(shape_statistics=str(f)))[9.5] == pub[9.5]
    with pytest.raises(InputError, match="pgf_xc = 11"):
        CompactionParams(pgf_xc=11.0)
