"""LAMMPS's fix rigid/small uses the mass and inertia lmpdem computes, on both paths:
bodies inserted from the molecule header (fix deposit ... mol ... rigid) and bodies created
in place (create_atoms 0 single ... mol) with the infile."""

from pathlib import Path

import numpy as np
import pytest

from lmpdem.clumps import CuboidCutGenerator, ellipsoid_clump, write_molecule, write_rigid_infile
from lmpdem.clumps.lammps_io import placed_com
from lmpdem.engine import run_deck

pytestmark = pytest.mark.engine

HEAD = """units si
atom_style sphere
atom_modify map array
boundary f f f
region box block -0.1 0.1 -0.1 0.1 -0.1 0.1 units box
create_box 1 box
fix pmol all property/atom mol ghost yes
comm_modify vel yes cutoff {cut}
pair_style zero 0.001
pair_coeff * *
neighbor 0.0005 bin
molecule c c.mol
molecule e e.mol
thermo_style custom step atoms
"""
TAIL = """compute rl all rigid/local rb mol mass x y z inertiax inertiay inertiaz
dump d all local 1 rigid.dump c_rl[*]
"""


def _read_dump(path: Path) -> dict[int, np.ndarray]:
    lines = path.read_text().splitlines()
    last = max(i for i, line in enumerate(lines) if line.startswith("ITEM: ENTRIES"))
    rows = [np.array(line.split(), float) for line in lines[last + 1:] if line.strip()]
    return {int(r[0]): r[1:] for r in rows}


@pytest.fixture(scope="module")
def bodies():
    c = CuboidCutGenerator(9.5, r_e_m=1.25e-3, seed=2).generate(1)[0]
    e = ellipsoid_clump(2.5)
    return c, e


def _write(tmp: Path, bodies) -> float:
    c, e = bodies
    write_molecule(c, tmp / "c.mol")
    write_molecule(e, tmp / "e.mol")
    return 2.5 * max(c.bounding_radius, e.bounding_radius)


def _check(got: np.ndarray, clump, com=None):
    assert abs(got[0] / clump.mass_kg - 1) < 1e-5
    assert np.allclose(np.sort(got[4:7]), np.sort(clump.principal_moments), rtol=1e-5)
    if com is not None:
        assert np.allclose(got[1:4], com, atol=1e-9)


@pytest.mark.parametrize("with_infile", [True, False])
def test_created_in_place_uses_infile(tmp_path, bodies, with_infile):
    c, e = bodies
    cut = _write(tmp_path, bodies)
    p1, p2 = np.zeros(3), np.array([0.04, 0.0, 0.0])
    write_rigid_infile([(1, c, placed_com(c, p1), None), (2, e, placed_com(e, p2), None)],
                       tmp_path / "bodies.txt")
    deck = HEAD.format(cut=cut) + (
        "create_atoms 0 single 0 0 0 mol c 1 units box rotate 0 0 0 1\n"
        "create_atoms 0 single 0.04 0 0 mol e 2 units box rotate 0 0 0 1\n"
        + ("fix rb all rigid/small molecule infile bodies.txt\n" if with_infile
           else "fix rb all rigid/small molecule\n")
        + TAIL + "run 0\n"
    )
    (tmp_path / "in.rigid").write_text(deck)
    run_deck("in.rigid", tmp_path, mode="lmp")
    got = _read_dump(tmp_path / "rigid.dump")
    if with_infile:
        _check(got[1], c, placed_com(c, p1))
        _check(got[2], e, placed_com(e, p2))
    else:  # from the atoms: equal split masses sum to the body mass, inertia differs
        assert not np.allclose(np.sort(got[1][4:7]), np.sort(c.principal_moments), rtol=1e-3)


@pytest.mark.parametrize("which", ["c", "e"])
def test_deposit_uses_molecule_header(tmp_path, bodies, which):
    cut = _write(tmp_path, bodies)
    clump = bodies[0] if which == "c" else bodies[1]
    deck = HEAD.format(cut=cut) + (
        f"fix rb all rigid/small molecule mol {which}\n"
        "region ins block -0.01 0.01 -0.01 0.01 -0.01 0.01 units box\n"
        f"fix dep all deposit 1 0 1 4567 region ins mol {which} rigid rb near 0.0 units box\n"
        + TAIL + "run 3\n"
    )
    (tmp_path / "in.deposit").write_text(deck)
    run_deck("in.deposit", tmp_path, mode="lmp")
    got = _read_dump(tmp_path / "rigid.dump")
    assert len(got) == 1
    _check(next(iter(got.values())), clump)
