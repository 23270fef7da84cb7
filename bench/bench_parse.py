"""Benchmark: reading LAMMPS outputs. Dump frames with ``lmpdem.logparse.read_dump_frames``
against a plain numpy read of the same file (``numpy.loadtxt`` of the whole atom block, headers
skipped by known line numbers) and MDAnalysis's LAMMPSDUMP reader; log parsing in MB/s.

Writes ``bench/parse.json`` and prints a table.

    .venv/bin/python bench/bench_parse.py [--atoms 32000] [--frames 10]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import write_record  # noqa: E402

from lmpdem.logparse import parse_log, read_dump_frames  # noqa: E402


def write_dump(path: Path, atoms: int, frames: int) -> None:
    rng = np.random.default_rng(1)
    with open(path, "w") as f:
        for k in range(frames):
            f.write(f"ITEM: TIMESTEP\n{k * 100}\nITEM: NUMBER OF ATOMS\n{atoms}\n"
                    "ITEM: BOX BOUNDS ff ff ff\n0 1\n0 1\n0 1\nITEM: ATOMS id type x y z radius\n")
            a = np.column_stack([np.arange(1, atoms + 1), np.ones(atoms), rng.random((atoms, 4))])
            np.savetxt(f, a, fmt=["%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g"])


def write_log(path: Path, rows: int) -> None:
    with open(path, "w") as f:
        f.write("LAMMPS (22 Jul 2025)\n"
                "Per MPI rank memory allocation (min/avg/max) = 1 | 1 | 1 Mbytes\n")
        f.write("   Step   KinEng   PotEng   Press   c_f   v_s\n")
        rng = np.random.default_rng(2)
        for i in range(rows):
            v = rng.random(5)
            f.write(f"{i:10d} {v[0]:.8g} {v[1]:.8g} {v[2]:.8g} {v[3]:.8g} {v[4]:.8g}\n")
        f.write(f"Loop time of 1.0 on 1 procs for {rows} steps with 1 atoms\n")


def numpy_reference(path: Path, atoms: int, frames: int) -> list[np.ndarray]:
    out = []
    with open(path) as fh:
        for _ in range(frames):
            for _ in range(9):
                fh.readline()
            out.append(np.loadtxt(fh, max_rows=atoms))
    return out


def timed(fn, *args):
    t0 = time.perf_counter()
    res = fn(*args)
    return time.perf_counter() - t0, res


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--atoms", type=int, default=32000)
    ap.add_argument("--frames", type=int, default=10)
    a = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        dump, logf = Path(tmp) / "big.dump", Path(tmp) / "log.lammps"
        write_dump(dump, a.atoms, a.frames)
        write_log(logf, 200_000)
        mb, mb_log = os.path.getsize(dump) / 1e6, os.path.getsize(logf) / 1e6
        t_ours, ours = timed(read_dump_frames, dump)
        t_np, ref = timed(numpy_reference, dump, a.atoms, a.frames)
        assert len(ours) == len(ref) and all(np.array_equal(o[2], r)
                                             for o, r in zip(ours, ref, strict=True))
        t_log, _ = timed(parse_log, logf)
        try:
            import MDAnalysis as mda

            def mda_read():
                u = mda.Universe(str(dump), format="LAMMPSDUMP", atom_style="id type x y z")
                return [ts.positions.copy() for ts in u.trajectory]

            t_mda, _ = timed(mda_read)
        except Exception as exc:  # noqa: BLE001 - report, don't fail the suite
            t_mda = float("nan")
            print(f"MDAnalysis read failed: {exc}")
    rec = {"dump_MB": mb, "log_MB": mb_log,
           "dump_MB_per_s": {"lmpdem": mb / t_ours, "numpy_loadtxt": mb / t_np,
                             "MDAnalysis": mb / t_mda},
           "lmpdem_over_numpy": t_np / t_ours, "log_MB_per_s": mb_log / t_log}
    write_record("parse", rec)
    r = rec["dump_MB_per_s"]
    print(f"dump: lmpdem {r['lmpdem']:.0f} MB/s, numpy {r['numpy_loadtxt']:.0f} MB/s, "
          f"MDAnalysis {r['MDAnalysis']:.0f} MB/s; log: {rec['log_MB_per_s']:.0f} MB/s")


if __name__ == "__main__":
    main()
