"""Shared fixtures. Engine tests run the real LAMMPS on small systems; nothing is mocked."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

import pytest

VENV_BIN = Path(sys.executable).parent


@pytest.fixture
def lmp_bin() -> str:
    """The wheel's `lmp` launcher of this environment."""
    exe = VENV_BIN / "lmp"
    assert exe.exists(), f"{exe} missing: run `make install`"
    return str(exe)


@pytest.fixture
def has_mpiexec() -> bool:
    return (VENV_BIN / "mpiexec").exists() or shutil.which("mpiexec") is not None


GOLDEN = Path(__file__).parent / "golden"


@pytest.fixture
def golden():
    """Compare a rendered text with ``tests/golden/NAME``; ``LMPDEM_REGEN_GOLDEN=1`` rewrites it."""

    def check(name: str, text: str) -> None:
        path = GOLDEN / name
        if os.environ.get("LMPDEM_REGEN_GOLDEN"):
            path.write_text(text)
        assert text == path.read_text(), (f"{name} differs from {path}; "
                                          "LMPDEM_REGEN_GOLDEN=1 rewrites it")

    return check


@pytest.fixture(scope="session")
def slurm(tmp_path_factory):
    """A real single-node SLURM (slurmctld + slurmd + munged, 2 CPUs) on localhost for the
    session, configured in a temporary folder (``tests/slurm_cluster.py``); every daemon it
    started is stopped at the end. Skipped, with the reason, without slurm-wlm and munge."""
    from slurm_cluster import SlurmCluster, missing

    why = missing()
    if why:
        pytest.skip(why)
    cluster = SlurmCluster(tmp_path_factory.mktemp("slurm"))
    try:
        cluster.start()
        yield cluster
    finally:
        cluster.stop()
