"""Noise floor and zero-rate (Richardson) limit of `study errortime` (issue 16)."""

from __future__ import annotations

import json
import statistics

import pytest

from lmpdem import study
from lmpdem.errors import ConfigError, InputError
from lmpdem.runfolder import RunFolder
from lmpdem.study.convergence import NoiseFloor, noise_floor, noise_ks, plan_noise, zero_limit
from lmpdem.study.errortime import ErrorTimeStudy, _analyse, _recommend, _zero_limits
from lmpdem.study.points import Point

# a 10 mm mortar cylinder of 2 mm spheres to 1 % strain: each run well under a second
TINY = {"diameter_m": 0.01, "height_m": 0.01, "fill_diameter_m": 0.002, "strain_max": 0.01}


# ----------------------------------------------------------------------------- noise runs

def test_noise_runs_parameters_and_folders():
    assert noise_ks(5) == [1, -1, 2, -2, 3]
    runs = plan_noise("uniaxial", Point("base", {}, {}), 3)
    assert [p.params["timestep_factor"] for p in runs] == [1.0 + 1e-5, 1.0 - 1e-5, 1.0 + 2e-5]
    assert [p.name for p in runs] == ["noise_timestep_factor-1.00001",
                                      "noise_timestep_factor-0.99999",
                                      "noise_timestep_factor-1.00002"]
    assert [p.value for p in runs] == [1, -1, 2]
    # the reference's own changes stay, its timestep_factor is the one multiplied
    ref = Point("rate_speedup-1000_timestep_factor-0.5",
                {"rate_speedup": 1000.0, "timestep_factor": 0.5},
                {"rate_speedup": 1000.0, "timestep_factor": 0.5})
    runs = plan_noise("uniaxial", ref, 2)
    assert [p.params["timestep_factor"] for p in runs] == [0.5 * (1 + 1e-5), 0.5 * (1 - 1e-5)]
    assert [p.params["rate_speedup"] for p in runs] == [1000.0, 1000.0]
    assert runs[0].name == "noise_rate_speedup-1000_timestep_factor-0.500005"
    # a point that sets its time step ignores the factor: the step itself is perturbed
    runs = plan_noise("uniaxial", Point("x", {"timestep_s": 2e-7}, {"timestep_s": 2e-7}), 1)
    assert runs[0].params["timestep_s"] == 2e-7 * (1 + 1e-5)
    assert "timestep_factor" not in runs[0].params
    with pytest.raises(InputError, match="timestep_factor"):  # 10 x (1 + 1e-5) is out of range
        plan_noise("uniaxial", Point("x", {"timestep_factor": 10.0}, {}), 1)


def test_noise_refused_without_a_perturbation_before_any_run(tmp_path):
    out = tmp_path / "tri"
    with pytest.raises(ConfigError, match=r"--noise-runs.*'triaxial' has no timestep_factor"
                                          r".*--noise-runs 0"):
        study.errortime("triaxial", [study.parse_ladder("initial_solid_fraction=0.3,0.35")],
                        out=out)
    with pytest.raises(InputError, match=r"--noise-runs\) = -1 .*\[0, 20\]"):
        study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000")], TINY,
                        out=out, noise_runs=-1)
    assert not out.exists()


def test_noise_floor():
    floor, std = noise_floor(100.0, [101.0, 98.0])
    assert floor == pytest.approx(0.02)
    assert std == pytest.approx(statistics.stdev([0.0, 0.01, -0.02]))  # reference counts
    assert noise_floor(100.0, [100.0, 100.0]) == (0.0, 0.0)
    assert noise_floor(100.0, []) == (None, None)           # no noise run finished
    assert noise_floor(0.0, [1.0]) == (None, None)           # no relative deviation
    assert noise_floor(100.0, [None, 103.0])[0] == pytest.approx(0.03)


def _synthetic(peaks: dict[float, float], floor: float | None) -> ErrorTimeStudy:
    """A study over rate_speedup whose points are filled in by hand (no run)."""
    lad = study.Ladder("rate_speedup", tuple(peaks))
    pts = [Point(f"rate_speedup-{r:g}", {"rate_speedup": r}, {"rate_speedup": r},
                 "rate_speedup", r, status="complete", values={"peak_stress_Pa": f},
                 atom_steps=1e9 / r, wall_s=1e4 / r) for r, f in peaks.items()]
    st = ErrorTimeStudy("uniaxial", {}, [lad], ("peak_stress_Pa",), 0.05, pts,
                           noise_runs=2, _by_name={p.name: p for p in pts},
                           _ladder_names={"rate_speedup": [p.name for p in pts]},
                           _ladder_values={"rate_speedup": list(peaks)})
    _analyse(st, {})
    if floor is not None:
        st.noise["rate_speedup"] = NoiseFloor(pts[0].name, "timestep_factor", [],
                                                 floor={"peak_stress_Pa": floor},
                                                 std={"peak_stress_Pa": floor / 2})
    _recommend(st)
    _zero_limits(st)
    return st


