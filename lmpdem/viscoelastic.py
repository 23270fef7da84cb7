"""Linear viscoelasticity of the ``burgers`` bond and of a specimen: the bond's complex
stiffness, the 4-parameter Burger's creep compliance and its fit, the smooth load ramp the
stress-controlled decks use, and the least-squares sinusoid of a cyclic record. Pure numpy /
scipy; nothing here runs LAMMPS.

The bond (docs/bond_burgers.md) is, in its normal direction, a Burger's body (Maxwell spring
``Km`` and dashpot ``Cm`` in series with a Kelvin body ``Kk || Ck``) in parallel with the
parallel bond's spring ``k_pb = pb_kn pi (lambda r)^2``. Under ``exp(i omega t)``:
``1/K_B = 1/Km + 1/(i omega Cm) + 1/(Kk + i omega Ck)`` and ``k* = k_pb + K_B``.

Example:
    >>> k = bond_complex_stiffness(1e9, Km=1e4, Cm=1e3, Kk=3e3, Ck=1e3, k_pb=0.0)
    >>> round(abs(k)), round(float(np.degrees(np.angle(k))), 3)
    (10000, 0.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import InputError


def bond_complex_stiffness(omega_rad_s: float | np.ndarray, *, Km: float, Cm: float,
                           Kk: float, Ck: float, k_pb: float = 0.0) -> complex | np.ndarray:
    """``k*(omega)`` of one bond's normal direction, N/m (complex): the Burger's body in
    parallel with the parallel bond's spring ``k_pb``. ``omega`` > 0."""
    w = np.asarray(omega_rad_s, dtype=float)
    body = 1.0 / (1.0 / Km + 1.0 / (1j * w * Cm) + 1.0 / (Kk + 1j * w * Ck))
    out = k_pb + body
    return complex(out) if out.ndim == 0 else out


def burgers_compliance(t_s: np.ndarray, E1: float, eta1: float, E2: float, eta2: float
                       ) -> np.ndarray:
    """The 4-parameter Burger's creep compliance, 1/Pa:
    ``J(t) = 1/E1 + t/eta1 + (1/E2)(1 - exp(-E2 t/eta2))``.

    >>> float(burgers_compliance(np.array([0.0]), 1e9, 1e10, 1e8, 1e9)[0])
    1e-09
    """
    t = np.asarray(t_s, dtype=float)
    return 1.0 / E1 + t / eta1 + (1.0 - np.exp(-E2 * t / eta2)) / E2


@dataclass(frozen=True)
class BurgersFit:
    """Macro Burger's parameters fitted to a creep compliance curve, with the fit's residual
    (root mean square of ``J_fit - J``, relative to the mean of ``J``)."""

    E1_Pa: float
    eta1_Pa_s: float
    E2_Pa: float
    eta2_Pa_s: float
    rms_residual_rel: float
    points: int

    def as_dict(self) -> dict[str, float]:
        return {"E1_Pa": self.E1_Pa, "eta1_Pa_s": self.eta1_Pa_s, "E2_Pa": self.E2_Pa,
                "eta2_Pa_s": self.eta2_Pa_s, "rms_residual_rel": self.rms_residual_rel,
                "points": self.points}


