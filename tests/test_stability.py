"""Stiff and extreme cases (bench/stability.py at the tiny scale): each runs stably at the
proposed step (finite, KE below the platen work, stress bounded) or stops with a message that
says what to change."""

from __future__ import annotations

import importlib.util
import tomllib
from pathlib import Path

import pytest

from lmpdem.materials import load_materials

BENCH = Path(__file__).resolve().parent.parent / "bench" / "stability.py"


@pytest.fixture(scope="module")
def stab():
    spec = importlib.util.spec_from_file_location("bench_stability", BENCH)
    mod = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(mod)
    return mod


def test_materials_variant_is_a_valid_parameter_set(stab, tmp_path):
    path = stab.write_materials(tmp_path / "v.toml", {"burgers.*.C_*": 1e4, "limestone.E": 10})
    m = load_materials(path)
    base = load_materials()
    assert m.burgers_normal.C_m == pytest.approx(1e4 * base.burgers_normal.C_m)
    assert m.burgers_shear.C_k == pytest.approx(1e4 * base.burgers_shear.C_k)
    assert m.burgers_normal.K_m == base.burgers_normal.K_m
    assert m.limestone.E == pytest.approx(10 * base.limestone.E)
    assert "parallel_bond" in tomllib.loads(path.read_text())


STABLE = ["reference", "rate_1e+06", "viscous_x1e4", "soft_burgers_x1e-3", "soft_viscous",
          "stiff_burgers_x1e3", "soft_mortar_E_x1e-2"]


@pytest.fixture(scope="module")
def outcomes(stab, tmp_path_factory):
    work = tmp_path_factory.mktemp("stability")
    rows = stab.run_all("tiny", work, None, STABLE + ["rate_1", "rate_1e+07", "timestep_x8"])
    return {r["name"]: r for r in rows}


@pytest.mark.parametrize("name", STABLE)
def test_case_runs_stably(outcomes, name):
    r = outcomes[name]
    assert r["outcome"] == "stable", r
    assert r["finite"] and r["ke_max_J"] <= r["platen_work_J"]
    assert 0 < r["peak_stress_Pa"] < 1e8


def test_stiff_burgers_springs_lower_the_step(outcomes):
    assert outcomes["stiff_burgers_x1e3"]["timestep_s"] < outcomes["reference"]["timestep_s"]
    assert outcomes["stiff_burgers_x1e3"]["binding_limit"] == "bond burgers lattice"


def test_highest_rate_is_flagged_not_quasi_static(outcomes):
    assert outcomes["rate_1e+06"]["quasi_static"] is False


def test_a_platen_jumping_a_tenth_of_a_sphere_a_step_is_refused(outcomes):
    r = outcomes["rate_1e+07"]
    assert r["outcome"] == "stopped" and r["when"] == "before the run"
    assert "of the smallest sphere" in r["message"] and "allowed up to 5%" in r["message"]


def test_lab_rate_is_refused_before_the_run(outcomes):
    r = outcomes["rate_1"]
    assert r["outcome"] == "stopped" and r["when"] == "before the run"
    assert "raise rate_speedup or mass_scale" in r["message"]


def test_oversized_step_stops_or_stays_bounded(outcomes):
    r = outcomes["timestep_x8"]
    if r["outcome"] == "stopped":
        assert "time step" in r["message"]
    else:
        assert r["outcome"] == "stable"
