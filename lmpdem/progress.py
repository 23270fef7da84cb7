"""Progress of a running deck, read from its log file as LAMMPS writes it.

Works the same for in-process, ``lmp`` and ``mpiexec`` runs because it only tails the log.
On a terminal a bar (tqdm) shows step, percent, time left and one chosen thermo value. Off a
terminal (a log file, a batch job) the same goes out as a log line every ``every_s`` seconds
(``LMPDEM_PROGRESS_S``, default 60): ``step 12000 of 45000 (27 %), about 3.1 min left,
v_stress=1.2e+06``; for a ``run N upto`` (a test that stops on its own criterion) N is said to
be a cap. ``progress=False`` silences both.

Example:
    >>> line = _line(12000, 0, 45000, 30.0, "v_stress", "1.2e+06")
    >>> line
    'LAMMPS step 12000 of 45000 (27 %), about 1.4 min left, v_stress=1.2e+06'
"""

from __future__ import annotations

import logging
import os
import re
import sys
import threading
import time
from pathlib import Path
from typing import Any

log = logging.getLogger("lmpdem.progress")

_RUN = re.compile(r"^\s*run\s+(\d+)(\s+upto)?")


def _line(step: int, start: int, total: int, elapsed_s: float, key: str | None,
          value: str | None, at_most: bool = False) -> str:
    done = max(step - start, 0)
    left = total - start
    pct = 100.0 * done / left if left > 0 else 100.0
    eta = elapsed_s * (left - done) / done if done > 0 else float("nan")
    when = f"about {eta / 60:.1f} min left" if eta == eta else "time left unknown yet"
    tail = f", {key}={value}" if key and value is not None else ""
    if at_most:  # `run N upto` with a stop criterion: N is a cap, the run may end before it
        when = f"{when.replace('left', 'left at most')}"
        return f"LAMMPS step {step} of at most {total} ({pct:.0f} % of the cap), {when}{tail}"
    return f"LAMMPS step {step} of {total} ({pct:.0f} %), {when}{tail}"


class LogProgress:
    """Context manager that follows ``log_path`` in a thread and reports progress: a bar on a
    terminal, periodic log lines elsewhere (``enabled=None``), or nothing (``False``)."""

    def __init__(self, log_path: Path, *, key: str | None = None, enabled: bool | None = None,
                 poll_s: float = 0.5, every_s: float | None = None) -> None:
        self.log_path = Path(log_path)
        self.key = key
        self.mode = ("bar" if sys.stderr.isatty() else "lines") if enabled is None else (
            "bar" if enabled else "off")
        self.poll_s = poll_s
        self.every_s = float(os.environ.get("LMPDEM_PROGRESS_S", 60.0)) if every_s is None \
            else every_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> LogProgress:
        if self.mode != "off":
            self._thread = threading.Thread(target=self._follow, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def _follow(self) -> None:
        sink: Any = _Bar() if self.mode == "bar" else _Lines(self.every_s)
        header: list[str] | None = None
        pending, pos, expect_header = "", 0, False
        while not self._stop.is_set():
            time.sleep(self.poll_s)
            if not self.log_path.exists():
                continue
            with open(self.log_path, errors="replace") as fh:
                fh.seek(pos)
                chunk = fh.read()
                pos = fh.tell()
            lines = (pending + chunk).split("\n")
            pending = lines.pop()
            for line in lines:
                m = _RUN.match(line)
                if m:
                    sink.new_run(int(m.group(1)), upto=bool(m.group(2)))
                    header = None
                    continue
                if line.startswith("Per MPI rank memory"):
                    expect_header = True
                    continue
                if expect_header:
                    header, expect_header = line.split(), False
                    continue
                if header:
                    toks = line.split()
                    if len(toks) != len(header):
                        continue
                    try:
                        step = int(float(toks[0]))
                    except ValueError:
                        continue
                    value = toks[header.index(self.key)] if self.key in header else None
                    sink.update(step, self.key, value)
        sink.close()


class _Bar:
    def __init__(self) -> None:
        self.bar: Any = None
        self.start, self.upto = -1, False

    def new_run(self, n: int, upto: bool) -> None:
        from tqdm import tqdm

        self.close()
        self.bar = tqdm(total=n, unit="step", dynamic_ncols=True, file=sys.stderr,
                        desc="LAMMPS run")
        self.start, self.upto = -1, upto

    def update(self, step: int, key: str | None, value: str | None) -> None:
        if self.bar is None:
            return
        if self.start < 0:
            self.start = step
            if self.upto:  # `run N upto`: N is the last step, not a count
                self.bar.total = max(self.bar.total - step, 1)
        self.bar.n = min(step - self.start, self.bar.total)
        if key and value is not None:
            self.bar.set_postfix({key: value}, refresh=False)
        self.bar.refresh()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


class _Lines:
    def __init__(self, every_s: float) -> None:
        self.every_s = every_s
        self.total, self.start, self.t0, self.last, self.upto = 0, -1, 0.0, 0.0, False

    def new_run(self, n: int, upto: bool) -> None:
        self.total, self.start, self.upto = n, -1, upto
        self.t0 = self.last = time.monotonic()

    def update(self, step: int, key: str | None, value: str | None) -> None:
        now = time.monotonic()
        if self.start < 0:
            self.start = step
            if not self.upto:
                self.total += step
        if now - self.last >= self.every_s:
            self.last = now
            log.info("%s", _line(step, self.start, self.total, now - self.t0, key, value,
                                 at_most=self.upto))

    def close(self) -> None:
        pass
