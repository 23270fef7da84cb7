"""Batch jobs for HPC clusters: SLURM and PBS scripts from templates, submission, job arrays.

*What* runs is a run folder written by :func:`lmpdem.runner.write_deck`; *how* it runs is a
:class:`JobSpec` (scheduler, nodes, tasks, walltime, partition, account, modules, launcher).
The script calls ``lmpdem execute RUN_DIR --np N --launcher srun|mpiexec``, so MPI comes from
the cluster's launcher and LAMMPS's own domain decomposition; several folders become one job
array. Rendering is pure; :func:`write_job` writes, :func:`submit` calls the scheduler.

Example:
    >>> spec = JobSpec(scheduler="slurm", ntasks=4, walltime="02:00:00")
    >>> "#SBATCH --ntasks=4" in render_job(spec, ["/scratch/r1"], lmpdem="/opt/venv/bin/lmpdem")
    True
"""

from __future__ import annotations

import logging
import re
import shutil
import subprocess
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import __version__
from .deck import render
from .errors import InputError, SchedulerError
from .params import Params, param
from .runfolder import write_atomic

log = logging.getLogger(__name__)

SUBMIT_COMMAND = {"slurm": "sbatch", "pbs": "qsub"}
SCRIPT_NAME = {"slurm": "job.slurm", "pbs": "job.pbs"}
_WALLTIME = re.compile(r"^(?:(\d+)-)?(\d{1,3}):(\d{2}):(\d{2})$")
#: what SLURM partitions/accounts and PBS queues/projects are named with (no spaces, quotes or
#: shell characters; SLURM takes a comma-separated list of partitions)
_NAME = re.compile(r"^[A-Za-z0-9_.\-]+(,[A-Za-z0-9_.\-]+)*$")


@dataclass(frozen=True)
class JobSpec(Params):
    scheduler: str = param("slurm", doc="batch system", choices=("slurm", "pbs"))
    job_name: str = param("lmpdem", doc="job name shown by the scheduler")
    nodes: int = param(1, doc="nodes", lo=1, hi=100_000)
    ntasks: int = param(1, doc="MPI ranks in all (LAMMPS domain decomposition)", lo=1,
                        hi=10_000_000)
    walltime: str = param("01:00:00", doc="wall-clock limit, HH:MM:SS or D-HH:MM:SS")
    partition: str = param("", doc="partition (SLURM) or queue (PBS); empty: the default")
    account: str = param("", doc="account or project to charge; empty: none")
    modules: tuple[str, ...] = param((), doc="environment modules to load before running")
    launcher: str = param("auto", doc="MPI launcher inside the job (auto: srun on SLURM, "
                          "mpiexec on PBS)", choices=("auto", "srun", "mpiexec"))

    @classmethod
    def from_mapping(cls, data: dict[str, Any], source: str | None = None) -> JobSpec:
        """As :meth:`Params.from_mapping`; a list of modules (a TOML array, repeated
        ``--module``) becomes the tuple the field holds."""
        data = dict(data)
        if isinstance(data.get("modules"), list):
            data["modules"] = tuple(data["modules"])
        return super().from_mapping(data, source)

    def __post_init__(self) -> None:
        super().__post_init__()
        m = _WALLTIME.match(self.walltime)
        if not m:
            raise InputError(f"walltime = {self.walltime!r} is not HH:MM:SS or D-HH:MM:SS.")
        days, hours, minutes, seconds = (int(g or 0) for g in m.groups())
        if minutes > 59 or seconds > 59 or (days and hours > 23):
            raise InputError(f"walltime = {self.walltime!r}: minutes and seconds must be 00-59"
                             f"{' and hours 00-23 after a day count' if days else ''}.")
        for key in ("partition", "account"):
            value = getattr(self, key)
            if value and not _NAME.match(value):
                raise InputError(f"{key} = {value!r} is not a name a scheduler accepts: letters, "
                                 "digits, '_', '.', '-' (comma-separated for several).")
        if self.nodes > self.ntasks:
            raise InputError(f"nodes = {self.nodes} is more than ntasks = {self.ntasks}; "
                             "allowed: nodes <= ntasks.")
        if not isinstance(self.modules, tuple) or not all(isinstance(m, str) for m in self.modules):
            raise InputError(f"modules = {self.modules!r} must be a list of module names.")
        if not self.job_name or any(c.isspace() for c in self.job_name):
            raise InputError(f"job_name = {self.job_name!r} must be one word.")


