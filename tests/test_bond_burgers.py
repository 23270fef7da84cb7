"""bond style burgers (lmpdem's LAMMPS plugin) against exact solutions, with the real LAMMPS.

Every test runs a small deck (one bond, or a short chain) through :func:`lmpdem.engine.run_deck`
and reads what the deck wrote with ``fix print``. Numbers quoted in docs/bond_burgers.md come
from ``pytest -s`` output of this file (lines starting with ``burgers:``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from lmpdem import plugin
from lmpdem.errors import EngineError

pytestmark = pytest.mark.engine

# method Table 3 (mortar, 20 C), N/m and N s/m
TABLE3_N = dict(Km=11.44e3, Cm=8.431e3, Kk=2.921e3, Ck=10.35e3)
TABLE3_S = dict(Km=4.09e3, Cm=3.01e3, Kk=1.04e3, Ck=3.70e3)
# a fast body (time constants of a few ms) for the convergence study
FAST = dict(Km=1.0e4, Cm=20.0, Kk=3.0e3, Ck=30.0)

RADIUS = 1.25e-3          # m, 2.5 mm spheres
DENSITY = 2400.0          # kg/m^3
MASS = DENSITY * 4.0 / 3.0 * math.pi * RADIUS**3
# parallel bond of the mortar: pb_kn = E/(r1+r2), pb_ks = pb_kn/(2(1+nu)) (potentials/README.md)
PB_KN = 0.63e9 / (2 * RADIUS)
PB_KS = PB_KN / (2 * 1.4)
SIGMA_C, TAU_C = 1.21e6, 0.49e6


@pytest.fixture(scope="module", autouse=True)
def _built_plugin():
    plugin.build()


def run(deck: str, tmp_path: Path, name: str = "in.test", **kw):
    from lmpdem.engine import run_deck

    (tmp_path / name).write_text(deck)
    return run_deck(name, tmp_path, **kw)


def coeffs(normal: dict, shear: dict, pb_kn=0.0, pb_ks=0.0, sigma_c=0.0, tau_c=0.0, lam=1.0):
    vals = [normal["Km"], normal["Cm"], normal["Kk"], normal["Ck"],
            shear["Km"], shear["Cm"], shear["Kk"], shear["Ck"], pb_kn, pb_ks, sigma_c, tau_c, lam]
    return vals


def cstr(vals) -> str:
    return " ".join(f"{v:.12g}" for v in vals)


def default_dt(vals) -> float:
    return plugin.burgers_timestep_limit(vals, MASS, RADIUS).dt_s


HEADER = """\
units si
atom_style bpm/sphere
boundary {boundary}
newton on off
comm_modify vel yes cutoff {cut}
special_bonds lj 1 1 1 coul 1 1 1
region box block {lo} {hi} {lo} {hi} {lo} {hi}
create_box 1 box bond/types 1 extra/bond/per/atom 6 extra/special/per/atom 6
"""

PAIR = f"""\
set type 1 diameter {2 * RADIUS}
set type 1 density {DENSITY}
pair_style zero {2.4 * RADIUS}
pair_coeff * *
# bond style burgers comes from lmpdem's plugin: `make install` / `python -m lmpdem.plugin build`
bond_style burgers
"""


def two_atoms(vals, boundary="f f f") -> str:
    return (HEADER.format(boundary=boundary, cut=0.006, lo=-0.01, hi=0.01)
            + f"create_atoms 1 single 0 0 0\ncreate_atoms 1 single {2 * RADIUS} 0 0\n" + PAIR
            + f"bond_coeff 1 {cstr(vals)}\ncreate_bonds single/bond 1 1 2\ngroup mover id 2\n")


def read_print(path: Path) -> np.ndarray:
    return np.loadtxt(path, comments="#", ndmin=2)


# ---------------------------------------------------------------------------------------------
# exact solutions


def creep_exact(t, F0, Km, Cm, Kk, Ck):
    return F0 * (1.0 / Km + t / Cm + (1.0 - np.exp(-Kk * t / Ck)) / Kk)


def relax_exact(t, u0, Km, Cm, Kk, Ck):
    """f + a1 f' + a2 f'' = b1 u' + b2 u'' for u = u0 H(t): two exponentials."""
    a1 = Cm / Km + Cm / Kk + Ck / Kk
    a2 = Cm * Ck / (Km * Kk)
    b1, b2 = Cm, Cm * Ck / Kk
    disc = math.sqrt(a1 * a1 - 4 * a2)
    s1, s2 = (-a1 + disc) / (2 * a2), (-a1 - disc) / (2 * a2)
    return u0 / a2 * ((b1 + b2 * s1) * np.exp(s1 * t) - (b1 + b2 * s2) * np.exp(s2 * t)) / (s1 - s2)


# ---------------------------------------------------------------------------------------------
# creep under a constant force


def creep_run(tmp_path, body: dict, direction: str, t_end: float, dt: float | None = None,
              F0: float = 1.0e-3, other: dict | None = None, gamma: float = 0.05):
    other = other or TABLE3_S
    vals = coeffs(body, other) if direction == "x" else coeffs(other, body)
    dt = dt or default_dt(vals)
    steps = int(round(t_end / dt))
    every = max(1, steps // 200)
    fvec = {"x": f"{F0} 0 0", "y": f"0 {F0} 0"}[direction]
    comp = {"x": f"x[2]-{2 * RADIUS}", "y": "y[2]"}[direction]
    deck = two_atoms(vals) + f"""\
