"""Run folders: one folder per run, holding the deck, every file it reads, the LAMMPS log,
the outputs, ``manifest.json`` and ``result.json``.

Files are written atomically (a temporary file in the same folder, then ``os.replace``), so a
kill never leaves half a file. The manifest's ``status`` is ``incomplete`` from the moment the
folder is made, ``running`` while LAMMPS runs, ``failed`` or ``interrupted`` when it stops early
and ``complete`` only after ``result.json`` has been written.

Example:
    >>> import tempfile, pathlib
    >>> rf = RunFolder.create(pathlib.Path(tempfile.mkdtemp()) / "r1")
    >>> rf.manifest["status"]
    'incomplete'
"""

from __future__ import annotations

import json
import os
import platform
import shutil
import socket
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from . import __version__
from .errors import RunFolderError

INCOMPLETE, RUNNING, COMPLETE, FAILED, INTERRUPTED = (
    "incomplete", "running", "complete", "failed", "interrupted")
MANIFEST, RESULT, DECK = "manifest.json", "result.json", "in.lmp"
HEARTBEAT = ".heartbeat"
#: seconds between heartbeats of a running run, and the age at which a heartbeat is stale
HEARTBEAT_S, STALE_S = 15.0, 120.0


def _read_umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: read once at import (setting it to read it is not thread-safe later, with LAMMPS running)
_UMASK = _read_umask()