def fit_burgers(t_s: np.ndarray, J_1_Pa: np.ndarray, ramp_s: float = 0.0) -> BurgersFit:
    """Least squares of :func:`burgers_compliance` on ``(t, J)`` (scipy), the parameters
    fitted as logarithms so they stay positive. With ``ramp_s`` > 0 the load rose as
    :func:`ramp_weight` over ``ramp_s``: the model is then the response to that ramp,
    ``J_obs(t) = int_0^min(t, T) J(t - s) w'(s) ds`` (a step for ``ramp_s = 0``). A curve
    without flow (a bounded compliance) drives ``eta1`` to the upper end of its search range
    (1e6 x its first guess).

    >>> t = np.linspace(0.0, 10.0, 200)
    >>> f = fit_burgers(t, burgers_compliance(t, 2e9, 5e10, 5e8, 1e9))
    >>> round(f.E1_Pa / 2e9, 4), round(f.eta2_Pa_s / 1e9, 4)
    (1.0, 1.0)
    """
    from scipy.optimize import least_squares

    t = np.asarray(t_s, dtype=float)
    J = np.asarray(J_1_Pa, dtype=float)
    if len(t) < 5 or not np.all(np.isfinite(J)) or J.min() <= 0:
        raise InputError(f"a Burger's fit needs at least 5 points of positive compliance; got "
                         f"{len(t)} points, smallest {J.min() if len(J) else float('nan'):.3g}.")
    if ramp_s > 0.0:  # the ramp's rate on a fine grid, trapezoid weights: J_obs = W @ J(t - s)
        s = np.linspace(0.0, ramp_s, 201)
        rate = np.pi / (2.0 * ramp_s) * np.sin(np.pi * s / ramp_s)
        lag = t[:, None] - s[None, :]
        wts = np.full(len(s), s[1] - s[0])
        wts[[0, -1]] *= 0.5
        weights = np.where(lag >= 0.0, rate * wts, 0.0)
        lag = np.clip(lag, 0.0, None)

        def model(x: np.ndarray) -> np.ndarray:
            return np.sum(weights * burgers_compliance(lag, *np.exp(x)), axis=1)
    else:
        def model(x: np.ndarray) -> np.ndarray:
            return burgers_compliance(t, *np.exp(x))

    J0, Jend = float(J[0]), float(J[-1])
    span = float(t[-1] - t[0]) or 1.0
    rise = max(Jend - J0, 1e-6 * J0)
    scale = float(np.mean(J))

    def resid(x: np.ndarray) -> np.ndarray:
        return (model(x) - J) / scale

    best = None
    for flow_share in (0.2, 0.8):  # of the rise: viscous flow, the rest the Kelvin body
        for tau_share in (0.1, 1.0):  # the Kelvin time, of the curve's span
            E2 = 1.0 / max((1.0 - flow_share) * rise, 1e-30)
            g = np.log([1.0 / J0, span / (flow_share * rise), E2, E2 * tau_share * span])
            sol = least_squares(resid, g, bounds=(g - np.log(1e6), g + np.log(1e6)),
                                x_scale="jac")
            if best is None or sol.cost < best.cost:
                best = sol
    assert best is not None
    E1, eta1, E2, eta2 = (float(v) for v in np.exp(best.x))
    rms = float(np.sqrt(np.mean(best.fun**2)))
    return BurgersFit(E1, eta1, E2, eta2, rms, int(len(t)))


def ramp_weight(t_s: np.ndarray, ramp_s: float) -> np.ndarray:
    """The decks' load ramp: ``sin^2(pi t / (2 T))`` up to ``T``, then 1 (smooth at both ends,
    so the step excites little of the specimen's elastic ringing).

    >>> ramp_weight(np.array([0.0, 0.5, 1.0, 2.0]), 1.0).round(3).tolist()
    [0.0, 0.5, 1.0, 1.0]
    """
    t = np.asarray(t_s, dtype=float)
    return np.where(t < ramp_s, np.sin(0.5 * np.pi * np.clip(t, 0.0, None) / ramp_s) ** 2, 1.0)


@dataclass(frozen=True)
class Sinusoid:
    """``y = drift(t) + amplitude sin(omega t + phase)``: amplitude, phase (rad), the
    root-mean-square residual and the number of samples fitted."""

    amplitude: float
    phase_rad: float
    rms_residual: float
    samples: int


def fit_sinusoid(t_s: np.ndarray, y: np.ndarray, omega_rad_s: float,
                 drift_order: int = 2) -> Sinusoid:
    """Linear least squares of ``y`` on a polynomial drift of ``drift_order`` in ``t`` (the
    creep under the mean stress and the decaying transients) plus ``a cos(omega t) + b sin(omega
    t)``; ``amplitude = hypot(a, b)``, ``phase = atan2(a, b)``.

    >>> t = np.linspace(0.0, 3.0, 301)
    >>> s = fit_sinusoid(t, 2.0 + 0.1 * t + 0.5 * np.sin(2 * np.pi * t - 0.3), 2 * np.pi)
    >>> round(s.amplitude, 9), round(s.phase_rad, 9)
    (0.5, -0.3)
    """
    t = np.asarray(t_s, dtype=float)
    yy = np.asarray(y, dtype=float)
    x = (t - t.mean()) / max(float(np.ptp(t)), 1e-300)
    cols = [x**k for k in range(drift_order + 1)]
    cols += [np.cos(omega_rad_s * t), np.sin(omega_rad_s * t)]
    A = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(A, yy, rcond=None)
    a, b = coef[-2], coef[-1]
    rms = float(np.sqrt(np.mean((A @ coef - yy) ** 2)))
    return Sinusoid(float(math.hypot(a, b)), float(math.atan2(a, b)), rms, int(len(t)))
