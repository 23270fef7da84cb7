"""The triaxial and biaxial packing scenes: golden decks, bad input, measurements, and small
real LAMMPS runs (servo, equilibrium, packing fraction between RLP and RCP, stiff limestone)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmpdem import measure, runner
from lmpdem.errors import EngineError, InputError
from lmpdem.scenes import get_scene
from lmpdem.scenes import packing as pk
from lmpdem.scenes.biaxial import BiaxialParams
from lmpdem.scenes.triaxial import TriaxialParams

SMALL_3D = {"cylinder_diameter_m": 0.06, "height_m": 0.12, "diameter_m": 0.008,
            "wall_margin": 1.0}
SMALL_2D = {"width_m": 0.06, "height_m": 0.12, "diameter_m": 0.006, "wall_margin": 1.0}



@pytest.mark.parametrize("scene,params,golden_name", [
    ("triaxial", TriaxialParams(), "triaxial_default.lmp"),
    ("triaxial", TriaxialParams(particle="ellipsoid", sar=3.5, cylinder_diameter_m=0.08,
                                height_m=0.16, diameter_m=0.008, initial_solid_fraction=0.1),
     "triaxial_ellipsoid.lmp"),
    ("biaxial", BiaxialParams(), "biaxial_default.lmp"),
    ("biaxial", BiaxialParams(particle="polygon", pgf=5), "biaxial_polygon.lmp"),
])
def test_golden_decks(scene, params, golden_name, golden):
    prep = get_scene(scene).prepare(params)
    golden(golden_name, prep.deck)
    assert "{" not in prep.deck and "}" not in prep.deck
    # packing decks: no bonds, no Burger's styles, no gravity; rigid only for clumps; of the
    # plugin only the triaxial side wall's compute wall/radial
    for absent in ("bond_style", "gravity", "burgers"):
        assert absent not in prep.deck
    assert ("compute         f_side all wall/radial side 0.0 0.0" in prep.deck) == (
        scene == "triaxial")
    rigid = params.particle in ("ellipsoid", "polygon")
    assert ("fix             integrate all rigid/small" in prep.deck) == rigid
    assert ("bodies_rigid.txt" in prep.files) == rigid
    assert prep.files["bodies.lmp"].count("create_atoms 0 single") == prep.derived["n_bodies"]


@pytest.mark.parametrize("bad", [0.0, -1e6])
def test_confining_pressure_must_be_positive(bad, tmp_path):
    for scene in ("triaxial", "biaxial"):
        with pytest.raises(InputError, match="confining_pressure_Pa"):
            runner.run(scene, {"confining_pressure_Pa": bad}, out=tmp_path / scene)
        assert not (tmp_path / scene).exists()


def test_impossible_sizes_rejected_before_the_run(tmp_path):
    with pytest.raises(InputError, match="too large for the cylinder diameter"):
        runner.run("triaxial", {"diameter_m": 0.04}, out=tmp_path / "a")
    with pytest.raises(InputError, match="too large for the specimen width"):
        runner.run("biaxial", {"diameter_m": 0.035, "width_m": 0.1}, out=tmp_path / "b")
    with pytest.raises(InputError, match="no free place"):
        runner.run("triaxial", {"initial_solid_fraction": 0.35, "cylinder_diameter_m": 0.04,
                                "height_m": 0.08}, out=tmp_path / "c")
    with pytest.raises(InputError, match="sar"):
        TriaxialParams(particle="ellipsoid", sar=5.0)
    # the method's AC-25 (28.9 mm in 100 mm) fits; SAR 3.5 clumps of it are 65 mm long, under
    # 0.69 x 100 mm (the compacted span), not under 0.69 x 90 mm
    p = TriaxialParams(particle="ellipsoid", sar=3.5, gradation="AC-25")
    tpl = pk.templates_3d("ellipsoid", 3.5, pk.size_classes("AC-25", 0.01), 2700.0)
    d_max, extent = max(t.d_eq_m for t in tpl), max(2 * t.clump.bounding_radius for t in tpl)
    assert d_max == pytest.approx(0.02889, abs=1e-5) and 0.063 < extent < 0.069
    pk.check_sizes(p, d_max, extent, 0.1, "cylinder diameter")
    with pytest.raises(InputError, match=r"mm long does not fit .* 0.69 of it"):
        pk.check_sizes(p, d_max, extent, 0.09, "cylinder diameter")
    assert not any((tmp_path / n).exists() for n in "abc")


def test_exact_sphere_volume_agrees_with_voxel_union():
    rng = np.random.default_rng(1)
    xyz = rng.uniform([-0.02, -0.02, 0.0], [0.02, 0.02, 0.04], (60, 3))
    r = rng.uniform(0.002, 0.004, 60)
    rm, z_lo, z_hi = 0.015, 0.01, 0.03
    # the union counts overlaps once, the per-sphere sum twice: compare without overlaps
    pairs, _ = measure.body_contacts(xyz, r, np.arange(60))
    keep = np.setdiff1d(np.arange(60), pairs.ravel())
    exact = measure.sphere_volume_in_cylinder(xyz[keep], r[keep], rm, z_lo, z_hi).sum() / (
        math.pi * rm**2 * 0.02)
    vox = measure.union_fraction(xyz[keep], r[keep], np.array([-rm, -rm, z_lo]),
                            np.array([rm, rm, z_hi]), lambda a: a[0]**2 + a[1]**2 < rm * rm,
                            2e-4)
    assert exact > 0.02 and vox == pytest.approx(exact, rel=0.02)


def test_exact_disk_area_agrees_with_pixel_union():
    rng = np.random.default_rng(2)
    xy = rng.uniform(-0.02, 0.02, (40, 2))
    r = np.full(40, 0.0015)
    pairs, _ = measure.body_contacts(np.column_stack([xy, np.zeros(40)]), r, np.arange(40))
    keep = np.setdiff1d(np.arange(40), pairs.ravel())
    exact = measure.disk_area_in_rect(xy[keep], r[keep], -0.015, 0.015, -0.01, 0.01).sum() / 6e-4
    pix = measure.union_fraction(xy[keep], r[keep], np.array([-0.015, -0.01]),
                            np.array([0.015, 0.01]), lambda a: np.ones((1, 1), bool), 2e-5)
    assert exact > 0.05 and pix == pytest.approx(exact, rel=0.01)


def test_clump_overlaps_count_once_and_contacts_are_between_bodies():
    t = pk.templates_3d("ellipsoid", 2.0, [(0.01, 1.0)], 2700.0)[0]
    c = t.clump
    union = measure.union_fraction(c.centres, c.radii, np.array([-0.02] * 3), np.array([0.02] * 3),
                              lambda a: np.ones((1, 1, 1), bool), 1e-4) * 0.04**3
    assert union == pytest.approx(c.union_volume(), rel=0.03)
    assert union < (4 / 3 * np.pi * c.radii**3).sum()  # own overlaps not counted twice
    pairs, _ = measure.body_contacts(c.centres, c.radii, np.ones(c.n_spheres, int))
    assert len(pairs) == 0


@pytest.fixture(scope="module")
def spheres_3d(tmp_path_factory):
    return runner.run("triaxial", SMALL_3D, out=tmp_path_factory.mktemp("tri") / "run")


@pytest.mark.engine
def test_triaxial_spheres_pack_between_rlp_and_rcp(spheres_3d):
    res = spheres_3d
    assert res["equilibrated"], res.values
    assert 0.55 <= res["packing_fraction"] <= 0.64, res["packing_fraction"]
    assert res["global_packing_fraction"] < res["packing_fraction"]  # the walls loosen it
    assert 3.5 < res["coordination_number"] < 7.0
    assert res["porosity"] == pytest.approx(1 - res["packing_fraction"])


@pytest.mark.engine
def test_inertial_number_of_the_servo_stage_is_reported_and_bounded(spheres_3d):
    res, p = spheres_3d, TriaxialParams(**SMALL_3D)
    limit = p.servo_strain_rate_per_s * 0.008 * math.sqrt(p.density_kg_m3 / 1e7)
    assert res["inertial_number_servo_limit"] == pytest.approx(limit)
    # the wall strain rate never exceeds the servo's and p >= target / 2 while loaded
    assert 0 < res["inertial_number_loaded_max"] <= math.sqrt(2) * limit * 1.001
    assert res["inertial_number_final"] < res["inertial_number_loaded_max"]


@pytest.mark.engine
def test_triaxial_servo_holds_the_confining_pressure(spheres_3d):
    res = spheres_3d
    p = TriaxialParams(**SMALL_3D)
    assert res["pressure_error"] < p.pressure_tolerance
    assert res["unbalanced_force_ratio"] < p.unbalanced_force_ratio
    for key in ("sigma_r_Pa", "sigma_z_Pa"):
        assert res[key] == pytest.approx(1e7, rel=p.pressure_tolerance)


@pytest.mark.engine
def test_stiff_limestone_runs_stably_at_the_proposed_step(spheres_3d):
    res = spheres_3d
    man = res.manifest
    assert man["parameters"]["youngs_modulus_Pa"] == 39.3e9  # the method's limestone, unsoftened
    assert man["timestep"]["binding"] == "rayleigh" and man["timestep"]["user_s"] is None
    assert res["max_overlap_over_d"] < 0.05 and res["mean_overlap_over_d"] < 0.02
    assert res["pressure_over_modulus"] < 1e-3


@pytest.mark.engine
def test_energy_balance_of_the_walls_work_holds(spheres_3d):
    """The blow-up guard's two sides: the walls' work, integrated in the deck every step, agrees
    with the work of the logged wall stresses over the walls' travel, and the bodies' kinetic
    energy stays below it (a physical run cannot gain more than the walls put in)."""
    res = spheres_3d
    t = res.thermo()[0]
    r, h = t["v_radius"], t["v_ztop"]
    sr, sz = t["v_sigma_r"], t["v_sigma_z"]
    mid = lambda a: 0.5 * (a[1:] + a[:-1])  # noqa: E731
    logged = float(np.sum(mid(sr) * 2 * math.pi * mid(r) * mid(h) * -np.diff(r)
                          + mid(sz) * math.pi * mid(r) ** 2 * -np.diff(h)))
    assert res["wall_work_J"] == pytest.approx(float(t["v_work"][-1]))
    assert res["wall_work_J"] == pytest.approx(logged, rel=0.1), (res["wall_work_J"], logged)
    assert 0.0 < res["kinetic_over_work_max"] < 1.0, res["kinetic_over_work_max"]
    assert 0.0 < res["kinetic_energy_max_J"] < res["wall_work_J"]


@pytest.mark.engine
def test_blowup_guard_stops_an_unstable_step_early(tmp_path):
    """Ten times the proposed step (twice the Rayleigh bound) creates energy: the guard stops
    the run within a few thousand steps, with an error that says what to do."""
    scene = get_scene("biaxial")
    dt = scene.prepare(scene.Params(**SMALL_2D)).timestep.dt_s
    with pytest.raises(EngineError) as err:
        runner.run("biaxial", {**SMALL_2D, "timestep_s": 10 * dt}, out=tmp_path / "b")
    msg = str(err.value)
    assert "fix-id blowup" in msg and "kinetic energy exceeded the work" in msg, msg
    step = int(msg.split("met on step ")[1].split()[0])
    assert step < 20_000, msg


@pytest.mark.engine
def test_biaxial_disks_reach_equilibrium_in_2d(tmp_path):
    res = runner.run("biaxial", SMALL_2D, out=tmp_path / "bi")
    assert res["equilibrated"], res.values
    assert res["pressure_error"] < BiaxialParams().pressure_tolerance
    assert 0.75 <= res["area_fraction"] <= 0.907  # below the hexagonal crystal
    # all the disks over the walls' rectangle: loosened by the walls
    assert 0.6 < res["global_area_fraction"] < res["area_fraction"]
    assert 2.5 < res["coordination_number"] < 4.5
    assert 0.0 < res["kinetic_over_work_max"] < 1.0  # the energy balance (blow-up guard)


@pytest.mark.engine
def test_biaxial_polygon_clumps_are_rigid_and_confined(tmp_path):
    res = runner.run("biaxial", {**SMALL_2D, "particle": "polygon", "pgf": 5, "diameter_m": 0.008,
                                 "wall_margin": 1.0}, out=tmp_path / "poly")
    assert res["n_spheres"] == 21 * res["n_bodies"]
    assert res["equilibrated"], res.values
    assert res["pressure_error"] < BiaxialParams().pressure_tolerance
    assert 0.4 < res["area_fraction"] < 0.9


# PGF 4: the greedy cover of a square leaves 17 of its 25 disks within 0.5 mm of its centre,
# so a face contact between two squares engages up to 13 x 13 disk pairs, each with a dashpot
# for the whole body; above the dashpot bound 2 m_rel / sum(eta) the bodies lock into a cycle
# that flips their forces every step (docs/packing.md, "PGF 4")
TINY_PGF4 = {"width_m": 0.036, "height_m": 0.072, "diameter_m": 0.008, "particle": "polygon",
             "pgf": 4, "seed": 2, "initial_solid_fraction": 0.3, "wall_margin": 0.25,
             "servo_strain_rate_per_s": 20.0, "max_time_s": 0.04}


def test_clump_dashpot_limit_binds_for_pgf4_5_7():
    scene = get_scene("biaxial")
    for pgf in (4, 5, 6, 7, 8):
        ts = scene.prepare(BiaxialParams(**{**TINY_PGF4, "pgf": pgf})).timestep
        dashpot = [lim for lim in ts.limits if lim.name == "clump-dashpot"]
        assert len(dashpot) == 1
        rayleigh = next(lim for lim in ts.limits if lim.name == "rayleigh")
        if pgf in (4, 5, 7):
            # the rotation of two bodies on a face contact (PGF 4: of 169 disk pairs)
            assert ts.binding == "clump-dashpot"
            assert ts.dt_s == pytest.approx(0.5 * dashpot[0].bound_s)
            assert ts.dt_s < {4: 0.2, 5: 0.6, 7: 0.8}[pgf] * rayleigh.dt_s
        else:  # PGF 6 and 8 keep the Rayleigh step they ran with
            assert ts.binding == "rayleigh"
    disks = scene.prepare(BiaxialParams(**{**TINY_PGF4, "particle": "disk"})).timestep
    assert disks.binding == "rayleigh"
    assert not [lim for lim in disks.limits if lim.name == "clump-dashpot"]


@pytest.mark.engine
def test_biaxial_pgf4_squares_reach_equilibrium(tmp_path):
    # at the Rayleigh step (5.3e-7 s, 1.2 x the dashpot bound) this case reaches 10 MPa by
    # 0.032 s and then stays at an unbalanced-force ratio of 2.34 to the cap; at the step of
    # the dashpot limit (2.1e-7 s) it settles at 0.025 s
    res = runner.run("biaxial", TINY_PGF4, out=tmp_path / "pgf4")
    assert res["equilibrated"], res.values
    assert res["unbalanced_force_ratio"] < BiaxialParams().unbalanced_force_ratio
    assert res.manifest["timestep"]["binding"] == "clump-dashpot"
    assert res["pressure_error"] < BiaxialParams().pressure_tolerance


@pytest.mark.engine
def test_a_dashpot_cycle_stalls_the_run_early_and_says_to_halve_the_step(tmp_path, caplog):
    # the same squares at their Rayleigh step (6.3 x the dashpot-limited step): on target
    # from about 0.027 s, then a cycle at an unbalanced-force ratio of 2.34; the stall check
    # stops the run stall_time_s later, long before the 0.04 s cap, not in equilibrium
    scene = get_scene("biaxial")
    ts = scene.prepare(BiaxialParams(**TINY_PGF4)).timestep
    rayleigh = next(lim for lim in ts.limits if lim.name == "rayleigh").dt_s
    res = runner.run("biaxial", {**TINY_PGF4, "timestep_s": rayleigh, "stall_time_s": 0.002},
                     out=tmp_path / "cycle")
    assert res["stalled"] and not res["equilibrated"], res.values
    assert res["pressure_error"] < BiaxialParams().pressure_tolerance
    assert res["unbalanced_force_ratio"] > 100 * BiaxialParams().unbalanced_force_ratio
    assert res["equilibrium_time_s"] < 0.8 * TINY_PGF4["max_time_s"]
    assert f"timestep_s = {rayleigh / 2:.4g}" in caplog.text


def test_stall_window_is_the_stall_time_in_checks_and_needs_every_one_on_target():
    p = BiaxialParams(**{**TINY_PGF4, "max_time_s": 0.2})
    stops = pk.servo_stops(p, 1e-7)
    cap = stops["max_steps"]  # 0.2 s over the step, up to a whole check (round-off)
    assert stops["stall_checks"] == 2500 and 2_000_000 <= cap <= 2_000_200 and cap % 200 == 0
    deck = get_scene("biaxial").prepare(BiaxialParams(**{**TINY_PGF4, "max_time_s": 0.2,
                                                         "timestep_s": 1e-7})).deck
    assert "fix             held all ave/time 200 1 200 v_on_target ave window 2500" in deck
    # the window's sum, not its mean against a tolerance: one check off target in 2500 is
    # a sum of 2499, below the threshold (a mean above 0.999 would let two through)
    assert "variable        stalled equal (f_held*2500>2499.5)*(step>=500000)" in deck
    assert "fix             stall all halt 200 v_stalled > 0.5 error continue" in deck
    # a line at the cap is neither; one stopped by the equilibrium check is equilibrated
    line = {"Step": np.array([cap]), "v_stalled": np.array([0.0]),
            "v_equilibrium": np.array([0.0])}
    assert pk.servo_end(line, cap) == {"equilibrated": False, "stalled": False}
    early = {**line, "Step": np.array([3000])}
    assert pk.servo_end({**early, "v_equilibrium": np.array([1.0])}, cap)["equilibrated"]
    assert pk.servo_end({**early, "v_stalled": np.array([1.0])},
                        cap) == {"equilibrated": False, "stalled": True}
    # both checks met on one line: the equilibrium check stopped it first
    assert pk.servo_end({**early, "v_stalled": np.array([1.0]),
                         "v_equilibrium": np.array([1.0])}, cap)["equilibrated"]


def test_approach_stage_is_refused_when_it_cannot_hand_over(tmp_path):
    """The approach runs from the initial solid fraction up to its hand-over fraction, faster
    than the servo: anything else is refused before the assembly is built."""
    with pytest.raises(InputError, match="approach_solid_fraction = 0.2 must be above"):
        runner.run("triaxial", {**SMALL_3D, "approach_strain_rate_per_s": 20.0,
                                "approach_solid_fraction": 0.2}, out=tmp_path / "a")
    with pytest.raises(InputError, match="approach_strain_rate_per_s = 5.0 /s must be above"):
        runner.run("biaxial", {**SMALL_2D, "approach_strain_rate_per_s": 5.0},
                   out=tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()
    # unset, the deck is the servo's alone (the golden decks above)
    assert "v_rate" not in get_scene("triaxial").prepare(TriaxialParams(**SMALL_3D)).deck


@pytest.mark.engine
def test_approach_stage_closes_fast_then_hands_over_to_the_servo(tmp_path):
    """With an approach at 20 /s and the servo at 5 /s, the walls close at 20 /s (the radius
    and height shrink as exp(-20 t)) while the enclosed volume is above the hand-over ratio,
    at 5 /s below it, and the run still settles at the target."""
    p = {**SMALL_3D, "servo_strain_rate_per_s": 5.0, "approach_strain_rate_per_s": 20.0,
         "approach_solid_fraction": 0.35}
    res = runner.run("triaxial", p, out=tmp_path / "t")
    assert res["equilibrated"], res.values
    t = res.thermo()[0]
    r, h, step = t["v_radius"], t["v_ztop"], t["Step"]
    dt = res.manifest["timestep"]["dt_s"]
    ratio = r * r * h / (r[0] ** 2 * h[0])
    switch = 0.2 / 0.35
    rate = -np.diff(np.log(h)) / (np.diff(step) * dt)  # the top platen's strain rate
    fast = (ratio[1:] > switch + 0.05) & (t["v_sigma_z"][1:] < 0.5e7)
    slow = (ratio[1:] < switch - 0.02) & (t["v_sigma_z"][1:] < 0.5e7)  # both saturated
    assert fast.sum() > 5 and slow.sum() > 5, (fast.sum(), slow.sum())
    assert np.allclose(rate[fast], 20.0, rtol=0.02), rate[fast]
    assert np.allclose(rate[slow], 5.0, rtol=0.02), rate[slow]