def _hours(walltime: str) -> str:
    """``D-HH:MM:SS`` as ``HH:MM:SS`` with hours past 24 (PBS has no day field)."""
    days, _, hms = walltime.rpartition("-")
    h, m, sec = hms.split(":")
    return f"{int(days or 0) * 24 + int(h):02d}:{m}:{sec}"


@dataclass(frozen=True)
class FollowUp:
    """A test run in the same job on the specimen the job's run folder built: its deck is
    written (``lmpdem deck SCENE --set specimen=RUN_DIR``) into ``RUN_DIR/../FOLDER``, then
    run with the job's ranks and launcher."""

    scene: str
    folder: str
    sets: tuple[str, ...] = ()


def render_job(spec: JobSpec, run_dirs: Sequence[str | Path], *, lmpdem: str | None = None,
               log_pattern: str | None = None, followup: FollowUp | None = None) -> str:
    """The batch script for ``run_dirs`` (one folder: a job; several: a job array). Pure."""
    if not run_dirs:
        raise InputError("a job needs at least one run folder.")
    runs = [str(Path(r).resolve()) for r in run_dirs]
    launcher = spec.launcher if spec.launcher != "auto" else (
        "srun" if spec.scheduler == "slurm" else "mpiexec")
    ctx = {**spec.to_dict(), "launcher": launcher, "runs": runs,
           "walltime_hours": _hours(spec.walltime), "lmpdem_version": __version__,
           "tasks_per_node": -(-spec.ntasks // spec.nodes), "last_index": len(runs) - 1,
           "lmpdem": lmpdem or str(Path(sys.executable).parent / "lmpdem"),
           "log_pattern": log_pattern or str(Path(runs[0]).parent / log_name(spec, len(runs))),
           "followup": followup}
    return render(f"batch/{spec.scheduler}.sh.j2", ctx)


def log_name(spec: JobSpec, n_runs: int) -> str:
    """The job's output file name: per array task on SLURM (``%A_%a``; a job that is no array
    has no ``%a``, which SLURM would print as 4294967294, so ``%j``); one file on PBS.

    Example:
        >>> log_name(JobSpec(), 3), log_name(JobSpec(), 1)
        ('lmpdem-%A_%a.out', 'lmpdem-%j.out')
    """
    if spec.scheduler == "pbs":
        return "lmpdem.out"
    return "lmpdem-%A_%a.out" if n_runs > 1 else "lmpdem-%j.out"


def write_job(spec: JobSpec, run_dirs: Sequence[str | Path], script_dir: str | Path,
              **kw: Any) -> Path:
    """Write the script into ``script_dir`` (atomically) and return its path; the job's output
    goes into the same folder unless ``log_pattern`` says where."""
    path = Path(script_dir) / SCRIPT_NAME[spec.scheduler]
    kw.setdefault("log_pattern", str(Path(script_dir).resolve() / log_name(spec, len(run_dirs))))
    write_atomic(path, render_job(spec, run_dirs, **kw))
    path.chmod(0o755)
    return path


@dataclass(frozen=True)
class Submission:
    """What :func:`submit` did: the job id, or the command to run where no scheduler is."""

    script: Path
    command: list[str]
    job_id: str | None


def submit(script: str | Path, scheduler: str) -> Submission:
    """Submit with ``sbatch``/``qsub`` when it is on PATH; otherwise say what to run.

    Raises:
        SchedulerError: the scheduler refused the job (its own message is quoted).
    """
    exe = SUBMIT_COMMAND[scheduler]
    # absolute: the scheduler runs in the script's folder (its working directory for the job),
    # where a path relative to the caller's folder names nothing
    script = Path(script).resolve()
    found = shutil.which(exe)
    if found is None:
        return Submission(script, [exe, str(script)], None)
    proc = subprocess.run([found, str(script)], capture_output=True, text=True,
                          cwd=script.parent, check=False)
    if proc.returncode != 0:
        said = (proc.stderr or proc.stdout).strip()
        raise SchedulerError(f"{exe} refused {script} (exit {proc.returncode}): {said}\n"
                             "  What to do: check the partition, account and walltime.")
    m = re.search(r"(\d+(?:\.[\w.-]+)?)", proc.stdout)
    job_id = m.group(1) if m else proc.stdout.strip()
    log.info("submitted %s as job %s", script, job_id)
    return Submission(script, [exe, str(script)], job_id)
