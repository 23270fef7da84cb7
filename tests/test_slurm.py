"""Batch jobs through a real SLURM (the ``slurm`` fixture, ``tests/slurm_cluster.py``): what a
user submits is accepted by ``sbatch``, runs as a job array with ``srun`` on 1 and 2 ranks,
ends ``complete`` with the result the same command gives locally, is read by ``lmpdem
status``; a cancelled task resumes from its restart when requeued; ``sacct`` shows each task's
exit code, non-zero for a task whose run failed."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.engine, pytest.mark.slurm]

LMPDEM = [sys.executable, "-m", "lmpdem.cli"]
#: a 10 mm mortar cylinder: 72 spheres; at rate_speedup 3000 about 1,900 steps, under a second
#: (two ranks of a 2-core machine that is busy with other work can take 10x that: MPI ranks wait
#: for each other's time slices, so the 2-rank runs are kept shortest)
TINY = ["--set", "diameter_m=0.01", "--set", "height_m=0.01", "--set", "fill_diameter_m=0.002"]
#: a 30 mm AC-16 specimen (about 3 s to build) and a short test on it
SPECIMEN = ["--set-specimen", "specimen_diameter_m=0.03", "--set-specimen",
            "specimen_height_m=0.03", "--set-specimen", "column_height_m=0.075",
            "--set-specimen", "hold_max_time_s=0.01"]
FAST = ["--set", "rate_speedup=10000", "--set", "strain_max=0.004"]


def _lmpdem(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    r = subprocess.run([*LMPDEM, *args], capture_output=True, text=True, cwd=cwd)
    assert r.returncode == 0, f"lmpdem {' '.join(args)}:\n{r.stdout}\n{r.stderr[-3000:]}"
    return r


def _job_id(stdout: str) -> str:
    m = re.search(r"submitted job (\d+)", stdout) or re.search(r"Submitted batch job (\d+)",
                                                                stdout)
    assert m, stdout
    return m.group(1)


def _values(folder: Path) -> dict:
    return json.loads((folder / "result.json").read_text())["values"]


def _check_ran_under_srun(folder: Path, ranks: int) -> None:
    man = json.loads((folder / "manifest.json").read_text())
    assert man["status"] == "complete", (folder, man["status"])
    assert man["run"]["np"] == ranks and Path(man["run"]["launcher"][0]).name == "srun"
    # LAMMPS itself saw one MPI world of `ranks` ranks (not `ranks` one-rank copies)
    # (a killed segment's log ends before its first "Loop time" line: the union over logs)
    logs = [folder / "log.lammps", *sorted(folder.glob("log.resume.*.lammps")),
            *sorted(folder.glob("fill/log.lammps"))]
    procs = {n for log in logs
             for n in re.findall(r"^Loop time of \S+ on (\d+) procs", log.read_text(), re.M)}
    assert procs == {str(ranks)}, (folder, procs)


def _check_accounting(slurm, tasks: dict[int, dict[str, str]], codes: dict[int, str]) -> None:
    """scontrol and sacct agree on each task's end and exit code (``code:signal``)."""
    acct = slurm.sacct([t["JobId"] for t in tasks.values()])
    for i, t in tasks.items():
        want = ("COMPLETED" if codes[i] == "0:0" else "FAILED", codes[i])
        assert (t["JobState"], t["ExitCode"]) == want, (i, t)
        assert acct[t["JobId"]] == want, (i, acct)


@pytest.mark.parametrize("ranks", [1, 2])
def test_submit_sweep_runs_as_an_array_like_locally(slurm, tmp_path, ranks):
    # a relative --out, as typed at a prompt
    r = _lmpdem("submit", "uniaxial", "--out", "sw", "--sweep", "rate_speedup=3000,5000", *TINY,
                "--ntasks", str(ranks), "--walltime", "00:05:00", cwd=tmp_path)
    job = _job_id(r.stdout)
    tasks = slurm.wait(job)
    assert sorted(tasks) == [0, 1]
    _check_accounting(slurm, tasks, {0: "0:0", 1: "0:0"})
    for i, v in enumerate((3000, 5000)):
        folder = tmp_path / "sw" / f"rate_speedup-{v}"
        _check_ran_under_srun(folder, ranks)
        assert (tmp_path / "sw" / f"lmpdem-{job}_{i}.out").is_file()
        _lmpdem("run", "uniaxial", "--out", f"local-{v}", "--set", f"rate_speedup={v}", *TINY,
                "--np", str(ranks), cwd=tmp_path)
        assert _values(folder) == _values(tmp_path / f"local-{v}")
    st = _lmpdem("status", "sw", cwd=tmp_path).stdout.splitlines()
    assert len(st) == 2 and all(" complete " in line for line in st), st


