"""The ``idt`` scene (real LAMMPS, small discs): the elastic centre stress, where the first
bonds break, and the refusal of bad input before any run.

The disc: the built-in mortar cylinder, fcc lattice without voids, D = 20 mm, t = 5 mm
(nominal; 4.54 mm to the outer spheres' faces), spheres of 1 mm, strips 2.54 mm wide (w/D =
0.127, the standard's ratio), rate_speedup 30 (the elastic ratio is the same at 10 to 4
digits). Elastic: the bonds unbreakable (strengths 1e12 Pa in a copy of mortar_20C.toml); the
central spheres' mean horizontal and vertical stresses against the elastic disc under point
loads averaged over the same spheres (the lattice's equivalent disc: its layers' thickness and
the volume its spheres stand for). The numbers quoted in docs/idt.md are the ``idt:`` lines of
``pytest -s``.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from test_bond_burgers import _built_plugin  # noqa: F401 (the autouse fixture)

from lmpdem import runner
from lmpdem.errors import InputError
from lmpdem.materials import materials_path
from lmpdem.scenes import get_scene
from lmpdem.scenes.idt import IdtParams

DISC = {"diameter_m": 0.02, "thickness_m": 0.005, "fill_diameter_m": 0.001,
        "void_fraction": 0.0, "strip_width_m": 0.00254, "rate_speedup": 30.0}


def _unbreakable(tmp_path: Path) -> Path:
    text = materials_path().read_text().splitlines()
    out = [('sigma_c = [1.0e12, "Pa"]' if ln.startswith("sigma_c") else
            'tau_c = [1.0e12, "Pa"]' if ln.startswith("tau_c") else ln) for ln in text]
    path = tmp_path / "mortar_unbreakable.toml"
    path.write_text("\n".join(out) + "\n")
    return path


def _run(tmp_path: Path, name: str, **change) -> tuple[dict, float]:
    t0 = time.perf_counter()
    runner.run("idt", {**DISC, **change}, out=tmp_path / name, progress=False)
    values = json.loads((tmp_path / name / "result.json").read_text())["values"]
    return values, time.perf_counter() - t0


@pytest.mark.engine
def test_elastic_disc_centre_stress_matches_the_disc_solution(tmp_path):
    v, wall = _run(tmp_path, "el", materials=str(_unbreakable(tmp_path)),
                   travel_max_fraction=0.002)
    ref = v["centre_elastic_reference"]
    print(f"idt: elastic disc {v['n_atoms']} spheres, {v['steps']} steps, {wall:.1f} s: centre "
          f"({ref['n_spheres']} spheres) horizontal stress / elastic {ref['horizontal_ratio']:.4f}"
          f" (/ centre value 2P/(pi D t) {ref['horizontal_ratio_to_centre_value']:.4f}), "
          f"vertical {ref['vertical_ratio']:.4f}; nominal factors "
          f"{v['centre_horizontal_stress_factor']:.4f}, {v['centre_vertical_stress_factor']:.4f}"
          f"; lower/upper strip load {v['lower_over_upper_load']:.4f}")
    assert v["broken_bonds_final"] == 0 and not v["post_peak_reached"]
    assert abs(ref["horizontal_ratio"] - 1.0) < 0.10
    assert abs(ref["horizontal_ratio_to_centre_value"] - 1.0) < 0.10
    assert abs(ref["vertical_ratio"] - 1.0) < 0.10
    assert v["horizontal_deformation_at_peak_m"] > 0  # the horizontal diameter grows
    assert v["lower_over_upper_load"] == pytest.approx(1.0, abs=0.05)
    assert (tmp_path / "el/idt_curve.png").is_file()


@pytest.mark.engine
def test_breakage_reaches_the_post_peak_stop_and_records_the_first_broken_bonds(tmp_path):
    """With the normal strengths: a peak, the stop at 80 % after it, the fracture energy, and
    the positions of the first broken bonds. Observed on this disc (2.5 spheres under each
    strip): the first bonds break under the strips, not at the centre (docs/idt.md); the test
    records where they are and does not assert a place."""
    v, wall = _run(tmp_path, "br")
    c = v["first_cracks"]
    print(f"idt: breakage {v['steps']} steps, {wall:.1f} s: peak {v['peak_load_N']:.4g} N, "
          f"IDT strength {v['idt_strength_Pa'] / 1e3:.4g} kPa at travel "
          f"{v['travel_at_peak_m'] * 1e6:.3g} um, fracture energy "
          f"{v['fracture_energy_J_m2']:.3g} J/m^2, broken {v['broken_bonds_final']}; first "
          f"{c['n_spheres']} spheres: mean r/R {c['mean_distance_from_centre_over_R']:.3f}, "
          f"|y|/R {c['mean_distance_from_loaded_diameter_over_R']:.3f}, to strip/R "
          f"{c['mean_distance_from_nearer_strip_over_R']:.3f}, at strips "
          f"{c['share_at_strips']:.2f}, central third {c['share_in_central_third']:.2f}")
    assert v["post_peak_reached"] and v["broken_bonds_final"] > 0
    assert v["idt_strength_Pa"] == pytest.approx(
        2 * v["peak_load_N"] / (3.141592653589793 * v["diameter_m"] * v["thickness_m"]))
    assert v["fracture_energy_J_m2"] > 0
    assert 0 < c["n_spheres"] <= 2 * 20 and len(c["positions_m"]) == c["n_spheres"]
    assert 0.0 <= c["mean_distance_from_centre_over_R"] <= 1.0
    for f in ("cracks.dump", "cracks_final.dump", "crack_peak.png", "crack_end.png"):
        assert (tmp_path / "br" / f).stat().st_size > 0, f
    final = (tmp_path / "br" / "cracks_final.dump").read_text().splitlines()
    box = final[final.index("ITEM: BOX BOUNDS mm mm mm") + 1:][:3]  # numbers, as OVITO reads
    assert [len([float(x) for x in line.split()]) for line in box] == [2, 2, 2], box
    assert sum(v["cracks"]["end"]["broken_bonds"].values()) == v["broken_bonds_final"]
    assert sum(v["cracks"]["peak"]["broken_bonds"].values()) == v["broken_bonds_at_peak"]
    pat = v["crack_pattern"]
    print("crack pattern:", pat)
    for when in ("peak", "end"):  # a sphere may have lost bonds of both kinds
        per_kind = v["cracks"][when]["spheres"].values()
        assert max(per_kind) <= pat[when]["n_spheres"] <= sum(per_kind)
        assert 0.0 <= pat[when]["share_at_strips"] + pat[when]["share_loaded_band"] <= 1.0
    assert pat["splits"] == ("warning" not in v or "local crushing" not in v["warning"])


def test_golden_deck(golden):
    golden("idt_small.lmp", get_scene("idt").prepare(IdtParams(**DISC)).deck)


def test_hondros_and_point_load_centre_values():
    from lmpdem.scenes.idt import disc_point_load_stress, hondros_centre_factors

    hy, hx = hondros_centre_factors(1e-9, 1.0)
    assert hy == pytest.approx(1.0, abs=1e-9) and hx == pytest.approx(-3.0, abs=1e-9)
    import numpy as np

    # on the loaded diameter the horizontal stress of point loads is uniform, 2P/(pi D t)
    sx, sy = disc_point_load_stress(np.linspace(-0.9, 0.9, 7), np.zeros(7), np.pi, 1.0, 1.0)
    assert np.allclose(sy, 1.0)


@pytest.mark.parametrize("change,words", [
    ({"diameter_m": 100.0}, ["diameter_m", "100", "1"]),          # mm given for m
    ({"strip_width_m": 12.7}, ["strip_width_m", "12.7"]),
    ({"strip_width_m": 0.011}, ["strip_width_m", "0.011", "0.5 D", "0.01"]),
    ({"strip_width_m": 0.0005}, ["strip_width_m", "narrower", "0.001"]),
    ({"thickness_m": 0.025}, ["thickness t = 0.025", "0.1 D to 1 D", "0.002 to 0.02"]),
    ({"thickness_m": 0.0019}, ["thickness_m", "0.002"]),
    ({"rate_speedup": 0.5}, ["rate_speedup", "0.5"]),
    ({"post_peak_fraction": 1.0}, ["post_peak_fraction"]),
    ({"lattice": "hcp"}, ["lattice", "hcp"]),
])
def test_bad_input_is_refused_before_running(change, words):
    with pytest.raises(InputError) as exc:
        get_scene("idt").prepare(IdtParams(**{**DISC, **change}))
    for w in words:
        assert w in str(exc.value), (w, str(exc.value))


def test_a_step_above_the_critical_step_is_refused():
    sc = get_scene("idt")
    ok = sc.prepare(IdtParams(**DISC))
    bound = min(lim.bound_s for lim in ok.timestep.limits)
    with pytest.raises(InputError, match="above the critical step"):
        sc.prepare(IdtParams(**DISC, timestep_s=1.01 * bound))
