"""Batch scripts: golden files, bash syntax, a fake scheduler, and one real 2-rank run. PBS is
tested here only (no PBS server is packaged); SLURM also for real in tests/test_slurm.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from lmpdem.engine import launcher_command
from lmpdem.errors import EngineError, InputError, SchedulerError
from lmpdem.hpc import JobSpec, render_job, submit, write_job
from lmpdem.runlog import read_output

LMPDEM = [sys.executable, "-m", "lmpdem.cli"]



SPEC = dict(job_name="ac20", nodes=2, ntasks=8, walltime="1-02:00:00", partition="cpu,long",
            account="proj-1.a", modules=("gcc/12", "openmpi/4.1"))


@pytest.mark.parametrize("scheduler", ["slurm", "pbs"])
def test_scripts_match_golden_and_pass_bash_n(tmp_path, scheduler, golden):
    text = render_job(JobSpec(scheduler=scheduler, **SPEC), ["/scratch/r 1", "/scratch/r2"],
                      lmpdem="/opt/venv/bin/lmpdem", log_pattern="/scratch/job.out")
    golden(f"job_array.{scheduler}", text)
    f = tmp_path / "job.sh"
    f.write_text(text)
    subprocess.run(["bash", "-n", str(f)], check=True)
    assert "'/scratch/r 1'" in text and "cpu,long" in text and "proj-1.a" in text


def test_bad_job_values():
    # values no scheduler accepts are refused, not just quoted
    for key, value in (("partition", "cpu queue"), ("account", "proj$1"),
                       ("partition", "cpu; touch X")):
        with pytest.raises(InputError, match=f"{key} = "):
            JobSpec(**{key: value})
    with pytest.raises(InputError, match="walltime = '90 minutes'"):
        JobSpec(walltime="90 minutes")
    with pytest.raises(InputError, match="nodes = 4 is more than ntasks = 2"):
        JobSpec(nodes=4, ntasks=2)
    with pytest.raises(InputError, match="ntasks = 0"):
        JobSpec(ntasks=0)
    with pytest.raises(InputError, match="scheduler = 'lsf'"):
        JobSpec(scheduler="lsf")


def _fake_scheduler(bindir: Path, name: str, body: str) -> None:
    bindir.mkdir(exist_ok=True)
    exe = bindir / name
    exe.write_text("#!/bin/bash\n" + body)
    exe.chmod(0o755)


def test_fake_scheduler_accepts_and_refuses(tmp_path, monkeypatch):
    bindir = tmp_path / "bin"
    _fake_scheduler(bindir, "sbatch", 'echo "$@" > "$(dirname "$0")/args"\n'
                                      'echo "Submitted batch job 4242"\n')
    _fake_scheduler(bindir, "qsub", 'echo "qsub: Unknown queue" >&2; exit 170\n')
    monkeypatch.setenv("PATH", f"{bindir}:{os.environ['PATH']}")
    script = write_job(JobSpec(), [tmp_path], tmp_path)
    sub = submit(script, "slurm")
    assert sub.job_id == "4242" and (bindir / "args").read_text().strip() == str(script)
    with pytest.raises(SchedulerError, match="qsub refused .*exit 170.*Unknown queue"):
        submit(write_job(JobSpec(scheduler="pbs"), [tmp_path], tmp_path), "pbs")


def test_submit_passes_a_path_the_scheduler_can_open(tmp_path, monkeypatch):
    # sbatch runs in the script's folder (the job's working directory): a script path
    # relative to the caller's folder must reach it as a path that opens from there
    bindir = tmp_path / "bin"
    _fake_scheduler(bindir, "sbatch", '[ -f "$1" ] || { echo "sbatch: error: Unable to open '
                                      'file $1" >&2; exit 1; }\necho "Submitted batch job 7"\n')
    monkeypatch.setenv("PATH", f"{bindir}:{os.environ['PATH']}")
    write_job(JobSpec(), [tmp_path / "r"], tmp_path / "sw")
    monkeypatch.chdir(tmp_path)
    assert submit(Path("sw/job.slurm"), "slurm").job_id == "7"


def test_srun_asks_for_pmi2_unless_the_site_says(monkeypatch):
    monkeypatch.delenv("SLURM_MPI_TYPE", raising=False)
    assert launcher_command("srun", 2)[1:] == ["--mpi=pmi2", "-n", "2"]
    monkeypatch.setenv("SLURM_MPI_TYPE", "pmix")  # srun reads it itself
    assert launcher_command("srun", 2)[1:] == ["-n", "2"]


def test_ranks_that_are_not_one_mpi_world_are_an_error(tmp_path):
    # what `srun -n 2` without PMI leaves: two one-rank copies of the deck, one log
    (tmp_path / "in.lmp").write_text("run 10\n")
    (tmp_path / "log.lammps").write_text(
        "Per MPI rank memory allocation (min/avg/max) = 1 | 1 | 1 Mbytes\n   Step    KinEng\n"
        "         0   0\n        10   0\nLoop time of 0.01 on 1 procs for 10 steps with 1 atoms\n")
    with pytest.raises(EngineError, match=r"(?s)on 1 MPI rank\(s\), not the np = 2.*--mpi=pmi2"):
        read_output(tmp_path / "in.lmp", tmp_path, mode="mpiexec", np=2)
    assert read_output(tmp_path / "in.lmp", tmp_path, mode="mpiexec", np=1).np == 1
    # a deck run by hand and analysed afterwards (`lmpdem analyze`) ran on whatever it was given
    assert read_output(tmp_path / "in.lmp", tmp_path, mode="lmp", np=1).np == 1


def test_job_output_goes_beside_the_script(tmp_path):
    text = (write_job(JobSpec(), [tmp_path / "a" / "r1"], tmp_path / "job")).read_text()
    assert f"#SBATCH --output={tmp_path / 'job'}/lmpdem-%j.out" in text
    text = write_job(JobSpec(), [tmp_path / "a" / "r1", tmp_path / "b" / "r2"],
                     tmp_path / "job").read_text()
    assert f"#SBATCH --output={tmp_path / 'job'}/lmpdem-%A_%a.out" in text
    assert "#SBATCH --open-mode=append" in text


def test_no_scheduler_prints_the_command(tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path))
    sub = submit(write_job(JobSpec(), [tmp_path], tmp_path), "slurm")
    assert sub.job_id is None and sub.command[0] == "sbatch"


@pytest.mark.engine
@pytest.mark.mpi
def test_generated_script_runs_here_on_two_ranks(tmp_path):
    out = tmp_path / "job"
    r = subprocess.run([*LMPDEM, "submit", "pour", "--out", str(out), "--ntasks", "2",
                        "--launcher", "mpiexec", "--set", "n_spheres=600",
                        "--set", "diameter_m=0.01", "--dry-run"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    script = out / "job.slurm"
    run = subprocess.run(["bash", str(script)], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-2000:]
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "complete" and man["run"]["np"] == 2
    assert "mpiexec" in man["run"]["launcher"][0]
    res = json.loads((out / "result.json").read_text())["values"]
    assert 0.55 <= res["packing_fraction"] <= 0.64


def test_sweep_makes_one_folder_per_value_and_an_array(tmp_path):
    out = tmp_path / "sw"
    r = subprocess.run([*LMPDEM, "submit", "pour", "--out", str(out), "--sweep", "seed=1,2,3",
                        "--dry-run"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["seed-1", "seed-2", "seed-3"]
    text = (out / "job.slurm").read_text()
    assert "#SBATCH --array=0-2" in text
    st = subprocess.run([*LMPDEM, "status", str(out)], capture_output=True, text=True)
    assert st.stdout.count("incomplete") == 3


def test_execute_refuses_an_edited_deck(tmp_path):
    out = tmp_path / "e"
    subprocess.run([*LMPDEM, "deck", "pour", "--out", str(out)], check=True, capture_output=True)
    with open(out / "in.lmp", "a") as fh:
        fh.write("run 10\n")
    r = subprocess.run([*LMPDEM, "execute", str(out)], capture_output=True, text=True)
    assert r.returncode == 2 and "was edited" in r.stderr
