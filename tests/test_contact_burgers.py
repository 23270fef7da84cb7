"""pair style burgers/contact (lmpdem's LAMMPS plugin) against exact solutions, with real LAMMPS.

The Burger's contact of the mortar (compression only, Coulomb slip), the handover of a broken
``burgers`` bond's Burger's body to the contact, and the linear slip contact of the aggregates.
Numbers quoted in docs/contact_burgers.md come from ``pytest -s`` output of this file (lines
starting with ``contact:``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

# the bond's tests share their constants, exact Burger's creep and relaxation, plugin build and
# deck runner (pytest puts tests/ on sys.path)
from test_bond_burgers import (  # noqa: F401 (_built_plugin: the autouse fixture)
    DENSITY,
    FAST,
    MASS,
    PB_KS,
    RADIUS,
    TABLE3_N,
    TABLE3_S,
    TAU_C,
    _built_plugin,
    creep_exact,
    relax_exact,
    run,
)

from lmpdem import plugin
from lmpdem.errors import EngineError

pytestmark = pytest.mark.engine



def body_vals(normal: dict, shear: dict) -> list[float]:
    return [normal["Km"], normal["Cm"], normal["Kk"], normal["Ck"],
            shear["Km"], shear["Cm"], shear["Kk"], shear["Ck"]]


def cstr(vals) -> str:
    return " ".join(f"{v:.12g}" for v in vals)


def contact_dt(normal: dict, shear: dict) -> float:
    """The proposed step of one Burger's contact: that of a Burger's body without a bond."""
    return plugin.burgers_timestep_limit(body_vals(normal, shear) + [0, 0, 0, 0, 1], MASS,
                                         RADIUS).dt_s


def header(newton: str = "off off", boundary: str = "f f f", lo: float = -0.01,
           hi: float = 0.01) -> str:
    return f"""\
units si
atom_style bpm/sphere
boundary {boundary}
newton {newton}
comm_modify vel yes cutoff 0.006
special_bonds lj 1 1 1 coul 1 1 1
region box block {lo} {hi} {lo} {hi} {lo} {hi}
create_box 1 box bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 6
"""


def two_spheres(normal: dict, shear: dict, mu: float = 0.5, newton: str = "off off",
                gap: float = 0.0) -> str:
    return header(newton) + f"""\
create_atoms 1 single 0 0 0
create_atoms 1 single {2 * RADIUS + gap} 0 0
set type 1 diameter {2 * RADIUS}
set type 1 density {DENSITY}
# pair style burgers/contact comes from lmpdem's plugin (python -m lmpdem.plugin build)
pair_style burgers/contact
pair_coeff 1 1 burgers {cstr(body_vals(normal, shear))} {mu}
group mover id 2
"""


def read_print(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


PRINT = 'fix p all print {every} "$(time) $(x[2]:%.15g) $(y[2]:%.15g) $(fx[1]:%.15g) ' \
        '$(fy[1]:%.15g) $(fz[1]:%.15g)" file {file} screen no\n'


def contact_frame(d: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Overlap, normal force (compression > 0) and shear force magnitude on sphere 1 from
    columns t, x2, y2, fx1, fy1, fz1 of PRINT (sphere 1 sits at the origin)."""
    pos = np.stack([d[:, 1], d[:, 2], np.zeros(len(d))], axis=1)
    r = np.linalg.norm(pos, axis=1)
    n = -pos / r[:, None]  # from sphere 2 to sphere 1 (the lower atom ID)
    f = d[:, 3:6]
    fn = np.sum(f * n, axis=1)
    fs = np.linalg.norm(f - fn[:, None] * n, axis=1)
    return 2 * RADIUS - r, fn, fs


# ---------------------------------------------------------------------------------------------
# creep, relaxation, slip, no tension


