"""Progress of a running deck, read from its log file as LAMMPS writes it.

Works the same for in-process, ``lmp`` and ``mpiexec`` runs because it only tails the log.
The bar (tqdm) shows step, percent, time left and one chosen thermo value; it stays quiet when
stderr is not a terminal.
"""

from __future__ import annotations

import re
import sys
import threading
import time
from pathlib import Path

_RUN = re.compile(r"^\s*run\s+(\d+)(.*)$")


class LogProgress:
    """Context manager that follows ``log_path`` in a thread and drives a progress bar."""

    def __init__(self, log_path: Path, *, key: str | None = None, enabled: bool | None = None,
                 poll_s: float = 0.5) -> None:
        self.log_path = Path(log_path)
        self.key = key
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.poll_s = poll_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> LogProgress:
        if self.enabled:
            self._thread = threading.Thread(target=self._follow, daemon=True)
            self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)

    def _follow(self) -> None:
        from tqdm import tqdm

        bar = None
        header: list[str] | None = None
        start_step = 0
        pending = ""
        pos = 0
        expect_header = False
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
                    if bar is not None:
                        bar.close()
                    bar = tqdm(total=int(m.group(1)), unit="step", dynamic_ncols=True,
                               file=sys.stderr, desc="LAMMPS run")
                    header = None
                    continue
                if line.startswith("Per MPI rank memory"):
                    expect_header = True
                    continue
                if expect_header:
                    header, expect_header, start_step = line.split(), False, -1
                    continue
                if header and bar is not None:
                    toks = line.split()
                    if len(toks) != len(header):
                        continue
                    try:
                        step = int(float(toks[0]))
                    except ValueError:
                        continue
                    if start_step < 0:
                        start_step = step
                    bar.n = min(step - start_step, bar.total)
                    if self.key and self.key in header:
                        bar.set_postfix({self.key: toks[header.index(self.key)]}, refresh=False)
                    bar.refresh()
        if bar is not None:
            bar.close()
