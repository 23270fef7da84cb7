"""Grading delivery (docs/method.md section 6): clumps of each coarse sieve group placed at random,
non-overlapping positions in the tall column until each group's mass target is reached.

Placement, in Python and seeded:

* groups are delivered from the largest down (large clumps are the hardest to place);
* clump ``i`` of a group comes from the group's :class:`~lmpdem.clumps.CuboidCutGenerator`
  (seed ``[seed, group index]``), is given a uniformly random orientation and a uniformly
  random centre in the column; it is accepted when every sphere lies inside the column (centre
  at least one sphere radius from the floor, the top and the side) and no sphere overlaps a
  sphere of a clump already placed; else a new position and orientation are drawn (up to
  ``max_attempts``);
* overlap test: the clump centres and bounding radii give the few neighbours whose bounding
  spheres intersect the candidate's (a vectorised distance test); only for those a k-d tree
  of the neighbour's spheres is queried with the candidate's spheres;
* a group takes clumps while one more brings its mass nearer the target
  (``|M + m - T| < |M - T|``); once less than two clump masses are missing,
  ``final_candidates`` clumps are drawn and the subset of them whose total fits the rest best
  is placed (:func:`best_subset`; stated deviation from the plain "place until reached": the
  19-31.5 mm groups hold two to ten clumps, and one clump more or less moves their share by
  20-50 %; the single best clump of the old rule left AC-25 seed 3 at R^2 = 0.983).

Before anything is generated, :func:`check_capacity` refuses a mass target the column (or
the compacted specimen) cannot hold at a sensible porosity.

Two resolutions (docs/specimen.md, :mod:`lmpdem.specimen.resolution`): the shapes come from
the generator at its default rule (``r_e = mean opening / size_over_r_e``); for the
compaction each solid is re-meshed (:func:`remesh`) with coarser spheres, and with
``shell_only`` only the spheres that can touch anything are kept (:func:`shell_spheres`).
The mass, centre and inertia of each body are the solid's (the infile), never the spheres'.

>>> from lmpdem.specimen.gradation import builtin, mass_targets
>>> t = mass_targets(builtin("AC-16"), diameter_m=0.05, height_m=0.05)
>>> d = deliver(t, column_diameter_m=0.05, column_height_m=0.125, seed=1, groups_mm=[4.75])
>>> d.groups[0]["count"] > 10
True
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from ..checks import check_number, check_positive
from ..clumps import Clump, CuboidCutGenerator
from ..errors import InputError
from .resolution import DEFAULT_DEM_SIZE_OVER_R, DEFAULT_SIZE_OVER_R_E, remesh, shell_spheres

log = logging.getLogger(__name__)

__all__ = ["PlacedClump", "Delivery", "deliver", "check_capacity", "shell_spheres",
           "MAX_DELIVERY_FRACTION", "MAX_PACKING_FRACTION", "DEFAULT_SIZE_OVER_R_E",
           "DEFAULT_DEM_SIZE_OVER_R", "best_subset", "remesh"]

#: Largest solid fraction the random sequential placement reaches in reasonable time in the
#: delivery column (random sequential addition of compact bodies jams near 0.3-0.38).
MAX_DELIVERY_FRACTION = 0.30
#: Largest coarse solid fraction a compacted skeleton can reach: random close packing of
#: polydisperse angular particles is about 0.60-0.65; above it no compaction reaches the height.
MAX_PACKING_FRACTION = 0.62


@dataclass
class PlacedClump:
    """One aggregate in the column.

    Attributes:
        group_mm: lower sieve of its group.
        clump: the clump (body frame: origin at the solid's centre of mass).
        com_m: centre of mass in the box, m.
        rotation: body-to-box rotation matrix.
    """

    group_mm: float
    clump: Clump
    com_m: np.ndarray
    rotation: np.ndarray

    def sphere_centres(self, centres: np.ndarray | None = None) -> np.ndarray:
        """Sphere centres in the box (the clump's, or ``centres`` given in the body frame)."""
        c = self.clump.centres if centres is None else centres
        return c @ self.rotation.T + self.com_m

    @property
    def mass_kg(self) -> float:
        """Mass of the solid."""
        return self.clump.mass_kg

    @property
    def volume_m3(self) -> float:
        """Volume of the solid."""
        return float(self.clump.props.volume)

    def inertia_box(self) -> np.ndarray:
        """Inertia tensor about the centre of mass in box axes, kg m^2."""
        r = self.rotation
        return r @ self.clump.inertia @ r.T


@dataclass
class Delivery:
    """The delivered skeleton: placed clumps, the column, per-group counts and timings."""

    placed: list[PlacedClump]
    column_radius_m: float
    column_height_m: float
    groups: list[dict[str, Any]]
    seconds: dict[str, float] = field(default_factory=dict)
    shell_only: bool = True
    seed: int = 0

    def dem_spheres(self, k: int) -> np.ndarray:
        """Body-frame centres of the spheres the DEM uses for clump ``k``."""
        c = self.placed[k].clump
        return shell_spheres(c) if self.shell_only else c.centres

    def volume_by_group(self) -> dict[float, float]:
        """Solid volume of the placed clumps per group (lower sieve mm -> m^3)."""
        out: dict[float, float] = {}
        for p in self.placed:
            out[p.group_mm] = out.get(p.group_mm, 0.0) + p.volume_m3
        return out

    def summary(self) -> dict[str, Any]:
        """JSON-ready record for the manifest."""
        vol = sum(p.volume_m3 for p in self.placed)
        col = math.pi * self.column_radius_m**2 * self.column_height_m
        return {"clumps": len(self.placed), "groups": self.groups,
                "spheres": int(sum(len(self.dem_spheres(k)) for k in range(len(self.placed)))),
                "column_radius_m": self.column_radius_m, "column_height_m": self.column_height_m,
                "solid_fraction_in_column": vol / col, "shell_only": self.shell_only,
                "seed": self.seed, "seconds": self.seconds}


def best_subset(masses: Sequence[float], rest: float) -> list[int]:
    """Indices of the subset of ``masses`` whose sum is nearest ``rest`` (the empty subset
    included; ties go to fewer clumps, then to the earlier ones).

    >>> best_subset([56.7, 39.4, 48.0, 70.4], 91.8)
    [0, 1]
    >>> best_subset([50.0], 20.0)
    []
    """
    n = len(masses)
    if n > 16:
        raise InputError(f"final_candidates = {n} is above 16 (the subset search is exhaustive).")
    m = np.asarray(masses, dtype=float)
    best: tuple[float, int, tuple[int, ...]] = (abs(rest), 0, ())
    for k in range(1, 1 << n):
        idx = tuple(i for i in range(n) if k >> i & 1)
        key = (abs(rest - float(m[list(idx)].sum())), len(idx), idx)
        if key < best:
            best = key
    return list(best[2])

def check_capacity(coarse_volume_m3: float, column_radius_m: float, column_height_m: float,
                   specimen_height_m: float) -> dict[str, float]:
    """Refuse a coarse volume that the delivery column or the specimen cannot hold.

    Returns the two solid fractions. Raises :class:`InputError` naming the value and the limit.

    >>> round(check_capacity(3.9e-4, 0.05, 0.25, 0.1)["specimen"], 3)
    0.497
    """
    col = math.pi * column_radius_m**2 * column_height_m
    spec = math.pi * column_radius_m**2 * specimen_height_m
    f_col, f_spec = coarse_volume_m3 / col, coarse_volume_m3 / spec
    if f_spec > MAX_PACKING_FRACTION:
        raise InputError(
            f"the coarse aggregate ({coarse_volume_m3 * 1e6:.0f} cm^3 of solid) would fill "
            f"{100 * f_spec:.1f} % of the {specimen_height_m * 1e3:g} mm specimen, above the "
            f"{100 * MAX_PACKING_FRACTION:.0f} % a compacted skeleton can reach (porosity "
            f"{100 * (1 - f_spec):.1f} % < {100 * (1 - MAX_PACKING_FRACTION):.0f} %); lower the "
            "coarse content (gradation, asphalt content, air voids) or make the specimen taller.")
    if f_col > MAX_DELIVERY_FRACTION:
        need = coarse_volume_m3 / (MAX_DELIVERY_FRACTION * math.pi * column_radius_m**2)
        raise InputError(
            f"the coarse aggregate would fill {100 * f_col:.1f} % of the delivery column "
            f"({column_height_m * 1e3:g} mm high), above the {100 * MAX_DELIVERY_FRACTION:.0f} % "
            f"random placement can reach; give column_height_mm >= {need * 1e3:.0f}.")
    return {"column": f_col, "specimen": f_spec}


def _random_rotation(rng: np.random.Generator) -> np.ndarray:
    return Rotation.random(random_state=rng).as_matrix()


class _Column:
    """Placed clumps with their bounding spheres and per-clump k-d trees."""

    def __init__(self, radius: float, height: float, capacity: int = 1024) -> None:
        self.R, self.H = radius, height
        self.centres = np.zeros((capacity, 3))
        self.bound = np.zeros(capacity)
        self.trees: list[cKDTree] = []
        self.r_sphere: list[float] = []
        self.n = 0

    def fits_walls(self, pts: np.ndarray, r: float) -> bool:
        rr = pts[:, 0] ** 2 + pts[:, 1] ** 2
        return bool(rr.max() <= (self.R - r) ** 2 and pts[:, 2].min() >= r
                    and pts[:, 2].max() <= self.H - r)

    def free(self, com: np.ndarray, bound: float, pts: np.ndarray, r: float) -> bool:
        if self.n == 0:
            return True
        d2 = ((self.centres[: self.n] - com) ** 2).sum(1)
        near = np.nonzero(d2 < (self.bound[: self.n] + bound) ** 2)[0]
        for j in near:
            dist, _ = self.trees[j].query(pts, k=1, distance_upper_bound=r + self.r_sphere[j])
            if np.isfinite(dist).any():
                return False
        return True

    def add(self, com: np.ndarray, bound: float, pts: np.ndarray, r: float) -> None:
        if self.n == len(self.bound):
            self.centres = np.vstack([self.centres, np.zeros_like(self.centres)])
            self.bound = np.concatenate([self.bound, np.zeros_like(self.bound)])
        self.centres[self.n], self.bound[self.n] = com, bound
        self.trees.append(cKDTree(pts))
        self.r_sphere.append(r)
        self.n += 1


def deliver(
    targets: dict[str, Any],
    *,
    column_diameter_m: float = 0.1,
    column_height_m: float = 0.25,
    seed: int = 1,
    sphere_ratio: float | None = None,
    size_over_r_e: float = DEFAULT_SIZE_OVER_R_E,
    dem_size_over_r: float | None = DEFAULT_DEM_SIZE_OVER_R,
    shell_only: bool = True,
    max_attempts: int = 20000,
    groups_mm: Sequence[float] | None = None,
    final_candidates: int = 8,
    generator_options: dict[str, Any] | None = None,
) -> Delivery:
    """Deliver the coarse groups of ``targets`` (from :func:`~.gradation.mass_targets`).

    Args:
        column_diameter_m, column_height_m: the delivery column (the method's 100 x 250 mm).
        seed: seeds the clump generators and the placement.
        sphere_ratio: DEM sphere radius over the group's lower sieve; None (default): the
            generator's rule ``r_e = mean opening / size_over_r_e`` (module docstring).
        size_over_r_e: mean sieve opening of a group over the generator's r_e, the shape
            resolution (default 10, :data:`DEFAULT_SIZE_OVER_R_E`).
        dem_size_over_r: mean sieve opening over the radius of the DEM spheres each solid is
            re-meshed with for the compaction (:func:`remesh`; default 5); None keeps the
            generator's spheres. ``sphere_ratio`` given: its radius is used for both.
        shell_only: keep only the clump spheres that can touch anything.
        max_attempts: positions tried for one clump before the column counts as full.
        groups_mm: deliver only these groups (lower sieves), e.g. for tests.
        final_candidates: clumps drawn to choose the best-fitting one once less than two
            clump masses are missing from a group's target (1 = plain nearest count).
        generator_options: extra keyword arguments of :class:`CuboidCutGenerator`.

    Raises:
        InputError: the column cannot take a clump after ``max_attempts`` tries.
    """
    radius = 0.5 * check_positive("column_diameter_m", column_diameter_m, unit="m")
    height = check_positive("column_height_m", column_height_m, unit="m")
    ratio = None if sphere_ratio is None else check_number("sphere_ratio", sphere_ratio,
                                                            lo=0.05, hi=0.45)
    size_over = check_number("size_over_r_e", size_over_r_e, lo=2.0, lo_open=True, hi=40.0)
    dem_over = None if (dem_size_over_r is None or ratio is not None) else check_number(
        "dem_size_over_r", dem_size_over_r, lo=1.0, hi=40.0)
    max_attempts = int(check_number("max_attempts", max_attempts, lo=1, integer=True))
    groups = sorted(targets["groups"], key=lambda g: -g["lower_mm"])
    if groups_mm is not None:
        want = {round(float(x), 6) for x in groups_mm}
        groups = [g for g in groups if round(g["lower_mm"], 6) in want]
    rng = np.random.default_rng([int(seed), 7919])
    col = _Column(radius, height)
    placed: list[PlacedClump] = []
    out_groups: list[dict[str, Any]] = []
    t_gen = t_place = 0.0
    attempts_total = 0
    for gi, grp in enumerate(groups):
        lower = float(grp["lower_mm"])
        target = float(grp["mass_kg"])
        gen = CuboidCutGenerator(lower, r_e_m=None if ratio is None else ratio * lower * 1e-3,
                                 size_over_r_e=size_over, seed=int(seed) * 1000 + gi,
                                 **(generator_options or {}))
        mass, count, attempts, drawn = 0.0, 0, 0, 0
        queue: list[Clump] = []
        final = False
        while True:
            if not queue:
                if final:
                    break
                t0 = time.perf_counter()
                first = gen.clump(drawn)
                drawn += 1
                if target - mass < 2.0 * first.mass_kg:
                    # the last clumps of a group, chosen jointly: among ``final_candidates``
                    # drawn, the subset whose mass fits the rest of the target best (large
                    # groups hold only a handful of clumps)
                    pool = [first]
                    for _ in range(final_candidates - 1):
                        pool.append(gen.clump(drawn))
                        drawn += 1
                    pick = best_subset([x.mass_kg for x in pool], target - mass)
                    queue = [pool[i] for i in pick]
                    final = True
                elif abs(mass + first.mass_kg - target) < abs(mass - target):
                    queue = [first]
                t_gen += time.perf_counter() - t0
                if not queue:
                    break
            c = queue.pop(0)
            if dem_over is not None:
                t0 = time.perf_counter()
                c = remesh(c, 0.5e-3 * (lower + float(grp["upper_mm"])) / dem_over)
                t_gen += time.perf_counter() - t0
            t0 = time.perf_counter()
            body = shell_spheres(c) if shell_only else c.centres
            r = float(c.radii.max())
            bound = c.bounding_radius
            ok = False
            for _ in range(max_attempts):
                attempts += 1
                rot = _random_rotation(rng)
                pts0 = body @ rot.T
                lo, hi = pts0.min(0) - r, pts0.max(0) + r
                # draw the centre where the rotated clump's box stays inside the column
                rmax = radius - max(-lo[0], hi[0], -lo[1], hi[1])
                zlo, zhi = -lo[2], height - hi[2]
                if rmax <= 0 or zhi <= zlo:
                    continue
                rho = rmax * math.sqrt(rng.uniform())
                phi = 2 * math.pi * rng.uniform()
                com = np.array([rho * math.cos(phi), rho * math.sin(phi), rng.uniform(zlo, zhi)])
                pts = pts0 + com
                if not col.fits_walls(pts, r) or not col.free(com, bound, pts, r):
                    continue
                col.add(com, bound, pts, r)
                placed.append(PlacedClump(lower, c, com, rot))
                ok = True
                break
            t_place += time.perf_counter() - t0
            if not ok:
                vol = sum(p.volume_m3 for p in placed)
                frac = vol / (math.pi * radius**2 * height)
                raise InputError(
                    f"the delivery column ({2e3 * radius:g} mm x {1e3 * height:g} mm) is full: "
                    f"clump {count} of the {lower:g} mm group found no free place in "
                    f"{max_attempts} tries at a solid fraction of {100 * frac:.1f} %; give a "
                    "taller column (column_height_mm) or a smaller specimen.")
            mass += c.mass_kg
            count += 1
        attempts_total += attempts
        out_groups.append({"lower_mm": lower, "upper_mm": grp["upper_mm"], "count": count,
                           "target_mass_kg": target, "mass_kg": mass,
                           "mass_error_pct": 100 * (mass - target) / target if target else 0.0,
                           "shape_r_e_m": gen.r_e, "r_e_rule": gen.r_e_rule,
                           "sphere_radius_m": gen.r_e if dem_over is None else
                           0.5e-3 * (lower + float(grp["upper_mm"])) / dem_over,
                           "attempts": attempts,
                           "clumps_drawn": drawn,
                           "generator": gen.report.to_dict()})
        log.info("delivered %d clumps of %g mm: %.1f g of %.1f g (%d attempts)", count, lower,
                 1e3 * mass, 1e3 * target, attempts)
    out_groups.sort(key=lambda g: g["lower_mm"])
    return Delivery(placed, radius, height, out_groups,
                    seconds={"clump_generation": t_gen, "placement": t_place},
                    shell_only=shell_only, seed=int(seed))
