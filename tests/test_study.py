"""Study machinery (lmpdem.study, lmpdem.study.cli) on the built-in 20 mm mortar cylinder."""

from __future__ import annotations

import json
import math

import pytest

from lmpdem import study
from lmpdem.errors import ConfigError, InputError
from lmpdem.runfolder import RunFolder

# the mortar-only cylinder is rate-converged at 1000 (bench/errortime.json: -0.03 % against 100)
SMALL = {"diameter_m": 0.02, "height_m": 0.02, "rate_speedup": 1000.0}


# ----------------------------------------------------------------------------- bad input

@pytest.mark.parametrize("text, match", [
    ("rate_speedup=", "lists 0 value"),
    ("rate_speedup=1000", "at least 2"),
    ("rate_speedup", "not of the form"),
    ("=1,2", "names no parameter"),
    ("mass_scale=1,1", "repeats a value"),
])
def test_parse_ladder_rejects(text, match):
    with pytest.raises(ConfigError, match=match):
        study.parse_ladder(text)


def test_unknown_key_out_of_range_and_reference_before_any_run(tmp_path):
    out = tmp_path / "st"
    with pytest.raises(ConfigError, match="'no_such_key' is not a parameter of scene 'uniaxial'"):
        study.errortime("uniaxial", [study.Ladder("no_such_key", (1, 2))], SMALL, out=out)
    with pytest.raises(InputError, match=r"rate_speedup = 0.5 .*outside the allowed range"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=0.5,1000")], SMALL, out=out)
    with pytest.raises(ConfigError, match="not on the ladder"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")], SMALL,
                        out=out, reference={"rate_speedup": 300})
    with pytest.raises(ConfigError, match="not one of the ladders"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")], SMALL,
                        out=out, reference={"mass_scale": 1})
    with pytest.raises(ConfigError, match="at least one --ladder"):
        study.errortime("uniaxial", [], SMALL, out=out)
    with pytest.raises(InputError, match="tolerance"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")], SMALL,
                        out=out, tolerance=5.0)
    with pytest.raises(ConfigError, match="'bogus' is not a parameter"):
        study.sweep("uniaxial", [study.parse_ladder("bogus=1", min_values=1)], 2, SMALL, out=out)
    with pytest.raises(InputError, match="seeds = 0"):
        study.sweep("uniaxial", [], 0, SMALL, out=out)
    assert not out.exists()


def test_scene_check_runs_before_any_run(tmp_path):
    # the scene's own prepare() check (too many steps) fires for the point, before running
    # (the lab rate on a 50 mm cylinder: about 108 M steps)
    with pytest.raises(InputError, match="rate_speedup = 1 .*50,000,000"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1,1000")],
                        {**SMALL, "diameter_m": 0.05, "height_m": 0.05}, out=tmp_path / "st")
    assert not (tmp_path / "st").exists()


def test_plan_shares_equal_points():
    pts, names = study.plan_errortime(
        "uniaxial", [study.parse_ladder("rate_speedup=1000,3000"),
                     study.parse_ladder("mass_scale=1,10")], SMALL, prepare=False)
    # rate_speedup=1000 and mass_scale=1 are both the defaults: one run, folder "base"
    assert sorted(p.name for p in pts) == ["base", "mass_scale-10", "rate_speedup-3000"]
    assert names["rate_speedup"][0] == names["mass_scale"][0] == "base"


def test_replicate_stats():
    s = study.replicate_stats([4.0, 6.0])
    assert s["mean"] == 5.0 and math.isclose(s["std"], math.sqrt(2.0))
    assert math.isclose(s["ci95"], 12.7062 * math.sqrt(2.0) / math.sqrt(2.0), rel_tol=1e-4)
    assert study.replicate_stats([3.0])["ci95"] is None


# ----------------------------------------------------------------------------- on LAMMPS

def test_errortime_two_point_ladder(tmp_path):
    out = tmp_path / "et"
    st = study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")],
                         SMALL, out=out, progress=False)
    assert [p.status for p in st.points][:2] == ["complete", "complete"]
    ref = st.references["rate_speedup"]
    assert ref == "base"                                   # most atom-steps: the slower rate
    assert st.deviations[f"rate_speedup:{ref}"]["peak_stress_Pa"] == 0.0
    assert st.recommended["rate_speedup"] in (1000, 3000)
    for p in st.points:
        assert p.wall_s > 0 and p.atom_steps > 0 and p.n_atoms == 331
        assert RunFolder.open(out / p.name).manifest["status"] == "complete"
    paths = study.write_errortime(st, out)
    data = json.loads(paths["json"].read_text())
    assert {r["folder"] for r in data["rows"]} == {"base", "rate_speedup-3000"}
    assert paths["csv"].read_text().startswith("ladder,value,folder,status")
    assert paths["png"].stat().st_size > 1000
    assert "rate_speedup" in study.errortime_table(st)
    from lmpdem.cli import status_lines

    assert sum("complete" in ln for ln in status_lines([str(out)])) >= 2

    # read back only: nothing reruns, same numbers
    again = study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")],
                            SMALL, out=out, summarize_only=True, progress=False)
    assert again.deviations == st.deviations


