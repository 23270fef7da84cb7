"""Progress from the log, and what a killed run leaves behind."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time

import pytest

from lmpdem.engine import run_deck

DECK = """units si
atom_style sphere
boundary p p p
comm_modify vel yes
region box block 0 0.1 0 0.1 0 0.1 units box
create_box 1 box
lattice sc 0.012
create_atoms 1 box
set type 1 diameter 0.01
set type 1 density 2500
velocity all create 1e19 4928459 loop geom
pair_style granular
pair_coeff * * hertz/material 1e7 0.5 0.3 tangential mindlin NULL 1.0 0.5 damping tsuji
fix nve all nve/sphere
timestep 1e-6
thermo_style custom step atoms ke
thermo 500
run 20000
"""


@pytest.mark.engine
def test_progress_bar_shows_steps_and_thermo_value(tmp_path, capfd):
    (tmp_path / "in.lmp").write_text(DECK)
    run_deck("in.lmp", tmp_path, mode="lmp", progress=True, progress_key="KinEng")
    err = capfd.readouterr().err
    assert "LAMMPS run" in err and "/20000" in err and "KinEng=" in err


@pytest.mark.engine
def test_progress_quiet_off_terminal(tmp_path, capfd):
    (tmp_path / "in.lmp").write_text(DECK.replace("run 20000", "run 2000"))
    run_deck("in.lmp", tmp_path, mode="lmp")  # stderr is not a terminal under pytest
    assert "LAMMPS run" not in capfd.readouterr().err


@pytest.mark.engine
def test_progress_off_a_terminal_is_periodic_log_lines(tmp_path, monkeypatch, caplog):
    """A batch job or a log file gets 'step S of N (P %), time left' lines instead of a bar."""
    monkeypatch.setenv("LMPDEM_PROGRESS_S", "0.3")
    (tmp_path / "in.lmp").write_text(DECK.replace("run 20000", "run 60000"))
    with caplog.at_level("INFO", logger="lmpdem.progress"):
        run_deck("in.lmp", tmp_path, mode="lmp", progress_key="KinEng")
    lines = [r.getMessage() for r in caplog.records if r.name == "lmpdem.progress"]
    assert lines, "no progress line in a run of several seconds"
    assert all(re.match(r"LAMMPS step \d+ of 60000 \(\d+ %\), .*KinEng=", ln) for ln in lines)


@pytest.mark.engine
def test_killed_run_never_looks_finished(tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "lmpdem.cli", "run", "pour", "--out", str(out),
                             "--set", "n_spheres=3000"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    while not (out / "log.lammps").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "running"
    assert not (out / "result.json").exists()
    from lmpdem.errors import RunFolderError
    from lmpdem.runner import Result

    with pytest.raises(RunFolderError, match="'running', not complete"):
        Result.load(out)


@pytest.mark.engine
def test_ctrl_c_stops_an_inprocess_run_and_marks_it_interrupted(tmp_path):
    out = tmp_path / "int"
    # a background shell (nohup, CI runners) starts children with SIGINT ignored; a user at a
    # terminal has it at its default, which is what this test is about
    proc = subprocess.Popen([sys.executable, "-m", "lmpdem.cli", "run", "pour", "--out", str(out),
                             "--set", "n_spheres=3000"], stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.time() + 60
    while not (out / "log.lammps").exists() and time.time() < deadline:
        time.sleep(0.2)
    time.sleep(1.0)
    proc.send_signal(signal.SIGINT)
    t0 = time.time()
    text, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130, text
    # every later `run` of the deck is stopped too, not only the one that was running
    assert time.time() - t0 < 30.0
    assert "interrupted" in text
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and "ended" in man
    assert not (out / "result.json").exists()