def creep_run(tmp_path, direction: str, t_end: float = 2.0, F0: float = 1e-3,
              Fn0: float = 1e-2) -> tuple[np.ndarray, np.ndarray, float]:
    """Overlap (normal) or tangential displacement (shear) of sphere 2 under a constant force;
    in shear the normal push Fn0 acts alone for 0.05 s first (a fresh contact carries no shear
    until its normal force has built up), and time and displacement count from then."""
    dt = contact_dt(TABLE3_N, TABLE3_S)
    steps = int(round(t_end / dt))
    pre = 0 if direction == "normal" else int(round(0.05 / dt))
    push = F0 if direction == "normal" else Fn0
    deck = two_spheres(TABLE3_N, TABLE3_S) + f"""\
fix 1 mover nve
fix 2 mover addforce {-push} 0 0
fix 3 mover viscous 0.05
timestep {dt}
run {pre}
"""
    if direction == "shear":
        deck += f'print "$(y[2]:%.17g)" file y0.txt screen no\nfix 4 mover addforce 0 {F0} 0\n'
    deck += f"""\
{PRINT.format(every=max(1, steps // 200), file="creep.txt")}
thermo {steps}
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "creep.txt")
    t0 = pre * dt
    if direction == "normal":
        return d[:, 0] - t0, 2 * RADIUS - d[:, 1], dt
    y0 = float((tmp_path / "y0.txt").read_text().split()[-1])  # before the shear force
    return d[:, 0] - t0, d[:, 2] - y0, dt


@pytest.mark.parametrize("direction,body", [("normal", TABLE3_N), ("shear", TABLE3_S)])
def test_unbonded_contact_creeps_as_the_exact_burgers_body(tmp_path, direction, body):
    F0 = 1e-3
    t, u, dt = creep_run(tmp_path, direction, F0=F0)
    keep = t > 0.02  # the sphere's start-up is damped out by then
    exact = creep_exact(t[keep], F0, **body)
    err = np.max(np.abs(u[keep] - exact) / exact)
    print(f"contact: creep {direction} dt={dt:.3g} s max rel err {err:.2e}")
    assert err < 5e-3


def relax_run(tmp_path, body: dict, dt: float, t_end: float, u0: float = 1e-7,
              shear: dict | None = None) -> float:
    steps = int(round(t_end / dt))
    deck = two_spheres(body, shear or TABLE3_S) + f"""\
timestep {dt}
fix mv mover move linear {-u0 / dt} 0 0
run 1
unfix mv
velocity mover set 0 0 0
{PRINT.format(every=1, file="relax.txt")}
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "relax.txt")
    t = d[:, 0] - 0.5 * dt  # the overlap jumps during the first step
    f = -d[:, 3]  # the push on sphere 1 is along -x
    return float(np.max(np.abs(f - relax_exact(t, u0, **body))) / (u0 * body["Km"]))


def test_held_overlap_relaxes_as_two_exponentials(tmp_path):
    dt = contact_dt(TABLE3_N, TABLE3_S)
    err = relax_run(tmp_path, TABLE3_N, dt, t_end=0.5)
    print(f"contact: relaxation dt={dt:.3g} s max err / (Km u0) {err:.2e}")
    assert err < 5e-3


def test_relaxation_error_falls_with_second_order(tmp_path):
    errs = []
    for k, dt in enumerate([2e-4, 1e-4, 5e-5]):
        d = tmp_path / f"dt{k}"
        d.mkdir()
        errs.append(relax_run(d, FAST, dt, t_end=0.02, shear=FAST))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    print(f"contact: convergence errs {[f'{e:.2e}' for e in errs]} orders "
          f"{[f'{o:.2f}' for o in orders]}")
    assert all(1.8 < o < 2.3 for o in orders)


def test_sliding_contact_carries_mu_times_normal_force(tmp_path):
    mu, u0, vy = 0.5, 1e-5, 5e-3
    dt = contact_dt(TABLE3_N, TABLE3_S)
    steps = int(round(0.01 / dt))
    deck = two_spheres(TABLE3_N, TABLE3_S, mu=mu) + f"""\
timestep {dt}
fix mv mover move linear {-u0 / dt} 0 0
run 1
unfix mv
fix mv mover move linear 0 {vy} 0
{PRINT.format(every=10, file="slip.txt")}
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "slip.txt")
    _, fn, fs = contact_frame(d)
    onset = mu * u0 * TABLE3_N["Km"] / TABLE3_S["Km"] / vy  # the shear spring reaches mu Fn
    sliding = d[:, 0] > 2 * onset
    ratio = fs[sliding] / fn[sliding]
    print(f"contact: sliding |Fs|/Fn {ratio.min():.6f}..{ratio.max():.6f} (mu {mu}), "
          f"before slip max {np.max(fs[d[:, 0] < 0.5 * onset] / fn[d[:, 0] < 0.5 * onset]):.3f}")
    assert sliding.sum() > 20
    assert np.all(np.abs(ratio / mu - 1) < 0.01)


def test_unbonded_contact_never_pulls(tmp_path):
    """Pressed in, held while the Maxwell dashpot creeps, then pulled back slowly: the normal
    force falls to zero while the spheres still overlap (a gap opens in series with the body)
    and never turns tensile."""
    u0 = 1e-5
    dt = contact_dt(TABLE3_N, TABLE3_S)
    hold, back = int(round(0.5 / dt)), int(round(0.1 / dt))
    deck = two_spheres(TABLE3_N, TABLE3_S) + f"""\
