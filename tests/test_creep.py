"""The ``creep`` scene against the exact creep of a chain of Burger's bonds (real LAMMPS).

The specimen: the built-in mortar cylinder on a simple cubic lattice without voids, loaded
along the lattice axis, so each of its columns is a chain of bonds in series and the loaded
layer moves as each chain's end. Without the parallel bond (``pb_stiffness_scale = 0``) each
bond is the Burger's body alone, whose creep under a constant force is
``test_bond_burgers.creep_exact``; the chain's strain is one bond's shortening over the lattice
spacing, ``u(t) / d``, under the column's force ``F = sigma A / N_columns``, and the scene's
``sin^2`` ramp is convolved in exactly. Inertia: the fastest Burger's time at rate_speedup 100
(``Cm/Km / 100 = 7.4 ms``) is about 28 radian periods of the chain's first axial resonance
(about 600 Hz), so the run is quasi-static to well under the 1 % asked for. Numbers quoted in
docs/viscoelastic_tests.md are the ``creep:`` lines of ``pytest -s``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from test_bond_burgers import (  # noqa: F401 (_built_plugin: the autouse fixture)
    RADIUS,
    TABLE3_N,
    _built_plugin,
    creep_exact,
)

from lmpdem import runner
from lmpdem.errors import InputError
from lmpdem.scenes import get_scene
from lmpdem.scenes.creep import CreepParams
from lmpdem.specimen.folder import DATA, META
from lmpdem.specimen.mortar import mortar_cylinder
from lmpdem.viscoelastic import ramp_weight

CHAIN = {"diameter_m": 0.01, "height_m": 0.02, "lattice": "sc", "void_fraction": 0.0,
         "pb_stiffness_scale": 0.0, "rate_speedup": 100.0, "hold_time_s": 5.0,
         "stress_Pa": 1000.0}


def chain_strain(t_lab: np.ndarray, ramp_s: float, force_N: float) -> np.ndarray:
    """One bond's exact creep under the ramped force, over the spacing: ``int J(t - s) dF(s)``
    (the ramp's rate on a fine grid; lab time with lab viscosities, which is the run's)."""
    s = np.linspace(0.0, ramp_s, 20001)
    rate = force_N * np.gradient(ramp_weight(s, ramp_s), s)
    out = np.empty(len(t_lab))
    for i, t in enumerate(t_lab):
        m = s <= t
        out[i] = np.trapezoid(creep_exact(t - s[m], 1.0, **TABLE3_N) * rate[m], s[m]) \
            if m.sum() > 1 else 0.0
    return out / (2.0 * RADIUS)


def chain_strain_with_parallel_bond(t_lab: np.ndarray, ramp_s: float, force_N: float,
                                    k_pb: float) -> np.ndarray:
    """The same with the parallel bond's spring beside the Burger's body (docs/bond_burgers.md:
    the forces add), from the model's equations integrated to 1e-11: the Maxwell dashpot's
    and the Kelvin body's displacements ``x_d``, ``x_k``; the body's force ``f = Km (u - x_d -
    x_k)``; ``F(t) = k_pb u + f``, so ``u = (F + Km (x_d + x_k)) / (k_pb + Km)``;
    ``Cm x_d' = f``, ``Ck x_k' + Kk x_k = f``."""
    from scipy.integrate import solve_ivp

    n = TABLE3_N

    def rhs(t: float, x: np.ndarray) -> list[float]:
        F = force_N * float(ramp_weight(np.array([t]), ramp_s)[0])
        u = (F + n["Km"] * (x[0] + x[1])) / (k_pb + n["Km"])
        f = n["Km"] * (u - x[0] - x[1])
        return [f / n["Cm"], (f - n["Kk"] * x[1]) / n["Ck"]]

    sol = solve_ivp(rhs, (0.0, float(t_lab.max())), [0.0, 0.0], t_eval=t_lab, rtol=1e-11,
                    atol=1e-20, max_step=ramp_s / 50.0, method="LSODA")
    F = force_N * ramp_weight(t_lab, ramp_s)
    u = (F + n["Km"] * (sol.y[0] + sol.y[1])) / (k_pb + n["Km"])
    return u / (2.0 * RADIUS)


def test_the_two_exact_references_agree_without_the_parallel_bond():
    t = np.linspace(0.0, 6.0, 61)
    a = chain_strain(t[t > 1.0], 1.0, 1e-3)
    b = chain_strain_with_parallel_bond(t, 1.0, 1e-3, 0.0)[t > 1.0]
    assert np.max(np.abs(a / b - 1.0)) < 1e-6


def timings(run_dir: Path) -> str:
    """The run's stage wall times, from its manifest."""
    t = json.loads((run_dir / "manifest.json").read_text())["timings_s"]
    return ", ".join(f"{k} {v:.2f} s" for k, v in t.items() if isinstance(v, float))


