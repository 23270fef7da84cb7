"""Delivery, capacity and fill (pure Python, small systems)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lmpdem.errors import InputError
from lmpdem.specimen.check import gradation_check
from lmpdem.specimen.delivery import check_capacity, deliver
from lmpdem.specimen.fill import check_fill_size, fill, lattice_sites
from lmpdem.specimen.gradation import builtin, mass_targets

D = 0.05


@pytest.fixture(scope="module")
def small():
    t = mass_targets(builtin("AC-16"), diameter_m=D, height_m=D)
    return t, deliver(t, column_diameter_m=D, column_height_m=2.5 * D, seed=3, sphere_ratio=0.3,
                      groups_mm=[4.75, 9.5])


def test_delivery_is_seeded_non_overlapping_and_inside(small):
    t, d = small
    again = deliver(t, column_diameter_m=D, column_height_m=2.5 * D, seed=3, sphere_ratio=0.3,
                    groups_mm=[4.75, 9.5])
    assert [p.com_m.tolist() for p in d.placed] == [p.com_m.tolist() for p in again.placed]
    pts = np.vstack([p.sphere_centres(d.dem_spheres(k)) for k, p in enumerate(d.placed)])
    rad = np.concatenate([np.full(len(d.dem_spheres(k)), p.clump.radii.max())
                          for k, p in enumerate(d.placed)])
    body = np.concatenate([np.full(len(d.dem_spheres(k)), k) for k in range(len(d.placed))])
    pairs = cKDTree(pts).query_pairs(2 * rad.max(), output_type="ndarray")
    pairs = pairs[body[pairs[:, 0]] != body[pairs[:, 1]]]
    gap = np.linalg.norm(pts[pairs[:, 0]] - pts[pairs[:, 1]], axis=1) - rad[pairs].sum(1)
    assert gap.size == 0 or gap.min() >= -1e-12
    assert (np.hypot(pts[:, 0], pts[:, 1]) + rad <= D / 2 + 1e-12).all()
    assert (pts[:, 2] - rad >= -1e-12).all() and (pts[:, 2] + rad <= 2.5 * D + 1e-12).all()
    for g in d.groups:  # nearest count: off by at most half a clump
        biggest = max(p.mass_kg for p in d.placed if p.group_mm == g["lower_mm"])
        assert abs(g["mass_kg"] - g["target_mass_kg"]) <= 0.5 * biggest + 1e-12


def test_capacity_errors_name_the_value():
    with pytest.raises(InputError, match=r"fill 70.0 % of the 100 mm specimen"):
        check_capacity(0.7 * math.pi * 0.05**2 * 0.1, 0.05, 0.25, 0.1)
    with pytest.raises(InputError, match=r"column_height_mm >= "):
        check_capacity(0.5 * math.pi * 0.05**2 * 0.1, 0.05, 0.12, 0.1)


def test_full_column_is_refused(small):
    t, _ = small
    with pytest.raises(InputError, match="delivery column .* is full"):
        deliver(t, column_diameter_m=D, column_height_m=0.3 * D, seed=1, groups_mm=[4.75],
                max_attempts=50)


def test_fill_assigns_each_sphere_once_and_hits_the_void_target(small):
    _, d = small
    fr = fill(d.placed, radius_m=D / 2, height_m=2.5 * D, fill_diameter_m=0.0025, seed=2)
    s = fr.stats
    assert abs(s["void_fraction"] - 0.04) * 100 <= 0.2
    assert s["aggregate_spheres"] + s["mortar_spheres"] == s["spheres"] == len(fr.xyz)
    assert s["sites"] == s["spheres"] + s["removed_spheres"]
    assert set(np.unique(fr.body[fr.body >= 0])) == set(range(len(d.placed)))
    # by sites and by solids the aggregate volume agrees (centre rule is unbiased)
    assert s["aggregate_fraction_sites"] == pytest.approx(s["aggregate_fraction_solids"], rel=0.1)
    # bonds only where one end is mortar
    assert (fr.body[fr.bonds].min(axis=1) < 0).all()
    assert set(np.unique(fr.bond_types)) <= {1, 2}
    over = fill(d.placed, radius_m=D / 2, height_m=2.5 * D, rule="overlap", seed=2).stats
    assert over["aggregate_spheres"] > s["aggregate_spheres"]


def test_end_mortar_layers_keep_the_faces_mortar_and_change_nothing_else(small):
    _, d = small
    H, dia = 2.5 * D, 0.0025
    base = fill(d.placed, radius_m=D / 2, height_m=H, fill_diameter_m=dia, seed=2)
    ends = fill(d.placed, radius_m=D / 2, height_m=H, fill_diameter_m=dia, seed=2,
                end_mortar_layers=2)

    def in_ends(fr):
        z = fr.xyz[:, 2]
        return (z < 2 * dia) | (z > H - 2 * dia)

    assert (base.body[in_ends(base)] >= 0).sum() > 0  # the method's fill has stones there
    assert (ends.body[in_ends(ends)] >= 0).sum() == 0
    assert ends.stats["end_layer_sites"] >= in_ends(ends).sum() > 0  # voids are removed too
    assert set(np.unique(ends.body[ends.body >= 0])) == set(range(len(d.placed)))
    assert ends.stats["aggregate_spheres"] < base.stats["aggregate_spheres"]
    # the stones at the faces: counted again from the written spheres of the face layers
    for fr in (base, ends):
        z, top, bottom = fr.xyz[:, 2], fr.stats["end_faces"]["top"], fr.stats["end_faces"]["bottom"]
        for face, layer in ((top, z > z.max() - dia / 2), (bottom, z < z.min() + dia / 2)):
            own = fr.body[layer]
            assert face["clumps"] == len(set(own[own >= 0].tolist()))
            assert 0.0 <= face["aggregate_share"] < 1.0
    assert base.stats["end_faces"]["bottom"]["clumps"] > 0  # the stones settle on the floor
    assert base.stats["end_faces"]["bottom"]["aggregate_share"] > 0.0
    assert ends.stats["end_faces"] == {f: {"clumps": 0, "aggregate_share": 0.0}
                                       for f in ("bottom", "top")}
    for bad in (-1, 1.5, True, 100):
        with pytest.raises(InputError, match=r"end_mortar_layers = .* outside the allowed"):
            fill(d.placed, radius_m=D / 2, height_m=H, fill_diameter_m=dia,
                 end_mortar_layers=bad)


def test_a_stone_inside_the_end_layers_takes_no_site_of_them(small):
    """A stone lying wholly within the end layers kept mortar owns no site there: the site
    that stands for it, and the one that tops it up to two spheres, lie above the layers (two
    specimens of the contact study had such a stone's site in the bottom layer)."""
    _, d = small
    dia, k = 0.0025, 3

    def z_extent(p):
        return np.ptp((p.clump.solid_vertices @ p.rotation.T)[:, 2])

    flat = min(d.placed, key=z_extent)
    assert z_extent(flat) < 0.9 * k * dia  # fits inside the bottom layers kept mortar
    low = dataclasses.replace(flat, com_m=np.array([0.0, 0.0, 0.5 * k * dia]))
    rest = [p for p in d.placed if p.com_m[2] > 8 * dia]
    fr = fill([low, *rest], radius_m=D / 2, height_m=2.5 * D, fill_diameter_m=dia, seed=2,
              end_mortar_layers=k)
    z = fr.xyz[:, 2]
    mine = fr.body == 0
    assert mine.sum() == 2 and (z[mine] > k * dia).all()
    assert (fr.body[(z < k * dia) | (z > 2.5 * D - k * dia)] < 0).all()
    assert fr.stats["aggregates_given_nearest_site"] >= 1


def test_fill_sphere_larger_than_the_smallest_feature_is_refused(small):
    _, d = small
    with pytest.raises(InputError, match=r"fill_diameter_m = 0.006 m is larger than the smallest "
                                         r"coarse sieve"):
        check_fill_size(0.006, d.placed, 0.00475)
    with pytest.raises(InputError, match=r"fill_diameter_m = 0.0045 m is larger than the "
                                         r"smallest clump feature"):
        check_fill_size(0.0045, d.placed, 0.00475)
    ok = check_fill_size(0.0025, d.placed, 0.00475)
    assert ok["smallest_feature_m"] >= 0.0025


@pytest.mark.parametrize("kind, n", [("sc", 48040)])
def test_lattice_count_near_the_method(kind, n):
    # the method had 49,520 (axis on a site)
    assert len(lattice_sites(kind, 0.0025, 0.05, 0.1)) == n
    for k in ("bcc", "fcc"):
        pts = lattice_sites(k, 0.0025, 0.05, 0.1)
        dmin = cKDTree(pts).query(pts, k=2)[0][:, 1].min()
        assert dmin == pytest.approx(0.0025)


def test_delivered_default_ac20_meets_the_method():
    g = builtin("AC-20")
    t = mass_targets(g)
    d = deliver(t, seed=1, sphere_ratio=0.3)
    rep = gradation_check(g, d.volume_by_group(), sum(x["volume_m3"] for x in t["groups"]))
    assert rep["r2"] >= 0.99 and rep["all_in_band"], rep


def test_last_clumps_of_a_group_are_chosen_jointly():
    from lmpdem.specimen.delivery import best_subset

    # one clump of 70.4 g was the old pick for a 91.8 g rest (-23 %, AC-25 seed 3, 26.5 mm)
    assert best_subset([56.7, 39.4, 48.0, 57.0, 56.5, 70.4, 52.0, 56.8], 91.8) == [1, 6]
    assert best_subset([50.0, 60.0], 20.0) == []
    t = mass_targets(builtin("AC-25"))
    d = deliver(t, seed=3, groups_mm=[26.5])
    assert abs(d.groups[0]["mass_error_pct"]) < 5.0, d.groups


def test_remesh_keeps_the_solid_and_coarsens_the_spheres():
    from scipy.spatial import ConvexHull

    from lmpdem.clumps import CuboidCutGenerator
    from lmpdem.specimen.delivery import remesh

    c = CuboidCutGenerator(4.75, seed=1).clump(0)  # default shape resolution, mean opening / 10
    r = 7.125e-3 / 5
    m = remesh(c, r)
    assert m.mass_kg == c.mass_kg and np.allclose(m.inertia, c.inertia)
    assert 0 < m.n_spheres < c.n_spheres and (m.radii == r).all()
    eq = ConvexHull(m.solid_vertices).equations
    assert (m.centres @ eq[:, :3].T + eq[:, 3] <= 1e-12).all()  # centres inside the solid


def test_remesh_gives_a_thin_solid_two_spheres_inside_it():
    # a solid that holds one lattice point or none at this radius (PGF 7, seed 5 of the contact
    # study failed its compaction on such a body: LAMMPS refuses one-particle rigid bodies)
    from scipy.spatial import ConvexHull

    from lmpdem.clumps import CuboidCutGenerator
    from lmpdem.specimen.delivery import remesh

    c = CuboidCutGenerator(4.75, seed=3).clump(0)
    eq = ConvexHull(c.solid_vertices).equations
    for r in (4e-3, 2e-2):
        m = remesh(c, r)
        assert m.n_spheres == 2 and (m.radii == r).all() and m.mass_kg == c.mass_kg
        assert (m.centres @ eq[:, :3].T + eq[:, 3] <= 1e-12).all()  # inside the solid
        size = np.ptp(c.solid_vertices, axis=0).max()
        assert np.linalg.norm(m.centres[1] - m.centres[0]) > 0.25 * size