def test_within_noise_is_marked_but_does_not_widen_the_tolerance():
    peaks = {300.0: 100.0, 1000.0: 107.0, 3000.0: 120.0}
    assert _synthetic(peaks, None).recommended == {"rate_speedup": 300.0}   # 7 % > 5 %
    st = _synthetic(peaks, 0.08)        # a noise floor of 8 %: 1000's +7 % is within it
    # ... which says the test cannot tell 1000 from 300, not that 1000 is good enough
    assert st.recommended == {"rate_speedup": 300.0}
    assert st.within_noise("rate_speedup", "rate_speedup-1000", "peak_stress_Pa") is True
    assert st.within_noise("rate_speedup", "rate_speedup-3000", "peak_stress_Pa") is False
    assert st.deviation_over_noise("rate_speedup", "rate_speedup-3000",
                                   "peak_stress_Pa") == pytest.approx(0.2 / 0.08)
    rows = {r["folder"]: r for r in st.to_dict()["rows"]}
    assert rows["rate_speedup-1000"]["within_noise"] == {"peak_stress_Pa": True}
    assert rows["rate_speedup-1000"]["noise_floor"] == {"peak_stress_Pa": 0.08}
    table = study.errortime_table(st)
    assert "/noise" in table and "(within noise)" in table
    # the zero limit: differences 7 % and 13 % are above the 8 % floor only for the second
    zl = st.to_dict()["zero_limit"]["rate_speedup"]["peak_stress_Pa"]
    assert not zl["resolved"] and "within the noise floor 8 %" in zl["reason"]
    assert zl["f0"] is None and "not resolved" in table


# ----------------------------------------------------------------------------- zero limit

@pytest.mark.parametrize("xs, p", [
    ((300.0, 1000.0, 3000.0), 1.0),     # not quite geometric (3.33, 3)
    ((100.0, 300.0, 1000.0), 2.0),
    ((1000.0, 3000.0, 9000.0, 27000.0), 1.5),  # geometric; the fit uses the three smallest
])
def test_zero_limit_recovers_f0_and_p(xs, p):
    f0, c = 3.2e6, 2.0e6 / max(xs) ** p
    r = zero_limit(xs, [f0 + c * x**p for x in xs], reference_value=f0 + c * xs[0] ** p,
                      key="rate_speedup")
    assert r["resolved"] and r["method"] == "three points, p solved"
    assert r["p"] == pytest.approx(p, rel=1e-8)
    assert r["f0"] == pytest.approx(f0, rel=1e-10)
    assert r["reference_error"] == pytest.approx(c * xs[0] ** p / f0, rel=1e-6)
    assert r["x"] == list(xs[:3]) and r["limit"] == "rate_speedup -> 0"


def test_zero_limit_two_points_is_linear():
    r = zero_limit([1000.0, 300.0], [4.0 + 1e-3 * 1000, 4.0 + 1e-3 * 300], noise_floor=0.01)
    assert r["resolved"] and r["p"] == 1.0 and "p = 1 assumed" in r["method"]
    assert r["f0"] == pytest.approx(4.0) and r["x"] == [300.0, 1000.0]
    assert r["noise_checked"] is True
    assert r["reference_error"] is None  # no reference value given


@pytest.mark.parametrize("fs, floor, reason", [
    ((3.30, 3.03, 3.68), None, "not monotone"),                 # the demo's 300/1000/3000
    ((3.30, 3.30, 3.50), None, "not monotone"),
    ((3.00, 3.20, 3.25), None, "not positive"),                  # differences shrink upwards
    ((3.00, 3.01, 3.02), None, "outside [0.25, 4]"),             # p = 0.08: no real decay
    ((3.00, 3.05, 3.30), 0.02, "within the noise floor 2 %"),    # 300 -> 1000 is 1.7 %
    ((3.00, 3.30, 3.31), 0.02, "1000 and 3000 differ by 0.333 %"),
    ((1.0, 5.0, 15.0), None, "another sign"),                    # f0 < 0 < the points
])
def test_zero_limit_not_resolved(fs, floor, reason):
    r = zero_limit([300.0, 1000.0, 3000.0], fs, noise_floor=floor, reference_value=fs[0],
                      key="rate_speedup")
    assert not r["resolved"] and reason in r["reason"]
    assert r["f0"] is None and r["p"] is None and r["reference_error"] is None


