"""A uniaxial test killed twice (SIGKILL of its whole process group, between restarts) and
resumed twice continues the same physics and loses nothing; SIGTERM ends a run like Ctrl-C."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from lmpdem import runner
from lmpdem.cracks import broken_bonds, joined_frames
from lmpdem.logparse import parse_log
from lmpdem.runfolder import RunFolder
from lmpdem.scenes.uniaxial import rigid_file_step, segment_starts

# rate 150: long enough (about 29,000 steps) to be killed twice between restarts on a quiet machine
CYLINDER = {"diameter_m": 0.02, "height_m": 0.02, "rate_speedup": 150.0, "restart_every": 2000}
SPECIMEN = {"gradation": "AC-16", "specimen_diameter_m": 0.03, "specimen_height_m": 0.03,
            "column_height_m": 0.06, "hold_max_time_s": 0.01, "seed": 2}


def _cli(*args: str, **kw) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "lmpdem.cli", *args], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True, **kw)


def _restart_writes(folder: Path) -> set[tuple[str, int]]:
    """The restart files and their modification times (each write changes one)."""
    return {(f.name, f.stat().st_mtime_ns) for f in folder.glob("restart.*.bin")}


def _bodies_written(folder: Path) -> bool:
    """Whether the newest restart file's rigid bodies' file (``<restart>.rigid``, which LAMMPS
    writes after the restart) is written since it and names its step."""
    newest = max(folder.glob("restart.*.bin"), key=lambda f: f.stat().st_mtime_ns)
    rigid = folder / f"{newest.name}.rigid"
    return (rigid.is_file() and rigid.stat().st_mtime_ns >= newest.stat().st_mtime_ns
            and rigid_file_step(rigid) is not None)


def _kill_between_restarts(proc: subprocess.Popen, folder: Path, writes: int, *,
                           bodies: bool = False) -> None:
    """Let the run write ``writes`` more restart files, then SIGKILL its process group, not at
    a restart step: 0.3 s later, or, for a run with rigid bodies, as soon as the newest
    restart's bodies' file is written (a specimen's 1000 steps between restarts can take less
    than 0.3 s, and a kill between the two writes makes the resume pass that restart over)."""
    seen = _restart_writes(folder)
    deadline = time.time() + 300
    new = 0
    while new < writes and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
        now = _restart_writes(folder)
        new += len(now - seen)
        seen = now
    while bodies and not _bodies_written(folder) and proc.poll() is None and time.time() < deadline:
        time.sleep(0.005)
    assert proc.poll() is None, "the run ended before it could be killed"
    time.sleep(0.02 if bodies else 0.3)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()


def _thermo_at(log: Path, step: int, col: str) -> float:
    for table in parse_log(log).thermo:
        hit = np.nonzero(table["Step"] == step)[0]
        if len(hit):
            return float(table[col][hit[0]])
    raise AssertionError(f"no thermo line at step {step} in {log}")


def _kill_resume_twice(out: Path, scene_args: list[str], *, bodies: bool = False) -> dict:
    proc = _cli("run", "uniaxial", "--out", str(out), *scene_args)
    _kill_between_restarts(proc, out, 1, bodies=bodies)
    rf = RunFolder.open(out)
    assert rf.manifest["status"] == "running" and rf.live_status() == "interrupted"
    status = subprocess.run([sys.executable, "-m", "lmpdem.cli", "status", str(out)],
                            capture_output=True, text=True).stdout
    assert "interrupted" in status and "last step" in status
    proc = _cli("run", "uniaxial", "--out", str(out), "--resume")
    _kill_between_restarts(proc, out, 2, bodies=bodies)
    r = subprocess.run([sys.executable, "-m", "lmpdem.cli", "run", "uniaxial", "--out", str(out),
                        "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads((out / "manifest.json").read_text())


def _check_joined(out: Path, man: dict, uninterrupted: runner.Result, *,
                  same_builds: bool) -> runner.Result:
    res = runner.Result.load(out)
    assert man["status"] == "complete" and [s["segment"] for s in man["resumed"]] == [1, 2]
    for k in (1, 2):  # every segment keeps its own deck, log and curve
        for name in (f"in.resume.{k}.lmp", f"log.resume.{k}.lammps", f"stress_strain.{k}.txt"):
            assert (out / name).is_file(), name
    assert (out / "in.lmp").is_file() and (out / "log.lammps").is_file()
    curve = res.curve()
    steps = curve["step"]
    assert (np.diff(steps) > 0).all(), "a step is doubled or out of order"
    every = steps[1] - steps[0]
    assert np.array_equal(steps, np.arange(len(steps)) * every), "the joined curve has a gap"
    ref = uninterrupted.curve()["step"]
    n = min(len(ref), len(steps))  # a chaotic run may reach its stop a few points apart
    assert np.array_equal(steps[:n], ref[:n])
    # the crack frames join as the curve does: no step doubled, the end's broken bonds
    frames = joined_frames(out, segment_starts(out))
    assert (np.diff([f.step for f in frames]) > 0).all() and (out / "cracks.1.dump").is_file()
    assert sum(broken_bonds(frames[-1]).values()) == res["broken_bonds_final"]
    thermo_steps = np.concatenate([t["Step"] for t in res.thermo()])
    assert (np.diff(thermo_steps) >= 0).all() and len(set(thermo_steps)) == len(thermo_steps)
    seg = man["timings_s"]["segments"]
    assert len(seg) == 3 and man["timings_s"]["lammps"] == pytest.approx(
        sum(s["lammps_s"] for s in seg))
    # each resumed segment starts from its restart with the state the killed run had there
    for entry in man["resumed"]:
        step, log = entry["step"], out / entry["log"]
        earlier = [out / "log.lammps", *(out / e["log"] for e in man["resumed"]
                                        if e["segment"] < entry["segment"])]
        before = next(_thermo_at(lg, step, "c_kinetic") for lg in reversed(earlier)
                      if _has_step(lg, step))
        assert _thermo_at(log, step, "c_kinetic") == pytest.approx(before, rel=1e-9, abs=1e-18)
        cutoff = re.search(r"master list distance cutoff = (\S+)", log.read_text()).group(1)
        assert cutoff == re.search(r"master list distance cutoff = (\S+)",
                                   (out / "log.lammps").read_text()).group(1)
    if not same_builds:  # a chaotic specimen: bench/resume.py compares its cost with the spread
        return res
    # the neighbour search of the segment that ran to the end is an uninterrupted run's: the
    # same number of builds over the same steps
    last = out / man["resumed"][-1]["log"]
    start = man["resumed"][-1]["step"]
    seg, ref = parse_log(last).thermo[0], parse_log(uninterrupted.run_dir / "log.lammps").thermo[0]
    end = min(seg["Step"][-1], ref["Step"][-1])
    builds = [t["Nbuild"][t["Step"] == end][0] - t["Nbuild"][t["Step"] == start][0]
              for t in (seg, ref)]
    assert end - start >= 3000 and builds[0] == pytest.approx(builds[1], rel=0.05), builds
    return res


def _has_step(log: Path, step: int) -> bool:
    try:
        _thermo_at(log, step, "Step")
        return True
    except AssertionError:
        return False


@pytest.mark.engine
def test_mortar_cylinder_killed_twice_resumes_to_the_uninterrupted_peak(tmp_path):
    sets = [x for k, v in CYLINDER.items() for x in ("--set", f"{k}={v}")]
    ref = runner.run("uniaxial", CYLINDER, out=tmp_path / "ref", progress=False)
    man = _kill_resume_twice(tmp_path / "killed", sets)
    res = _check_joined(tmp_path / "killed", man, ref, same_builds=True)
    assert np.array_equal(res.curve()["step"], ref.curve()["step"])
    assert res["peak_stress_Pa"] == pytest.approx(ref["peak_stress_Pa"], rel=1e-3)


@pytest.mark.engine
def test_specimen_with_aggregates_resumes_its_rigid_bodies(tmp_path):
    spec = runner.run("specimen", SPECIMEN, out=tmp_path / "spec", progress=False)
    params = {"specimen": str(spec.run_dir), "rate_speedup": 1000.0, "restart_every": 1000}
    ref = runner.run("uniaxial", params, out=tmp_path / "ref", progress=False)
    sets = [x for k, v in params.items() for x in ("--set", f"{k}={v}")]
    man = _kill_resume_twice(tmp_path / "killed", sets, bodies=True)
    assert all(e.get("passed_over") == [] for e in man["resumed"]), man["resumed"]
    deck = (tmp_path / "killed" / "in.resume.1.lmp").read_text()
    assert "infile restart." in deck and ".bin.rigid" in deck
    _check_joined(tmp_path / "killed", man, ref, same_builds=False)
    # its peak is not compared with the uninterrupted run's here: a specimen with aggregates
    # is chaotic (a 1e-5 change of the time step moves this one's peak by 10-30 %); the resumed
    # peak against that spread is in bench/resume.py (bench/resume.json)


@pytest.mark.engine
def test_sigterm_ends_a_run_with_a_restart_and_marks_it_interrupted(tmp_path):
    out = tmp_path / "term"
    sets = [x for k, v in {**CYLINDER, "restart_every": 0}.items() for x in ("--set", f"{k}={v}")]
    proc = _cli("run", "uniaxial", "--out", str(out), *sets)
    deadline = time.time() + 120
    while not (out / "stress_strain.txt").exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 130
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted" and (out / "restart.stop.bin").is_file()
    assert not (out / "STOP").exists()
    res = runner.resume(out, progress=False)
    assert res.manifest["resumed"][0]["restart_file"] == "restart.stop.bin"
    assert res["post_peak_reached"]


def test_joined_curve_skips_a_missing_segment_and_never_doubles_the_restart_step(tmp_path):
    from lmpdem.scenes.uniaxial import joined_curve

    head = "# step strain stress_Pa broken_bonds"
    rows = lambda steps: "".join(f"{s} {s * 1e-6} {s * 1.0} 0\n" for s in steps)  # noqa: E731
    (tmp_path / "stress_strain.txt").write_text(f"{head}\n" + rows(range(0, 50, 10)))
    # segment 1 was killed before it printed: no file; segment 2 resumed from step 30 and, the
    # step falling on its print interval, printed it again
    (tmp_path / "stress_strain.2.txt").write_text(
        f"{head} (segment 2, from step 30)\n" + rows(range(30, 80, 10)))
    steps = joined_curve(tmp_path)[:, 0]
    assert steps.tolist() == [0, 10, 20, 30, 40, 50, 60, 70]
    assert joined_curve(tmp_path, upto_step=30)[:, 0].tolist() == [0, 10, 20, 30]


@pytest.mark.engine
def test_execute_resume_reruns_a_task_killed_before_its_first_restart(tmp_path):
    """A requeued batch task that was pre-empted before any restart starts again from step 0;
    a folder with resumed segments is not silently rerun by a plain execute."""
    rf = runner.write_deck("uniaxial", {**CYLINDER, "restart_every": 0}, out=tmp_path / "t")
    rf.update(status="running", run={"deck": "in.lmp"},
              process={"host": "elsewhere", "pid": 1, "started": "2026-01-01T00:00:00+0000"})
    res = runner.execute(rf.path, resume_ok=True, progress=False)
    assert res["peak_stress_Pa"] > 0 and res.manifest["status"] == "complete"
    again = runner.write_deck("uniaxial", CYLINDER, out=tmp_path / "r")
    again.update(resumed=[{"segment": 1, "step": 2000}])
    with pytest.raises(Exception, match="resumed segments"):
        runner.execute(again.path)


def test_a_run_begun_without_the_crack_dump_resumes_without_it(tmp_path):
    """A folder whose first segment wrote no crack dump (begun by an lmpdem without it, or with
    crack_dump off) resumes with no crack dump and no crack pictures, instead of a deck that
    reads bond files the folder never had and an analysis that looks for frames it never
    wrote; a folder with the dump resumes with it. No LAMMPS run."""
    from lmpdem.scenes import get_scene

    sc = get_scene("uniaxial")
    p = sc.Params.from_mapping({"diameter_m": 0.01, "height_m": 0.01})
    (tmp_path / "stress_strain.txt").write_text("# step strain stress_Pa broken_bonds\n"
                                                "0 0 0 0\n100 1e-5 1000 0\n200 2e-5 2000 0\n")
    point = sc.resume_point(tmp_path, "restart.a.bin", 200, 1)
    assert point["cracks"] is False
    prep = sc.prepare(p, resume=point)
    assert prep.derived["crack_every_steps"] == 0 and "cracks" not in prep.deck
    (tmp_path / "cracks.dump").write_text("")
    point = sc.resume_point(tmp_path, "restart.a.bin", 200, 1)
    prep = sc.prepare(p, resume=point)
    assert point["cracks"] is True and prep.derived["crack_every_steps"] > 0
    assert "cracks.1.dump" in prep.deck
