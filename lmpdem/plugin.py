"""Locate lmpdem's LAMMPS plugin (the Burger's bond).

``import lammps`` calls every ``lammps.plugins`` entry point at import time, so
:func:`plugin_dir` must stay cheap and must never raise.
"""

from __future__ import annotations

from pathlib import Path

PLUGIN_DIR = Path(__file__).resolve().parent / "_plugins"


def plugin_dir() -> str:
    """Folder that holds the built plugin; the wheel's launcher adds it to LAMMPS_PLUGIN_PATH."""
    return str(PLUGIN_DIR)
