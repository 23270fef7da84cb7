"""The one module that touches LAMMPS.

A deck (a file inside its run folder) runs in one of three ways behind :func:`run_deck`:

- ``"inprocess"``: the ``lammps`` Python module in this process (mpich's ``libmpi.so.12`` is
  preloaded so no ``LD_LIBRARY_PATH`` is needed);
- ``"lmp"``: a subprocess ``lmp -in deck`` with the wheel's launcher;
- ``"mpiexec"``: ``mpiexec -n N lmp -in deck``, LAMMPS's own domain decomposition.

All three run with the run folder as working directory and write ``log.lammps`` there; the log
is parsed into thermo arrays afterwards (:mod:`lmpdem.runlog`), so the result has the same form
whichever way ran it. LAMMPS errors (including lost atoms, out-of-range atoms and NaN thermo
values) become :class:`~lmpdem.errors.EngineError` naming the deck line and quoting LAMMPS.
SIGINT and SIGTERM stop a run the same way (the stop file, then a restart where the deck
writes one).

Example:
    >>> from lmpdem.engine import run_deck            # doctest: +SKIP
    >>> out = run_deck("in.lmp", "runs/demo")          # doctest: +SKIP
    >>> out.thermo[-1]["Step"][-1]                     # doctest: +SKIP
"""

from __future__ import annotations

import ctypes
import importlib.metadata as metadata
import logging
import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from .errors import EngineError, InputError, PluginError
from .plugin import cache_root, ensure_built, plugin_dir
from .progress import LogProgress
from .runfolder import pid_alive
from .runlog import LOG_NAME, PLUGIN_PROBLEM, RunOutput, read_output

log = logging.getLogger(__name__)

MODES = ("inprocess", "lmp", "mpiexec")
SCREEN_NAME = "screen.txt"
#: written into the run's folder on SIGINT/SIGTERM: a deck that checks for it (``is_file``)
#: ends its run at the next check and writes a restart; removed before every run
STOP_NAME = "STOP"
#: how long a subprocess run may take to stop after STOP is written before it is killed
STOP_GRACE_S = 600.0


@lru_cache(maxsize=1)
def _mpi_library() -> str:
    """Path of mpich's ``libmpi.so.12`` from the ``mpich`` wheel."""
    try:
        files = metadata.files("mpich") or []
    except metadata.PackageNotFoundError as exc:  # pragma: no cover - install problem
        raise EngineError("the mpich wheel is not installed; run `make install`.") from exc
    for f in files:
        if f.name == "libmpi.so.12":
            return str(f.locate())
    raise EngineError("mpich is installed but holds no libmpi.so; reinstall it (`make install`).")


def _bin(name: str) -> str:
    """An executable of this environment (``lmp``, ``mpiexec``) next to the running Python."""
    cand = Path(sys.executable).parent / name
    if cand.exists():
        return str(cand)
    found = shutil.which(name)
    if not found:
        raise EngineError(f"`{name}` was not found next to {sys.executable} nor on PATH; "
                          "run `make install`.")
    return found


LAUNCHERS = ("mpiexec", "srun")


#: the PMI that ``srun`` gives the ranks unless ``SLURM_MPI_TYPE`` names another: SLURM's own
#: default (``MpiDefault``) is often ``none``, under which the ``mpich`` wheel's ranks each
#: start alone (N one-rank copies of the deck); every SLURM build has ``pmi2``, and MPICH
#: speaks it
SRUN_MPI = "pmi2"


def launcher_command(name: str, np: int) -> list[str]:
    """The MPI launcher prefix for ``np`` ranks: this environment's ``mpiexec`` or SLURM's
    ``srun`` (with ``--mpi=pmi2`` unless ``SLURM_MPI_TYPE`` is set, which srun then reads).

    Example:
        >>> launcher_command("srun", 4)[1:] if "SLURM_MPI_TYPE" not in os.environ else None
        ['--mpi=pmi2', '-n', '4']
    """
    if name not in LAUNCHERS:
        raise InputError(f"launcher = {name!r} is not one of: {', '.join(LAUNCHERS)}.")
    if name == "mpiexec":
        return [_bin("mpiexec"), "-n", str(np)]
    mpi = [] if os.environ.get("SLURM_MPI_TYPE") else [f"--mpi={SRUN_MPI}"]
    return [shutil.which("srun") or "srun", *mpi, "-n", str(np)]