def write_atomic(path: str | Path, data: str | bytes) -> None:
    """Write ``data`` to ``path`` so that readers see the old file or the new one, never half.

    The one atomic writer of lmpdem: a temporary file in the same folder (made if missing),
    flushed to disk, given the mode a plain ``open`` would (0666 less the user's umask, not the
    temporary file's 0600), then renamed over ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, 0o666 & ~_UMASK)
        with os.fdopen(fd, "wb") as fh:
            fh.write(data.encode() if isinstance(data, str) else data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_json_atomic(path: str | Path, obj: Any) -> None:
    """JSON version of :func:`write_atomic` (sorted keys, numpy scalars as Python numbers)."""
    write_atomic(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def save_figure_atomic(fig: Any, path: str | Path, dpi: int = 120) -> Path:
    """Save a matplotlib figure to ``path`` via a temporary file and a rename, then close it."""
    import io

    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, dpi=dpi, format=Path(path).suffix.lstrip(".") or "png")
    plt.close(fig)
    write_atomic(path, buf.getvalue())
    return Path(path)


def _json_default(o: Any) -> Any:
    if hasattr(o, "tolist"):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"{type(o).__name__} is not JSON serialisable")


def _now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%S%z")


class RunFolder:
    """A run folder and its manifest."""

    def __init__(self, path: Path, manifest: dict[str, Any]) -> None:
        self.path = path
        self.manifest = manifest

    @classmethod
    def create(cls, path: str | Path, *, overwrite: bool = False,
               command: list[str] | None = None) -> RunFolder:
        """Make a new run folder; an existing non-empty folder needs ``overwrite=True``."""
        p = Path(path).resolve()
        if p.exists() and not p.is_dir():
            raise RunFolderError(f"run folder {p} is a file; choose another --out.")
        if p.is_dir() and any(p.iterdir()):
            if not overwrite:
                state = _status_of(p)
                raise RunFolderError(
                    f"run folder {p} already holds a run (status: {state}); choose another "
                    "--out or pass --overwrite to replace it.")
            shutil.rmtree(p)
        p.mkdir(parents=True, exist_ok=True)
        manifest = {
            "status": INCOMPLETE,
            "created": _now(),
            "command": command if command is not None else sys.argv,
            "versions": {"lmpdem": __version__, "python": platform.python_version(),
                         "platform": platform.platform()},
        }
        rf = cls(p, manifest)
        rf.save()
        return rf

    @classmethod
    def open(cls, path: str | Path) -> RunFolder:
        """An existing run folder (any status)."""
        p = Path(path).resolve()
        mf = p / MANIFEST
        if not mf.is_file():
            raise RunFolderError(f"{p} is not a run folder: it has no {MANIFEST}.")
        try:
            return cls(p, json.loads(mf.read_text()))
        except json.JSONDecodeError as exc:
            raise RunFolderError(f"{mf} is corrupt ({exc}); rerun into a new folder.") from None

    def save(self) -> None:
        write_json_atomic(self.path / MANIFEST, self.manifest)

    def update(self, **fields: Any) -> None:
        """Merge ``fields`` into the manifest and save it."""
        self.manifest.update(fields)
        self.save()

    def write_inputs(self, files: dict[str, str | bytes]) -> None:
        """Write the deck and the files it reads (names relative to the folder, no '..')."""
        for name, data in files.items():
            target = (self.path / name).resolve()
            if self.path not in target.parents:
                raise RunFolderError(f"input file {name!r} would land outside {self.path}.")
            target.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(target, data)

    def write_figure(self, name: str, fig: Any) -> Path:
        """Save a matplotlib figure as ``name`` in the folder (atomically), then close it."""
        target = (self.path / name).resolve()
        if self.path not in target.parents:
            raise RunFolderError(f"figure {name!r} would land outside {self.path}.")
        return save_figure_atomic(fig, target)

    @contextmanager
    def heartbeat(self, every_s: float = HEARTBEAT_S) -> Iterator[None]:
        """While the block runs, touch ``.heartbeat`` every ``every_s`` seconds; the manifest's
        ``process`` (host, pid, start) says who runs the folder, so :meth:`live_status` can tell
        a live run from one whose process is gone."""
        self.update(process={"host": socket.gethostname(), "pid": os.getpid(), "started": _now()})
        beat = self.path / HEARTBEAT
        stop = threading.Event()

        def loop() -> None:
            while True:
                beat.touch()
                if stop.wait(every_s):
                    return

        thread = threading.Thread(target=loop, name="heartbeat", daemon=True)
        thread.start()
        try:
            yield
        finally:
            stop.set()
            thread.join(timeout=5)

    def live_status(self) -> str:
        """The status, with a ``running`` folder whose process is gone read as ``interrupted``:
        on this host, its pid is no longer alive; elsewhere, its heartbeat is older than
        :data:`STALE_S` (a killed run never marks itself)."""
        status = str(self.manifest.get("status", "?"))
        if status != RUNNING:
            return status
        proc = self.manifest.get("process") or {}
        if proc.get("host") == socket.gethostname() and proc.get("pid"):
            return RUNNING if _alive(int(proc["pid"])) else INTERRUPTED
        beat = self.path / HEARTBEAT
        if beat.exists() and time.time() - beat.stat().st_mtime < STALE_S:
            return RUNNING
        return INTERRUPTED

    def mark(self, status: str, **fields: Any) -> None:
        """Set the status (and the end time for a final one)."""
        self.manifest["status"] = status
        if status in (COMPLETE, FAILED, INTERRUPTED):
            self.manifest["ended"] = _now()
        self.update(**fields)

    def write_result(self, result: dict[str, Any]) -> None:
        """Write ``result.json``, then mark the folder complete (in that order)."""
        write_json_atomic(self.path / RESULT, result)
        self.mark(COMPLETE)

    def result(self) -> dict[str, Any]:
        """The saved result; only a complete run has one."""
        if self.manifest.get("status") != COMPLETE:
            raise RunFolderError(
                f"run in {self.path} is {self.manifest.get('status')!r}, not complete; "
                "rerun it (or resume it) before reading results.")
        return json.loads((self.path / RESULT).read_text())


def pid_alive(pid: int) -> bool:
    """Whether a process of that number lives on this host (a zombie does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process of that number
        return True
    try:  # a zombie (killed, not yet reaped) is no live run
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except (OSError, IndexError):
        return True


def _alive(pid: int) -> bool:
    if pid == os.getpid():  # a requeued job may get the dead run's pid: that is us, not it
        return False
    return pid_alive(pid)


def _status_of(p: Path) -> str:
    try:
        return str(json.loads((p / MANIFEST).read_text()).get("status", "unknown"))
    except (OSError, json.JSONDecodeError):
        return "not an lmpdem run"
