"""Gradations, mass targets and the gradation check (pure Python)."""

from __future__ import annotations

import math

import pytest

from lmpdem.errors import InputError
from lmpdem.runfolder import save_figure_atomic
from lmpdem.specimen.check import check_figure, check_table, gradation_check, r_squared
from lmpdem.specimen.gradation import (
    BUILTIN,
    Gradation,
    builtin,
    coarse_groups,
    get_gradation,
    load_gradation,
    mass_targets,
)


@pytest.mark.parametrize("name", BUILTIN)
def test_builtin_is_band_middle_and_inside_band(name):
    g = builtin(name)
    for lo, p, hi in zip(g.band_lo_pct, g.passing_pct, g.band_hi_pct, strict=True):
        assert p == pytest.approx(0.5 * (lo + hi))
    assert g.passing_pct[0] == 100.0 and g.sieves_mm[-1] == 0.075


def test_coarse_groups_follow_max_size():
    assert ([x["lower_mm"] for x in coarse_groups(builtin("AC-25"))]
            == [4.75, 9.5, 13.2, 16, 19, 26.5])
    assert [x["lower_mm"] for x in coarse_groups(builtin("AC-16"))] == [4.75, 9.5, 13.2, 16]
    ac20 = coarse_groups(builtin("AC-20"))
    assert ac20[-1]["retained_pct"] == pytest.approx(100 - 95)       # 19-26.5 mm
    assert ac20[0]["retained_pct"] == pytest.approx(61 - 41)         # 4.75-9.5 mm


def test_mass_calculation_by_hand():
    t = mass_targets(builtin("AC-20"))
    v = math.pi / 4 * 0.1**2 * 0.1
    rho_max = 1 / (0.954 / 2700 + 0.046 / 1030)
    m_agg = 0.954 * rho_max * 0.96 * v
    assert t["steps"]["specimen_volume_m3"]["value"] == pytest.approx(v)
    assert t["steps"]["max_density_kg_m3"]["value"] == pytest.approx(rho_max)
    assert t["steps"]["aggregate_mass_kg"]["value"] == pytest.approx(m_agg)
    masses = [x["mass_kg"] for x in t["groups"]]
    assert masses == pytest.approx([m_agg * f for f in (0.20, 0.10, 0.14, 0.10, 0.05)])
    assert t["groups"][0]["volume_m3"] == pytest.approx(masses[0] / 2700)
    assert "formula" in t["steps"]["mixture_density_kg_m3"]


def test_user_curves_toml_and_csv(tmp_path):
    toml = tmp_path / "mine.toml"
    toml.write_text('sieves_mm = [4.75, 19, 9.5, 2.36]\npassing_pct = [40, 100, 60, 25]\n'
                    'asphalt_content_pct = 4.8\n')
    g = load_gradation(toml)
    assert g.sieves_mm == (19, 9.5, 4.75, 2.36) and g.asphalt_content_pct == 4.8
    # 13.2 and 16 are interpolated semi-log between 19 (100 %) and 9.5 (60 %)
    f = math.log(13.2 / 9.5) / math.log(19 / 9.5)
    assert g.passing_at(13.2) == pytest.approx(60 + f * 40)
    assert [x["lower_mm"] for x in coarse_groups(g)] == [4.75, 9.5, 13.2, 16]
    csv = tmp_path / "mine.csv"
    csv.write_text("sieve_mm,passing_pct,band_lo_pct,band_hi_pct\n19,100,100,100\n9.5,60,50,70\n"
                   "4.75,40,30,50\n")
    g2 = get_gradation(csv)
    assert g2.has_band and g2.name == "mine"
    with pytest.raises(InputError, match="no asphalt content"):
        mass_targets(g2)
    assert mass_targets(g2, asphalt_content_pct=5.0)["groups"]


@pytest.mark.parametrize("sieves, passing, needle", [
    ((19, 9.5, 4.75), (100, 60, 70), r"not monotonic: 70 % passing at 4.75 mm"),
    ((19, 9.5, 4.75), (100, 101, 40), r"% passing at 9.5 mm = 101 % .*above 100 %"),
    ((19, 9.5), (100, 60), r"does not reach the coarse sieves: its smallest sieve is 9.5 mm"),
    ((19, 9.5, 4.75), (90, 60, 40), r"does not reach the coarse sieves: 90 % passes"),
    ((37.5, 31.5, 4.75), (100, 90, 40), r"maximum size 37.5 mm"),
    ((19, 9.5, 4.75), (100, -1, -2), r"negative"),
    ((9.5, 19, 4.75), (100, 60, 40), r"strictly descending"),
])
def test_bad_gradations_name_the_value(sieves, passing, needle):
    with pytest.raises(InputError, match=needle):
        Gradation("bad", sieves, passing)


def test_bad_files(tmp_path):
    with pytest.raises(InputError, match="does not exist"):
        load_gradation(tmp_path / "nope.csv")
    p = tmp_path / "x.csv"
    p.write_text("sieve_mm,passing_pct\n19,100\n9.5,abc\n4.75,40\n")
    with pytest.raises(InputError, match="'abc'"):
        load_gradation(p)
    with pytest.raises(InputError, match="AC-30"):
        get_gradation("AC-30")


def test_check_exact_design_and_a_skewed_one(tmp_path):
    g = builtin("AC-20")
    t = mass_targets(g)
    vols = {x["lower_mm"]: x["volume_m3"] for x in t["groups"]}
    rep = gradation_check(g, vols, t["steps"]["coarse_mass_kg"]["value"] / 2700)
    assert rep["r2"] == pytest.approx(1.0) and rep["all_in_band"]
    for r in rep["sieves"]:
        assert r["generated_pct"] == pytest.approx(r["design_pct"])
    # moving the 19 mm group into the 4.75 mm group keeps every sieve in its band ...
    skew = dict(vols)
    skew[4.75] += skew.pop(19.0)
    mild = gradation_check(g, skew)
    assert mild["r2"] < 0.9 and mild["all_in_band"]
    # ... moving 13.2-26.5 mm there too pushes 13.2 and 16 mm out of it
    skew[4.75] += skew.pop(16.0) + skew.pop(13.2)
    bad = gradation_check(g, skew)
    assert not bad["all_in_band"]
    assert not next(r for r in bad["sieves"] if r["sieve_mm"] == 13.2)["in_band"]
    assert "NO" in check_table(bad)
    png = save_figure_atomic(check_figure(bad), tmp_path / "check.png")
    assert png.stat().st_size > 10_000


def test_r_squared_formula():
    s, g = [0.2, 0.3, 0.5], [0.25, 0.25, 0.5]
    ss_tot = sum((x - 1 / 3) ** 2 for x in s)
    assert r_squared(s, g) == pytest.approx(1 - 0.005 / ss_tot)
