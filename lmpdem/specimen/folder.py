"""The specimen folder: the format the virtual tests read, its one dataclass, reader and writer.

A specimen folder (a ``specimen`` run folder, or any folder with these files) holds:

- ``specimen.data``: a LAMMPS data file, ``atom_style bpm/sphere`` (``id mol type diameter
  density x y z``), atom type 1 = mortar sphere, 2 = aggregate sphere (molecule ID > 0 = its
  rigid body); bond type 1 = mortar-mortar, 2 = aggregate-mortar;
- ``bodies.infile`` when there are aggregate bodies (``fix rigid/small ... infile``: the true
  mass, centre and inertia of each aggregate);
- ``specimen.json``: the geometry (``diameter_m``, ``height_m``, ``z_bottom_m``, ``z_top_m``,
  ``fill_diameter_m``), the mortar spheres' density (``mortar_density_kg_m3``, the one density
  key), the counts and what built it;
- ``fill/specimen.restart`` (specimen scene only): the specimen read back into LAMMPS.

:class:`SpecimenFiles` is a specimen in memory; :meth:`SpecimenFiles.files` gives the texts to
write (the runner writes them) and :func:`load_specimen` reads a folder back. The built-in
mortar cylinder (:mod:`lmpdem.specimen.mortar`) and the specimen scene both make one.

Example:
    >>> spec = SpecimenFiles("data", {"n_atoms": 1, "mortar_density_kg_m3": 2000.0})
    >>> sorted(spec.files())
    ['specimen.data', 'specimen.json']
    >>> mortar_density(spec.meta)
    2000.0
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import RunFolderError

DATA, INFILE, META = "specimen.data", "bodies.infile", "specimen.json"
FILL_DIR, RESTART = "fill", "specimen.restart"
#: the key of the mortar spheres' density in ``specimen.json``
DENSITY_KEY = "mortar_density_kg_m3"


@dataclass
class SpecimenFiles:
    """A specimen in memory: the data file and infile texts and the description."""

    data: str
    meta: dict[str, Any]
    infile: str | None = None

    @property
    def n_atoms(self) -> int:
        return int(self.meta.get("n_atoms", 0))

    @property
    def n_bonds(self) -> int:
        return int(self.meta.get("n_bonds", 0))

    def files(self) -> dict[str, str]:
        """The folder's files, by name."""
        out = {DATA: self.data, META: json.dumps(self.meta, indent=2, sort_keys=True) + "\n"}
        if self.infile is not None:
            out[INFILE] = self.infile
        return out


def load_specimen(folder: str | Path) -> SpecimenFiles:
    """Read a specimen folder (a complete specimen run folder or a folder of the files)."""
    p = Path(folder)
    if not p.is_dir():
        raise RunFolderError(f"specimen folder {p} does not exist; build one first "
                             "(`lmpdem run specimen ...`) or leave `specimen` empty for the "
                             "built-in mortar cylinder.")
    man = p / "manifest.json"
    if man.exists() and _json(man).get("status") != "complete":
        raise RunFolderError(f"specimen run {p} is not complete; finish or rerun it first.")
    for name in (DATA, META):
        if not (p / name).is_file():
            raise RunFolderError(f"specimen folder {p} has no {name}; it is not a specimen.")
    meta = _json(p / META)
    if DENSITY_KEY not in meta:
        raise RunFolderError(f"{p / META} has no {DENSITY_KEY}; it was not written by lmpdem's "
                             "specimen scene. Rebuild the specimen (`lmpdem run specimen`).")
    infile = (p / INFILE).read_text() if (p / INFILE).exists() else None
    return SpecimenFiles((p / DATA).read_text(), meta, infile)


def _json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise RunFolderError(f"{path} is not valid JSON ({exc}); the folder is damaged: "
                             "rebuild it.") from None
    if not isinstance(data, dict):
        raise RunFolderError(f"{path} holds a {type(data).__name__}, not a JSON object; "
                             "rebuild the folder.")
    return data


def mortar_density(meta: dict[str, Any]) -> float:
    """The mortar spheres' density recorded in ``specimen.json`` (kg/m^3)."""
    return float(meta[DENSITY_KEY])


def describe(spec: SpecimenFiles) -> dict[str, Any]:
    """The specimen's description, for a test's manifest."""
    return {"n_atoms": spec.n_atoms, "n_bonds": spec.n_bonds} | spec.meta
