"""Shared helpers of the benchmarks: machine description and JSON records."""

from __future__ import annotations

import json
import os
import platform
import time
from pathlib import Path

BENCH = Path(__file__).resolve().parent


def machine() -> dict:
    """What ran the benchmark (the machine is shared and noisy: compare ratios, not rates)."""
    cpu = ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "machine": platform.machine(),
            "python": platform.python_version(), "platform": platform.platform(),
            "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}


def write_record(name: str, record: dict) -> Path:
    """Write ``bench/<name>.json`` with the machine description beside the figures."""
    path = BENCH / f"{name}.json"
    path.write_text(json.dumps({"machine": machine(), **record}, indent=2, sort_keys=True) + "\n")
    return path


def claim(path: Path, lane: str) -> bool:
    """Claim a job for this lane: create ``path`` exclusively, holding this process's host, pid
    and lane name. A claim whose process is dead on this host (or that is half-written) is
    taken over; a live one, or one from another host, is left alone. True if the job is ours:
    the caller removes ``path`` when the job is done (a lane killed on it leaves a dead claim,
    which the next lane takes over)."""
    import socket

    from lmpdem.runfolder import _alive

    me = {"host": socket.gethostname(), "pid": os.getpid(), "lane": lane}
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(2):
        try:
            fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            try:
                other = json.loads(path.read_text())
                pid = int(other["pid"])
                alive = other.get("host") != me["host"] or pid == os.getpid() or _alive(pid)
            except (OSError, ValueError, KeyError, TypeError):
                alive = False  # half-written or unreadable: its writer died on it
            if alive:
                return False
            path.unlink(missing_ok=True)  # a dead lane's claim
            continue
        with os.fdopen(fd, "w") as f:
            f.write(json.dumps(me))
        return True
    return False


def git_commit(root: Path, path: Path, message: str) -> None:
    """Commit one file alone; retried while another lane's git command holds the index lock
    (two lanes land records minutes apart, sometimes in the same second). Any other failure is
    logged, not raised: the record is on disk and the next commit of the file carries it."""
    import logging
    import subprocess

    rel = str(path.resolve().relative_to(root))
    for attempt in range(20):
        a = subprocess.run(["git", "add", rel], cwd=root, capture_output=True, text=True)
        c = subprocess.run(["git", "commit", "-q", "-m", message, "--", rel], cwd=root,
                           capture_output=True, text=True) if a.returncode == 0 else a
        if c.returncode == 0:
            return
        if "index.lock" not in (a.stderr + c.stderr):
            logging.warning("could not commit %s: %s", rel, (a.stderr + c.stderr).strip())
            return
        time.sleep(3 + attempt)