def _ensure_plugin() -> None:
    """Build lmpdem's plugin on first use; a failed build is remembered for the error a
    deck that needs the plugin then gets (decks without it run on)."""
    if PLUGIN_PROBLEM:
        return
    try:
        ensure_built()
    except PluginError as exc:
        PLUGIN_PROBLEM.append(str(exc))
        log.warning("lmpdem's plugin is not available: %s", exc)


#: where mpich keeps its node-local shared memory: ``mpich_shm_<creator's pid, hex>_<n>``
SHM_DIR = Path("/dev/shm")
#: Linux's largest pid_max (2^22): a larger number in a segment's name is no pid
PID_MAX_LIMIT = 1 << 22
_SHM_NAME = re.compile(r"mpich_shm_([0-9a-f]+)_\d+")


def clear_stale_mpich_shm(folder: Path = SHM_DIR) -> list[Path]:
    """Remove this user's mpich shared-memory segments whose creating process is gone; return
    them.

    mpich names a segment by its creator's pid and leaves it behind when the process is killed
    (a stopped batch task, an interrupted test). Once the pids wrap (``pid_max``, often 32768) a
    new rank with that pid opens the old segment and MPI_Init fails (UCX "failed to unpack
    address", or "Message ... truncated"), and a job under srun then hangs to its time limit.
    A segment of a live process is left alone; unlinking one that another process still maps
    would not disturb it either.
    """
    removed: list[Path] = []
    try:
        entries = list(folder.iterdir())
    except OSError:
        return removed
    for f in entries:
        m = _SHM_NAME.fullmatch(f.name)
        if m is None:
            continue
        pid = int(m.group(1), 16)
        if pid > PID_MAX_LIMIT:  # not a pid (under srun the name holds another number)
            continue
        try:
            if f.stat().st_uid != os.getuid() or pid_alive(pid):
                continue
            f.unlink()
        except OSError:
            continue
        removed.append(f)
    if removed:
        log.info("removed %d stale mpich shared-memory segment(s) from %s", len(removed),
                 folder)
    return removed


def _environment() -> dict[str, str]:
    """The environment a run gets: LAMMPS_PLUGIN_PATH starts with this install's plugin folder
    and keeps the user's folders, but no other build of lmpdem's plugin (an earlier run in this
    process put its folder there: after a source change it would load after the new build and
    put its older styles back)."""
    _ensure_plugin()
    clear_stale_mpich_shm()
    env = dict(os.environ)
    own = plugin_dir()
    builds = cache_root()
    paths = [own] + [p for p in env.get("LAMMPS_PLUGIN_PATH", "").split(":")
                     if p and Path(p).parent != builds]
    env["LAMMPS_PLUGIN_PATH"] = ":".join(dict.fromkeys(paths))
    env.setdefault("OMP_NUM_THREADS", "1")
    return env


def _new_lammps(cmdargs: list[str]):
    """A LAMMPS instance in this process."""
    ctypes.CDLL(_mpi_library(), mode=ctypes.RTLD_GLOBAL)
    os.environ.update({k: v for k, v in _environment().items() if k == "LAMMPS_PLUGIN_PATH"})
    from lammps import lammps  # the only import of lammps in lmpdem

    return lammps(cmdargs=cmdargs)


@lru_cache(maxsize=1)
def lammps_info() -> dict[str, object]:
    """Version and the styles lmpdem relies on, asked of the engine itself."""
    lmp = _new_lammps(["-log", "none", "-screen", "none", "-nocite"])
    try:
        styles = {
            "pair granular": lmp.has_style("pair", "granular"),
            "bond bpm/rotational": lmp.has_style("bond", "bpm/rotational"),
            "bond burgers": lmp.has_style("bond", "burgers"),
            "fix rigid/small": lmp.has_style("fix", "rigid/small"),
        }
        return {"version": lmp.version(), "version_string": _version_string(lmp), "styles": styles}
    finally:
        lmp.close()


def _version_string(lmp) -> str:
    try:
        return str(lmp.extract_global("lammps_version") or lmp.version())
    except Exception:  # noqa: BLE001 - older modules lack the global
        return str(lmp.version())