def test_zero_limit_sign_change_and_too_few_points():
    # a straight line through (1, 1) and (2, 3) crosses zero before x = 0
    r = zero_limit([1.0, 2.0], [1.0, 3.0])
    assert not r["resolved"] and "another sign" in r["reason"]
    assert "needs two or more" in zero_limit([1.0], [1.0])["reason"]


# ----------------------------------------------------------------------------- on LAMMPS

def test_errortime_with_noise_end_to_end(tmp_path, capsys):
    from lmpdem.study import cli as study_cli

    out = tmp_path / "et"
    args = ["study", "errortime", "uniaxial", "--ladder", "rate_speedup=1000,3000,10000",
            *[a for k, v in TINY.items() for a in ("--set", f"{k}={v}")], "--out", str(out),
            "--no-progress", "--no-verify"]
    assert study_cli.main(args) == 0
    printed = capsys.readouterr().out
    assert "/noise" in printed and "noise floor of rate_speedup: 2 of 2 runs" in printed
    assert "zero limit (rate_speedup -> 0" in printed
    noise_dirs = ["noise_rate_speedup-1000_timestep_factor-1.00001",
                  "noise_rate_speedup-1000_timestep_factor-0.99999"]
    for d in noise_dirs:
        man = RunFolder.open(out / d).manifest
        assert man["status"] == "complete"
        assert man["parameters"]["rate_speedup"] == 1000.0
    data = json.loads((out / "errortime.json").read_text())
    assert data["noise_runs"] == 2
    nf = data["noise"]["rate_speedup"]
    assert nf["reference"] == "rate_speedup-1000" and nf["perturbed"] == "timestep_factor"
    assert [r["folder"] for r in nf["runs"]] == noise_dirs
    assert [r["timestep_factor"] for r in nf["runs"]] == [1.00001, 0.99999]
    floor = nf["floor"]["peak_stress_Pa"]
    assert floor is not None and floor >= 0 and nf["std"]["peak_stress_Pa"] is not None
    devs = [abs(r["deviation"]["peak_stress_Pa"]) for r in nf["runs"]]
    assert floor == pytest.approx(max(devs))
    for row in data["rows"]:
        assert set(row["within_noise"]) == {"peak_stress_Pa"}
    zl = data["zero_limit"]["rate_speedup"]["peak_stress_Pa"]
    assert zl["x"] == [1000.0, 3000.0, 10000.0] and zl["noise_checked"] is True
    assert zl["resolved"] == (zl["f0"] is not None)
    assert "noise_floor_peak_stress_Pa" in (out / "errortime.csv").read_text().splitlines()[0]
    # a rerun reads the noise folders back: nothing runs again, same floor
    stamp = (out / noise_dirs[0] / "log.lammps").stat().st_mtime_ns
    again = study.errortime("uniaxial", [study.parse_ladder("rate_speedup=1000,3000,10000")],
                            TINY, out=out, verify=False, progress=False)
    assert (out / noise_dirs[0] / "log.lammps").stat().st_mtime_ns == stamp
    assert again.noise["rate_speedup"].floor["peak_stress_Pa"] == floor


def test_noise_write_only_and_off(tmp_path):
    lad = [study.parse_ladder("rate_speedup=3000,10000")]
    st = study.errortime("uniaxial", lad, TINY, out=tmp_path / "wo", write_only=True,
                         progress=False)
    assert not st.noise and any("noise runs of ladder rate_speedup not written" in n
                                for n in st.notes)
    st = study.errortime("uniaxial", lad, TINY, out=tmp_path / "wr", write_only=True,
                         reference={"rate_speedup": 3000}, progress=False)
    assert [p.status for p in st.noise["rate_speedup"].runs] == ["incomplete", "incomplete"]
    assert (tmp_path / "wr" / "noise_rate_speedup-3000_timestep_factor-1.00001"
            / "in.lmp").is_file()
    st = study.errortime("uniaxial", lad, TINY, out=tmp_path / "off", noise_runs=0,
                         verify=False, progress=False)
    assert not st.noise and st.to_dict()["noise"] == {}
    assert not any(p.name.startswith("noise") for p in (tmp_path / "off").iterdir())
    assert all(r["within_noise"] == {"peak_stress_Pa": None} for r in st.to_dict()["rows"])