timestep {dt}
fix mv mover move linear {-u0 / dt} 0 0
run 1
unfix mv
velocity mover set 0 0 0
run {hold}
{PRINT.format(every=10, file="pull.txt")}
fix mv mover move linear {1.5 * u0 / (back * dt)} 0 0
run {back}
"""
    run(deck, tmp_path)
    overlap, fn, _ = contact_frame(read_print(tmp_path / "pull.txt"))
    gap_in_series = (overlap > 0.1 * u0) & (fn == 0.0)
    print(f"contact: pull-back min Fn {fn.min():.3g} N; zero force at overlap up to "
          f"{overlap[gap_in_series].max() if gap_in_series.any() else 0:.3g} m")
    assert fn.min() >= 0.0
    assert gap_in_series.any()
    assert np.all(fn[overlap <= 0] == 0.0)


# ---------------------------------------------------------------------------------------------
# a broken bond goes on as a Burger's contact


def bonded_pair(tau_c: float) -> str:
    # normal: the Burger's body only (no normal parallel bond), shear: a parallel bond that breaks
    bond = body_vals(TABLE3_N, TABLE3_S) + [0.0, PB_KS, 0.0, tau_c, 1.0]
    return two_spheres(TABLE3_N, TABLE3_S) + f"""\
bond_style burgers
bond_coeff 1 {cstr(bond)}
create_bonds single/bond 1 1 2
"""


def test_broken_bond_creep_goes_on_through_the_contact(tmp_path):
    """Creep under a constant push with a bond whose normal part is the Burger's body alone;
    spinning sphere 2 breaks the bond in shear half-way; the overlap follows the exact creep of
    that body through the break (the contact takes over its state: no jump, no step without
    force)."""
    F0, t_end = 1e-3, 1.0
    dt = plugin.burgers_timestep_limit(body_vals(TABLE3_N, TABLE3_S) + [0, PB_KS, 0, TAU_C, 1],
                                       MASS, RADIUS).dt_s
    half, spin = int(round(0.5 * t_end / dt)), int(round(0.02 / dt))
    w = 1e-3 / RADIUS  # contact point moves at 1 mm/s: the bond breaks after ~5 ms
    deck = bonded_pair(TAU_C) + f"""\
