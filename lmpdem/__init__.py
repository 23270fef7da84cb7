"""lmpdem: virtual asphalt-mixture specimens and virtual laboratory tests on LAMMPS.

The whole pipeline in a few lines (each step writes a run folder; see README.md)::

    import lmpdem
    spec = lmpdem.run("specimen", {"gradation": "AC-16", "specimen_diameter_m": 0.05,
                                   "specimen_height_m": 0.05, "column_height_m": 0.125},
                      out="runs/s50")
    test = lmpdem.run("uniaxial", {"specimen": str(spec.run_dir)}, out="runs/u50")
    test["peak_stress_Pa"], test.curve()["stress_Pa"]
    lmpdem.Result.load("runs/u50")          # later, from the folder

``import lmpdem`` stays light: ``import lammps`` calls :func:`lmpdem.plugin.plugin_dir` through
its entry point, so the heavier modules load only when first used.
"""

from __future__ import annotations

from typing import Any

__version__ = "0.1.0"

_API = {"run": "runner", "write_deck": "runner", "execute": "runner", "resume": "runner",
        "finish": "runner",
        "Result": "runner", "make_params": "runner", "SCENES": "scenes", "get_scene": "scenes"}


def __getattr__(name: str) -> Any:
    if name in _API:
        import importlib

        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module 'lmpdem' has no attribute {name!r}")


__all__ = ["__version__", *_API]