fix 1 mover nve
fix 2 mover addforce {fvec}
fix 3 mover viscous {gamma}
timestep {dt}
variable u equal {comp}
variable t equal time
fix p all print {every} "${{t}} ${{u}}" file creep.txt screen no
thermo {steps}
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "creep.txt")
    return d[:, 0], d[:, 1], dt


@pytest.mark.parametrize("direction,body", [("x", TABLE3_N), ("y", TABLE3_S)],
                         ids=["normal", "shear"])
def test_creep_matches_exact_solution(tmp_path, direction, body):
    F0 = 1.0e-3
    t, u, dt = creep_run(tmp_path, body, direction, t_end=2.0, F0=F0)
    keep = t > 0.02  # the sphere's inertial start-up (critically damped) is over by then
    exact = creep_exact(t[keep], F0, **body)
    err = np.max(np.abs(u[keep] - exact) / np.abs(exact))
    print(f"burgers: creep {direction} dt={dt:.3g} s max rel err {err:.2e}")
    assert err < 5e-3


def test_creep_limits_kelvin_and_maxwell(tmp_path):
    F0 = 1.0e-3
    kelvin = dict(TABLE3_N, Cm=1e30)  # C_m -> infinity: Kelvin body plus spring
    t, u, _ = creep_run(tmp_path, kelvin, "x", t_end=1.0, F0=F0)
    keep = t > 0.02
    exact_k = creep_exact(t[keep], F0, **kelvin)
    err_k = np.max(np.abs(u[keep] - exact_k) / exact_k)
    maxwell = dict(TABLE3_N, Kk=1e30, Ck=1e-30)  # K_k -> inf, C_k -> 0: Maxwell body
    t, u, _ = creep_run(tmp_path, maxwell, "x", t_end=1.0, F0=F0)
    exact_m = F0 * (1 / maxwell["Km"] + t[keep] / maxwell["Cm"])
    err_m = np.max(np.abs(u[keep] - exact_m) / exact_m)
    print(f"burgers: limits kelvin err {err_k:.2e} maxwell err {err_m:.2e}")
    assert err_k < 5e-3 and err_m < 5e-3


# ---------------------------------------------------------------------------------------------
# relaxation after a step displacement (imposed kinematically in one step)


