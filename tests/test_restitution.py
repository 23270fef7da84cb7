"""The contact the scenes use (templates/macros.lmp.j2) rebounds at the restitution asked for,
in sphere-sphere and sphere-wall collisions on the real LAMMPS, and a wall's modulus is the
contact's effective one (the rule of lmpdem.contact.wall_modulus relies on it)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmpdem.contact import (
    STEEL_E_PA,
    as_wall_gran,
    restitution_damping,
    wall_effective_modulus,
    wall_gran_modulus,
)
from lmpdem.deck import render_string
from lmpdem.engine import run_deck
from lmpdem.errors import InputError

E, NU, RHO, D = 1e8, 0.3, 2700.0, 0.01
E_PAIR = E / (2.0 * (1.0 - NU**2))
#: a sphere-wall contact of E* = sqrt(2) E*_pair lasts as long as a sphere pair's at the same
#: closing speed (m* = m, R* = R against m/2, R/2); as_wall_gran writes it the way wall/gran
#: reads it
WALL_E = as_wall_gran(math.sqrt(2.0) * E_PAIR, NU)
DT = 4e-6  # 108-125 steps per collision at 1 m/s (Hertz duration 4.2e-4 s), 81-94 at 4 m/s
STEPS = 1500

DECK = """{% from "macros.lmp.j2" import granular %}
units           si
atom_style      sphere
atom_modify     map array
boundary        f f f
newton          off
comm_modify     vel yes
region          box block -0.1 0.1 -0.1 0.1 -0.1 0.1 units box
create_box      1 box
# pair A closes at 1 m/s, pair B at 4 m/s, sphere 5 falls on the wall z = 0 at 1 m/s
create_atoms    1 single -0.0051 0.0 0.05 units box
create_atoms    1 single 0.0051 0.0 0.05 units box
create_atoms    1 single -0.0051 0.05 0.05 units box
create_atoms    1 single 0.0051 0.05 0.05 units box
create_atoms    1 single 0.0 -0.05 0.0051 units box
set             type 1 diameter {{ d }}
set             type 1 density {{ rho }}
set             atom 1 vx 0.5
set             atom 2 vx -0.5
set             atom 3 vx 2.0
set             atom 4 vx -2.0
set             atom 5 vz -1.0
pair_style      granular
pair_coeff      * * {{ granular(E, e, nu, 0.5) }}
fix             floor all wall/gran granular {{ granular(wall_E, e, nu, 0.5) }} zplane 0.0 NULL
fix             integrate all nve/sphere
timestep        {{ dt }}
variable        gap_a equal x[2]-x[1]-{{ d }}
variable        gap_b equal x[4]-x[3]-{{ d }}
variable        gap_w equal z[5]-{{ d / 2 }}
variable        va equal vx[2]-vx[1]
variable        vb equal vx[4]-vx[3]
variable        vw equal vz[5]
fix             gaps all print 1 "${gap_a} ${gap_b} ${gap_w}" file gaps.txt screen no
thermo_style    custom step v_va v_vb v_vw
thermo_modify   format float %.17g
thermo          {{ steps }}
run             {{ steps }}
"""


def _collide(tmp_path, e: float):
    deck = render_string(DECK, {"d": D, "rho": RHO, "E": E, "e": e, "nu": NU, "wall_E": WALL_E,
                                "dt": DT, "steps": STEPS})
    (tmp_path / "in.lmp").write_text(deck)
    out = run_deck("in.lmp", tmp_path, mode="inprocess")
    last = {k: float(v[-1]) for k, v in out.thermo[-1].items()}
    gaps = np.loadtxt(tmp_path / "gaps.txt", comments="#")
    return last, (gaps < 0.0).sum(axis=0)


@pytest.mark.engine
@pytest.mark.parametrize("e", [0.3, 0.5, 0.8])
def test_pair_and_wall_rebound_at_the_restitution_asked_for(tmp_path, e):
    last, _ = _collide(tmp_path, e)
    # closing speeds 1, 4 and 1 m/s, 80-125 steps per collision: the rebound is within 0.7 %
    # (at 500 steps within 0.11 %, at 20 within 4.2 %: the error is the time step's)
    assert last["v_va"] == pytest.approx(e * 1.0, rel=7e-3)
    assert last["v_vb"] == pytest.approx(e * 4.0, rel=7e-3)
    assert last["v_vw"] == pytest.approx(e * 1.0, rel=7e-3)


@pytest.mark.engine
def test_wall_modulus_is_the_contacts_effective_one(tmp_path):
    # elastic (e = 1): sphere-wall and sphere-sphere contacts last equally long when wall/gran
    # forms E* = WALL_E/(2(1-nu^2)); were WALL_E taken as E*, the wall contact would be 27 % shorter
    _, steps = _collide(tmp_path, 1.0)
    assert steps[2] == pytest.approx(steps[0], abs=1)
    assert steps[1] < 0.8 * steps[0]  # Hertz: shorter at 4 m/s, (1/4)^(1/5) = 0.76


def test_damping_constant_and_wall_rule():
    assert restitution_damping(1.0) == 0.0
    assert restitution_damping(1e-12) < math.sqrt(5.0)
    # the wall is steel in series with the particle; far softer particles see a rigid wall
    assert wall_effective_modulus(1e8, 0.23) == pytest.approx(1e8 / (1 - 0.23**2), rel=1e-3)
    assert 1.0 / wall_effective_modulus(STEEL_E_PA, 0.3) == pytest.approx(2 * 0.91 / STEEL_E_PA)
    assert wall_gran_modulus(39.3e9, 0.23) == pytest.approx(
        2 * (1 - 0.23**2) / ((1 - 0.23**2) / 39.3e9 + 0.91 / STEEL_E_PA))
    with pytest.raises(InputError, match=r"restitution = 0.0 .*\(0, 1\]"):
        restitution_damping(0.0)
    with pytest.raises(InputError, match=r"restitution = 1.5 .*\(0, 1\]"):
        restitution_damping(1.5)
