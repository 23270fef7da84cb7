"""What a deck left behind: its log read into a :class:`RunOutput`, with every LAMMPS failure
(an ERROR line, lost or out-of-range atoms, a non-finite thermo value) turned into an
:class:`~lmpdem.errors.EngineError` that names the deck line, quotes LAMMPS and says what to
do. Reads files only; :mod:`lmpdem.engine` runs decks and calls :func:`read_output`, and so
does ``lmpdem analyze`` for a deck that ran under plain ``lmp``.

Example:
    >>> _hint("ERROR: Lost atoms: original 10 current 9")[:40]
    'particles moved too far in one step: low'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .errors import EngineError
from .logparse import LogSummary, parse_log

LOG_NAME = "log.lammps"
#: why lmpdem's plugin could not be built (set by the engine), for the error hint
PLUGIN_PROBLEM: list[str] = []
#: the styles lmpdem's plugin registers (a deck that names one needs the plugin)
PLUGIN_STYLES = (("bond", "burgers"), ("pair", "burgers/contact"),
                 ("compute", "wall/radial"))


@dataclass
class RunOutput:
    """What a finished LAMMPS run left behind, parsed.

    Attributes:
        thermo: one dict per ``run``/``minimize`` command, thermo keyword -> column array.
        log_path: the LAMMPS log in the run folder.
        wall_time_s: wall time of the whole deck as seen from Python.
        loop_time_s: the sum of LAMMPS's own "Loop time" over the runs (time in the run loop).
        warnings: LAMMPS warnings, in order.
        mode, np: how it ran.
    """

    thermo: list[dict[str, np.ndarray]]
    log_path: Path
    wall_time_s: float
    loop_time_s: float
    warnings: list[str] = field(default_factory=list)
    mode: str = "inprocess"
    np: int = 1
    lammps_version: str = ""


def read_output(deck_path: Path, workdir: Path, log_name: str = LOG_NAME, *, mode: str = "lmp",
                np: int = 1, wall_time_s: float | None = None, lammps_error: str | None = None,
                version: str = "") -> RunOutput:
    """The :class:`RunOutput` of a deck that has run in ``workdir`` (by lmpdem, or by plain
    ``lmp -in``), with the same checks: an ERROR in the log or non-finite thermo raises
    :class:`~lmpdem.errors.EngineError`."""
    log_path = workdir / log_name
    summary = parse_log(log_path) if log_path.exists() else LogSummary()
    error = lammps_error or summary.error
    if error is not None:
        last = summary.last_command or _last_echoed_command(deck_path, log_path)
        raise _engine_error(error, last, deck_path, workdir, log_name)
    _check_finite(summary, deck_path, workdir)
    if mode == "mpiexec":  # a deck run by hand (`lmpdem analyze`) may have had any launcher
        _check_ranks(summary, np, deck_path, workdir, log_name)
    return RunOutput(
        thermo=summary.thermo,
        log_path=log_path,
        wall_time_s=summary.loop_time_s if wall_time_s is None else wall_time_s,
        loop_time_s=summary.loop_time_s,
        warnings=summary.warnings,
        mode=mode,
        np=np,
        lammps_version=version or summary.version,
    )


def _normalise(line: str) -> str:
    return " ".join(line.split("#", 1)[0].split())


def _last_echoed_command(deck_path: Path, log_path: Path) -> str | None:
    """The last deck command that LAMMPS echoed into its log before failing."""
    if not log_path.exists():
        return None
    commands = {_normalise(ln) for ln in deck_path.read_text().splitlines()} - {""}
    for line in reversed(log_path.read_text(errors="replace").splitlines()):
        if _normalise(line) in commands:
            return _normalise(line)
    return None


def _deck_line_number(deck_path: Path, command: str | None) -> int | None:
    if not command:
        return None
    want = _normalise(command)
    for i, line in enumerate(deck_path.read_text().splitlines(), start=1):
        if _normalise(line) == want:
            return i
    return None


def _engine_error(error: str, last_command: str | None, deck_path: Path, workdir: Path,
                  log_name: str = LOG_NAME) -> EngineError:
    lines = error.strip().splitlines()
    lammps_msg = lines[0] if lines else error
    cmd = last_command
    for ln in lines:
        if ln.startswith("Last input line:"):
            cmd = ln.split(":", 1)[1].strip()
    lineno = _deck_line_number(deck_path, cmd)
    where = f"{deck_path.name}:{lineno}" if lineno else deck_path.name
    hint = _hint(lammps_msg)
    at = f"`{cmd}`" if cmd else "(the failing line is not in the log)"
    msg = f"LAMMPS failed at {where}: {at}\n  LAMMPS said: {lammps_msg}"
    if hint:
        msg += f"\n  What to do: {hint}"
    msg += f"\n  Run folder: {workdir} (see {log_name})"
    return EngineError(msg, deck_line=cmd, lammps_message=lammps_msg, run_dir=str(workdir))


def _hint(msg: str) -> str:
    low = msg.lower()
    if "lost atoms" in low or "out of range atoms" in low or "non-numeric" in low:
        return ("particles moved too far in one step: lower the time step (see the manifest's "
                "time-step record) or soften the loading.")
    if "fix-id blowup" in low or "fix blowup" in low:
        return ("the kinetic energy exceeded the work the platens or walls have done (an energy "
                "balance a stable run keeps): the integration blew up. Lower the time step "
                "(timestep_factor, or a timestep_s below the manifest's proposal) or the loading "
                "rate (rate_speedup / mass_scale of the tests, servo_strain_rate_per_s of the "
                "packing scenes), and rerun.")
    if "unrecognized" in low and any(f"{kind} style '{name}'" in low
                                     for kind, name in PLUGIN_STYLES):
        why = (f" (building it failed: {PLUGIN_PROBLEM[0].splitlines()[0]})"
               if PLUGIN_PROBLEM else "")
        return (f"lmpdem's plugin is missing{why}: run `lmpdem plugin build` "
                "(or `python -m lmpdem.plugin build`).")
    if "unrecognized" in low:
        return "this LAMMPS build lacks the style; check `lmpdem.engine.lammps_info()`."
    return ""


def _check_ranks(summary: LogSummary, np: int, deck_path: Path, workdir: Path,
                 log_name: str) -> None:
    """LAMMPS ran on the ``np`` ranks asked for. A launcher that gives the processes no common
    MPI world (``srun`` without a PMI plugin the MPI library speaks) starts ``np`` one-rank
    copies of the deck, which all write the same files."""
    if summary.ranks and summary.ranks != np:
        raise EngineError(
            f"LAMMPS ran {deck_path.name} on {summary.ranks} MPI rank(s), not the np = {np} "
            f"asked for (its log {log_name} says 'on {summary.ranks} procs'): the launcher "
            f"started {np} separate {summary.ranks}-rank copies, whose outputs overwrite one "
            "another.\n  What to do: give the launcher the MPI library's process manager "
            "interface (under SLURM: `srun --mpi=pmi2`, or export SLURM_MPI_TYPE=pmi2; "
            "`srun --mpi=list` shows what the site has), then rerun the folder.\n"
            f"  Run folder: {workdir}",
            deck_line=None, lammps_message=f"on {summary.ranks} procs", run_dir=str(workdir))


def _check_finite(summary: LogSummary, deck_path: Path, workdir: Path) -> None:
    for k, run in enumerate(summary.thermo, start=1):
        for name, col in run.items():
            if col.size and not np.all(np.isfinite(col)):
                step = run.get("Step", np.arange(col.size))[~np.isfinite(col)][0]
                raise EngineError(
                    f"LAMMPS printed a non-finite thermo value: {name} at step {int(step)} of run "
                    f"{k} in {deck_path.name}; the simulation blew up.\n  What to do: lower the "
                    f"time step or check the contact stiffness.\n  Run folder: {workdir}",
                    deck_line=None, lammps_message=f"{name} = nan", run_dir=str(workdir))