fix 1 mover nve
fix 2 mover addforce {-F0} 0 0
fix 3 mover viscous 0.05
fix 4 mover setforce NULL 0 0
timestep {dt}
variable nbr equal f_BURGERS_STATE
{PRINT.format(every=max(1, half // 100), file="creep.txt")}
run {half}
print "before ${{nbr}}" append broken.txt screen no
set atom 2 omega 0 0 {w}
run {spin}
set atom 2 omega 0 0 0
print "after ${{nbr}}" append broken.txt screen no
run {half - spin}
"""
    run(deck, tmp_path)
    broken = (tmp_path / "broken.txt").read_text().split()
    assert broken == ["before", "0", "after", "1"]
    d = read_print(tmp_path / "creep.txt")
    t, u = d[:, 0], 2 * RADIUS - d[:, 1]
    keep = t > 0.02
    err = np.abs(u[keep] - creep_exact(t[keep], F0, **TABLE3_N)) / creep_exact(t[keep], F0,
                                                                            **TABLE3_N)
    after = t[keep] > 0.5 * t_end
    print(f"contact: creep through a bond break: max rel err before {err[~after].max():.2e} "
          f"after {err[after].max():.2e}")
    assert err.max() < 5e-3


def test_broken_bond_pushed_back_is_a_burgers_contact(tmp_path):
    """A bond pulled apart until it breaks in tension, then the spheres pushed back into an
    overlap and held: the force relaxes as the exact Burger's body from a fresh contact."""
    u0 = 1e-7
    bond = body_vals(TABLE3_N, TABLE3_S) + [2.52e11, PB_KS, 1.21e6, TAU_C, 1.0]
    dt = 1e-6
    pull = 2e-5  # m, beyond the tensile break (sigma_c A / (pb_kn A) = 4.8e-6 m)
    deck = two_spheres(TABLE3_N, TABLE3_S) + f"""\
bond_style burgers
bond_coeff 1 {cstr(bond)}
create_bonds single/bond 1 1 2
timestep {dt}
variable nbr equal f_BURGERS_STATE
fix mv mover move linear {pull / (100 * dt)} 0 0
run 100
unfix mv
print "broken ${{nbr}}" file broken.txt screen no
fix mv mover move linear {-(pull + u0) / dt} 0 0
run 1
unfix mv
velocity mover set 0 0 0
{PRINT.format(every=100, file="relax.txt")}
run 100000
"""
    run(deck, tmp_path)
    assert (tmp_path / "broken.txt").read_text().split() == ["broken", "1"]
    d = read_print(tmp_path / "relax.txt")
    t = d[:, 0] - d[0, 0] + dt - 0.5 * dt
    f = -d[:, 3]
    err = np.max(np.abs(f - relax_exact(t, u0, **TABLE3_N))) / (u0 * TABLE3_N["Km"])
    hertz = 4.0 / 3.0 * 0.63e9 / (2 * (1 - 0.4**2)) * math.sqrt(RADIUS / 2) * u0**1.5
    print(f"contact: broken bond pushed back: F(0) {f[0]:.4g} N (Burger's {u0 * TABLE3_N['Km']:.4g}"
          f", Hertz would be {hertz:.4g}); relaxation max err / (Km u0) {err:.2e}")
    assert err < 5e-3


# ---------------------------------------------------------------------------------------------
# restart, ranks


def test_restart_continues_creep(tmp_path):
    F0 = 1e-3
    dt = contact_dt(TABLE3_N, TABLE3_S)
    n1 = n2 = 10000
    common = f"""\
fix 1 mover nve
fix 2 mover addforce {-F0} 0 0
fix 3 mover viscous 0.05
timestep {dt}
"""
    full = two_spheres(TABLE3_N, TABLE3_S) + common + \
        PRINT.format(every=100, file="full.txt") + f"run {n1 + n2}\n"
    first = two_spheres(TABLE3_N, TABLE3_S) + common + f"run {n1}\nwrite_restart half.restart\n"
    second = f"""\
newton off off
read_restart half.restart
comm_modify vel yes cutoff 0.006
pair_style burgers/contact
pair_coeff 1 1 burgers {cstr(body_vals(TABLE3_N, TABLE3_S))} 0.5
group mover id 2
{common}
{PRINT.format(every=100, file="second.txt")}
run {n2}
"""
    run(full, tmp_path, "in.full")
    run(first, tmp_path, "in.first")
    run(second, tmp_path, "in.second")
    a, b = read_print(tmp_path / "full.txt"), read_print(tmp_path / "second.txt")
    a = a[a[:, 0] >= b[0, 0] - 1e-12]
    n = min(len(a), len(b))
    ua, ub = 2 * RADIUS - a[:n, 1], 2 * RADIUS - b[:n, 1]
    rel = np.max(np.abs(ua - ub) / ua)
    print(f"contact: restart vs uninterrupted creep max rel diff {rel:.2e}")
    assert rel < 1e-6


CHAIN_N = 12
CHAIN_SPACING = 0.999 * 2 * RADIUS  # every neighbour pair overlaps: contacts, no bonds
CHAIN_L = CHAIN_N * CHAIN_SPACING


def chain_deck(steps: int) -> str:
    lines = [f"""\
units si
processors * 1 1
atom_style bpm/sphere
boundary p p p
newton off off
comm_modify vel yes cutoff 0.006
region box block 0.0 {CHAIN_L} -0.004 0.004 -0.004 0.004
create_box 2 box bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 6
"""]
    for i in range(CHAIN_N):
        lines.append(f"create_atoms {1 + i % 2} single {(i + 0.5) * CHAIN_SPACING} 0 0")
    lines.append(f"""\
set group all diameter {2 * RADIUS}
set group all density {DENSITY}
pair_style burgers/contact
pair_coeff 1 1 burgers {cstr(body_vals(FAST, FAST))} 0.3
pair_coeff 1 2 burgers {cstr(body_vals(TABLE3_N, TABLE3_S))} 0.5
pair_coeff 2 2 slip 1e8 2.5 0.5 0.5
velocity all create 1e10 4928459 dist gaussian
velocity all set 0.6 NULL NULL sum yes
fix 1 all nve/sphere
timestep 2e-6
thermo_style custom step ke
thermo 1000
run {steps}
write_dump all custom final.txt id x y z vx vy vz omegax omegay omegaz &
  modify sort id format float %.17g
""")
    return "\n".join(lines)


@pytest.mark.mpi
def test_one_and_two_ranks_agree(tmp_path):
    steps = 8000  # the chain drifts 0.6 m/s * 8000 * 2e-6 s = 9.6 mm: atoms cross ranks
    a, b = tmp_path / "np1", tmp_path / "np2"
    a.mkdir()
    b.mkdir()
    run(chain_deck(steps), a, mode="lmp")
    run(chain_deck(steps), b, mode="mpiexec", np=2)
    da, db = np.loadtxt(a / "final.txt", skiprows=9), np.loadtxt(b / "final.txt", skiprows=9)
    dv = np.abs(da[:, 4:] - db[:, 4:]).max() / np.abs(da[:, 5:]).max()
    dpos = np.abs(da[:, 1:4] - db[:, 1:4]).max() / (2 * RADIUS)
    print(f"contact: 1 vs 2 ranks: max rel diff velocities {dv:.2e} positions {dpos:.2e}")
    assert 0.6 * steps * 2e-6 > 0.25 * CHAIN_L
    assert dv < 1e-9 and dpos < 1e-9


# ---------------------------------------------------------------------------------------------
# the slip model between aggregates


DT_SHARE = 0.005  # of the contact's period; at 0.02 (e = 0.3) the rebound is 2 % low


def test_slip_contact_gives_the_restitution_asked_for(tmp_path):
    """Two spheres colliding head-on on the linear slip contact: the rebound speed over the
    approach speed is the restitution given (exact for a linear spring and dashpot)."""
    E, v0 = 39.3e9, 0.1
    kn = E * math.pi * RADIUS**2 / (2 * RADIUS)
    dt = DT_SHARE * 2 * math.sqrt(MASS / 2 / kn)
    results = {}
    for e in (0.3, 0.5, 0.8):
        d = tmp_path / f"e{e}"
        d.mkdir()
        deck = header() + f"""\
create_atoms 1 single 0 0 0
create_atoms 1 single {2 * RADIUS + 1e-6} 0 0
set type 1 diameter {2 * RADIUS}
set type 1 density {DENSITY}
pair_style burgers/contact
pair_coeff 1 1 slip {E} 2.5 0.5 {e}
velocity all set 0 0 0
group a id 1
group b id 2
velocity a set {v0 / 2} 0 0
velocity b set {-v0 / 2} 0 0
fix 1 all nve/sphere
timestep {dt}
run {int(round(3e-5 / dt))}
print "$(vx[2]-vx[1]:%.15g)" file v.txt screen no
"""
        run(deck, d)
        results[e] = float((d / "v.txt").read_text()) / v0
    print("contact: slip restitution asked -> measured " +
          ", ".join(f"{e} -> {m:.4f}" for e, m in results.items()))
    for e, m in results.items():
        assert m == pytest.approx(e, rel=0.01)


# ---------------------------------------------------------------------------------------------
# bad input


@pytest.mark.parametrize("coeff,needle", [
    ("burgers 1 2 3", "takes 9 values"),
    ("burgers 0 8431 2921 10350 4090 3010 1040 3700 0.5", "Kmn"),
    ("burgers 11440 8431 2921 10350 4090 -1 1040 3700 0.5", "Cms"),
    ("burgers 11440 8431 2921 10350 4090 3010 1040 3700 -0.5", "mu"),
    ("slip 39.3e9 2.5 0.5 1.5", "e = 1.5"),
    ("slip -1 2.5 0.5 0.5", "E = -1"),
    ("hertz 1 2", "not one of burgers, slip, none"),
])
def test_bad_coefficients_are_named(tmp_path, coeff, needle):
    deck = header() + f"""\
create_atoms 1 single 0 0 0
set type 1 diameter {2 * RADIUS}
set type 1 density {DENSITY}
pair_style burgers/contact
pair_coeff 1 1 {coeff}
run 0
"""
    with pytest.raises(EngineError, match="burgers/contact") as exc:
        run(deck, tmp_path)
    assert needle in str(exc.value)


def test_newton_pair_on_is_refused_with_what_to_do(tmp_path):
    deck = two_spheres(TABLE3_N, TABLE3_S, newton="on off") + "run 0\n"
    with pytest.raises(EngineError, match="newton off"):
        run(deck, tmp_path)


def test_too_many_contacts_are_refused_with_what_to_do(tmp_path):
    deck = header() + f"""\
create_atoms 1 single 0 0 0
create_atoms 1 single {1.99 * RADIUS} 0 0
create_atoms 1 single {-1.99 * RADIUS} 0 0
set type 1 diameter {2 * RADIUS}
set type 1 density {DENSITY}
pair_style burgers/contact 1
pair_coeff 1 1 burgers {cstr(body_vals(TABLE3_N, TABLE3_S))} 0.5
fix 1 all nve/sphere
timestep 1e-6
run 2
"""
    with pytest.raises(EngineError, match="more than 1 contacts"):
        run(deck, tmp_path)
