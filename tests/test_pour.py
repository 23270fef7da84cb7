"""The pour scene end to end on the real LAMMPS, and its deck as a golden file."""

from __future__ import annotations

import json
import shutil
import subprocess

import numpy as np
import pytest

from lmpdem import runner
from lmpdem.deck import render
from lmpdem.errors import InputError, RenderError
from lmpdem.logparse import read_dump_frames
from lmpdem.scenes import get_scene
from lmpdem.scenes.pour import PourParams

SMALL = {"n_spheres": 600, "diameter_m": 0.01}



def test_golden_default_deck(golden):
    deck = get_scene("pour").prepare(PourParams()).deck
    golden("pour_default.lmp", deck)
    assert "{" not in deck and "}" not in deck
    # what the scene does not need is absent, not commented out
    for absent in ("bond_style", "fix rigid", "molecule", "plugin"):
        assert absent not in deck


def test_render_fails_on_missing_value():
    with pytest.raises(RenderError,
                       match="pour.lmp.j2 needs a value that was not given: 'box_lo_m'"):
        render("pour.lmp.j2", {"scene": "pour", "title": "t", "lmpdem_version": "0"})


def test_impossible_sizes_rejected_before_any_folder(tmp_path):
    with pytest.raises(InputError, match="diameter_m = 0.04"):
        runner.run("pour", {"diameter_m": 0.04}, out=tmp_path / "x")
    with pytest.raises(InputError, match="n_spheres = 20 .*allowed: n_spheres >= "):
        runner.run("pour", {"n_spheres": 20}, out=tmp_path / "y")
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()


@pytest.fixture(scope="module")
def poured(tmp_path_factory):
    out = tmp_path_factory.mktemp("pour") / "run"
    return runner.run("pour", SMALL, out=out)


@pytest.mark.engine
def test_pour_packing_is_physical(poured):
    # poured frictional monodisperse spheres: between random loose and random close packing
    phi = poured["packing_fraction"]
    assert 0.55 <= phi <= 0.64, phi
    assert poured["porosity"] == pytest.approx(1 - phi)
    assert poured["settled"] and poured["n_spheres"] == SMALL["n_spheres"]
    assert 4.0 < poured["coordination_number"] < 7.0
    assert poured["max_overlap_over_d"] < 0.01


@pytest.mark.engine
def test_run_folder_is_complete_and_loads_back(poured):
    d = poured.run_dir
    man = json.loads((d / "manifest.json").read_text())
    assert man["status"] == "complete" and man["scene"] == "pour"
    assert man["parameters"]["seed"] == 12345 and man["versions"]["lammps"]
    assert man["timestep"]["binding"] in ("rayleigh", "hertz", "hertz-wall")
    assert {"prepare", "lammps", "analyze"} <= set(man["timings_s"])
    again = runner.Result.load(d)
    assert again.values == poured.values and again.thermo()[0]["Step"][0] == 0


@pytest.mark.engine
def test_deck_runs_alone_with_lmp_and_gives_the_same_result(poured, lmp_bin, tmp_path):
    copy = tmp_path / "copy"
    copy.mkdir()
    shutil.copy(poured.run_dir / "in.lmp", copy / "in.lmp")
    subprocess.run([lmp_bin, "-in", "in.lmp"], cwd=copy, check=True, capture_output=True)
    a = read_dump_frames(poured.run_dir / "final.dump")[-1][2]
    b = read_dump_frames(copy / "final.dump")[-1][2]
    assert np.array_equal(a, b)


def test_no_overwrite_of_a_finished_run(tmp_path):
    runner.write_deck("pour", SMALL, out=tmp_path / "d")
    from lmpdem.errors import RunFolderError

    with pytest.raises(RunFolderError, match="--overwrite"):
        runner.write_deck("pour", SMALL, out=tmp_path / "d")


@pytest.mark.engine
def test_universe_opens_the_dump_in_box_coordinates(poured):
    """MDAnalysis sees the same spheres as lmpdem's float64 reader: positions in the deck's
    coordinates (the reader's shift by the box corner undone), radii as per-frame data."""
    from lmpdem.logparse import read_dump_frames

    u = poured.universe()
    _, cols, data = read_dump_frames(poured.run_dir / "final.dump")[-1]
    order = np.argsort(data[:, cols.index("id")])
    xyz = data[order][:, [cols.index(c) for c in ("x", "y", "z")]]
    assert len(u.atoms) == len(xyz) and (xyz[:, 0] < 0).any()
    np.testing.assert_allclose(u.atoms.positions[np.argsort(u.atoms.ids)], xyz, atol=1e-7)
    radius = u.trajectory.ts.data["radius"][np.argsort(u.atoms.ids)]
    np.testing.assert_allclose(radius, data[order][:, cols.index("radius")], rtol=1e-6)
    with pytest.raises(Exception, match="dump files"):
        type(poured)(poured.run_dir.parent, "pour", {}, {}).universe()
