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
