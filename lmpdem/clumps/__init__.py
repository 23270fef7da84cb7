"""Aggregate clumps: cuboid-cut generation from shape statistics, template families, the
sphere filler, true rigid-body properties and LAMMPS files. See ``docs/clumps.md``.

>>> from lmpdem.clumps import CuboidCutGenerator
>>> clumps = CuboidCutGenerator(9.5, r_e_m=1.25e-3, seed=1).generate(3)
>>> len(clumps)
3
"""

from .generator import (
    DEFAULT_SIZE_OVER_R_E,
    CuboidCutGenerator,
    GenerationReport,
    default_r_e,
    resolve_statistics,
)
from .lammps_io import (
    placed_com,
    read_index,
    rigid_infile_text,
    write_library,
    write_molecule,
    write_rigid_infile,
)
from .massprops import (
    LIMESTONE_DENSITY_KG_M3,
    MassProperties,
    ellipsoid_mass_properties,
    mesh_mass_properties,
    sphere_union_volume,
)
from .model import Clump, measure_pgf, measure_sar
from .templates import (
    ELLIPSOID_SPHERES,
    POLYGON_DISKS,
    ellipsoid_clump,
    ellipsoid_family,
    fill_mesh,
    polygon_clump,
    polygon_family,
)

__all__ = [
    "Clump", "CuboidCutGenerator", "GenerationReport", "resolve_statistics", "default_r_e",
    "DEFAULT_SIZE_OVER_R_E", "measure_pgf",
    "measure_sar", "MassProperties", "mesh_mass_properties", "ellipsoid_mass_properties",
    "sphere_union_volume", "LIMESTONE_DENSITY_KG_M3", "ELLIPSOID_SPHERES", "POLYGON_DISKS",
    "ellipsoid_clump", "ellipsoid_family", "polygon_clump", "polygon_family", "fill_mesh",
    "write_molecule", "write_library", "read_index", "rigid_infile_text",
    "write_rigid_infile", "placed_com",
]
