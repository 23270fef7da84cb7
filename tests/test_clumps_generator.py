"""Cuboid-cut generator: reproducibility, virtual sieve, round trip, bad input, library."""

import json

import numpy as np
import pytest
import trimesh

from lmpdem.clumps import (
    CuboidCutGenerator,
    default_r_e,
    fill_mesh,
    measure_pgf,
    measure_sar,
    read_index,
    write_library,
)
from lmpdem.errors import GeometryError, InputError
from lmpdem.shape.stats import published_statistics, sample_pgf, sample_sar

STATS = published_statistics()


def test_reproducible_and_records_drawn_values():
    a = CuboidCutGenerator(13.2, seed=7).generate(3)
    b = CuboidCutGenerator(13.2, seed=7).generate(3, start=0)
    for x, y in zip(a, b, strict=True):
        assert np.array_equal(x.centres, y.centres)
    d = a[0].drawn
    for k in ("sieve_mm", "R_m", "SAR", "PGF", "cuts", "seed", "index", "r_e_m"):
        assert k in d
    assert CuboidCutGenerator(13.2, seed=7).clump(2).drawn["PGF"] == a[2].drawn["PGF"]


@pytest.mark.parametrize("sieve", sorted(STATS))
def test_every_clump_passes_its_sieve(sieve):
    g = CuboidCutGenerator(sieve, seed=3)
    lo, hi = STATS[sieve].lower_mm * 1e-3, STATS[sieve].upper_mm * 1e-3
    for c in g.generate(15):
        assert lo < c.passage_size() <= hi
    assert 0.0 <= g.report.rejection_rate < 0.5


@pytest.mark.parametrize("sieve", [4.75, 9.5, 13.2, 16.0, 19.0, 26.5])
def test_round_trip_pgf_sar(sieve):
    """200 clumps at the default r_e rule (mean opening / 10): measured means against the
    target distributions, every sieve group."""
    cs = CuboidCutGenerator(sieve, seed=11).generate(200)
    rng = np.random.default_rng(0)
    pgf_target = sample_pgf(STATS[sieve].pgf, 100_000, rng).mean()
    sar_target = sample_sar(STATS[sieve].sar, 100_000, rng).mean()
    pgf = np.mean([measure_pgf(c) for c in cs])
    sar = np.mean([measure_sar(c) for c in cs])
    assert abs(pgf - pgf_target) <= 0.3, (pgf, pgf_target)
    assert abs(sar / sar_target - 1) <= 0.05, (sar, sar_target)


def test_default_r_e_rule_and_explicit_r_e():
    for sieve, st in STATS.items():
        g = CuboidCutGenerator(sieve)
        assert g.r_e == pytest.approx(0.5 * (st.lower_mm + st.upper_mm) * 1e-3 / 10)
        assert g.r_e == default_r_e(sieve) and g.describe()["r_e_rule"].startswith("mean")
    g = CuboidCutGenerator(26.5, r_e_m=1.25e-3)
    assert g.r_e == 1.25e-3 and g.describe()["r_e_rule"] == "given"
    assert CuboidCutGenerator(9.5, size_over_r_e=8).r_e == pytest.approx(11.35e-3 / 8)
    # a similar sphere count in every group
    n = [np.mean([c.n_spheres for c in CuboidCutGenerator(s, seed=1).generate(10)])
         for s in sorted(STATS)]
    assert max(n) / min(n) < 2.0, n


def test_bad_input_names_the_value(tmp_path):
    with pytest.raises(GeometryError, match="r_e = 3 mm"):
        CuboidCutGenerator(4.75, r_e_m=3e-3)
    with pytest.raises(InputError, match="sieve = 7"):
        CuboidCutGenerator(7.0)
    with pytest.raises(InputError, match="sar_range"):
        CuboidCutGenerator(9.5, sar_range=(3.0, 2.0))
    with pytest.raises(InputError, match="pgf_range"):
        CuboidCutGenerator(9.5, pgf_range=(8, 5))
    with pytest.raises(GeometryError, match="size check with radii"):
        CuboidCutGenerator(16.0, rule="published", size_check="radius", max_tries=20).generate(1)
    box = trimesh.creation.box([0.01, 0.01, 0.01])
    box.faces = box.faces[:-2]
    with pytest.raises(GeometryError, match="not closed"):
        fill_mesh(box)
    path = tmp_path / "open.stl"
    box.export(path)
    with pytest.raises(GeometryError, match="open.stl"):
        fill_mesh(path)


def test_library_atomic(tmp_path):
    cs = CuboidCutGenerator(9.5, seed=1).generate(3)
    out = write_library(cs, tmp_path / "lib", meta={"seed": 1})
    idx = read_index(out)
    assert idx["count"] == 3 and all((out / t["file"]).is_file() for t in idx["templates"])
    bad = cs[:2] + [cs[0]]  # duplicate name -> nothing written
    with pytest.raises(InputError):
        write_library(bad, tmp_path / "lib2")
    cs[1].props = type(cs[1].props)(-1.0, 1.0, np.zeros(3), np.eye(3))
    with pytest.raises(GeometryError):
        write_library(cs, tmp_path / "lib3")
    assert not (tmp_path / "lib2").exists() and not (tmp_path / "lib3").exists()
    assert [p.name for p in tmp_path.iterdir()] == ["lib"]
    json.dumps(idx)


def test_fill_mesh_volume_match():
    m = trimesh.creation.icosphere(3)
    m.apply_scale([6e-3, 4e-3, 3e-3])
    c = fill_mesh(m)
    assert 0.85 < c.drawn["volume_match"] <= 1.0
    assert c.radii.min() / c.radii.max() >= 0.5 - 1e-9


def test_parallel_generation_is_identical():
    a = CuboidCutGenerator(16.0, seed=4)
    b = CuboidCutGenerator(16.0, seed=4)
    ca, cb = a.generate(12, start=3), b.generate(12, start=3, workers=2)
    assert [c.name for c in ca] == [c.name for c in cb]
    for x, y in zip(ca, cb, strict=True):
        assert np.array_equal(x.centres, y.centres) and x.drawn == y.drawn
    assert (a.report.accepted, a.report.attempts, a.report.rejected) == (
        b.report.accepted, b.report.attempts, b.report.rejected)