def relax_run(tmp_path, body: dict, direction: str, dt: float, t_end: float, u0: float = 1e-7,
              other: dict | None = None):
    other = other or TABLE3_S
    vals = coeffs(body, other) if direction == "x" else coeffs(other, body)
    steps = int(round(t_end / dt))
    vel = {"x": f"{u0 / dt} 0 0", "y": f"0 {u0 / dt} 0"}[direction]
    col = {"x": 1, "y": 2}[direction]
    deck = two_atoms(vals) + f"""\
timestep {dt}
compute bl all bond/local b1 b2
compute bf all reduce sum c_bl[{col}] inputs local
variable f equal c_bf
variable t equal time
thermo_style custom step c_bf
run 0
fix mv mover move linear {vel}
run 1
unfix mv
velocity mover set 0 0 0
fix p all print 1 "${{t}} ${{f}}" file relax.txt screen no
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "relax.txt")
    # the displacement jumps during the first step: its exact counterpart steps at t = dt/2
    t = d[:, 0] - 0.5 * dt
    f = np.abs(d[:, 1])
    exact = relax_exact(t, u0, **body)
    return np.max(np.abs(f - exact)) / (u0 * body["Km"])


@pytest.mark.parametrize("direction,body", [("x", TABLE3_N), ("y", TABLE3_S)],
                         ids=["normal", "shear"])
def test_relaxation_matches_two_exponential_solution(tmp_path, direction, body):
    vals = coeffs(TABLE3_N, TABLE3_S)
    dt = default_dt(vals)
    err = relax_run(tmp_path, body, direction, dt=dt, t_end=0.5)
    print(f"burgers: relaxation {direction} dt={dt:.3g} s max err / (Km u0) {err:.2e}")
    assert err < 5e-3


@pytest.mark.parametrize("direction", ["x", "y"], ids=["normal", "shear"])
def test_relaxation_error_falls_with_second_order(tmp_path, direction):
    dts = [2e-4, 1e-4, 5e-5]
    errs = []
    for k, dt in enumerate(dts):
        d = tmp_path / f"dt{k}"
        d.mkdir()
        body = FAST
        errs.append(relax_run(d, body, direction, dt=dt, t_end=0.02,
                              other=FAST if direction == "x" else TABLE3_N))
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(len(errs) - 1)]
    print(f"burgers: convergence {direction} errs {[f'{e:.2e}' for e in errs]} orders "
          f"{[f'{o:.2f}' for o in orders]}")
    assert all(1.8 < o < 2.3 for o in orders)


# ---------------------------------------------------------------------------------------------
# stiff, soft and viscous bodies at the proposed time step


@pytest.mark.parametrize("case", ["stiff", "soft", "viscous"])
def test_extreme_bodies_run_stably(tmp_path, case):
    body = {"stiff": dict(Km=1e9, Cm=1e9, Kk=1e9, Ck=1e9),
            "soft": dict(Km=1e-2, Cm=1e-2, Kk=1e-2, Ck=1e-2),
            "viscous": dict(Km=1e4, Cm=1e14, Kk=1e4, Ck=1e14)}[case]
    vals = coeffs(body, body, pb_kn=PB_KN, pb_ks=PB_KS)
    dt = default_dt(vals)
    deck = two_atoms(vals) + f"""\
velocity mover set 0.01 0.01 0.0
fix 1 all nve/sphere
timestep {dt}
compute bl all bond/local b1 b2
compute bf all reduce max c_bl[1] c_bl[2] inputs local
variable d equal sqrt((x[2]-x[1])^2+(y[2]-y[1])^2+(z[2]-z[1])^2)
variable ke equal ke
fix p all print 50 "$(step) ${{d}} ${{ke}}" file out.txt screen no
thermo_style custom step ke c_bf[1] c_bf[2]
run 5000
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "out.txt")
    assert np.all(np.isfinite(d))
    # energy cannot grow: the bond is passive (springs and dashpots)
    assert d[:, 2].max() <= d[0, 2] * 1.001 + 1e-30


