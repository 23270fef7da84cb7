"""Read a LAMMPS log into arrays: one table per run, warnings, the error, the loop times.

Pure Python and numpy; knows the log layout, not the engine.

Example:
    >>> s = parse_text("Per MPI rank memory allocation (min/avg/max) = 1 | 1 | 1 Mbytes\\n"
    ...                "   Step   KinEng\\n     0   1.5\\n    10   0.5\\n"
    ...                "Loop time of 0.01 on 1 procs for 10 steps with 1 atoms\\n")
    >>> s.thermo[0]["KinEng"].tolist()
    [1.5, 0.5]
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

_LOOP = re.compile(r"^Loop time of ([0-9.eE+-]+) on (\d+) procs for (\d+) steps")
_VERSION = re.compile(r"^LAMMPS \((.+)\)")


@dataclass
class LogSummary:
    """What :func:`parse_log` found."""

    thermo: list[dict[str, np.ndarray]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    error: str | None = None
    last_command: str | None = None
    loop_time_s: float = 0.0
    steps: int = 0
    version: str = ""
    #: the MPI ranks LAMMPS ran on (its "Loop time of ... on N procs" lines; 0 before a run)
    ranks: int = 0


def _floats(tokens: list[str]) -> list[float] | None:
    try:
        return [float(t) for t in tokens]
    except ValueError:
        return None


def parse_text(text: str) -> LogSummary:
    """Parse the text of a LAMMPS log (see :func:`parse_log`)."""
    out = LogSummary()
    header: list[str] | None = None
    rows: list[list[str]] = []
    expect_header = False

    def close_table() -> None:
        nonlocal header, rows
        if header is not None:
            try:  # one conversion for the whole table; row by row only if a line is not numeric
                arr = np.array(rows, dtype=float).reshape(-1, len(header))
            except ValueError:
                good = [v for v in map(_floats, rows) if v is not None]
                arr = np.array(good, dtype=float).reshape(-1, len(header))
            out.thermo.append({name: arr[:, j].copy() for j, name in enumerate(header)})
        header, rows = None, []

    for line in text.splitlines():
        if header is not None and line[:1] == " ":  # the common case: a thermo row
            toks = line.split()
            if len(toks) == len(header):
                rows.append(toks)
                continue
        if line.startswith("ERROR"):
            if out.error is None:
                out.error = line.strip()
            continue
        if line.startswith("Last input line:") and out.error is not None:
            out.error += "\n" + line.strip()
            continue
        if line.startswith("WARNING"):
            out.warnings.append(line.strip())
            continue
        if not out.version:
            m = _VERSION.match(line)
            if m:
                out.version = m.group(1)
                continue
        if line.startswith("Per MPI rank memory allocation"):
            close_table()
            expect_header = True
            continue
        if expect_header:
            header = line.split()
            expect_header = False
            continue
        if header is not None:
            m = _LOOP.match(line)
            if m:
                out.loop_time_s += float(m.group(1))
                out.steps += int(m.group(3))
                out.ranks = int(m.group(2))
                close_table()
                continue
            toks = line.split()
            if len(toks) == len(header):
                rows.append(toks)
            continue
    close_table()
    if out.error and "\nLast input line:" in out.error:
        out.last_command = out.error.split("\nLast input line:", 1)[1].strip()
    return out


def parse_log(path: str | Path) -> LogSummary:
    """Parse ``log.lammps``: thermo tables (one per run), warnings, error and loop times."""
    return parse_text(Path(path).read_text(errors="replace"))


def read_dump_frames(path: str | Path) -> list[tuple[int, list[str], np.ndarray]]:
    """Read a text ``dump custom`` file: a list of (timestep, column names, float64 array).

    Unlike MDAnalysis's reader it keeps float64, the box as LAMMPS wrote it and a changing
    atom count (see docs/engine.md). A last frame cut short (a run killed while it wrote) is
    left out.
    """
    frames: list[tuple[int, list[str], np.ndarray]] = []
    with open(path) as fh:
        while True:
            line = fh.readline()
            if not line:
                break
            if not line.startswith("ITEM: TIMESTEP"):
                continue
            step = int(fh.readline())
            fh.readline()  # ITEM: NUMBER OF ATOMS
            n = int(fh.readline())
            box = fh.readline()
            ndim = 3 if box.startswith("ITEM: BOX") else 0
            for _ in range(ndim):
                fh.readline()
            cols = fh.readline().split()[2:]
            try:
                data = np.loadtxt(fh, max_rows=n, ndmin=2) if n else np.empty((0, len(cols)))
            except ValueError:  # a row cut short
                break
            if data.shape != (n, len(cols)):
                break
            frames.append((step, cols, data))
    return frames
