"""LAMMPS data files of ``atom_style bpm/sphere`` (spheres with molecule IDs and bonds), pure.

Atoms line (LAMMPS ``bpm/sphere``): ``atom-ID molecule-ID atom-type diameter density x y z``.
A molecule ID > 0 is a rigid body for ``fix rigid/small molecule``; 0 is a free sphere.

>>> import numpy as np
>>> txt = data_text(np.zeros((1, 3)), np.array([0.001]), np.array([2700.0]),
...                 mol=np.array([1]), types=np.array([1]), box=((-1, 1), (-1, 1), (0, 1)))
>>> "1 1 1 0.002 2700" in txt
True
"""

from __future__ import annotations

from collections.abc import Sequence
from io import StringIO

import numpy as np

__all__ = ["data_text", "atoms_table", "bonds_table"]


def data_text(
    xyz: np.ndarray,
    radius: np.ndarray,
    density: np.ndarray,
    *,
    mol: np.ndarray,
    types: np.ndarray,
    box: Sequence[Sequence[float]],
    n_types: int | None = None,
    bonds: np.ndarray | None = None,
    bond_types: np.ndarray | None = None,
    n_bond_types: int = 1,
    extra_bond_per_atom: int = 0,
    title: str = "lmpdem specimen",
) -> str:
    """The text of a ``bpm/sphere`` data file (SI units, atom IDs 1..N in the given order).

    ``bonds`` is an (M, 2) array of 1-based atom IDs; ``bond_types`` its types (default 1).
    """
    n = len(xyz)
    ntypes = int(n_types if n_types is not None else max(1, int(types.max()) if n else 1))
    out = StringIO()
    nb = 0 if bonds is None else len(bonds)
    out.write(f"# {title} (SI units, atom_style bpm/sphere)\n\n{n} atoms\n{ntypes} atom types\n")
    if nb or n_bond_types and bonds is not None:
        out.write(f"{nb} bonds\n{n_bond_types} bond types\n")
    if extra_bond_per_atom:
        out.write(f"{extra_bond_per_atom} extra bond per atom\n")
    (xl, xh), (yl, yh), (zl, zh) = box
    out.write(f"\n{xl!r} {xh!r} xlo xhi\n{yl!r} {yh!r} ylo yhi\n{zl!r} {zh!r} zlo zhi\n")
    out.write("\nAtoms # bpm/sphere\n\n")
    ids = np.arange(1, n + 1)
    table = np.column_stack([ids, mol, types, 2.0 * radius, density, xyz])
    np.savetxt(out, table, fmt=["%d", "%d", "%d", "%.17g", "%.17g", "%.17g", "%.17g", "%.17g"])
    if bonds is not None and nb:
        bt = np.ones(nb, dtype=int) if bond_types is None else np.asarray(bond_types, int)
        out.write("\nBonds\n\n")
        np.savetxt(out, np.column_stack([np.arange(1, nb + 1), bt, bonds]), fmt="%d")
    return out.getvalue()


def atoms_table(data: str) -> np.ndarray:
    """The Atoms section of a ``bpm/sphere`` data file: one row per atom, the columns id,
    mol, type, diameter, density, x, y, z."""
    start = data.index("Atoms")
    body = data[start:].split("\n", 2)[2]
    end = body.find("\n\n", 1)
    block = body[: end if end > 0 else None].strip()
    return np.array(block.split(), dtype=float).reshape(-1, 8)


def bonds_table(data: str) -> np.ndarray:
    """The Bonds section of a data file: one row per bond, the columns id, type, atom1, atom2
    (integers; no rows without a Bonds section)."""
    start = data.find("\nBonds")
    if start < 0:
        return np.zeros((0, 4), dtype=np.int64)
    body = data[start + 1:].split("\n", 2)[2]
    end = body.find("\n\n", 1)
    block = body[: end if end > 0 else None].strip()
    return np.array(block.split(), dtype=np.int64).reshape(-1, 4)