def test_too_large_step_stops_with_clear_error(tmp_path):
    body = dict(Km=1e9, Cm=1e9, Kk=1e9, Ck=1e9)
    vals = coeffs(body, body)
    dt = 1.5 * plugin.burgers_critical_timestep_s(vals, MASS, RADIUS)
    deck = two_atoms(vals, boundary="p p p") + f"""\
velocity mover set 0.01 0.0 0.0
fix 1 all nve/sphere
timestep {dt}
thermo 1000
run 20000
"""
    with pytest.raises(EngineError) as exc:
        run(deck, tmp_path)
    assert "burgers" in str(exc.value) and "time step" in str(exc.value)


# ---------------------------------------------------------------------------------------------
# breakage


@pytest.mark.parametrize("direction", ["x", "y"], ids=["normal", "shear"])
def test_breakage_at_predicted_force(tmp_path, direction):
    vals = coeffs(TABLE3_N, TABLE3_S, pb_kn=PB_KN, pb_ks=PB_KS, sigma_c=SIGMA_C, tau_c=TAU_C)
    dt = default_dt(vals)
    area = math.pi * RADIUS**2
    k = (PB_KN if direction == "x" else PB_KS) * area
    f_pred = (SIGMA_C if direction == "x" else TAU_C) * area
    u_break = f_pred / k
    steps = 3000
    speed = 1.5 * u_break / (steps * dt)   # breaks after about 2000 steps
    vel = {"x": f"{speed} 0 0", "y": f"0 {speed} 0"}[direction]
    col = {"x": 1, "y": 2}[direction]
    deck = two_atoms(vals) + f"""\
timestep {dt}
compute bl all bond/local b1 b2
compute bf all reduce sum c_bl[{col}] inputs local
compute nb all nbond/atom
compute nbt all reduce sum c_nb
fix mv mover move linear {vel}
variable f equal c_bf
fix p all print 1 "$(step) ${{f}} $(c_nbt) $(f_BURGERS_STATE)" file brk.txt screen no
thermo_style custom step c_bf
thermo 1000
run {steps}
"""
    run(deck, tmp_path)
    d = read_print(tmp_path / "brk.txt")
    fmax = np.max(np.abs(d[:, 1]))
    err = abs(fmax - f_pred) / f_pred
    print(f"burgers: breakage {direction} predicted {f_pred:.5g} N peak {fmax:.5g} N err {err:.2e}")
    assert err < 0.01
    assert d[-1, 2] == 0 and d[-1, 3] == 1 and d[-1, 1] == 0.0


# ---------------------------------------------------------------------------------------------
# parallel runs and restarts


CHAIN_N = 12


CHAIN_L = CHAIN_N * 2 * RADIUS


def chain_deck(vals, steps: int) -> str:
    L = CHAIN_L
    head = HEADER.format(boundary="p p p", cut=0.006, lo=0.0, hi=L)
    head = head.replace("units si\n", "units si\nprocessors * 1 1\n")
    head = "\n".join(f"region box block 0.0 {L} -0.004 0.004 -0.004 0.004"
                     if ln.startswith("region box") else ln for ln in head.splitlines()) + "\n"
    lines = [head]
    for i in range(CHAIN_N):
        lines.append(f"create_atoms 1 single {(i + 0.5) * 2 * RADIUS} 0 0")
    lines.append(PAIR + f"bond_coeff 1 {cstr(vals)}")
    for i in range(1, CHAIN_N):
        lines.append(f"create_bonds single/bond 1 {i} {i + 1}")
    lines.append(f"create_bonds single/bond 1 {CHAIN_N} 1")
    lines.append(f"""\
velocity all create 1e12 4928459 dist gaussian
velocity all set 0.2 NULL NULL sum yes
fix 1 all nve/sphere
timestep {default_dt(vals)}
thermo_style custom step ke
thermo 1000
run {steps}
write_dump all custom final.txt id x y z vx vy vz omegax omegay omegaz &
  modify sort id format float %.17g
""")
    return "\n".join(lines)


CHAIN_VALS = coeffs(dict(Km=1e4, Cm=5.0, Kk=3e3, Ck=8.0), dict(Km=4e3, Cm=3.0, Kk=1e3, Ck=4.0),
                    pb_kn=PB_KN * 1e-3, pb_ks=PB_KS * 1e-3)


