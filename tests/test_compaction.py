"""The compaction and specimen scenes on the real LAMMPS (small systems), and the golden deck."""

from __future__ import annotations

import json
import re

import pytest

from lmpdem import runner
from lmpdem.errors import InputError
from lmpdem.scenes import get_scene
from lmpdem.scenes.compaction import CompactionParams

SMALL = {"gradation": "AC-16", "specimen_diameter_m": 0.05, "specimen_height_m": 0.05,
         "column_height_m": 0.1, "hold_max_time_s": 0.02, "seed": 2}


_FLOAT = re.compile(r"-?\d+\.\d*(?:[eE][-+]?\d+)?")


def _rounded(text: str) -> str:
    # the deck's numbers come from generated clumps (mass properties through qhull): compare
    # them to 10 significant digits so that last-bit changes upstream do not break the test
    return _FLOAT.sub(lambda m: f"{float(m.group()):.10g}", text)



def test_golden_small_deck(golden):
    deck = get_scene("compaction").prepare(CompactionParams(**SMALL)).deck
    # rounded: decks differ in the last digits across builds
    golden("compaction_small.lmp", _rounded(deck))
    for absent in ("bond_style", "fix pour", "plugin", "{{", "{%"):
        assert absent not in deck
    assert "rigid/small molecule infile bodies.rigid" in deck and "halt_settled all halt" in deck


def test_bad_input_before_any_folder(tmp_path):
    coarse = tmp_path / "coarse.csv"  # nothing passes 4.75 mm: too much coarse aggregate
    coarse.write_text("sieve_mm,passing_pct\n19,100\n9.5,30\n4.75,0\n")
    with pytest.raises(InputError, match="above the 62 % a compacted skeleton can reach"):
        runner.run("compaction", {**SMALL, "gradation": str(coarse), "asphalt_content_pct": 5.0},
                   out=tmp_path / "a")
    with pytest.raises(InputError, match="column_height_mm >= "):
        runner.run("compaction", {**SMALL, "column_height_m": 0.06}, out=tmp_path / "b")
    with pytest.raises(InputError, match="not monotonic"):
        p = tmp_path / "g.csv"
        p.write_text("sieve_mm,passing_pct\n19,100\n9.5,50\n4.75,60\n")
        runner.run("compaction", {**SMALL, "gradation": str(p), "asphalt_content_pct": 5.0},
                   out=tmp_path / "c")
    with pytest.raises(InputError, match="fill_diameter_m = 0.005 m is larger"):
        runner.run("specimen", {**SMALL, "fill_diameter_m": 0.005}, out=tmp_path / "d")
    with pytest.raises(InputError, match=r"end_mortar_layers = 9 is outside the allowed range "
                                         r"0-4: .* quarter of the 50 mm height"):
        runner.run("specimen", {**SMALL, "end_mortar_layers": 9}, out=tmp_path / "e")
    assert not any((tmp_path / x).exists() for x in "abcde")


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    return runner.run("specimen", SMALL, out=tmp_path_factory.mktemp("spec") / "run",
                      progress=False)


@pytest.mark.engine
def test_specimen_small_end_to_end(built):
    v = built.values
    assert v["clumps"] > 10 and 0.3 < v["skeleton_porosity"] < 0.8
    assert v["max_overlap_over_r"] < 0.1
    f = v["fill"]
    assert abs(f["void_error_pp"]) <= 0.2
    assert f["aggregate_spheres"] + f["mortar_spheres"] == f["spheres"]
    chk = v["lammps_check"]
    assert chk["every_aggregate_one_body"] and chk["rigid_bodies"] == v["clumps"]
    assert chk["bonds_in_lammps"] in (None, chk["bonds_written"])
    assert chk["atoms_in_lammps"] == f["spheres"]
    d = built.run_dir
    man = json.loads((d / "manifest.json").read_text())
    assert "delivery_s" in man["derived"]["stage_times_s"]  # of prepare
    t = man["timings_s"]  # of the run: the compaction deck, the fill step, the check deck
    assert {"prepare", "lammps", "analyze"} <= set(t) and set(t["stages"]) == {"fill", "check"}
    assert all(v > 0 for v in t["stages"].values())
    assert (d / "fill" / "in.lmp").is_file() and (d / "fill" / "log.lammps").is_file()
    assert "M g d_min" in man["derived"]["equilibrium_criterion"]
    for name in ("specimen.data", "bodies.infile", "specimen.json", "fill/specimen.restart",
                 "gradation_check.png", "specimen_cut.png"):
        assert (d / name).is_file(), name
    meta = json.loads((d / "specimen.json").read_text())
    assert meta["n_bodies"] == v["clumps"] and meta["atom_types"]["2"] == "aggregate"


@pytest.mark.engine
def test_interior_aggregate_spheres_can_be_left_out(built, tmp_path):
    """interior_spheres=drop: the same specimen less the spheres nothing can touch; the same
    bonds, every aggregate still one rigid body with its solid's mass (from the infile)."""
    drop = runner.run("specimen", {**SMALL, "interior_spheres": "drop"}, out=tmp_path / "d",
                      progress=False)
    keep_f, drop_f = built.values["fill"], drop.values["fill"]
    n = drop_f["interior_spheres_dropped"]
    assert n > 0 and drop_f["spheres"] == keep_f["spheres"] - n
    assert drop_f["bonds"] == keep_f["bonds"]
    chk = drop.values["lammps_check"]
    assert chk["every_aggregate_one_body"] and chk["atoms_in_lammps"] == drop_f["spheres"]
    infile = "bodies.infile"
    assert (drop.run_dir / infile).read_text() == (built.run_dir / infile).read_text()
