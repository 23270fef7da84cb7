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
