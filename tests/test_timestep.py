import logging
import math

import pytest

from lmpdem.errors import InputError
from lmpdem.timestep import hertz_limit, propose, rayleigh_limit, spring_limit


def test_rayleigh_against_hand_value():
    # R = 1 mm, rho = 2500, E = 70 GPa, nu = 0.25: G = 28 GPa
    lim = rayleigh_limit(1e-3, 2500.0, 70e9, 0.25, share=1.0)
    expect = math.pi * 1e-3 * math.sqrt(2500.0 / 28e9) / (0.1631 * 0.25 + 0.8766)
    assert lim.bound_s == pytest.approx(expect, rel=1e-12)


def test_hertz_duration_scales_as_v_to_minus_one_fifth():
    a = hertz_limit(1e-3, 2500, 1e9, 0.3, 1.0)
    b = hertz_limit(1e-3, 2500, 1e9, 0.3, 32.0)
    assert a.bound_s / b.bound_s == pytest.approx(2.0, rel=1e-12)


def test_spring_bound_is_two_sqrt_m_over_k():
    assert spring_limit(4.0, 1.0, share=1.0).bound_s == pytest.approx(4.0)


def test_binding_limit_recorded_and_user_warning(caplog):
    lims = [spring_limit(1.0, 1.0, name="bond"), rayleigh_limit(1e-3, 2500, 1e9, 0.3)]
    ch = propose(lims)
    assert ch.binding == "rayleigh" and ch.dt_s == min(x.dt_s for x in lims)
    with caplog.at_level(logging.WARNING):
        user = propose(lims, user_dt_s=10 * ch.dt_s)
    assert user.dt_s == 10 * ch.dt_s and user.binding == "user"
    assert f"{user.dt_s:.3g}" in caplog.text and f"{ch.dt_s:.3g}" in caplog.text
    assert user.record()["limits"][0]["name"] == "bond"


def test_zero_timestep_rejected():
    with pytest.raises(InputError, match="timestep_s = 0"):
        propose([spring_limit(1.0, 1.0)], user_dt_s=0.0)


def _periodic_sc_omega_max(n, kn, ks, kb, kt, m, inertia, lever):
    """Highest frequency of an n x n x n periodic sc lattice, assembled bond by bond."""
    import itertools

    import numpy as np

    from lmpdem.timestep import bond_stiffness_matrix

    index = {c: i for i, c in enumerate(itertools.product(range(n), repeat=3))}
    k = np.zeros((6 * len(index),) * 2)
    for c, i in index.items():
        for axis in range(3):
            nb = list(c)
            nb[axis] = (nb[axis] + 1) % n
            dofs = [*range(6 * i, 6 * i + 6), *range(6 * index[tuple(nb)],
                                                     6 * index[tuple(nb)] + 6)]
            k[np.ix_(dofs, dofs)] += bond_stiffness_matrix(np.eye(3)[axis], kn, ks, kb, kt,
                                                           lever, lever)
    s = 1.0 / np.sqrt(np.tile([m] * 3 + [inertia] * 3, len(index)))
    return math.sqrt(np.linalg.eigvalsh(k * s[:, None] * s[None, :]).max())


@pytest.mark.parametrize("springs", [(1.3, 0.45, 0.2, 0.1), (1.0, 0.36, 0.0, 0.0),
                                     (1.0, 0.0, 0.5, 0.5)])
def test_lattice_bound_equals_an_assembled_periodic_lattice(springs):
    # the Bloch-wave maximum over the zone is the largest eigenvalue of the whole stiffness
    # matrix of a periodic lattice assembled from the same 12 x 12 bond matrices
    from lmpdem.timestep import lattice_omega_max

    args = (*springs, 1.0, 0.1, 0.5)
    assert lattice_omega_max("sc", *args) == pytest.approx(_periodic_sc_omega_max(4, *args),
                                                           rel=1e-9)


def test_lattice_bound_orders_and_damping():
    from lmpdem.timestep import lattice_limit, lattice_omega_max

    args = (1.0, 0.4, 0.05, 0.05, 1.0, 0.1, 0.5)
    # more neighbours, higher frequency: sc (6) < bcc (8) < fcc (12)
    w = [lattice_omega_max(lat, *args) for lat in ("sc", "bcc", "fcc")]
    assert w[0] < w[1] < w[2]
    undamped = lattice_limit("b", "sc", *args, share=1.0)
    damped = lattice_limit("b", "sc", *args, damping_ratio=0.3, share=1.0)
    assert damped.bound_s / undamped.bound_s == pytest.approx(math.sqrt(1.09) - 0.3)
    with pytest.raises(ValueError, match="lattice"):
        lattice_omega_max("hcp", *args)