@pytest.mark.mpi
def test_one_and_two_ranks_agree(tmp_path):
    steps = 4000  # the chain drifts 0.2 m/s * steps * dt: atoms cross the rank boundary
    a, b = tmp_path / "np1", tmp_path / "np2"
    a.mkdir()
    b.mkdir()
    deck = chain_deck(CHAIN_VALS, steps)
    run(deck, a, mode="lmp")
    run(deck, b, mode="mpiexec", np=2)
    da = np.loadtxt(a / "final.txt", skiprows=9)
    db = np.loadtxt(b / "final.txt", skiprows=9)
    drift = 0.2 * steps * default_dt(CHAIN_VALS)
    assert drift > 0.25 * CHAIN_L  # every atom moves by more than a quarter of the box
    dv = np.abs(da[:, 4:] - db[:, 4:]).max() / np.abs(da[:, 5:]).max()
    dpos = np.abs(da[:, 1:4] - db[:, 1:4]).max() / (2 * RADIUS)
    print(f"burgers: 1 vs 2 ranks: max rel diff velocities {dv:.2e} positions {dpos:.2e}")
    assert dv < 1e-9 and dpos < 1e-9


def test_restart_continues_creep(tmp_path):
    F0 = 1.0e-3
    vals = coeffs(TABLE3_N, TABLE3_S)
    dt = default_dt(vals)
    n1, n2 = 20000, 20000
    common = f"""\
fix 1 mover nve
fix 2 mover addforce {F0} 0 0
fix 3 mover viscous 0.05
timestep {dt}
variable u equal x[2]-{2 * RADIUS}
variable t equal time
"""
    full = two_atoms(vals) + common + f"""\
fix p all print 100 "${{t}} ${{u}}" file full.txt screen no
run {n1 + n2}
"""
    first = two_atoms(vals) + common + f"""\
run {n1}
write_restart half.restart
"""
    second = f"""\
read_restart half.restart
pair_style zero {2.4 * RADIUS}
pair_coeff * *
comm_modify vel yes cutoff 0.006
group mover id 2
{common}
fix p all print 100 "${{t}} ${{u}}" file second.txt screen no
run {n2}
"""
    run(full, tmp_path, "in.full")
    run(first, tmp_path, "in.first")
    run(second, tmp_path, "in.second")
    a = read_print(tmp_path / "full.txt")
    b = read_print(tmp_path / "second.txt")
    a = a[a[:, 0] >= b[0, 0] - 1e-12]
    n = min(len(a), len(b))
    rel = np.max(np.abs(a[:n, 1] - b[:n, 1]) / np.abs(a[:n, 1]))
    print(f"burgers: restart vs uninterrupted creep max rel diff {rel:.2e}")
    assert rel < 1e-6


# ---------------------------------------------------------------------------------------------
# bad input


GOOD = coeffs(TABLE3_N, TABLE3_S, pb_kn=PB_KN, pb_ks=PB_KS, sigma_c=SIGMA_C, tau_c=TAU_C)


@pytest.mark.parametrize("index,value,needle", [
    (None, None, "expected bond type + 13 values"),
    (0, 0.0, "Kmn"), (1, -1.0, "Cmn"), (2, -5.0, "Kkn"), (3, 0.0, "Ckn"),
    (4, 0.0, "Kms"), (5, 0.0, "Cms"), (6, -1.0, "Kks"), (7, 0.0, "Cks"),
    (8, -1.0, "pb_kn"), (9, -1.0, "pb_ks"), (12, 0.0, "lambda"), (12, -1.0, "lambda"),
])
def test_bad_coefficients_are_named(tmp_path, index, value, needle):
    vals = list(GOOD)
    if index is None:
        vals = vals[:-1]
    else:
        vals[index] = value
    deck = two_atoms(vals) + "run 0\n"
    with pytest.raises(EngineError) as exc:
        run(deck, tmp_path)
    msg = str(exc.value)
    assert "bond_coeff" in msg and needle in msg


