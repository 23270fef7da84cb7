"""The engine on the real LAMMPS: three ways to run, one result; errors mapped and located."""

from __future__ import annotations

import numpy as np
import pytest

from lmpdem.engine import has_style, lammps_info, run_deck
from lmpdem.errors import EngineError, InputError
from lmpdem.logparse import read_dump_frames

SMALL = """units si
atom_style sphere
boundary p p f
newton off
comm_modify vel yes
region box block 0 0.1 0 0.1 0 0.2 units box
create_box 1 box
region inner block 0.0 0.1 0.0 0.1 0.006 0.15 units box
lattice sc 0.011
create_atoms 1 region inner
set type 1 diameter 0.01
set type 1 density 2500
velocity all create 1.0 4928459 loop geom
pair_style granular
pair_coeff * * hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5 damping tsuji
fix grav all gravity 9.81 vector 0 0 -1
fix floor all wall/gran granular hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5 &
  damping tsuji zplane 0.0 0.2
fix nve all nve/sphere
timestep 2e-5
thermo_style custom step atoms ke
thermo_modify format float %.17g
thermo 50
run {steps}
write_dump all custom final.dump id x y z vx fx modify format float %.17g sort id
"""


def _write(tmp_path, name, text):
    d = tmp_path / name
    d.mkdir()
    (d / "in.lmp").write_text(text)
    return d


def _final(d):
    return read_dump_frames(d / "final.dump")[-1][2]


@pytest.mark.engine
def test_inprocess_and_lmp_are_bit_identical(tmp_path):
    a = _write(tmp_path, "a", SMALL.format(steps=300))
    b = _write(tmp_path, "b", SMALL.format(steps=300))
    out_a = run_deck("in.lmp", a, mode="inprocess")
    out_b = run_deck("in.lmp", b, mode="lmp")
    assert np.array_equal(_final(a), _final(b))
    assert np.array_equal(out_a.thermo[0]["KinEng"], out_b.thermo[0]["KinEng"])
    assert out_a.thermo[0]["Step"][-1] == 300 and out_a.loop_time_s > 0
    assert out_a.lammps_version and out_b.lammps_version


@pytest.mark.engine
@pytest.mark.mpi
def test_mpiexec_two_ranks_agree(tmp_path):
    a = _write(tmp_path, "a", SMALL.format(steps=200))
    b = _write(tmp_path, "b", SMALL.format(steps=200))
    run_deck("in.lmp", a, mode="inprocess")
    out = run_deck("in.lmp", b, mode="mpiexec", np=2)
    assert out.np == 2
    # domain decomposition changes the order of force sums: round-off, not more, after 200 steps
    np.testing.assert_allclose(_final(b)[:, 1:4], _final(a)[:, 1:4], rtol=0, atol=1e-12)


@pytest.mark.engine
@pytest.mark.parametrize("mode", ["inprocess", "lmp"])
def test_lammps_error_names_deck_line_and_quotes_lammps(tmp_path, mode):
    deck = SMALL.format(steps=10).replace("pair_style granular", "pair_style granular/bogus")
    d = _write(tmp_path, "e", deck)
    with pytest.raises(EngineError) as ei:
        run_deck("in.lmp", d, mode=mode)
    msg = str(ei.value)
    lineno = deck.splitlines().index("pair_style granular/bogus") + 1
    assert f"in.lmp:{lineno}" in msg and "pair_style granular/bogus" in msg
    assert "Unrecognized pair style" in msg and ei.value.run_dir == str(d)


@pytest.mark.parametrize("message", [
    "ERROR: Unrecognized compute style 'wall/radial' (src/src/modify.cpp:1298)",
    "ERROR: Unrecognized bond style 'burgers' (src/src/force.cpp:380)",
    "ERROR: Unrecognized pair style 'burgers/contact' (src/src/force.cpp:275)",
])
def test_a_missing_plugin_style_says_to_build_the_plugin(message):
    from lmpdem.runlog import _hint

    assert "lmpdem plugin build" in _hint(message)
    # a style lmpdem does not ship gets the general hint, not the plugin's
    other = message.replace("wall/radial", "wall/bogus").replace("'burgers", "'bogus")
    assert "lmpdem plugin build" not in _hint(other) and "lacks the style" in _hint(other)


