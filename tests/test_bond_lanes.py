"""bond style burgers: its lanes paths (two and four bonds at once) give the bits of its
one-bond path, with the real LAMMPS.

The kernel (plugin/burgers/bond_burgers.cpp) advances groups of bonds with the same templated
arithmetic as one bond and sends every group with a fresh, broken or breaking bond through the
one-bond path in bond-list order; ``LMPDEM_BURGERS_LANES`` caps the lanes. A small lattice
with three bond types (one without a parallel bond or strengths), spinning spheres, bonds that
break and hand their Burger's body to pair style ``burgers/contact``, and a bond list rebuilt
every step must end in the same bits with 1, 2 and 4 lanes (about 100 of the 630 bonds
break, spread over the run).
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from lmpdem import plugin

pytestmark = pytest.mark.engine

RADIUS = 1.25e-3
DENSITY = 2400.0
MASS = DENSITY * 4.0 / 3.0 * math.pi * RADIUS**3
BODY = [11.44e3, 8.431e3, 2.921e3, 10.35e3, 4.09e3, 3.01e3, 1.04e3, 3.70e3]
PB_KN = 0.63e9 / (2 * RADIUS)
# type 1: parallel bond, breaks at low stresses; type 2: the Burger's body alone, never breaks;
# type 3: the parts of type 1 with other values (groups of types 1 and 3 stay in lanes)
TYPE1 = BODY + [PB_KN, PB_KN / 2.8, 2.0e4, 1.0e4, 1.0]
TYPE2 = BODY + [0.0, 0.0, 0.0, 0.0, 1.0]
TYPE3 = [2 * v for v in BODY] + [0.5 * PB_KN, PB_KN / 5.6, 3.0e4, 1.5e4, 0.8]


@pytest.fixture(scope="module", autouse=True)
def _built_plugin():
    plugin.build()


def cstr(vals) -> str:
    return " ".join(f"{v:.12g}" for v in vals)


def lattice_deck(steps: int) -> str:
    dt = 0.5 * plugin.burgers_timestep_limit(TYPE1, MASS, RADIUS).dt_s
    d = 2 * RADIUS
    return f"""\
units si
atom_style bpm/sphere
boundary p p p
newton off off
comm_modify vel yes cutoff {3 * d}
special_bonds lj 0 1 1 coul 0 1 1
lattice sc {d}
region box block 0 7 0 6 0 5
create_box 2 box bond/types 3 extra/bond/per/atom 8 extra/special/per/atom 30
create_atoms 1 box
region half block 0 3.5 INF INF INF INF units lattice
group half region half
set group half type 2
set group all diameter {d}
set group all density {DENSITY}
group one type 1
group two type 2
pair_style burgers/contact
pair_coeff * * burgers {cstr(BODY)} 0.5
bond_style burgers
bond_coeff 1 {cstr(TYPE1)}
bond_coeff 2 {cstr(TYPE2)}
bond_coeff 3 {cstr(TYPE3)}
create_bonds many one one 1 {0.99 * d} {1.01 * d}
create_bonds many two two 2 {0.99 * d} {1.01 * d}
create_bonds many one two 3 {0.99 * d} {1.01 * d}
special_bonds lj 1 1 1 coul 1 1 1
velocity all create 1e14 4928459 dist gaussian
variable ox atom 20*(random(0,1,12345)-0.5)
variable oy atom 20*(random(0,1,23456)-0.5)
variable oz atom 20*(random(0,1,34567)-0.5)
set group all omega v_ox v_oy v_oz
neigh_modify every 1 delay 0 check no
atom_modify sort 10 {d}
fix 1 all nve/sphere
timestep {dt}
thermo_style custom step ke f_BURGERS_STATE
thermo {steps}
run {steps}
print "broken $(f_BURGERS_STATE)"
write_dump all custom final.txt id x y z vx vy vz omegax omegay omegaz modify sort id \
format float %.17g
"""


def run_lanes(tmp_path: Path, lanes: int, monkeypatch) -> tuple[str, int, int]:
    from lmpdem.engine import run_deck

    folder = tmp_path / f"lanes{lanes}"
    folder.mkdir()
    (folder / "in.lanes").write_text(lattice_deck(400))
    monkeypatch.setenv("LMPDEM_BURGERS_LANES", str(lanes))
    out = run_deck("in.lanes", folder)
    log = out.log_path.read_text()
    used = int(re.findall(r"Bond style burgers: kernel lanes (\d+)", log)[-1])
    broken = int(float(re.findall(r"^broken (\S+)", log, re.M)[-1]))
    return (folder / "final.txt").read_text(), used, broken


def test_lanes_give_the_bits_of_one_bond(tmp_path, monkeypatch):
    ref, used1, broken = run_lanes(tmp_path, 1, monkeypatch)
    assert used1 == 1
    nbonds = 3 * 7 * 6 * 5
    print(f"burgers lanes: {broken} of about {nbonds} bonds broke")
    assert 0 < broken < nbonds // 2
    for lanes in (2, 4):
        final, used, b = run_lanes(tmp_path, lanes, monkeypatch)
        assert used <= lanes
        assert b == broken
        assert final == ref, f"{used} lanes differ from the one-bond path"
