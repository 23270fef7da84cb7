"""The uniaxial compression scene on the built-in mortar cylinder (real LAMMPS, small)."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from lmpdem import cracks, runner
from lmpdem.errors import InputError, RunFolderError
from lmpdem.logparse import read_dump_frames
from lmpdem.scenes import get_scene
from lmpdem.scenes.uniaxial import UniaxialParams, read_curve, rigid_file_step, summarize_curve
from lmpdem.specimen.datafile import atoms_table, bonds_table

# the mortar-only cylinder is rate-converged at 1000 (bench/errortime.json: -0.03 % against 100)
SMALL = {"diameter_m": 0.02, "height_m": 0.02, "rate_speedup": 1000.0}



def test_golden_decks_fresh_and_resume(golden):
    sc = get_scene("uniaxial")
    p = UniaxialParams(**SMALL, restart_every=1000)
    golden("uniaxial_small.lmp", sc.prepare(p).deck)
    resume = sc.prepare(p, resume={"restart_file": "restart.a.bin", "step": 3000,
                                   "peak_Pa": 1.5e5, "segment": 1}).deck
    golden("uniaxial_small_resume.lmp", resume)
    assert "read_restart    restart.a.bin" in resume and "read_data" not in resume
    assert "bond_style" not in resume  # bond style and per-bond state come from the restart


@pytest.mark.parametrize("model", ["method", "hertz"])
def test_a_step_above_the_critical_step_is_refused_with_the_numbers(model):
    sc = get_scene("uniaxial")
    ok = sc.prepare(UniaxialParams(**SMALL, contact_model=model))
    bound = min(lim.bound_s for lim in ok.timestep.limits)
    assert ok.derived["timestep_used_s"] < bound
    with pytest.raises(InputError, match="above the critical step") as exc:
        sc.prepare(UniaxialParams(**SMALL, contact_model=model, timestep_s=1.01 * bound))
    assert f"{bound:.4g}" in str(exc.value) and "lower timestep_factor" in str(exc.value)
    sc.prepare(UniaxialParams(**SMALL, contact_model=model, timestep_s=0.99 * bound))


def _commands(deck: str) -> list[str]:
    return [" ".join(ln.split("#", 1)[0].split()) for ln in deck.splitlines()
            if ln.split("#", 1)[0].strip()]


@pytest.mark.parametrize("specimen", ["cylinder", "bodies"])
def test_resume_deck_sets_up_what_the_first_segment_had(specimen, tmp_path):
    """Command by command, a resumed segment's deck is the first one's except what the restart
    itself restores (the atoms and bonds, the platen groups) and what names the segment: the
    same units, communication and neighbour settings, pair style, time step, fixes, computes and
    outputs; rigid bodies from the state file written beside the restart."""
    sc = get_scene("uniaxial")
    p = UniaxialParams(**SMALL, restart_every=1000)
    if specimen == "bodies":
        spec = runner.run("specimen", {"gradation": "AC-16", "specimen_diameter_m": 0.03,
                                       "specimen_height_m": 0.03, "column_height_m": 0.06,
                                       "hold_max_time_s": 0.01, "seed": 2},
                          out=tmp_path / "spec", progress=False)
        p = UniaxialParams(specimen=str(spec.run_dir), rate_speedup=1000.0, restart_every=1000)
    point = {"restart_file": "restart.a.bin", "step": 3000, "peak_Pa": 1.5e5, "segment": 2,
             "rigid_file": "restart.a.bin.rigid"}
    fresh, resumed = _commands(sc.prepare(p).deck), _commands(sc.prepare(p, resume=point).deck)
    restored = ("read_data", "set type", "region near_", "group near_", "group top_",
                "group bottom_", "bond_style", "bond_coeff")
    only_fresh = [c for c in fresh if c not in resumed]
    only_resumed = [c for c in resumed if c not in fresh]
    # its own curve file and crack dump; the running peak so far
    segment = ("fix curve", "variable peak ", "dump cracks")
    assert all(c.startswith(restored) for c in only_fresh if "fix bodies" not in c
               and not c.startswith(segment)), only_fresh
    assert only_resumed[0] == "read_restart restart.a.bin"
    assert [c for c in only_resumed[1:] if not c.startswith(segment)] == (
        ["fix bodies aggregate rigid molecule reinit no infile restart.a.bin.rigid"]
        if specimen == "bodies" else [])
    assert "stress_strain.2.txt" in next(c for c in only_resumed if c.startswith("fix curve"))
    for must in ("pair_style granular", "comm_modify vel yes", "neighbor", "neigh_modify",
                 "timestep", "special_bonds"):
        assert [c for c in fresh if c.startswith(must)] == \
            [c for c in resumed if c.startswith(must)], must


def _rigid_state(step: int, bodies: int) -> str:
    """A ``fix rigid`` state file as LAMMPS writes it beside a restart."""
    rows = "".join(f"{i} " + " ".join(f"{0.1 * i + k:.16e}" for k in range(16)) + " 0 0 0\n"
                   for i in range(1, bodies + 1))
    return (f"# fix rigid mass, COM, inertia tensor info for {bodies} bodies on timestep "
            f"{step}\n\n{bodies}\n{rows}")


def test_a_bodies_file_cut_short_is_not_of_any_step(tmp_path):
    """A kill while LAMMPS writes ``<restart>.rigid`` leaves its header whole and its bodies
    short: it names no step, so the resume passes that restart over for an older one."""
    whole = _rigid_state(8000, 20)
    f = tmp_path / "restart.a.bin.rigid"
    f.write_text(whole)
    assert rigid_file_step(f) == 8000
    for cut in (len(whole) // 3, whole.rindex("\n", 0, len(whole) - 1) + 1, len(whole) - 5,
                len(whole) - 1):
        f.write_text(whole[:cut])
        assert rigid_file_step(f) is None, cut
    f.write_bytes(b"\xff\xfe garbage")
    assert rigid_file_step(f) is None
    assert rigid_file_step(tmp_path / "missing.rigid") is None
    # the resume point of a folder with bodies refuses it, naming the file
    (tmp_path / "bodies.infile").write_text("")
    f.write_text(whole[: len(whole) // 2])
    with pytest.raises(RunFolderError, match=r"restart\.a\.bin\.rigid is missing"):
        get_scene("uniaxial").resume_point(tmp_path, "restart.a.bin", 8000, 1)
    f.write_text(_rigid_state(7000, 20))
    with pytest.raises(RunFolderError, match="of step 7000, not of the restart's step 8000"):
        get_scene("uniaxial").resume_point(tmp_path, "restart.a.bin", 8000, 1)


def test_summary_of_a_known_curve():
    strain = np.linspace(0, 0.01, 101)
    stress = np.where(strain <= 0.005, 2e8 * strain, 1e6 - 4e8 * (strain - 0.005))
    curve = np.column_stack([np.arange(101), strain, stress, np.zeros(101)])
    s = summarize_curve(curve, 0.8)
    assert s["peak_stress_Pa"] == pytest.approx(1e6) and s["strain_at_peak"] == pytest.approx(0.005)
    assert s["initial_modulus_Pa"] == pytest.approx(2e8, rel=1e-9) and s["post_peak_reached"]


@pytest.mark.parametrize("kw, words", [
    ({"rate_speedup": 0.0}, ["rate_speedup = 0.0", "[1, 1e+07]"]),
    ({"platen_speed_lab_m_s": -1e-5}, ["platen_speed_lab_m_s = -1e-05"]),
    ({"fill_diameter_m": 0.01, **SMALL}, ["fill_diameter_m = 0.01", "too large"]),
])
def test_bad_input_before_any_run(tmp_path, kw, words):
    with pytest.raises(InputError) as ei:
        runner.run("uniaxial", kw, out=tmp_path / "x")
    for w in words:
        assert w in str(ei.value)
    assert not (tmp_path / "x").exists()


def test_missing_or_incomplete_specimen(tmp_path):
    with pytest.raises(RunFolderError, match="does not exist"):
        runner.run("uniaxial", {"specimen": str(tmp_path / "nope")}, out=tmp_path / "a")
    spec = tmp_path / "spec"
    spec.mkdir()
    (spec / "manifest.json").write_text(json.dumps({"status": "running"}))
    with pytest.raises(RunFolderError, match="not complete"):
        runner.run("uniaxial", {"specimen": str(spec)}, out=tmp_path / "b")
    assert not (tmp_path / "a").exists() and not (tmp_path / "b").exists()


@pytest.fixture(scope="module")
def compressed(tmp_path_factory):
    return runner.run("uniaxial", SMALL, out=tmp_path_factory.mktemp("uni") / "run")


@pytest.mark.engine
def test_compression_to_post_peak(compressed):
    r = compressed
    assert r["post_peak_reached"] and r["final_stress_Pa"] < 0.8 * r["peak_stress_Pa"]
    assert 0 < r["strain_at_peak"] < 0.05 and r["initial_modulus_Pa"] > 0
    assert r["broken_bonds_final"] > r["broken_bonds_at_peak"] >= 0
    assert r["quasi_static"] and r["inertial_number"] < 1e-3
    for f in ("stress_strain.csv", "stress_strain.png", "stress_strain.txt"):
        assert (r.run_dir / f).stat().st_size > 0
    curve = read_curve(r.run_dir / "stress_strain.txt")
    assert curve[-1, 2] == pytest.approx(r["final_stress_Pa"])


@pytest.mark.engine
def test_deck_alone_with_lmp_gives_the_same_curve(compressed, lmp_bin, tmp_path):
    """The deck and the files it names run alone under `lmp`: the same curve; and (a line
    added after the run writes every sphere's bonds at the end) the crack dump's last frame
    holds exactly the spheres whose bond count fell, by the count of each kind lost."""
    for f in ("in.lmp", "specimen.data", "specimen.json", "bonds0.mortar_mortar.atom",
              "bonds0.aggregate_mortar.atom"):
        shutil.copy(compressed.run_dir / f, tmp_path / f)
    deck = (tmp_path / "in.lmp").read_text()
    (tmp_path / "in.lmp").write_text(
        deck + "write_dump all custom final_nbond.dump id c_nbond_mm c_nbond_am\n")
    subprocess.run([lmp_bin, "-in", "in.lmp"], cwd=tmp_path, check=True, capture_output=True)
    a = np.loadtxt(compressed.run_dir / "stress_strain.txt")
    b = np.loadtxt(tmp_path / "stress_strain.txt")
    assert np.array_equal(a, b)
    step, cols, final = read_dump_frames(tmp_path / "final_nbond.dump")[0]
    final = final[np.argsort(final[:, 0])]
    data = (tmp_path / "specimen.data").read_text()
    ids, bonds = atoms_table(data)[:, 0].astype(int), bonds_table(data)
    lost = {}
    for k, (kind, btype, _) in enumerate(cracks.KINDS):
        start = np.bincount(bonds[bonds[:, 1] == btype][:, 2:].ravel(), minlength=ids.max() + 1)
        lost[kind] = start[final[:, 0].astype(int)] - final[:, 1 + k].astype(int)
    mask = (lost["mortar_mortar"] + lost["aggregate_mortar"]) > 0
    fell = final[:, 0].astype(int)[mask]
    last = cracks.read_frames(tmp_path / cracks.DUMP)[-1]
    assert last.step == step == int(a[-1, 0])
    order = np.argsort(last.ids)
    assert np.array_equal(last.ids[order], fell) and len(fell) > 0
    for kind in lost:
        assert np.array_equal(last.lost[kind][order], lost[kind][mask])


@pytest.mark.engine
def test_the_crack_dump_changes_nothing_of_the_run(compressed, tmp_path):
    """With the crack dump off the thermo output is the same bit for bit (all but the cpu
    column) and so is the curve."""
    off = runner.run("uniaxial", {**SMALL, "crack_dump": False}, out=tmp_path / "off",
                     progress=False)
    on_t, off_t = compressed.thermo(), off.thermo()
    assert len(on_t) == len(off_t)
    for a, b in zip(on_t, off_t, strict=True):
        cols = [c for c in a if c != "CPU"]
        assert cols == [c for c in b if c != "CPU"] and len(cols) > 5
        for c in cols:
            assert np.array_equal(a[c], b[c]), c
    assert np.array_equal(np.loadtxt(compressed.run_dir / "stress_strain.txt"),
                          np.loadtxt(off.run_dir / "stress_strain.txt"))
    assert not (off.run_dir / "cracks.dump").exists() and "cracks" not in off.values
    assert "dump" not in (off.run_dir / "in.lmp").read_text()


@pytest.mark.engine
def test_crack_pictures_at_the_peak_and_the_end(compressed):
    """The figures and the final dump are written; each frame's lost bonds are twice the
    curve's broken bonds at its step; every sphere's breakage strain is that of the first
    frame it is in, so they rise with the frame order."""
    r = compressed
    for f in ("crack_peak.png", "crack_end.png", "cracks.dump", "cracks_final.dump"):
        assert (r.run_dir / f).stat().st_size > 0, f
    c = r["cracks"]
    assert c["peak"]["step"] <= c["end"]["step"] == r["steps"]
    assert sum(c["end"]["broken_bonds"].values()) == r["broken_bonds_final"]
    assert sum(c["peak"]["broken_bonds"].values()) == r["broken_bonds_at_peak"]
    frames = cracks.read_frames(r.run_dir / cracks.DUMP)
    curve = read_curve(r.run_dir / "stress_strain.txt")
    broken = dict(zip(curve[:, 0].astype(int), curve[:, 3].astype(int), strict=True))
    assert [f.step for f in frames] == sorted({f.step for f in frames})
    for f in frames:
        if f.step in broken:
            assert sum(cracks.broken_bonds(f).values()) == broken[f.step]
    first = cracks.first_loss(frames, curve[:, 0], curve[:, 1])["mortar_mortar"]
    seen: list[int] = []
    for f in frames:
        seen += [int(i) for i in f.ids if int(i) not in seen]
    at = [first[i] for i in seen]
    assert at == sorted(at) and 0 < at[0] <= r["final_strain"]
    _, cols, final = read_dump_frames(r.run_dir / cracks.FINAL)[0]
    assert cols[-2:] == ["strain_mm", "strain_am"] and len(final) == len(frames[-1].ids)


@pytest.mark.engine
def test_a_deck_run_under_plain_lmp_is_finished_by_analyze(compressed, lmp_bin, tmp_path):
    """`lmpdem deck` + `lmp -in in.lmp` + `lmpdem analyze`: the folder ends complete with the
    result lmpdem's own run gives; before the deck has run, analyze refuses and says what to do."""
    out = tmp_path / "plain"
    rf = runner.write_deck("uniaxial", SMALL, out=out)
    with pytest.raises(RunFolderError, match="lmp -in in.lmp"):
        runner.finish(out)
    subprocess.run([lmp_bin, "-in", "in.lmp"], cwd=out, check=True, capture_output=True)
    r = subprocess.run([sys.executable, "-m", "lmpdem.cli", "analyze", str(out)],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    res = runner.Result.load(rf.path)
    assert res["peak_stress_Pa"] == compressed["peak_stress_Pa"]
    assert (out / "stress_strain.csv").is_file() and (out / "stress_strain.png").is_file()
    shown = subprocess.run([sys.executable, "-m", "lmpdem.cli", "show", str(out)],
                           capture_output=True, text=True)
    assert shown.returncode == 0


@pytest.mark.engine
@pytest.mark.mpi
def test_one_and_two_ranks_same_peak(compressed, tmp_path):
    two = runner.run("uniaxial", SMALL, out=tmp_path / "np2", np=2)
    # bonds are summed in a rank-independent frame; contact sums change order with the
    # decomposition (round-off), which a brittle failure could amplify: 0.1 % is stated
    assert two["peak_stress_Pa"] == pytest.approx(compressed["peak_stress_Pa"], rel=1e-3)
    assert two["strain_at_peak"] == pytest.approx(compressed["strain_at_peak"], rel=1e-3)


@pytest.mark.engine
def test_killed_run_resumes_to_the_same_result(compressed, tmp_path):
    out = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-m", "lmpdem.cli", "run", "uniaxial", "--out",
                             str(out), "--set", "diameter_m=0.02", "--set", "height_m=0.02",
                             "--set", "rate_speedup=1000", "--set", "restart_every=1000"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while not (out / "restart.b.bin").exists() and proc.poll() is None and time.time() < deadline:
        time.sleep(0.05)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert json.loads((out / "manifest.json").read_text())["status"] == "running"
    r = subprocess.run([sys.executable, "-m", "lmpdem.cli", "run", "uniaxial", "--out", str(out),
                        "--resume"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr[-2000:]
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and man["resumed"][0]["step"] > 0
    res = json.loads((out / "result.json").read_text())["values"]
    # granular contacts do not restart bit for bit: 0.1 % on the peak is the stated tolerance
    assert res["peak_stress_Pa"] == pytest.approx(compressed["peak_stress_Pa"], rel=1e-3)
    assert res["steps"] == compressed["steps"]
    assert (out / "in.lmp").exists() and (out / "log.lammps").exists()


def test_resume_refuses_without_restarts(tmp_path):
    rf = runner.write_deck("uniaxial", SMALL, out=tmp_path / "d")
    with pytest.raises(RunFolderError, match="no readable restart file"):
        runner.resume(rf.path)


@pytest.mark.engine
def test_resume_of_a_complete_run_changes_nothing(compressed):
    before = (compressed.run_dir / "manifest.json").read_text()
    again = runner.resume(compressed.run_dir)
    assert again.values == compressed.values
    assert (compressed.run_dir / "manifest.json").read_text() == before


@pytest.mark.engine
def test_a_run_that_blows_up_is_stopped_by_the_energy_guard(tmp_path):
    """10x the stable step: the kinetic energy outgrows the platen's work within the first
    check, LAMMPS stops (fix halt), the error says what to change, the folder is failed."""
    from lmpdem.errors import EngineError

    tiny = {"diameter_m": 0.01, "height_m": 0.01, "fill_diameter_m": 0.002,
            "strain_max": 0.004}
    stable = runner.run("uniaxial", tiny, out=tmp_path / "ok", progress=False)
    assert stable.values["post_peak_reached"] in (True, False)  # ran to its own stop
    with pytest.raises(EngineError, match="blew up") as err:
        runner.run("uniaxial", {**tiny, "timestep_s": 10 * stable.values["timestep_s"],
                                    "above_critical_step": True},
                   out=tmp_path / "bad", progress=False)
    assert "blowup" in str(err.value) and "time step" in str(err.value)
    man = json.loads((tmp_path / "bad" / "manifest.json").read_text())
    assert man["status"] == "failed"