def test_sweep_seeds_and_cli(tmp_path, capsys):
    from lmpdem.study import cli as study_cli

    out = tmp_path / "sw"
    rc = study_cli.main(["study", "sweep", "uniaxial", "--vary", "rate_speedup=10000",
                         "--seeds", "2", "--set", "diameter_m=0.02", "--set", "height_m=0.02",
                         "--out", str(out), "--no-progress"])
    assert rc == 0
    printed = capsys.readouterr().out
    assert "rate_speedup=10000" in printed and "sweep.json" in printed
    data = json.loads((out / "sweep.json").read_text())
    (g,) = data["groups"]
    assert g["complete"] == 2 and g["seeds"] == [1, 2]
    s = g["stats"]["peak_stress_Pa"]
    assert s["n"] == 2 and s["mean"] > 0 and s["ci95"] is not None
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == [
        "rate_speedup-10000_specimen_seed-1", "rate_speedup-10000_specimen_seed-2"]


def test_write_only_then_cli_errors(tmp_path, capsys):
    from lmpdem.study import cli as study_cli

    out = tmp_path / "wo"
    st = study.errortime("uniaxial", [study.parse_ladder("rate_speedup=3000,10000")], SMALL,
                         out=out, write_only=True, progress=False)
    assert {p.status for p in st.points} == {"incomplete"}
    assert (out / "rate_speedup-3000" / "in.lmp").is_file()
    rc = study_cli.main(["study", "errortime", "uniaxial", "--ladder", "mass_scale=0.1,1",
                         "--out", str(tmp_path / "bad")])
    assert rc == 2
    assert "mass_scale = 0.1" in capsys.readouterr().err


def test_run_points_resumes_a_killed_point_and_reruns_a_changed_one(tmp_path, monkeypatch):
    """A study point whose folder was killed (manifest 'running', its process gone) with the
    same parameters goes on from its restart (runner.resume), so a study outlasting a session
    loses no finished steps; a killed folder of other parameters is run afresh."""
    import socket

    from lmpdem import runner
    from lmpdem.study import points as pts

    calls = []
    monkeypatch.setattr(runner, "resume", lambda d, **kw: calls.append(("resume", d.name)))
    monkeypatch.setattr(runner, "run", lambda scene, p, out, **kw: calls.append(("run", out.name)))
    monkeypatch.setattr(pts, "collect", lambda pt, d: setattr(pt, "status", "complete"))
    same = pts.Point("rate_speedup-1000", {"rate_speedup": 1000}, {})
    other = pts.Point("rate_speedup-3000", {"rate_speedup": 3000}, {})
    for pt, ran in ((same, 1000), (other, 300)):
        (tmp_path / pt.name).mkdir()
        (tmp_path / pt.name / "manifest.json").write_text(json.dumps({
            "status": "running", "parameters": {"rate_speedup": ran},
            "process": {"pid": 2**22 + 4321, "host": socket.gethostname()}}))
    pts.run_points("uniaxial", [same, other], tmp_path, progress=False)
    assert calls == [("resume", "rate_speedup-1000"), ("run", "rate_speedup-3000")]
    assert same.status == other.status == "complete"