@pytest.mark.engine
def test_lost_atoms_is_an_engine_error(tmp_path):
    deck = SMALL.format(steps=10).replace("boundary p p f", "boundary f f f").replace(
        "velocity all create 1.0 4928459 loop geom", "velocity all set 2000 0 0")
    d = _write(tmp_path, "lost", deck)
    with pytest.raises(EngineError, match="Lost atoms") as ei:
        run_deck("in.lmp", d, mode="lmp")
    assert "time step" in str(ei.value)


@pytest.mark.engine
def test_nan_thermo_is_an_engine_error(tmp_path):
    deck = """units si
atom_style sphere
boundary p p p
comm_modify vel yes
region box block 0 1 0 1 0 1
create_box 1 box
create_atoms 1 single 0.5 0.5 0.5 units box
create_atoms 1 single 0.5 0.5 0.5 units box
set type 1 diameter 0.1
set type 1 density 1000
pair_style granular
pair_coeff * * hooke 1000 0.5 tangential linear_nohistory 1.0 0.5
fix 1 all nve/sphere
thermo_style custom step ke
thermo 1
run 2
"""
    d = _write(tmp_path, "nan", deck)
    with pytest.raises(EngineError, match="non-finite thermo value: KinEng at step 1"):
        run_deck("in.lmp", d)


def test_bad_arguments(tmp_path):
    (tmp_path / "in.lmp").write_text("units si\n")
    with pytest.raises(InputError, match="np = 0"):
        run_deck("in.lmp", tmp_path, np=0)
    with pytest.raises(InputError, match="mode = 'x'"):
        run_deck("in.lmp", tmp_path, mode="x")
    with pytest.raises(InputError, match="needs mode = 'mpiexec'"):
        run_deck("in.lmp", tmp_path, np=2)
    with pytest.raises(InputError, match="does not exist"):
        run_deck("none.lmp", tmp_path)


@pytest.mark.engine
def test_engine_knows_its_styles():
    info = lammps_info()
    assert info["styles"]["pair granular"] and info["styles"]["fix rigid/small"]
    assert has_style("bond", "bpm/rotational") and not has_style("bond", "no/such/style")


def test_plugin_path_holds_this_build_and_the_users_folders_not_older_builds(monkeypatch,
                                                                              tmp_path):
    """A long-lived process (a study lane) that ran before a plugin source change has the old
    build's folder in LAMMPS_PLUGIN_PATH; loaded after the new one, it would put back its
    styles. The run's path drops it and keeps the user's own folders."""
    from lmpdem import engine, plugin

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("LMPDEM_PLUGIN_DIR", raising=False)
    monkeypatch.setattr(engine, "_ensure_plugin", lambda: None)
    old = plugin.cache_root() / "lammps-0-000000000000"
    mine = tmp_path / "my_plugins"
    monkeypatch.setenv("LAMMPS_PLUGIN_PATH", f"{old}:{mine}:{plugin.plugin_dir()}")
    assert engine._environment()["LAMMPS_PLUGIN_PATH"] == f"{plugin.plugin_dir()}:{mine}"


def test_stale_mpich_segments_of_dead_processes_are_removed_live_ones_kept(tmp_path):
    """mpich names its /dev/shm segment by the creator's pid and leaves it when the process is
    killed; a later rank that gets the pid opens it and MPI_Init fails. Removed before a run."""
    import os
    import subprocess

    from lmpdem.engine import clear_stale_mpich_shm

    gone = subprocess.Popen(["true"])
    gone.wait()  # its pid is free now (and reaped)
    live = os.getpid()
    dead_seg = tmp_path / f"mpich_shm_{gone.pid:x}_0"
    live_seg = tmp_path / f"mpich_shm_{live:x}_0"
    other = tmp_path / "not_mpich_1234_0"
    big = tmp_path / "mpich_shm_7fffffffffff_0"  # not a pid: left alone
    for f in (dead_seg, live_seg, other, big):
        f.write_bytes(b"\0" * 16)
    assert clear_stale_mpich_shm(tmp_path) == [dead_seg]
    assert not dead_seg.exists() and live_seg.exists() and other.exists() and big.exists()
    assert clear_stale_mpich_shm(tmp_path / "missing") == []
