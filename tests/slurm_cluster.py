"""A real single-node SLURM on this machine for the batch-job tests (the ``slurm`` fixture).

Debian's ``slurm-wlm`` and ``munge`` daemons are started from a configuration written into a
temporary folder: ``munged`` with a fresh key and its own socket, ``slurmctld`` and ``slurmd``
on free localhost ports, one node of 2 CPUs in one partition. Nothing under ``/etc`` is read or
changed: the clients (``sbatch``, ``srun``, ``squeue``, ``scontrol``, ``sacct``) find the
configuration through ``SLURM_CONF``, which :meth:`SlurmCluster.start` puts into this process's
environment (so ``lmpdem submit`` and every job it submits see it, as on a cluster).

``MpiDefault`` is left at SLURM's own default (``none``), as on many clusters: a launcher that
relies on the site's default instead of asking for PMI would start N one-rank copies.

No ``slurmdbd`` (it needs a database server): job accounting goes to a text file
(``JobCompType=jobcomp/filetxt``), which ``sacct --completion`` reads.

Stopping cancels every job, waits for it to end, then stops the daemons it started (SIGTERM,
then SIGKILL) and checks that no ``slurmstepd`` of its jobs is left. The daemons also get a
SIGTERM if the test process dies without its teardown (``PR_SET_PDEATHSIG``).
"""

from __future__ import annotations

import os
import pwd
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

PACKAGES = "slurm-wlm munge"
DAEMONS = ("munged", "mungekey", "slurmctld", "slurmd", "slurmstepd")
CLIENTS = ("sbatch", "srun", "squeue", "scontrol", "scancel", "sacct")
SBIN = ("/usr/sbin", "/sbin")


def missing() -> str | None:
    """Why the cluster cannot start here (one line), or None."""
    path = os.pathsep.join([os.environ.get("PATH", ""), *SBIN])
    lacking = [e for e in (*DAEMONS, *CLIENTS) if shutil.which(e, path=path) is None]
    if lacking:
        return (f"SLURM tests need Debian's {PACKAGES} (missing {', '.join(lacking)}); "
                f"install with: apt-get install -y {PACKAGES}")
    if os.geteuid() != 0:
        return "SLURM tests need root (slurmd starts each job as its user); run them as root"
    return None