def test_missing_plugin_says_how_to_build(tmp_path):
    deck = "plugin clear\n" + two_atoms(GOOD) + "run 0\n"
    with pytest.raises(EngineError) as exc:
        run(deck, tmp_path, mode="lmp")   # plugin clear is process-wide: keep it out of this one
    assert "burgers" in str(exc.value) and "lmpdem.plugin build" in str(exc.value)


def test_requires_ghost_velocities(tmp_path):
    deck = two_atoms(GOOD).replace("comm_modify vel yes", "comm_modify vel no") + "run 0\n"
    with pytest.raises(EngineError, match="comm_modify vel yes"):
        run(deck, tmp_path)


# ---------------------------------------------------------------------------------------------
# parameter sets


def test_materials_load_and_reject(tmp_path):
    from lmpdem.errors import ConfigError
    from lmpdem.materials import burgers_bond_coeffs, load_materials

    m = load_materials()
    c = burgers_bond_coeffs(m, RADIUS, RADIUS)
    assert c["pb_kn"] == pytest.approx(PB_KN) and c["pb_ks"] == pytest.approx(PB_KS)
    assert c["sigma_c"] == SIGMA_C and c["Kmn"] == TABLE3_N["Km"]
    text = Path(m.source).read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(text.replace('K_m = [11.44e3, "N/m"]', 'K_m = [11.44, "kN/m"]'))
    with pytest.raises(ConfigError, match="unit"):
        load_materials(bad)
    bad.write_text(text + '\n[mortar2]\nE = [1.0, "Pa"]\n')
    with pytest.raises(ConfigError, match="unknown"):
        load_materials(bad)


# ---------------------------------------------------------------------------------------------
# the per-bond working copy (bond-list order) against the per-atom store: rebuilds, sorting,
# migration, breakage and restarts written during a run


LAT_N = 6
LAT_D = 2 * RADIUS
LAT_VALS = coeffs(TABLE3_N, TABLE3_S, pb_kn=2.52e11, pb_ks=9.0e10, sigma_c=0.9e6, tau_c=0.4e6)


def lattice_deck(run_block: str, neigh: str = "", ranks_x: bool = False) -> str:
    D = LAT_D
    # one create_atoms per site: atom IDs (and so the velocities) do not depend on the ranks
    sites = "\n".join(f"create_atoms 1 single {(i + 0.5) * D} {(j + 0.5) * D} {(k + 0.5) * D}"
                      for k in range(LAT_N) for j in range(LAT_N) for i in range(LAT_N))
    return f"""\
units si
{"processors * 1 1" if ranks_x else ""}
atom_style bpm/sphere
boundary p p p
newton on off
comm_modify vel yes cutoff {3 * D}
special_bonds lj 0 1 1 coul 0 1 1
region box block 0 {LAT_N * D} 0 {LAT_N * D} 0 {LAT_N * D}
create_box 1 box bond/types 1 extra/bond/per/atom 8 extra/special/per/atom 30
{sites}
set type 1 diameter {D}
set type 1 density {DENSITY}
pair_style zero {1.1 * D}
pair_coeff * *
bond_style burgers
bond_coeff 1 {cstr(LAT_VALS)}
create_bonds many all all 1 {0.99 * D} {1.01 * D}
special_bonds lj 0 1 1 coul 1 1 1
velocity all create 1e17 4928459 dist gaussian
velocity all set 0.2 NULL NULL sum yes
fix 1 all nve/sphere
{neigh}
timestep 2e-6
compute bl all bond/local dist b1 b2
compute pl all property/local batom1 batom2
thermo_style custom step ke
thermo 500
{run_block}
"""


FINAL_DUMPS = """\
variable nbr equal f_BURGERS_STATE
print "broken ${nbr}" file broken.txt screen no
write_dump all custom final.txt id xu yu zu vx vy vz omegax omegay omegaz &
  modify sort id format float %.17g
dump dl all local 1 bonds.txt c_pl[1] c_pl[2] c_bl[2] c_bl[3]
dump_modify dl format float %.17g
run 0
"""


