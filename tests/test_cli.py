"""The command line as a user meets it: help, decks, and one clear message on bad input."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

LMPDEM = [sys.executable, "-m", "lmpdem.cli"]


def _run(*args, cwd=None):
    return subprocess.run([*LMPDEM, *args], capture_output=True, text=True, cwd=cwd)


def test_help_lists_scenes():
    r = _run("--help")
    assert r.returncode == 0 and "pour" in r.stdout and "scenes:" in r.stdout


def test_params_lists_units_and_ranges():
    r = _run("params", "pour")
    assert r.returncode == 0 and "diameter_m [m] = 0.005" in r.stdout


def test_deck_writes_a_folder_without_running(tmp_path):
    r = _run("deck", "pour", "--out", str(tmp_path / "d"), "--set", "n_spheres=2500")
    assert r.returncode == 0, r.stderr
    man = json.loads((tmp_path / "d" / "manifest.json").read_text())
    assert man["status"] == "incomplete" and man["parameters"]["n_spheres"] == 2500
    assert (tmp_path / "d" / "in.lmp").exists()


@pytest.mark.parametrize("args, words", [
    (["run", "nosuch", "--out", "{o}"], ["unknown scene 'nosuch'", "pour"]),
    (["run", "pour", "--out", "{o}", "--config", "{missing}"], ["does not exist"]),
    (["run", "pour", "--out", "{o}", "--config", "{bad}"], ["not valid TOML"]),
    (["run", "pour", "--out", "{o}", "--config", "{unknown}"], ["unknown parameter", "'diamter_m'"]),
    (["run", "pour", "--out", "{o}", "--set", "diameter_m=-0.005"], ["diameter_m = -0.005", "(0, 0.05]"]),
    (["run", "pour", "--out", "{o}", "--set", "cylinder_diameter_m=0"], ["cylinder_diameter_m = 0"]),
    (["run", "pour", "--out", "{o}", "--set", "timestep_s=0"], ["timestep_s = 0"]),
    (["run", "pour", "--out", "{o}", "--np", "0"], ["np = 0"]),
    (["run", "pour", "--out", "{o}", "--set", "n_spheres=abc"], ["n_spheres = 'abc'"]),
])
def test_bad_input_one_message_no_traceback_no_folder(tmp_path, args, words):
    (tmp_path / "bad.toml").write_text("diameter_m = [\n")
    (tmp_path / "unknown.toml").write_text("diamter_m = 0.004\n")
    fill = {"o": str(tmp_path / "out"), "missing": str(tmp_path / "none.toml"),
            "bad": str(tmp_path / "bad.toml"), "unknown": str(tmp_path / "unknown.toml")}
    r = _run(*[a.format(**fill) for a in args])
    assert r.returncode == 2
    assert "Traceback" not in r.stderr and r.stderr.startswith("lmpdem: error: ")
    for w in words:
        assert w in r.stderr
    assert not (tmp_path / "out").exists()


def test_package_api_is_lazy_and_complete():
    code = ("import sys, lmpdem; assert 'lmpdem.runner' not in sys.modules; "
            "assert callable(lmpdem.run) and lmpdem.Result and 'uniaxial' in lmpdem.SCENES; "
            "print('ok')")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.stdout.strip() == "ok", r.stderr
