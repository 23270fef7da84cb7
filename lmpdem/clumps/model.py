"""The :class:`Clump`: a rigid body of overlapping spheres plus the solid it stands for.

Everything in SI units (metres, kilograms). Sphere centres are in the body frame: z up (the
aggregate lies on its flat base), origin at the centre of mass of the solid.

>>> import numpy as np
>>> from lmpdem.clumps.massprops import ellipsoid_mass_properties
>>> mp = ellipsoid_mass_properties((2e-3, 1e-3, 1e-3), 2700.0)
>>> c = Clump(np.zeros((1, 3)), np.array([1e-3]), mp, solid="ellipsoid", family="example")
>>> c.n_spheres, round(c.mass_kg * 1e6, 3)
(1, 22.619)
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .geometry import max_feret, outline_2d, passage_size, simplify_polygon
from .massprops import MassProperties, sphere_union_volume

__all__ = ["Clump", "measure_pgf", "measure_sar", "PGF_AREA_TOL_RF"]

#: Visvalingam-Whyatt tolerance of the measured PGF, as a fraction of r * F (sphere radius
#: times the maximum axis of the outline). A lattice step (height <= r) on an edge (length
#: <= F) makes a triangle of area <= r F / 2; real corners of a polygon with edges >= 2 r
#: make triangles near 0.03 F^2. 0.1 r F was chosen on generated clumps (docs/clumps.md).
PGF_AREA_TOL_RF = 0.1


@dataclass
class Clump:
    """A rigid clump.

    Attributes:
        centres: (n, 3) sphere centres, m, body frame (origin at the solid's centre of mass).
        radii: (n,) sphere radii, m.
        props: mass, volume, centre of mass (zero in the body frame) and inertia tensor of the
            solid the clump stands for (not the sum over spheres).
        solid: what that solid is: "cut-polyhedron", "ellipsoid", "polygon-prism", "mesh".
        family: "cuboid-cut", "ellipsoid", "polygon", "filled-mesh".
        drawn: every value drawn or chosen to build it (sieve, R, SAR, PGF, planes, seed...).
        solid_vertices, solid_faces: the solid's surface (body frame), when it has one.
    """

    centres: np.ndarray
    radii: np.ndarray
    props: MassProperties
    solid: str
    family: str
    drawn: dict[str, Any] = field(default_factory=dict)
    solid_vertices: np.ndarray | None = None
    solid_faces: np.ndarray | None = None
    name: str = "clump"

    @property
    def n_spheres(self) -> int:
        """Number of spheres."""
        return int(len(self.centres))

    @property
    def mass_kg(self) -> float:
        """Mass of the solid, kg."""
        return float(self.props.mass)

    @property
    def density_kg_m3(self) -> float:
        """Density used, kg/m^3."""
        return float(self.props.mass / self.props.volume)

    @property
    def inertia(self) -> np.ndarray:
        """Inertia tensor about the centre of mass, body frame, kg m^2."""
        return self.props.inertia

    @property
    def principal_moments(self) -> np.ndarray:
        """Principal moments of inertia, ascending, kg m^2."""
        return self.props.principal[0]

    @property
    def principal_axes(self) -> np.ndarray:
        """Rotation matrix whose columns are the principal axes (body frame)."""
        return self.props.principal[1]

    @property
    def extent(self) -> np.ndarray:
        """Size of the sphere envelope's bounding box along x, y, z (m)."""
        r = self.radii[:, None]
        return (self.centres + r).max(0) - (self.centres - r).min(0)

    @property
    def bounding_radius(self) -> float:
        """Largest distance from the centre of mass to a sphere surface (m)."""
        return float((np.linalg.norm(self.centres, axis=1) + self.radii).max())

    def passage_size(self) -> float:
        """Side of the smallest square opening the sphere envelope passes (m); see geometry."""
        return passage_size(self.centres, pad=float(self.radii.max()))

    def passes(self, lower_m: float, upper_m: float) -> bool:
        """Virtual sieve: passes the ``upper_m`` opening and is retained on ``lower_m``."""
        s = self.passage_size()
        return bool(lower_m < s <= upper_m)

    def union_volume(self, voxels_per_radius: int = 6) -> float:
        """Volume of the union of the spheres (voxel count), m^3."""
        return sphere_union_volume(self.centres, self.radii, voxels_per_radius=voxels_per_radius)

    def volume_match(self, voxels_per_radius: int = 6) -> float:
        """Union-of-spheres volume over the solid's volume (1.0 = perfect fill)."""
        return self.union_volume(voxels_per_radius) / float(self.props.volume)

    def summary(self) -> dict[str, Any]:
        """JSON-ready record: sizes, mass properties, drawn values."""
        w, rot = self.props.principal
        return {
            "name": self.name,
            "family": self.family,
            "solid": self.solid,
            "n_spheres": self.n_spheres,
            "sphere_radius_m": [float(self.radii.min()), float(self.radii.max())],
            "mass_kg": self.mass_kg,
            "volume_m3": float(self.props.volume),
            "density_kg_m3": self.density_kg_m3,
            "com_m": [float(x) for x in self.props.com],
            "inertia_kg_m2": [float(x) for x in self.props.lammps6()],
            "principal_moments_kg_m2": [float(x) for x in w],
            "principal_axes": rot.tolist(),
            "extent_m": [float(x) for x in self.extent],
            "bounding_radius_m": self.bounding_radius,
            "drawn": _jsonable(self.drawn),
        }


def _jsonable(x: Any) -> Any:
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    json.dumps(x)
    return x


def measure_pgf(clump: Clump, area_tol_rf: float = PGF_AREA_TOL_RF) -> int:
    """Measured PGF: edge count of the clump's outline seen from above (z), after
    Visvalingam-Whyatt simplification with tolerance ``area_tol_rf * r * F``.

    The outline of the union of the projected disks is the hull of their centres grown by the
    radius; its corners are the hull's vertices, so the hull of the centres is simplified.
    """
    r = float(clump.radii.max())
    xy = clump.centres[:, :2]
    hull = outline_2d(xy)
    if len(hull) < 3:
        return 2
    feret = max_feret(xy) + 2.0 * r
    poly = simplify_polygon(hull, area_tol_rf * r * feret)
    return int(len(poly))


def measure_sar(clump: Clump) -> float:
    """Measured SAR: maximum axis length of the outline from above over the thickness (z).

    >>> import numpy as np
    >>> from lmpdem.clumps.massprops import ellipsoid_mass_properties
    >>> c = Clump(np.array([[0, 0, 0], [4, 0, 0.0]]), np.array([1.0, 1.0]),
    ...           ellipsoid_mass_properties((3, 1, 1), 1.0), "ellipsoid", "x")
    >>> measure_sar(c)
    3.0
    """
    r = clump.radii
    feret = max_feret(clump.centres[:, :2]) + 2.0 * float(r.max())
    z = clump.centres[:, 2]
    thick = float((z + r).max() - (z - r).min())
    return feret / thick