def restart_step(path: str | Path) -> int | None:
    """The time step a binary restart file was written at, or None if LAMMPS cannot read it
    (a file cut short by a kill)."""
    lmp = _new_lammps(["-log", "none", "-screen", "none", "-nocite"])
    try:
        lmp.command(f"read_restart {Path(path).resolve()}")
        return int(lmp.get_thermo("step"))
    except Exception:  # noqa: BLE001 - any failure means the file is unusable
        return None
    finally:
        lmp.close()


def has_style(category: str, name: str) -> bool:
    """Whether this LAMMPS (with lmpdem's plugin path) knows a style, e.g.
    ``("bond", "burgers")``."""
    lmp = _new_lammps(["-log", "none", "-screen", "none", "-nocite"])
    try:
        return bool(lmp.has_style(category, name))
    finally:
        lmp.close()


def run_deck(
    deck: str | os.PathLike[str],
    workdir: str | os.PathLike[str],
    *,
    mode: str = "inprocess",
    np: int = 1,
    progress: bool | None = None,
    progress_key: str | None = None,
    extra_args: list[str] | None = None,
    launcher: list[str] | None = None,
    log_name: str = LOG_NAME,
) -> RunOutput:
    """Run ``deck`` (a path relative to ``workdir`` or absolute) with ``workdir`` as cwd.

    Args:
        mode: ``"inprocess"``, ``"lmp"`` or ``"mpiexec"``.
        np: MPI ranks; more than 1 needs ``mode="mpiexec"``.
        progress: show a progress bar (default: only when stderr is a terminal).
        progress_key: a thermo column to show beside the step count (e.g. ``"KinEng"``).
        extra_args: more LAMMPS command-line arguments (e.g. ``["-var", "seed", "3"]``).
        launcher: for ``mode="mpiexec"``, the MPI launcher to use instead of
            ``mpiexec -n np`` (e.g. ``["srun"]`` inside a SLURM job).
        log_name: the log file in ``workdir`` (a resumed run keeps the first log).

    Raises:
        InputError: unknown mode, ``np < 1``, or ``np > 1`` outside mpiexec.
        EngineError: LAMMPS stopped with an error, lost atoms or printed NaN thermo.
    """
    if mode not in MODES:
        raise InputError(f"mode = {mode!r} is not one of: {', '.join(MODES)}.")
    if isinstance(np, bool) or not isinstance(np, int) or np < 1:
        raise InputError(f"np = {np!r} MPI ranks is outside the allowed range [1, cores]; "
                         "give 1 or more.")
    if np > 1 and mode != "mpiexec":
        raise InputError(f"np = {np} needs mode = 'mpiexec' (mode = {mode!r} runs one rank).")
    workdir = Path(workdir).resolve()
    deck_path = (workdir / deck).resolve()
    if not deck_path.is_file():
        raise InputError(f"deck {deck_path} does not exist; write it first (`lmpdem deck ...`).")
    log_path = workdir / log_name
    if log_path.exists():
        log_path.unlink()
    args = ["-in", deck_path.name if deck_path.parent == workdir else str(deck_path),
            "-log", log_name, "-nocite", *(extra_args or [])]

    bar = LogProgress(log_path, key=progress_key, enabled=progress)
    stop = workdir / STOP_NAME
    stop.unlink(missing_ok=True)
    t0 = time.perf_counter()
    lammps_error: str | None = None
    version = ""
    try:
        with bar, _term_as_interrupt():
            if mode == "inprocess":
                lammps_error, version = _run_inprocess(args, workdir, stop)
            else:
                lammps_error = _run_subprocess(args, workdir, mode, np, launcher, stop)
    finally:
        stop.unlink(missing_ok=True)  # the deck has read it (or ended) by now
    wall = time.perf_counter() - t0
    return read_output(deck_path, workdir, log_name, mode=mode, np=np, wall_time_s=wall,
                       lammps_error=lammps_error, version=version)


def _run_file(lmp, deck: str, failure: list[str], done: threading.Event) -> None:
    """Worker-thread body: run the deck; record the module's error text."""
    try:
        lmp.file(deck)
    except Exception as exc:  # noqa: BLE001 - the module raises plain Exception
        failure.append(str(exc))
    finally:
        done.set()