def read_bonds(path: Path) -> dict:
    d = np.loadtxt(path, skiprows=9, ndmin=2)
    out = {}
    for a, b, fn, fs in d:
        out[(int(min(a, b)), int(max(a, b)))] = (fn, fs)
    return out


def compare_lattices(a: Path, b: Path):
    fa = np.loadtxt(a / "final.txt", skiprows=9)
    fb = np.loadtxt(b / "final.txt", skiprows=9)
    dpos = np.abs(fa[:, 1:4] - fb[:, 1:4]).max() / LAT_D
    dv = np.abs(fa[:, 4:] - fb[:, 4:]).max() / np.abs(fa[:, 4:]).max()
    ba, bb = read_bonds(a / "bonds.txt"), read_bonds(b / "bonds.txt")
    assert ba.keys() == bb.keys()
    va, vb = np.array([ba[k] for k in sorted(ba)]), np.array([bb[k] for k in sorted(bb)])
    dforce = np.abs(va - vb).max() / np.abs(va).max()
    nbr_a = float((a / "broken.txt").read_text().split()[1])
    nbr_b = float((b / "broken.txt").read_text().split()[1])
    return dpos, dv, dforce, nbr_a, nbr_b, len(ba)


@pytest.mark.mpi
def test_state_survives_rebuilds_sorting_migration_and_breakage(tmp_path):
    """A bonded lattice drifting across the rank boundary, on 2 ranks with a bond-list rebuild
    every step and atom sorting every 7 steps, against 1 rank that never rebuilds or sorts."""
    steps = 2000
    a, b = tmp_path / "rebuild_np2", tmp_path / "static_np1"
    a.mkdir()
    b.mkdir()
    run(lattice_deck(f"run {steps}\n" + FINAL_DUMPS, ranks_x=True,
                     neigh="neigh_modify every 1 delay 0 check no\natom_modify sort 7 0.0"),
        a, mode="mpiexec", np=2)
    run(lattice_deck(f"run {steps}\n" + FINAL_DUMPS,
                     neigh="neigh_modify every 100000 delay 0 check no\natom_modify sort 0 0.0"),
        b, mode="lmp")
    dpos, dv, dforce, nbr_a, nbr_b, nb = compare_lattices(a, b)
    print(f"burgers: lattice rebuild+sort+2 ranks vs static 1 rank: broken {nbr_a:g}/{nbr_b:g}, "
          f"{nb} intact, max rel diff positions {dpos:.2e} velocities {dv:.2e} bond forces "
          f"{dforce:.2e}")
    assert nbr_a == nbr_b and 0 < nbr_a and nb > 0
    assert dpos < 1e-9 and dv < 1e-9 and dforce < 1e-9


def test_restart_written_during_run_continues(tmp_path):
    """`restart N` writes the state while the working copy is live; the second half run from
    that file matches the uninterrupted run, breakage included."""
    a, b = tmp_path / "full", tmp_path / "second"
    a.mkdir()
    b.mkdir()
    neigh = "neigh_modify every 1 delay 0 check no"
    run(lattice_deck("restart 500 half\nrun 1000\n" + FINAL_DUMPS, neigh=neigh), a, mode="lmp")
    second = f"""\
read_restart {a / "half.500"}
pair_style zero {1.1 * LAT_D}
pair_coeff * *
comm_modify vel yes cutoff {3 * LAT_D}
fix 1 all nve/sphere
{neigh}
compute bl all bond/local dist b1 b2
compute pl all property/local batom1 batom2
thermo 500
run 500
""" + FINAL_DUMPS
    run(second, b, mode="lmp")
    dpos, dv, dforce, nbr_a, nbr_b, nb = compare_lattices(a, b)
    # the second run counts only the bonds broken after the restart: compare the intact ones
    print(f"burgers: restart written mid-run vs uninterrupted: {nb} intact bonds, max rel diff "
          f"positions {dpos:.2e} velocities {dv:.2e} bond forces {dforce:.2e}")
    assert nb > 0 and nbr_a > 0
    assert dpos < 1e-6 and dv < 1e-6 and dforce < 1e-6