# 1 rank: two seeds, an array whose tasks run side by side; 2 ranks: one seed, a single job
@pytest.mark.parametrize("ranks,seeds", [(1, 2), (2, 1)])
def test_study_specimens_job_builds_then_tests_like_locally(slurm, tmp_path, ranks, seeds):
    (tmp_path / "job.toml").write_text(f'scheduler = "slurm"\nntasks = {ranks}\n'
                                       'walltime = "00:10:00"\n')
    study = ["study", "specimens", "--vary", "gradation=AC-16", "--seeds", str(seeds),
             *SPECIMEN, *FAST]
    r = _lmpdem(*study, "--out", "st", "--write-only", "--job", "job.toml", cwd=tmp_path)
    cmd = re.search(r"submit it with: (sbatch \S+);", r.stdout)
    assert cmd, r.stdout
    sub = slurm.run(*cmd.group(1).split(), cwd=tmp_path)
    job = _job_id(sub.stdout)
    tasks = slurm.wait(job)
    assert sorted(tasks) == list(range(seeds))
    _check_accounting(slurm, tasks, dict.fromkeys(range(seeds), "0:0"))
    log = f"lmpdem-{job}_0.out" if seeds > 1 else f"lmpdem-{job}.out"
    assert (tmp_path / "st" / log).is_file(), sorted(p.name for p in (tmp_path / "st").iterdir())
    _lmpdem(*study, "--out", "local", "--np", str(ranks), "--no-progress", cwd=tmp_path)
    points = sorted(p.name for p in (tmp_path / "st").iterdir() if p.is_dir())
    assert points == [f"gradation-AC-16_seed-{k}" for k in range(1, seeds + 1)]
    for p in points:
        for scene in ("specimen", "uniaxial"):
            _check_ran_under_srun(tmp_path / "st" / p / scene, ranks)
        assert _values(tmp_path / "st" / p / "uniaxial") == \
            _values(tmp_path / "local" / p / "uniaxial")
    st = _lmpdem("status", "st", cwd=tmp_path).stdout.splitlines()
    assert len(st) == 2 * seeds and all(" complete " in line for line in st), st
    summary = _lmpdem(*study, "--out", "st", "--summarize-only", cwd=tmp_path).stdout
    assert "gradation=AC-16" in summary


def test_a_failing_task_exits_non_zero_in_sacct(slurm, tmp_path):
    # 1e-4 s is 200x the stable step: that run blows up, the other one completes (a step above
    # the critical step is refused before the run unless above_critical_step is set)
    r = _lmpdem("submit", "uniaxial", "--out", "f", "--sweep", "timestep_s=5e-7,1e-4", *TINY,
                "--set", "above_critical_step=true", "--walltime", "00:05:00", cwd=tmp_path)
    job = _job_id(r.stdout)
    tasks = slurm.wait(job)
    _check_accounting(slurm, tasks, {0: "0:0", 1: "2:0"})
    out = (tmp_path / "f" / f"lmpdem-{job}_1.out").read_text()
    assert "LAMMPS failed at in.lmp" in out and "blowup" in out, out
    st = _lmpdem("status", "f", cwd=tmp_path).stdout
    assert re.search(r"timestep_s-5e-07 +uniaxial +complete", st), st
    assert re.search(r"timestep_s-0.0001 +uniaxial +failed", st), st


def test_cancelled_task_resumes_from_its_restart_when_requeued(slurm, tmp_path):
    """scancel mid-run, scontrol requeue: the task resumes; a second submission of the same
    script then leaves every complete folder alone."""
    # a test of ~90,000 steps with a restart every 10,000 (about 4 s); the other task is short
    r = _lmpdem("submit", "uniaxial", "--out", "rq", "--sweep", "rate_speedup=60,3000", *TINY,
                "--set", "restart_every=10000", "--walltime", "00:05:00", cwd=tmp_path)
    job = _job_id(r.stdout)
    folder = tmp_path / "rq" / "rate_speedup-60"
    deadline = time.monotonic() + 600  # a safety net: a busy machine is slow
    while not list(folder.glob("restart.*.bin")):
        assert time.monotonic() < deadline, slurm.tasks(job)
        time.sleep(0.2)
    slurm.run("scancel", f"{job}_0")
    first = slurm.wait(f"{job}_0")[0]
    assert first["JobState"] == "CANCELLED", first
    st = _lmpdem("status", "rq", cwd=tmp_path).stdout
    assert re.search(r"rate_speedup-60 +uniaxial +interrupted", st), st
    # the scheduler's requeue (a node loss or preemption does the same); a requeued job is
    # held back ~2 minutes by SLURM: start it now
    slurm.run("scontrol", "requeue", f"{job}_0")
    slurm.run("scontrol", "update", f"jobid={job}_0", "StartTime=now")
    tasks = slurm.wait(job)
    assert tasks[0]["Restarts"] == "1", tasks[0]
    _check_accounting(slurm, tasks, {0: "0:0", 1: "0:0"})
    man = json.loads((folder / "manifest.json").read_text())
    assert man["status"] == "complete" and len(man["resumed"]) == 1, man.get("resumed")
    _check_ran_under_srun(folder, 1)
    assert (folder / "log.resume.1.lammps").is_file()
    # the first attempt's log is kept beside the second's
    log = (tmp_path / "rq" / f"lmpdem-{job}_0.out").read_text()
    assert "CANCELLED" in log and "uniaxial complete" in log, log
    # the same script submitted again leaves both complete folders as they are
    done = {p: _values(p) for p in (folder, tmp_path / "rq" / "rate_speedup-3000")}
    again = slurm.wait(_job_id(slurm.run("sbatch", "rq/job.slurm", cwd=tmp_path).stdout))
    _check_accounting(slurm, again, {0: "0:0", 1: "0:0"})
    assert {p: _values(p) for p in done} == done
    assert len(json.loads((folder / "manifest.json").read_text())["resumed"]) == 1
    # and the joined test ends where an uninterrupted one does (granular contacts do not
    # restart bit for bit: within 1 %)
    _lmpdem("run", "uniaxial", "--out", "whole", "--set", "rate_speedup=60", *TINY,
            cwd=tmp_path)
    got, want = _values(folder), _values(tmp_path / "whole")
    assert got["post_peak_reached"] and want["post_peak_reached"]
    assert got["peak_stress_Pa"] == pytest.approx(want["peak_stress_Pa"], rel=0.01)
