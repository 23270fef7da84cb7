"""The ``dynamic_modulus`` scene against the exact |E*| and phase angle of a chain lattice
(real LAMMPS).

The specimen: the built-in mortar cylinder on a simple cubic lattice without voids, loaded
along the lattice axis: each column is a chain of identical bonds in series, so the specimen's
complex modulus is one bond's complex stiffness over the spacing, per column area:
``E* = k*(omega) d N_columns / A``. The bond (docs/bond_burgers.md) is the Burger's body in
parallel with the parallel bond's spring ``k_pb = pb_kn pi (lambda r)^2``; the Burger's body's
``k*`` comes from its differential equation ``f + a1 f' + a2 f'' = b1 u' + b2 u''`` (the one
``test_bond_burgers.relax_exact`` solves), evaluated at ``i omega``. The parallel bond is
scaled by 0.01 so that it and the Burger's body are of one size and the phase angle is large
(1 to 15 degrees over the sweep; at the full parallel bond it is under 0.5 degree).

Inertia: every frequency runs at 25 Hz (per-frequency time scaling), against the chain's
first axial resonance of about 870 Hz (estimated by the scene; 0.03 of it), so inertia
shifts |E*| by about (25/870)^2 ~ 1e-3. Numbers quoted in docs/viscoelastic_tests.md are the
``dynamic_modulus:`` lines of ``pytest -s``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from test_bond_burgers import (  # noqa: F401 (_built_plugin: the autouse fixture)
    PB_KN,
    RADIUS,
    TABLE3_N,
    _built_plugin,
)

from lmpdem import runner
from lmpdem.errors import InputError
from lmpdem.scenes import get_scene
from lmpdem.scenes.dynamic_modulus import DynamicModulusParams
from lmpdem.viscoelastic import bond_complex_stiffness

PB_SCALE = 0.01
CHAIN = {"diameter_m": 0.01, "height_m": 0.02, "lattice": "sc", "void_fraction": 0.0,
         "pb_stiffness_scale": PB_SCALE, "run_frequency_hz": 25.0, "cycles": 5,
         "fit_cycles": 3}


def burgers_complex_stiffness(omega: float, Km: float, Cm: float, Kk: float, Ck: float
                              ) -> complex:
    """The Burger's body's ``k*(i omega)`` from its differential equation."""
    a1 = Cm / Km + Cm / Kk + Ck / Kk
    a2 = Cm * Ck / (Km * Kk)
    b1, b2 = Cm, Cm * Ck / Kk
    s = 1j * omega
    return (b1 * s + b2 * s * s) / (1.0 + a1 * s + a2 * s * s)


def test_the_library_complex_stiffness_is_the_differential_equations():
    k_pb = PB_KN * PB_SCALE * math.pi * RADIUS**2
    for f in (0.01, 0.1, 1.0, 25.0, 1e3):
        w = 2 * math.pi * f
        want = k_pb + burgers_complex_stiffness(w, **TABLE3_N)
        got = bond_complex_stiffness(w, **TABLE3_N, k_pb=k_pb)
        assert abs(got - want) < 1e-12 * abs(want)


@pytest.mark.engine
def test_modulus_and_phase_of_a_chain_lattice_match_the_bond(tmp_path):
    runner.run("dynamic_modulus", CHAIN, out=tmp_path / "d", progress=False)
    v = json.loads((tmp_path / "d/result.json").read_text())["values"]
    k_pb = PB_KN * PB_SCALE * math.pi * RADIUS**2
    assert v["parallel_bond_stiffness_N_m"] == pytest.approx(k_pb, rel=1e-12)
    per_area = 2.0 * RADIUS * v["n_load_layer"] / v["area_m2"]
    worst_e, worst_p = 0.0, 0.0
    for row in v["frequencies"]:
        k = k_pb + burgers_complex_stiffness(2 * math.pi * row["frequency_hz"], **TABLE3_N)
        e_err = row["dynamic_modulus_Pa"] / (abs(k) * per_area) - 1.0
        p_err = row["phase_angle_deg"] - math.degrees(np.angle(k))
        print(f"dynamic_modulus: {row['frequency_hz']:g} Hz (speed-up {row['speedup']:g}): "
              f"|E*| {row['dynamic_modulus_Pa'] / 1e6:.4f} MPa, err {e_err:+.2e}; phase "
              f"{row['phase_angle_deg']:.3f} deg, err {p_err:+.4f} deg; strain amplitude "
              f"{row['strain_amplitude'] * 1e6:.1f} microstrain")
        worst_e, worst_p = max(worst_e, abs(e_err)), max(worst_p, abs(p_err))
        assert 50e-6 <= row["strain_amplitude"] <= 150e-6
        # between the gauge points (a quarter and three quarters of the height) the chain
        # strains as between the platens
        g_err = row["dynamic_modulus_gauge_Pa"] / (abs(k) * per_area) - 1.0
        g_p = row["phase_angle_gauge_deg"] - math.degrees(np.angle(k))
        print(f"dynamic_modulus: gauge points {row['frequency_hz']:g} Hz: |E*| err "
              f"{g_err:+.2e}, phase err {g_p:+.4f} deg")
        assert abs(g_err) < 0.02 and abs(g_p) < 1.0
    t = json.loads((tmp_path / "d/manifest.json").read_text())["timings_s"]
    print(f"dynamic_modulus: worst |E*| {worst_e:.2e}, phase {worst_p:.4f} deg; {v['steps']} "
          f"steps; timings " + ", ".join(f"{k} {x:.2f} s" for k, x in t.items()
                                        if isinstance(x, float)))
    assert worst_e < 0.02 and worst_p < 1.0
    assert "warning" not in v
    assert (tmp_path / "d/dynamic_modulus.csv").read_text().count("\n") == 7
    assert (tmp_path / "d/dynamic_modulus.png").is_file()


def test_golden_deck(golden):
    golden("dynamic_modulus_chain.lmp",
           get_scene("dynamic_modulus").prepare(DynamicModulusParams(**CHAIN)).deck)


@pytest.mark.parametrize("change,words", [
    ({"frequencies_hz": "25,0,1"}, ["frequencies_hz entry 0 Hz", "(0, 1000]"]),
    ({"frequencies_hz": "25,-1"}, ["-1 Hz", "(0, 1000]"]),
    ({"frequencies_hz": "25,ten"}, ["'ten'", "not a number"]),
    ({"target_strain": 200e-6}, ["target_strain", "0.00015"]),
    ({"target_strain": 20e-6}, ["target_strain", "5e-05"]),
    ({"fit_cycles": 5}, ["fit_cycles = 5", "allowed 1 to 4"]),
    ({"run_frequency_hz": 10.0}, ["run_frequency_hz = 10 Hz", "allowed from 25 Hz"]),
    ({"rate_speedup": 0.5}, ["rate_speedup = 0.5", "[1, 1e7]"]),
    ({"stress_amplitude_Pa": -5.0}, ["stress_amplitude_Pa"]),
    ({"run_frequency_hz": 1e5}, ["steps per cycle", "at least 40"]),
])
def test_bad_input_is_refused_before_running(change, words):
    with pytest.raises(InputError) as exc:
        get_scene("dynamic_modulus").prepare(DynamicModulusParams(**{**CHAIN, **change}))
    assert all(w in str(exc.value) for w in words), str(exc.value)


def test_inertia_is_warned_of():
    sc = get_scene("dynamic_modulus")
    pr = sc.prepare(DynamicModulusParams(**{**CHAIN, "run_frequency_hz": 200.0}))
    assert any("resonance" in w for w in pr.derived["warnings"])