@contextmanager
def _term_as_interrupt() -> Iterator[None]:
    """SIGTERM (what a scheduler or ``kill`` sends) ends a run the way Ctrl-C does."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _ask_to_stop(stop: Path) -> None:
    log.warning("interrupted: asking LAMMPS to stop at its next check (%s)", stop)
    try:
        stop.write_text("stop requested by lmpdem (SIGINT/SIGTERM)\n")
    except OSError:
        pass


def _run_inprocess(args: list[str], workdir: Path, stop: Path) -> tuple[str | None, str]:
    """Run through the Python module; returns (error text or None, version).

    The deck runs in a worker thread so that Ctrl-C or SIGTERM reaches Python: it writes the
    stop file (a deck that checks it writes a restart after its run) and asks LAMMPS to time
    out, again for every later run of the deck (each stops at its first timeout check), then
    re-raises ``KeyboardInterrupt``.
    """
    here = os.getcwd()
    os.chdir(workdir)
    try:
        deck = args[1]
        cmdargs = ["-screen", "none"] + [a for i, a in enumerate(args) if i > 1]
        lmp = _new_lammps(cmdargs)
        version = str(lmp.version())
        failure: list[str] = []
        # an Event, not Thread.join(): a join interrupted by Ctrl-C can return early on
        # Python < 3.13 while the thread still runs
        done = threading.Event()
        worker = threading.Thread(target=_run_file, args=(lmp, deck, failure, done),
                                  name="lammps", daemon=True)
        worker.start()
        interrupted = False
        while not done.is_set():
            try:
                done.wait(0.2)
            except KeyboardInterrupt:
                if not interrupted:
                    _ask_to_stop(stop)
                interrupted = True
            if interrupted:
                # each `run` restarts LAMMPS's timeout clock: keep asking until the deck ends
                lmp.force_timeout()
        lmp.close()
        # no reference to the closed instance may outlive this frame (a traceback would keep
        # it until interpreter exit, after MPI is finalised, and its destructor would crash)
        del lmp, worker
        if interrupted:
            raise KeyboardInterrupt
        return (failure[0] if failure else None), version
    finally:
        os.chdir(here)


def _run_subprocess(args: list[str], workdir: Path, mode: str, np: int,
                    launcher: list[str] | None, stop: Path) -> str | None:
    """Run ``lmp`` (or the MPI launcher) as a child in lmpdem's own process group, so a kill of
    the group ends both. A SIGTERM to lmpdem alone (``kill PID``, a supervisor) makes it write
    the stop file and wait up to :data:`STOP_GRACE_S` for the deck to stop and write its
    restart, then re-raise; if it does not, the launcher is asked to terminate (mpiexec passes
    that on to its ranks), then killed. A Ctrl-C at a terminal reaches the whole foreground
    group, so ``lmp`` stops at once there: resume from its last periodic restart (the
    in-process mode, the default on one rank, stops gracefully on Ctrl-C)."""
    cmd = [_bin("lmp"), *args]
    if mode == "mpiexec":
        cmd = [*(launcher or [_bin("mpiexec"), "-n", str(np)]), *cmd]
    log.debug("running %s in %s", " ".join(cmd), workdir)
    with open(workdir / SCREEN_NAME, "wb") as screen:
        proc = subprocess.Popen(cmd, cwd=workdir, stdout=screen, stderr=subprocess.STDOUT,
                                env=_environment())
        try:
            proc.wait()
        except KeyboardInterrupt:
            _ask_to_stop(stop)
            try:
                proc.wait(timeout=STOP_GRACE_S)
            except (subprocess.TimeoutExpired, KeyboardInterrupt):
                proc.terminate()  # mpiexec forwards SIGTERM to its ranks
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()
            raise
    if proc.returncode == 0:
        return None
    text = (workdir / SCREEN_NAME).read_text(errors="replace")
    errors = [ln for ln in text.splitlines() if ln.startswith("ERROR")]
    last = [ln for ln in text.splitlines() if ln.startswith("Last input line:")]
    if errors:
        return "\n".join([errors[0], *last[:1]])
    tail = "\n".join(text.splitlines()[-15:])
    return f"{Path(cmd[0]).name} exited with code {proc.returncode}; its output ends:\n{tail}"