@pytest.mark.engine
def test_creep_of_a_chain_lattice_matches_the_exact_burgers_creep(tmp_path):
    runner.run("creep", CHAIN, out=tmp_path / "c", progress=False)
    v = json.loads((tmp_path / "c/result.json").read_text())["values"]
    curve = np.loadtxt(tmp_path / "c/creep.csv", delimiter=",", skiprows=1)
    t, strain, J = curve[:, 0], curve[:, 1], curve[:, 3]
    force = CHAIN["stress_Pa"] * v["area_m2"] / v["n_load_layer"]
    held = t >= v["ramp_lab_s"]
    exact = chain_strain(t[held], v["ramp_lab_s"], force)
    err = float(np.max(np.abs(strain[held] - exact) / exact))
    gauge_err = float(np.max(np.abs(curve[held, 5] - exact) / exact))
    assert gauge_err < 0.01  # between the gauge points the chain strains as between the platens
    assert np.allclose(J, strain / CHAIN["stress_Pa"], rtol=1e-9)
    # the macro Burger's parameters of the chain: one bond's, times d N_columns / A
    per_area = 2.0 * RADIUS * v["n_load_layer"] / v["area_m2"]
    fit = v["burgers_fit"]
    want = {"E1_Pa": TABLE3_N["Km"], "eta1_Pa_s": TABLE3_N["Cm"], "E2_Pa": TABLE3_N["Kk"],
            "eta2_Pa_s": TABLE3_N["Ck"]}
    fit_err = {k: fit[k] / (w * per_area) - 1.0 for k, w in want.items()}
    print(f"creep: chain {v['n_atoms']} spheres, {len(t)} points, rate_speedup "
          f"{CHAIN['rate_speedup']:g}: max rel err after the ramp {err:.2e}; Burger's fit "
          + ", ".join(f"{k} {e:+.2e}" for k, e in fit_err.items())
          + f", rms {fit['rms_residual_rel']:.1e}; gauge points max rel err {gauge_err:.2e}; "
          f"timings {timings(tmp_path / 'c')}")
    assert err < 0.01
    assert all(abs(e) < 0.01 for e in fit_err.values())
    assert fit["rms_residual_rel"] < 1e-3
    assert (tmp_path / "c/creep.png").is_file()


@pytest.mark.engine
def test_creep_of_a_chain_lattice_with_the_parallel_bond(tmp_path):
    """The parallel bond at 0.01 of its stiffness beside the Burger's body: the creep is
    bounded (no flow; the spring holds it at ``1/k_pb``)."""
    from test_bond_burgers import PB_KN

    params = {**CHAIN, "pb_stiffness_scale": 0.01}
    runner.run("creep", params, out=tmp_path / "c", progress=False)
    v = json.loads((tmp_path / "c/result.json").read_text())["values"]
    curve = np.loadtxt(tmp_path / "c/creep.csv", delimiter=",", skiprows=1)
    t, strain = curve[:, 0], curve[:, 1]
    k_pb = PB_KN * 0.01 * np.pi * RADIUS**2
    assert v["parallel_bond_stiffness_N_m"] == pytest.approx(k_pb, rel=1e-12)
    force = params["stress_Pa"] * v["area_m2"] / v["n_load_layer"]
    exact = chain_strain_with_parallel_bond(t, v["ramp_lab_s"], force, k_pb)
    held = t >= v["ramp_lab_s"]
    err = float(np.max(np.abs(strain[held] - exact[held]) / exact[held]))
    rise = float(exact[-1] / exact[held][0] - 1.0)
    print(f"creep: chain with parallel bond x0.01: max rel err after the ramp {err:.2e} (the "
          f"exact strain rises {rise:.1%} over the hold); timings {timings(tmp_path / 'c')}")
    assert err < 0.01 and rise > 0.05


@pytest.mark.engine
def test_a_blow_up_is_stopped_by_the_energy_guard(tmp_path):
    """At 8x the proposed step (allowed by above_critical_step) the creep run blows up; the
    deck's guard (kinetic energy against the load's work) stops it with what to change."""
    from lmpdem.errors import EngineError

    params = {"diameter_m": 0.01, "height_m": 0.01, "fill_diameter_m": 0.002,
              "hold_time_s": 1.0, "timestep_factor": 8.0, "above_critical_step": True}
    with pytest.raises(EngineError) as exc:
        runner.run("creep", params, out=tmp_path / "c", progress=False)
    assert "fix-id blowup" in str(exc.value) and "Lower the time step" in str(exc.value)


def test_golden_deck(golden):
    golden("creep_chain.lmp", get_scene("creep").prepare(CreepParams(**CHAIN)).deck)


@pytest.mark.parametrize("change,words", [
    ({"stress_Pa": 0.0}, ["stress_Pa", "0"]),
    ({"stress_Pa": 2e7}, ["stress_Pa", "1e+07"]),
    ({"hold_time_s": -1.0}, ["hold_time_s"]),
    ({"rate_speedup": 0.5}, ["rate_speedup"]),
    ({"diameter_m": 0.004}, ["diameter_m"]),
    ({"hold_time_s": 1e6, "rate_speedup": 1.0}, ["steps", "raise rate_speedup"]),
])
def test_bad_input_is_refused_before_running(change, words):
    with pytest.raises(InputError) as exc:
        get_scene("creep").prepare(CreepParams(**{**CHAIN, **change}))
    assert all(w in str(exc.value) for w in words), str(exc.value)


def test_a_top_layer_without_mortar_is_refused(tmp_path):
    """The loading plate is the top layer's mortar spheres (stones there are glued to it): a
    top layer made only of stone spheres has none and is refused before any run."""
    spec = mortar_cylinder(0.01, 0.02, 0.0025, void_fraction=0.0, lattice="sc")
    lines = spec.data.splitlines()
    k = lines.index("Atoms # bpm/sphere") + 2
    n = int(spec.meta["n_atoms"])
    z_load = float(spec.meta["z_top_m"]) - 0.0025
    for i in range(k, k + n):
        cols = lines[i].split()
        if float(cols[7]) > z_load:
            cols[2] = "2"  # every sphere of the top layer made a stone's
            lines[i] = " ".join(cols)
    folder = tmp_path / "spec"
    folder.mkdir()
    (folder / DATA).write_text("\n".join(lines) + "\n")
    (folder / META).write_text(json.dumps(spec.meta))
    (folder / "bodies.infile").write_text("")
    with pytest.raises(InputError, match="no mortar sphere in its top layer") as exc:
        get_scene("creep").prepare(CreepParams(specimen=str(folder)))
    assert "4 aggregate spheres" in str(exc.value), str(exc.value)
