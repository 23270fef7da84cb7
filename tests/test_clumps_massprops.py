"""Mass properties of the solid a clump stands for, against analytic values and trimesh."""

import numpy as np
import pytest
import trimesh

from lmpdem.clumps import CuboidCutGenerator, ellipsoid_clump, mesh_mass_properties, polygon_clump
from lmpdem.clumps.massprops import box_mesh, ellipsoid_mass_properties, sphere_union_volume


def rel(a, b):
    return np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b))


def test_cuboid_analytic():
    a, b, c, rho = 0.012, 0.008, 0.005, 2700.0
    v, f = box_mesh((a, b, c))
    mp = mesh_mass_properties(v + 0.3, f, rho)
    m = rho * a * b * c
    assert rel(mp.mass, m) < 1e-12
    assert rel(mp.com, [0.3 + a / 2, 0.3 + b / 2, 0.3 + c / 2]) < 1e-12
    expect = m / 12 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])
    assert rel(mp.inertia, expect) < 1e-10


def test_ellipsoid_mesh_vs_analytic_within_1_percent():
    m = trimesh.creation.icosphere(5)
    m.apply_scale([6e-3, 3e-3, 2e-3])
    mp = mesh_mass_properties(m.vertices, m.faces, 2700.0)
    ref = ellipsoid_mass_properties((6e-3, 3e-3, 2e-3), 2700.0)
    assert rel(mp.mass, ref.mass) < 0.01
    assert rel(mp.inertia, ref.inertia) < 0.01


def test_random_polyhedron_vs_trimesh():
    rng = np.random.default_rng(4)
    hull = trimesh.convex.convex_hull(rng.normal(size=(60, 3)) * [3e-3, 2e-3, 1e-3] + 0.01)
    mp = mesh_mass_properties(hull.vertices, hull.faces, 2500.0)
    hull.density = 2500.0
    assert rel(mp.mass, hull.mass) < 1e-9
    assert rel(mp.com, hull.center_mass) < 1e-9
    assert rel(mp.inertia, hull.moment_inertia) < 1e-9


@pytest.mark.parametrize("sieve", [4.75, 26.5])
def test_generated_clump_is_its_cut_polyhedron(sieve):
    c = CuboidCutGenerator(sieve, seed=5).generate(1)[0]
    t = trimesh.Trimesh(c.solid_vertices, c.solid_faces)
    assert t.is_watertight
    t.density = c.density_kg_m3
    assert rel(c.mass_kg, t.mass) < 1e-9
    assert np.allclose(c.props.com, 0, atol=1e-12)
    assert rel(c.inertia, t.moment_inertia) < 1e-9
    # the solid, not the spheres: summing sphere masses would count every overlap
    sum_spheres = c.density_kg_m3 * 4 / 3 * np.pi * (c.radii**3).sum()
    assert sum_spheres > 1.5 * c.mass_kg


def test_ellipsoid_template_and_polygon_prism():
    e = ellipsoid_clump(3.0, thickness_m=6e-3)
    ref = ellipsoid_mass_properties((9e-3, 3e-3, 3e-3), 2700.0)
    assert rel(e.inertia, ref.inertia) < 1e-12
    p = polygon_clump(6, circumradius_m=5e-3)
    area = 3 * np.sqrt(3) / 2 * 25e-6
    assert rel(p.props.volume, area * p.drawn["prism_thickness_m"]) < 1e-9


def test_sphere_union_volume_two_spheres():
    r, d = 1.0, 1.0
    lens = np.pi * (4 * r + d) * (2 * r - d) ** 2 / 12
    exact = 2 * 4 / 3 * np.pi * r**3 - lens
    v = sphere_union_volume(np.array([[0, 0, 0], [d, 0, 0.0]]), np.array([r, r]),
                            voxels_per_radius=20)
    assert abs(v / exact - 1) < 0.01
