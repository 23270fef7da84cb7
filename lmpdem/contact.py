"""The two rules of the granular contact every scene shares: the damping that makes a Hertz
contact rebound at the restitution asked for, and the modulus of a wall or platen.

Restitution. The decks use LAMMPS's ``damping coeff_restitution`` (``templates/macros.lmp.j2``):
a dashpot ``d sqrt(m* F_n / delta)`` with ``d = sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e)``
(:func:`restitution_damping`). For a Hertz contact this is exact: in the dimensionless
equation ``x'' = -x^(3/2) - d x^(1/4) x'`` the rebound speed over the impact speed is ``e`` for
every impact speed, mass and radius, and two-sphere and sphere-wall collisions in this LAMMPS
rebound at ``e`` within 1e-4 at 2000 steps per collision (``tests/test_restitution.py``).
``damping tsuji`` in this build (LAMMPS 22 Jul 2025) lacks the factor ``sqrt(2)`` of Tsuji et
al.'s effective-mass convention: asked 0.3, 0.5, 0.8 it gives 0.440, 0.616, 0.853.

Walls. Every wall and platen is steel (:data:`STEEL_E_PA`, :data:`STEEL_NU`): the moulds,
platens and loading caps of the laboratory tests the scenes imitate are steel, and a wall of
the particles' own material has no counterpart in the laboratory. The contact's effective
modulus is then ``1/E* = (1 - nu^2)/E + (1 - nu_steel^2)/E_steel``
(:func:`wall_effective_modulus`). For particles much softer than steel (the softened moduli of
``pour`` and ``compaction``, the mortar) this is the rigid-wall value ``E/(1 - nu^2)`` within a
fraction of a percent; for limestone (39.3 GPa) it is 34.9 GPa against the rigid 41.5 GPa.
``fix wall/gran``'s ``hertz/material E e nu`` forms ``E* = E/(2(1 - nu^2))`` from the value it
is given (LAMMPS's ``mix_stiffnessE_wall``: a wall of the particle's material), so a scene
writes ``2(1 - nu^2) E*`` (:func:`wall_gran_modulus`); ``tests/test_restitution.py`` measures
that convention.

Example:
    >>> round(restitution_damping(0.5), 4)
    0.4818
    >>> round(wall_effective_modulus(39.3e9, 0.23) / 1e9, 1)
    34.9
"""

from __future__ import annotations

import math

from .checks import check_number, check_positive

#: Young's modulus and Poisson's ratio of every wall and platen (structural steel)
STEEL_E_PA = 200e9
STEEL_NU = 0.3


def restitution_damping(restitution: float) -> float:
    """The dimensionless damping constant ``d`` of LAMMPS's ``damping coeff_restitution`` for a
    Hertz contact of restitution ``e`` in (0, 1]: ``sqrt(5) (-ln e) / sqrt(pi^2 + ln^2 e)``
    (0 at ``e = 1``, ``sqrt(5)`` as ``e -> 0``).

    >>> restitution_damping(1.0)
    0.0
    """
    e = check_number("restitution", restitution, lo=0.0, hi=1.0, lo_open=True)
    log_e = math.log(e)
    return math.sqrt(5.0) * abs(log_e) / math.sqrt(math.pi**2 + log_e**2)  # ln e <= 0


def wall_effective_modulus(youngs_Pa: float, poisson: float) -> float:
    """Effective modulus ``E*`` (Pa) of a particle of ``youngs_Pa``, ``poisson`` against a steel
    wall: ``1 / ((1 - nu^2)/E + (1 - nu_s^2)/E_s)``.

    >>> round(wall_effective_modulus(1e8, 0.23) / (1e8 / (1 - 0.23**2)), 4)
    0.9995
    """
    e = check_positive("youngs_modulus_Pa", youngs_Pa, unit="Pa")
    nu = check_number("poisson", poisson, lo=0.0, hi=0.5, hi_open=True)
    return 1.0 / ((1.0 - nu**2) / e + (1.0 - STEEL_NU**2) / STEEL_E_PA)


def as_wall_gran(effective_modulus_Pa: float, poisson: float) -> float:
    """The modulus to give ``fix wall/gran ... hertz/material`` for a contact of effective
    modulus ``effective_modulus_Pa`` with particles of Poisson's ratio ``poisson``: the fix
    forms ``E/(2(1 - nu^2))`` from it, so this is ``2(1 - nu^2) E*``.

    >>> as_wall_gran(1e9, 0.0)
    2000000000.0
    """
    e = check_positive("effective_modulus_Pa", effective_modulus_Pa, unit="Pa")
    nu = check_number("poisson", poisson, lo=0.0, hi=0.5, hi_open=True)
    return 2.0 * (1.0 - nu**2) * e


def wall_gran_modulus(youngs_Pa: float, poisson: float) -> float:
    """What a scene writes into ``fix wall/gran ... hertz/material`` for a steel wall against
    particles of ``youngs_Pa``, ``poisson``: :func:`as_wall_gran` of
    :func:`wall_effective_modulus`.

    >>> round(wall_gran_modulus(0.63e9, 0.4) / 1e9, 4)
    1.2557
    """
    return as_wall_gran(wall_effective_modulus(youngs_Pa, poisson), poisson)
