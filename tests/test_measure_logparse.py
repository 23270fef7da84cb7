import math

import numpy as np
import pytest

from lmpdem.logparse import parse_text, read_dump_frames
from lmpdem.measure import overlaps, slab_packing_fraction, sphere_volume_in_slab


def test_sphere_cut_by_planes_is_exact():
    r = np.array([1.0, 1.0, 1.0])
    z = np.array([0.0, 0.5, 10.0])
    v = sphere_volume_in_slab(z, r, 0.0, 5.0)
    assert v[0] == pytest.approx(2 * math.pi / 3)            # half sphere
    h = 1.5                                                  # cap of height 1.5
    assert v[1] == pytest.approx(math.pi * h * h * (3 - h) / 3)
    assert v[2] == 0.0


def test_simple_cubic_lattice_fraction():
    a = 1.0
    g = np.arange(0, 20) * a + 0.5
    x, y, zz = np.meshgrid(g, g, g, indexing="ij")
    z = zz.ravel()
    r = np.full(z.size, 0.5)
    phi = slab_packing_fraction(z, r, 20.0 * 20.0, 3.3, 15.3)   # whole periods, planes cut spheres
    assert phi == pytest.approx(math.pi / 6, rel=1e-12)


def test_overlaps():
    xyz = np.array([[0, 0, 0], [0.9, 0, 0], [5, 5, 5]], float)
    assert overlaps(xyz, np.full(3, 0.5)).tolist() == pytest.approx([0.1])


LOG = """LAMMPS (22 Jul 2025 - Update 4)
units si
Per MPI rank memory allocation (min/avg/max) = 5 | 5 | 5 Mbytes
   Step          KinEng    c_x
         0   1.5   2
WARNING: something odd (src/x.cpp:1)
        10   -nan   3
Loop time of 0.25 on 1 procs for 10 steps with 2 atoms
Per MPI rank memory allocation (min/avg/max) = 5 | 5 | 5 Mbytes
   Step          KinEng
        10   1
Loop time of 0.5 on 1 procs for 0 steps with 2 atoms
ERROR: Lost atoms: original 2 current 1 (src/thermo.cpp:1)
Last input line: run 10
"""


def test_log_tables_warnings_error():
    s = parse_text(LOG)
    assert len(s.thermo) == 2
    assert s.thermo[0]["Step"].tolist() == [0, 10]
    assert math.isnan(s.thermo[0]["KinEng"][1])
    assert s.thermo[1]["KinEng"].tolist() == [1.0]
    assert s.warnings == ["WARNING: something odd (src/x.cpp:1)"]
    assert s.error.startswith("ERROR: Lost atoms") and s.last_command == "run 10"
    assert s.loop_time_s == pytest.approx(0.75) and s.version == "22 Jul 2025 - Update 4"


def test_dump_reader(tmp_path):
    f = tmp_path / "d.dump"
    f.write_text("ITEM: TIMESTEP\n5\nITEM: NUMBER OF ATOMS\n2\nITEM: BOX BOUNDS ff ff ff\n"
                 "0 1\n0 1\n0 1\nITEM: ATOMS id x radius\n1 0.123456789012345678 0.5\n2 0.2 0.5\n"
                 "ITEM: TIMESTEP\n6\nITEM: NUMBER OF ATOMS\n1\nITEM: BOX BOUNDS ff ff ff\n"
                 "0 1\n0 1\n0 1\nITEM: ATOMS id x radius\n1 0.3 0.5\n")
    frames = read_dump_frames(f)
    assert [fr[0] for fr in frames] == [5, 6]
    assert frames[0][1] == ["id", "x", "radius"] and frames[1][2].shape == (1, 3)
    assert frames[0][2][0, 1] == 0.123456789012345678
