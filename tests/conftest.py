"""Shared fixtures. Engine tests run the real LAMMPS on small systems; nothing is mocked."""

from __future__ import annotations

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