def _die_with_parent() -> None:
    """In a daemon before it starts: SIGTERM it when the process that started it ends (a test
    session killed before its teardown leaves no daemon behind)."""
    import ctypes

    PR_SET_PDEATHSIG = 1
    ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class SlurmCluster:
    """``slurmctld`` + ``slurmd`` (+ ``munged``) on localhost, configured under ``root``."""

    def __init__(self, root: Path, cpus: int = 2) -> None:
        self.root = root
        self.cpus = cpus
        self.node = socket.gethostname().split(".")[0]
        self.conf = root / "slurm.conf"
        self.jobcomp = root / "jobcomp.txt"
        self.procs: dict[str, subprocess.Popen[bytes]] = {}
        self._sbin = os.pathsep.join([*SBIN, os.environ.get("PATH", "")])
        self._old_conf = os.environ.get("SLURM_CONF")

    # ---- setup -----------------------------------------------------------------------------
    def _exe(self, name: str) -> str:
        found = shutil.which(name, path=self._sbin)
        assert found, name
        return found

    def _write_config(self) -> None:
        r = self.root
        for d in ("munge", "state", "spool", "log"):
            (r / d).mkdir(mode=0o700, exist_ok=True)
        # munged wants its socket folder reachable by the users whose jobs authenticate
        (r / "munge").chmod(0o755)
        r.chmod(0o755)
        subprocess.run([self._exe("mungekey"), "--create", f"--keyfile={r / 'munge/munge.key'}"],
                       check=True, capture_output=True)
        user = pwd.getpwuid(os.geteuid()).pw_name
        lines = [
            "ClusterName=lmpdemtest",
            f"SlurmctldHost={self.node}(127.0.0.1)",
            f"SlurmctldPort={_free_port()}",
            f"SlurmdPort={_free_port()}",
            f"SlurmUser={user}",
            "AuthType=auth/munge",
            "CredType=cred/munge",
            f"AuthInfo=socket={r / 'munge/munge.socket'}",
            f"StateSaveLocation={r / 'state'}",
            f"SlurmdSpoolDir={r / 'spool'}",
            f"SlurmctldPidFile={r / 'slurmctld.pid'}",
            f"SlurmdPidFile={r / 'slurmd.pid'}",
            f"SlurmctldLogFile={r / 'log/slurmctld.log'}",
            f"SlurmdLogFile={r / 'log/slurmd.log'}",
            # no cgroups in a container: track processes by parentage, bind nothing
            "ProctrackType=proctrack/linuxproc",
            "TaskPlugin=task/none",
            "JobAcctGatherType=jobacct_gather/none",
            "AccountingStorageType=accounting_storage/none",
            "JobCompType=jobcomp/filetxt",
            f"JobCompLoc={self.jobcomp}",
            "SchedulerType=sched/backfill",
            "SelectType=select/cons_tres",
            "SelectTypeParameters=CR_CPU",
            "SlurmdParameters=config_overrides",
            "ReturnToService=2",
            "MinJobAge=3600",  # keep finished jobs in scontrol, to map array tasks to job ids
            "KillWait=10",
            "MailProg=/bin/true",
            f"NodeName={self.node} NodeAddr=127.0.0.1 CPUs={self.cpus} State=UNKNOWN",
            f"PartitionName=test Nodes={self.node} Default=YES MaxTime=INFINITE State=UP",
        ]
        self.conf.write_text("\n".join(lines) + "\n")

    def _daemon(self, name: str, *args: str) -> None:
        log = open(self.root / "log" / f"{name}.out", "wb")  # noqa: SIM115 - kept by the child
        self.procs[name] = subprocess.Popen([self._exe(name), *args], stdout=log,
                                            stderr=subprocess.STDOUT, env=self.env,
                                            start_new_session=True,
                                            preexec_fn=_die_with_parent)
        log.close()

    @property
    def env(self) -> dict[str, str]:
        return {**os.environ, "SLURM_CONF": str(self.conf)}

    def start(self, timeout_s: float = 60) -> None:
        """Write the configuration, start the daemons, wait until the node is idle."""
        self._write_config()
        m = self.root / "munge"
        self._daemon("munged", "--foreground", "--force", f"--key-file={m / 'munge.key'}",
                     f"--socket={m / 'munge.socket'}", f"--pid-file={m / 'munged.pid'}",
                     f"--seed-file={m / 'munged.seed'}", f"--log-file={m / 'munged.log'}")
        self._wait(lambda: (m / "munge.socket").exists(), timeout_s, "munged's socket")
        self._daemon("slurmctld", "-D", "-i", "-f", str(self.conf))
        self._daemon("slurmd", "-D", "-N", self.node, "-f", str(self.conf))
        os.environ["SLURM_CONF"] = str(self.conf)
        self._wait(lambda: self.node_state() == "idle", timeout_s, f"node {self.node} idle")

    def _wait(self, done, timeout_s: float, what: str) -> None:
        deadline = time.monotonic() + timeout_s
        while not done():
            for name, p in self.procs.items():
                if p.poll() is not None:
                    raise RuntimeError(f"{name} exited with code {p.returncode} while waiting "
                                       f"for {what}:\n{self.logs()}")
            if time.monotonic() > deadline:
                raise RuntimeError(f"SLURM: no {what} after {timeout_s:.0f} s:\n{self.logs()}")
            time.sleep(0.2)

    def logs(self, lines: int = 15) -> str:
        out = []
        for f in sorted((self.root / "log").glob("*")):
            tail = f.read_text(errors="replace").splitlines()[-lines:]
            out.append(f"--- {f.name}\n" + "\n".join(tail))
        return "\n".join(out)

    # ---- clients ---------------------------------------------------------------------------
    def run(self, *cmd: str, check: bool = True, cwd: Path | None = None
            ) -> subprocess.CompletedProcess[str]:
        """A SLURM client command against this cluster."""
        r = subprocess.run(list(cmd), capture_output=True, text=True, env=self.env, timeout=60,
                           cwd=cwd)
        if check and r.returncode != 0:
            raise AssertionError(f"{' '.join(cmd)} exited {r.returncode}: {r.stderr.strip()}")
        return r

    def node_state(self) -> str:
        r = self.run("sinfo", "-h", "-n", self.node, "-o", "%T", check=False)
        return r.stdout.strip().rstrip("*~#$@+")

    def tasks(self, job_id: str) -> dict[int, dict[str, str]]:
        """The array tasks of a job (one task ``0`` for a job that is no array), each as
        ``scontrol show job``'s fields (``JobId``, ``JobState``, ``ExitCode``, ``Restarts``)."""
        out = self.run("scontrol", "show", "job", "-o", job_id).stdout
        tasks = {}
        for line in out.splitlines():
            fields = dict(kv.split("=", 1) for kv in line.split() if "=" in kv)
            task = fields.get("ArrayTaskId", "0")
            if task.isdigit():
                tasks[int(task)] = fields
        return tasks

    def wait(self, job_id: str, timeout_s: float = 900) -> dict[int, dict[str, str]]:
        """Wait until every task of ``job_id`` has ended; its tasks as :meth:`tasks`."""
        ended = {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "NODE_FAIL", "OUT_OF_MEMORY",
                 "BOOT_FAIL", "DEADLINE", "PREEMPTED"}
        deadline = time.monotonic() + timeout_s
        while True:
            tasks = self.tasks(job_id)
            states = {t["JobState"] for t in tasks.values()}
            if tasks and states <= ended:
                return tasks
            if time.monotonic() > deadline:
                raise AssertionError(f"job {job_id} still {states} after {timeout_s:.0f} s:\n"
                                     f"{self.run('squeue', check=False).stdout}\n{self.logs()}")
            time.sleep(0.3)

    def sacct(self, job_ids: list[str]) -> dict[str, tuple[str, str]]:
        """``sacct --completion``'s state and exit code of each job id (its last record: a
        requeued job has one per run)."""
        r = self.run("sacct", "--completion", "-n", "-P", "-j", ",".join(job_ids),
                     "--format=JobID,State,ExitCode")
        rows = {}
        for line in r.stdout.splitlines():
            job, st, code = line.split("|")
            rows[job] = (st, code)
        return rows

    # ---- teardown --------------------------------------------------------------------------
    def stop(self) -> None:
        """Cancel every job, let them end, stop the daemons this cluster started."""
        if "slurmctld" in self.procs and self.procs["slurmctld"].poll() is None:
            self.run("scancel", "--full", "--user", pwd.getpwuid(os.geteuid()).pw_name,
                     check=False)
            deadline = time.monotonic() + 30
            while self.run("squeue", "-h", check=False).stdout.strip() and \
                    time.monotonic() < deadline:
                time.sleep(0.3)
        for name in ("slurmd", "slurmctld", "munged"):
            p = self.procs.get(name)
            if p is None or p.poll() is not None:
                continue
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        if self._old_conf is None:
            os.environ.pop("SLURM_CONF", None)
        else:
            os.environ["SLURM_CONF"] = self._old_conf
        left = self._stepds()
        for pid in left:  # a step daemon that outlived slurmd: end it, then say so
            os.kill(pid, signal.SIGKILL)
        assert not left, f"slurmstepd process(es) {left} outlived the test cluster"

    def _stepds(self) -> list[int]:
        """slurmstepd processes of this cluster (their command line or environment names our
        spool folder or configuration)."""
        found = []
        for proc in Path("/proc").iterdir():
            if not proc.name.isdigit():
                continue
            try:
                if (proc / "comm").read_text().strip() != "slurmstepd":
                    continue
                env = (proc / "environ").read_bytes()
            except OSError:
                continue
            if str(self.conf).encode() in env or str(self.root).encode() in env:
                found.append(int(proc.name))
        return found