WALL_SPRING_DECK = """{% from "macros.lmp.j2" import granular %}
units           si
atom_style      sphere
atom_modify     map array
boundary        f f f
newton          off
comm_modify     vel yes
region          box block -0.02 0.02 -0.02 0.02 -0.02 0.02 units box
create_box      1 box
create_atoms    1 single 0.0 0.0 {{ z0 }} units box
set             type 1 diameter {{ d }}
set             type 1 density {{ rho }}
set             atom 1 vz {{ v0 }}
fix             floor all wall/gran granular {{ granular(wall_E, e, nu, 0.5) }} zplane 0.0 NULL
fix             weight all gravity {{ g }} vector 0 0 -1
fix             integrate all nve/sphere
timestep        {{ dt }}
variable        z equal z[1]
fix             track all print 1 "${z}" file z.txt screen no
thermo          {{ steps }}
run             {{ steps }}
"""


@pytest.mark.engine
@pytest.mark.parametrize("e", [0.5, 0.8])
def test_contact_damping_ratio_is_the_decks_dashpot(tmp_path, e):
    """A sphere resting on a wall under a load oscillates about its static overlap; the decay of
    its overshoots is the contact's damping ratio, which the time-step bound uses."""
    import numpy as np

    from lmpdem.contact import as_wall_gran
    from lmpdem.deck import render_string
    from lmpdem.engine import run_deck
    from lmpdem.timestep import contact_damping_ratio

    d, rho, e_star, nu, g = 0.01, 2700.0, 5e7, 0.3, 1000.0
    r, m = d / 2, rho * math.pi * d**3 / 6
    delta0 = (3 * m * g / (4 * e_star * math.sqrt(r))) ** (2 / 3)   # static Hertz overlap
    k = 2 * e_star * math.sqrt(r * delta0)                           # its tangent stiffness
    omega = math.sqrt(k / m)
    zeta = contact_damping_ratio(e, k, k)
    v0 = 0.02 * delta0 * omega  # 2 % of the overlap: the linearised contact
    dt = 2 * math.pi / omega / 1000
    steps = int(3.2 * 2 * math.pi / omega / dt)
    (tmp_path / "in.lmp").write_text(render_string(WALL_SPRING_DECK, {
        "z0": r - delta0, "d": d, "rho": rho, "v0": v0, "wall_E": as_wall_gran(e_star, nu),
        "e": e, "nu": nu, "g": g, "dt": dt, "steps": steps}))
    run_deck("in.lmp", tmp_path, mode="inprocess")
    u = np.loadtxt(tmp_path / "z.txt", comments="#") - (r - delta0)
    peaks = [i for i in range(1, len(u) - 1) if u[i] > u[i - 1] and u[i] >= u[i + 1]
             and u[i] > 0]
    assert len(peaks) >= 2
    decrement = math.log(u[peaks[0]] / u[peaks[1]])
    measured = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
    assert measured == pytest.approx(zeta, rel=0.01)  # measured within 0.15 %
    # the old formula (Tsuji's polynomial, no sqrt(2/3)) is off by more than 10 %
    old = 0.5 * (1.2728 - 4.2783 * e + 11.087 * e**2 - 22.348 * e**3 + 27.467 * e**4
                 - 18.022 * e**5 + 4.8218 * e**6)
    assert abs(old / measured - 1) > 0.1


def test_rigid_contact_limit_matches_hand_solutions():
    """One contact at a lever arm: the stiffest of the body's modes, by hand."""
    import math

    import numpy as np

    from lmpdem.timestep import rigid_contact_limit

    m, inertia, kn, arm = 2e-3, 1e-9, 5e6, 2e-3
    # normal along x, contact point along y: translation x (kn/m) and rotation z (kn arm^2 / I)
    # couple; the 2x2 problem [[kn, -kn arm], [-kn arm, kn arm^2]] v = w^2 diag(m, I) v has
    # w^2 = kn (1/m + arm^2/I)
    lim = rigid_contact_limit("b", np.array([m]), np.array([np.eye(3) * inertia]),
                              [np.array([[0.0, arm, 0.0]])], [np.array([[1.0, 0.0, 0.0]])],
                              kn, 0.0, share=0.5)
    w = math.sqrt(kn * (1 / m + arm**2 / inertia))
    assert lim.bound_s == pytest.approx(2 / (math.sqrt(2) * w), rel=1e-9)
    assert lim.dt_s == pytest.approx(0.5 * lim.bound_s)
    # more contacts can only stiffen the body
    more = rigid_contact_limit("b", np.array([m]), np.array([np.eye(3) * inertia]),
                               [np.array([[0.0, arm, 0.0], [0.0, 0.0, arm]])],
                               [np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])], kn, 0.3 * kn)
    assert more.bound_s <= lim.bound_s
    assert rigid_contact_limit("b", np.array([m]), np.array([np.eye(3)]), [np.zeros((0, 3))],
                               [np.zeros((0, 3))], kn, 0.0) is None
