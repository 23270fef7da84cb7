"""Compute style wall/radial (lmpdem's plugin): the outward radial force a group's particles put
on a cylindrical wall, from the wall fix's per-atom forces. Checked on spheres pressed into a
cylinder off the origin: against the same sum written as an atom-style variable (what the
triaxial deck used before), against the force magnitudes (spheres at rest feel only the normal
force, which is radial), with a sphere off the wall adding nothing; and its bad uses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_bond_burgers import _built_plugin, run  # noqa: F401 (_built_plugin: autouse fixture)

from lmpdem.errors import EngineError

pytestmark = pytest.mark.engine

R_WALL = 0.01
R_SPHERE = 0.002
XC, YC = 0.003, -0.002
# sphere centres as (angle, overlap with the wall); the last one is off the wall
SPHERES = [(0.3, 2e-5), (2.0, 5e-5), (4.1, 1e-5), (5.5, 8e-5), (1.2, -3e-4)]


def deck(compute: str = "wall/radial side {xc} {yc}", contacts: str = "contacts",
         vtan: float = 0.0, vin: float = 0.0, steps: int = 3) -> str:
    atoms = []
    for k, (phi, overlap) in enumerate(SPHERES):
        d = R_WALL - R_SPHERE + overlap
        z = -0.004 + 0.002 * k
        atoms.append(f"create_atoms 1 single {XC + d * math.cos(phi)} "
                     f"{YC + d * math.sin(phi)} {z}")
        atoms.append(f"set atom {k + 1} vx {-vin * math.cos(phi)} vy {-vin * math.sin(phi)}")
    model = ("hertz/material 6e10 0.5 0.23 tangential mindlin NULL 1.0 0.5 "
            "damping coeff_restitution")
    return "\n".join([
        "units si", "atom_style sphere", "boundary f f f", "comm_modify vel yes",
        "region box block -0.02 0.02 -0.02 0.02 -0.02 0.02", "create_box 1 box", *atoms,
        f"set type 1 diameter {2 * R_SPHERE}", "set type 1 density 2700",
        "pair_style granular", f"pair_coeff * * {model}",
        f"region side cylinder z {XC} {YC} {R_WALL} -0.02 0.02 side in units box",
        f"velocity all set NULL NULL {vtan} units box",
        f"fix side all wall/gran/region granular {model} region side {contacts}",
        "fix nve all nve/sphere",
        f"compute rad all {compute.format(xc=XC, yc=YC)}",
        # the reference: the same sum as an atom-style variable over the fix's forces
        f"variable fr atom -(f_side[2]*(x-{XC})+f_side[3]*(y-{YC}))"
        f"/sqrt((x-{XC})^2+(y-{YC})^2+1e-30)",
        "compute ref all reduce sum v_fr",
        "variable fmag atom sqrt(f_side[2]^2+f_side[3]^2+f_side[4]^2)",
        "compute mag all reduce sum v_fmag",
        "thermo_style custom step c_rad c_ref c_mag", "thermo_modify format float %.17g",
        f"thermo {max(1, steps // 10)}", "timestep 1e-8", f"run {steps}", ""])


def test_radial_force_matches_the_variable_sum_and_at_rest_the_force_magnitudes(tmp_path):
    th = run(deck(), tmp_path).thermo[-1]
    rad, ref, mag = (np.asarray(th[k]) for k in ("c_rad", "c_ref", "c_mag"))
    assert rad[0] > 0.0  # the spheres push the wall outward
    assert np.array_equal(rad, ref)  # same sum, same order: bit for bit
    # at rest a sphere feels only the wall's normal force, along the radius
    assert rad[0] == pytest.approx(mag[0], rel=1e-12)


def test_a_sliding_sphere_adds_only_its_radial_component(tmp_path):
    th = run(deck(vtan=0.05), tmp_path).thermo[-1]
    rad, ref, mag = (np.asarray(th[k]) for k in ("c_rad", "c_ref", "c_mag"))
    assert np.array_equal(rad, ref)
    assert rad[-1] < mag[-1]  # friction along z is in the magnitude, not in the radial sum


def test_spheres_that_have_left_the_wall_add_nothing(tmp_path):
    th = run(deck(vin=1.0, steps=20000), tmp_path).thermo[-1]  # 80 um inward in 0.2 ms
    assert th["c_rad"][0] > 0.0
    assert th["c_rad"][-1] == 0.0 and th["c_mag"][-1] == 0.0


def test_the_group_limits_the_sum(tmp_path):
    one = deck().replace("compute rad all", "group first id 1\ncompute rad first")
    th = run(one, tmp_path).thermo[-1]
    assert 0.0 < th["c_rad"][0] < th["c_ref"][0]


@pytest.mark.parametrize("compute, contacts, needle", [
    ("wall/radial nowall {xc} {yc}", "contacts", "no fix with ID nowall"),
    ("wall/radial side {xc} {yc}", "", "give fix wall/gran/region the contacts keyword"),
    ("wall/radial side {xc}", "contacts", "compute wall/radial takes"),
])
def test_bad_uses_are_named(tmp_path, compute, contacts, needle):
    with pytest.raises(EngineError, match=needle):
        run(deck(compute=compute, contacts=contacts), tmp_path)
