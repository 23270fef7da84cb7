"""Mortar fill (docs/method.md section 8): the whole cylinder filled with equal spheres on a regular
lattice; spheres standing in an aggregate join it, the rest are mortar, and mortar spheres are
removed at random to the target void content; bonds between touching neighbours.

Lattice (``lattice``): ``"sc"`` simple cubic with spacing one diameter (the method's count:
48,040 sites in a 100 x 100 mm cylinder with 2.5 mm spheres, a site on the axis, against its
49,520), ``"bcc"`` or
``"fcc"`` with the nearest-neighbour distance one diameter. Sites are kept whose sphere lies
inside the cylinder.

Fill rule (``rule``, stated): ``"centre"`` (default): a sphere joins the aggregate whose solid
holds its centre, i.e. the sphere overlaps the solid by at least its own radius; then the
aggregate's sites times the cell volume estimate its volume without bias. ``"overlap"``: a
sphere joins an aggregate when it overlaps the solid at all (signed distance of the centre to
the convex solid below the radius), the literal reading of the method; it inflates every
aggregate by a half sphere layer. A sphere claimed by two aggregates goes to the one it lies
deepest in, so no sphere is in two bodies and none is both mortar and aggregate. An aggregate
whose solid holds no site gets the free site nearest its centre of mass (and any aggregate left
with fewer than two spheres the free sites nearest it up to two: LAMMPS refuses one-particle
rigid bodies), so every aggregate
stays one body.

Void content (stated): every site stands for one lattice cell of the same volume, so the void
content is ``removed mortar sites / all sites``; the count removed is
``round(target x all sites)``, which puts the achieved value within ``0.5 / sites`` of the
target. The aggregate volume fraction is reported by sites and by the solids' volumes.

Bonds: sphere pairs closer than ``bond_factor`` diameters (the lattice's nearest neighbours),
mortar-mortar (type 1) and aggregate-mortar (type 2); aggregate-aggregate pairs are left to the
slip contact and pairs inside one aggregate to the rigid body.

>>> sites = lattice_sites("sc", 0.0025, 0.05, 0.1)
>>> len(sites)
48040
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, cKDTree

from ..checks import check_choice, check_number, check_positive
from ..errors import InputError
from .delivery import PlacedClump

log = logging.getLogger(__name__)

__all__ = ["LATTICES", "RULES", "lattice_sites", "cell_volume", "FillResult", "fill",
           "check_fill_size", "smallest_feature_m", "check_end_mortar_layers"]

LATTICES = ("sc", "bcc", "fcc")
RULES = ("centre", "overlap")
MORTAR, AGGREGATE = 1, 2


#: Fewest fill spheres of an aggregate body (LAMMPS refuses one-particle rigid bodies).
MIN_BODY_SPHERES = 2

def cell_volume(kind: str, d: float) -> float:
    """Volume per site of a lattice with nearest-neighbour distance ``d``.

    >>> cell_volume("sc", 1.0), round(cell_volume("fcc", 1.0), 4)
    (1.0, 0.7071)
    """
    check_choice("lattice", kind, LATTICES)
    if kind == "sc":
        return d**3
    if kind == "bcc":
        a = 2.0 * d / math.sqrt(3.0)
        return a**3 / 2.0
    a = math.sqrt(2.0) * d
    return a**3 / 4.0


def lattice_sites(kind: str, d: float, radius_m: float, height_m: float) -> np.ndarray:
    """Centres of the spheres (diameter ``d``) of a lattice that lie inside the cylinder
    (axis z through the origin, floor at 0): ``x^2 + y^2 <= (R - d/2)^2``, ``d/2 <= z <= H - d/2``.
    The lattice is centred on the axis and starts half a diameter above the floor."""
    check_choice("lattice", kind, LATTICES)
    d = check_positive("fill_diameter_m", d, unit="m")
    if kind == "sc":
        a, basis = d, np.zeros((1, 3))
    elif kind == "bcc":
        a = 2.0 * d / math.sqrt(3.0)
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0.5]]) * a
    else:
        a = math.sqrt(2.0) * d
        basis = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]]) * a
    n_xy = int(math.ceil(radius_m / a)) + 1
    n_z = int(math.ceil(height_m / a)) + 1
    ix = np.arange(-n_xy, n_xy + 1) * a
    iz = np.arange(0, n_z + 1) * a + d / 2.0
    g = np.stack(np.meshgrid(ix, ix, iz, indexing="ij"), -1).reshape(-1, 3)
    pts = (g[:, None, :] + basis[None, :, :]).reshape(-1, 3)
    tol = 1e-9 * d
    keep = ((pts[:, 0] ** 2 + pts[:, 1] ** 2 <= (radius_m - d / 2) ** 2 + tol)
            & (pts[:, 2] >= d / 2 - tol) & (pts[:, 2] <= height_m - d / 2 + tol))
    pts = pts[keep]
    return pts[np.lexsort((pts[:, 0], pts[:, 1], pts[:, 2]))]


def smallest_feature_m(placed: Sequence[PlacedClump]) -> float:
    """The thinnest aggregate's thickness: the smallest extent of any solid along its own
    body axes (the clump lies on its base; the extents are its length, width and thickness)."""
    out = math.inf
    for p in placed:
        v = p.clump.solid_vertices
        ext = np.ptp(v, axis=0) if v is not None else p.clump.extent
        out = min(out, float(ext.min()))
    return out


def check_fill_size(
    d: float, placed: Sequence[PlacedClump], lower_sieve_m: float
) -> dict[str, float]:
    """Refuse a fill sphere that cannot resolve the aggregates (stated reading of "larger than
    the smallest clump feature"): larger than the smallest coarse sieve, or larger than the
    smallest sphere diameter of any clump (the size of the finest feature the clumps resolve).
    Aggregates thinner than ``d`` are counted, not refused: the nearest-site rule keeps them
    as one-sphere bodies."""
    feature = smallest_feature_m(placed)
    sphere = min(2.0 * float(p.clump.radii.min()) for p in placed)
    if d > lower_sieve_m:
        raise InputError(
            f"fill_diameter_m = {d:g} m is larger than the smallest coarse sieve "
            f"({lower_sieve_m:g} m); the fill spheres must be smaller than the aggregates they "
            f"make up: give fill_diameter_m < {lower_sieve_m:g} m.")
    if d > sphere:
        raise InputError(
            f"fill_diameter_m = {d:g} m is larger than the smallest clump feature, the "
            f"{sphere:g} m spheres of the finest clumps; give fill_diameter_m <= {sphere:g} m "
            "(or a larger sphere_ratio).")
    thin = sum(1 for p in placed if p.clump.solid_vertices is not None
               and float(np.ptp(p.clump.solid_vertices, axis=0).min()) < d)
    return {"smallest_feature_m": sphere, "thinnest_aggregate_m": feature,
            "aggregates_thinner_than_fill": thin, "lower_sieve_m": lower_sieve_m}


@dataclass
class FillResult:
    """The filled specimen.

    Attributes:
        xyz: (N, 3) centres of the kept spheres (aggregate and mortar), m.
        body: (N,) aggregate index (0-based) of each sphere, -1 for mortar.
        bonds: (M, 2) 0-based sphere indices; ``bond_types`` 1 mortar-mortar, 2 aggregate-mortar.
        stats: counts, void content, volume fractions.
    """

    xyz: np.ndarray
    body: np.ndarray
    bonds: np.ndarray
    bond_types: np.ndarray
    stats: dict[str, Any]
    #: aggregate spheres left out as interior (``interior="drop"``): centres and bodies
    interior_xyz: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    interior_body: np.ndarray = field(default_factory=lambda: np.zeros(0, int))


def _hull_equations(p: PlacedClump) -> np.ndarray:
    """Outward face planes ``n.x + b <= 0`` of the solid in box coordinates."""
    v = p.clump.solid_vertices
    if v is None:
        raise InputError(f"aggregate {p.clump.name!r} has no solid surface to fill.")
    w = v @ p.rotation.T + p.com_m
    return ConvexHull(w).equations


def check_end_mortar_layers(k: object, d: float, height_m: float) -> None:
    """Refuse an ``end_mortar_layers`` that is not a whole number from 0 or whose layers at
    each face reach a quarter of the height, naming the allowed count."""
    most = max(0, math.ceil(0.25 * height_m / d) - 1)
    if isinstance(k, bool) or not isinstance(k, int) or not 0 <= k <= most:
        raise InputError(f"end_mortar_layers = {k!r} is outside the allowed range 0-{most}: a "
                         f"whole number, the layers of {d * 1e3:g} mm at each face under a "
                         f"quarter of the {height_m * 1e3:.4g} mm height.")


def fill(
    placed: Sequence[PlacedClump],
    *,
    radius_m: float,
    height_m: float,
    fill_diameter_m: float = 0.0025,
    lattice: str = "sc",
    rule: str = "centre",
    void_fraction: float = 0.04,
    seed: int = 1,
    bond_factor: float = 1.001,
    interior: str = "keep",
    end_mortar_layers: int = 0,
) -> FillResult:
    """Fill the cylinder, assign spheres to aggregates or mortar, remove voids, find bonds.

    ``interior="drop"`` leaves out every aggregate sphere whose lattice sites within
    ``sqrt(3) d`` all belong to the same aggregate (and that lies that far inside the
    cylinder): nothing can touch it before a neighbour body has moved about ``0.7 d`` into its
    aggregate, and the body keeps its solid's mass, centre and inertia from the infile, so the
    test loses atoms, not physics. At least two spheres per body stay.

    ``end_mortar_layers = k`` keeps the sites whose centres lie within ``k`` diameters of the
    bottom or top face mortar (no aggregate claims them): a mortar layer between the stones and
    the platens, a departure from the method (0, the default, is the method's fill; docs/
    specimen.md "Mortar at the ends"). The bodies keep their solids' mass, centre and inertia.
    """
    d = check_positive("fill_diameter_m", fill_diameter_m, unit="m")
    check_choice("rule", rule, RULES)
    vf = check_number("void_fraction", void_fraction, lo=0.0, hi=0.5, hi_open=True)
    sites = lattice_sites(lattice, d, radius_m, height_m)
    n = len(sites)
    check_end_mortar_layers(end_mortar_layers, d, height_m)
    ends = (sites[:, 2] < end_mortar_layers * d) | (sites[:, 2] > height_m - end_mortar_layers * d)
    tree = cKDTree(sites)
    # the sites a stone may take: all but the end layers kept mortar
    open_idx = np.nonzero(~ends)[0]
    open_tree = cKDTree(sites[open_idx]) if ends.any() else tree

    def open_sites(x: np.ndarray, k: int) -> list[int]:
        _, i = open_tree.query(x, k=min(k, len(open_idx)))
        return [int(open_idx[j]) for j in np.atleast_1d(i)]

    depth = np.full(n, np.inf)  # signed distance of the centre to the claiming solid (< 0 inside)
    owner = np.full(n, -1)
    reach = 0.0 if rule == "centre" else d / 2.0
    lost = 0
    for k, p in enumerate(placed):
        eq = _hull_equations(p)
        cand = np.array(tree.query_ball_point(p.com_m, p.clump.bounding_radius + reach + d),
                        dtype=int)
        cand = cand[~ends[cand]] if len(cand) else cand
        if len(cand):
            sd = (sites[cand] @ eq[:, :3].T + eq[:, 3]).max(axis=1)
            hit = sd < (reach if rule == "overlap" else 0.0)
            c, s = cand[hit], sd[hit]
            better = s < depth[c]
            owner[c[better]], depth[c[better]] = k, s[better]
        if not len(cand) or not (owner[cand] == k).any():
            # no site inside: the nearest free site stands for the whole aggregate, else the
            # nearest site; never one of the end layers kept mortar
            near = open_sites(p.com_m, 8)
            free = [j for j in near if owner[j] == -1]
            j = free[0] if free else near[0]
            owner[j], depth[j] = k, -np.inf
            lost += 1
    counts = np.bincount(owner[owner >= 0], minlength=len(placed))
    empty = int((counts == 0).sum())  # taken over by a deeper neighbour
    # a rigid body in LAMMPS needs two particles: an aggregate left with fewer gets the free
    # sites nearest its centre of mass (thin 4.75 mm aggregates at the shape resolution)
    topped = 0
    for k in np.nonzero(counts < MIN_BODY_SPHERES)[0].tolist():
        free = [j for j in open_sites(placed[k].com_m, 32) if owner[j] == -1][
            : MIN_BODY_SPHERES - int(counts[k])]
        owner[free], depth[free] = k, -np.inf
        topped += 1
    counts = np.bincount(owner[owner >= 0], minlength=len(placed))
    mortar = np.nonzero(owner < 0)[0]
    n_remove = int(round(vf * n))
    if n_remove > len(mortar):
        raise InputError(
            f"void_fraction = {vf:g} asks for {n_remove} empty sites but only {len(mortar)} of "
            f"{n} sites are mortar; lower the void content or the aggregate content.")
    rng = np.random.default_rng([int(seed), 4099])
    removed = rng.choice(mortar, n_remove, replace=False) if n_remove else np.zeros(0, int)
    keep = np.ones(n, bool)
    keep[removed] = False
    check_choice("interior", interior, ("keep", "drop"))
    inner = _interior_sites(sites, owner, d, radius_m, height_m) if interior == "drop" \
        else np.zeros(n, bool)
    inner &= keep
    left = np.bincount(owner[keep & ~inner & (owner >= 0)], minlength=len(placed))
    for k in np.nonzero(left < MIN_BODY_SPHERES)[0].tolist():  # keep two per body
        inner[np.nonzero(inner & (owner == k))[0][: MIN_BODY_SPHERES - int(left[k])]] = False
    interior_xyz, interior_body = sites[inner], owner[inner]
    keep &= ~inner
    xyz, body = sites[keep], owner[keep]
    pairs = cKDTree(xyz).query_pairs(bond_factor * d, output_type="ndarray")
    ba, bb = body[pairs[:, 0]], body[pairs[:, 1]]
    bonded = (ba < 0) | (bb < 0)  # at least one mortar sphere
    pairs = pairs[bonded]
    btype = np.where((ba[bonded] < 0) & (bb[bonded] < 0), 1, 2)
    n_agg = int((body >= 0).sum())
    faces = end_faces(sites, owner, d)
    solids = sum(p.volume_m3 for p in placed)
    vol = math.pi * radius_m**2 * height_m
    stats = {
        "lattice": lattice, "rule": rule, "fill_diameter_m": d, "sites": n,
        "cell_volume_m3": cell_volume(lattice, d),
        "aggregate_spheres": n_agg, "mortar_spheres": int(len(xyz) - n_agg),
        "removed_spheres": n_remove, "spheres": int(len(xyz)),
        "void_fraction_target": vf, "void_fraction": n_remove / n,
        "void_error_pp": 100.0 * (n_remove / n - vf),
        "void_measurement": "removed sites / all sites (each site one lattice cell)",
        "aggregate_fraction_sites": n_agg / n, "aggregate_fraction_solids": solids / vol,
        "aggregates": len(placed), "aggregates_given_nearest_site": lost,
        "aggregates_without_spheres": empty,
        "aggregates_topped_up_to_two_spheres": topped,
        "spheres_per_aggregate": [int(counts.min()), float(counts.mean()), int(counts.max())],
        "bonds": int(len(pairs)), "bonds_mortar_mortar": int((btype == 1).sum()),
        "bonds_aggregate_mortar": int((btype == 2).sum()),
        "bonds_per_sphere": 2.0 * len(pairs) / max(1, len(xyz)),
        "bond_factor": bond_factor,
        "interior": interior, "interior_spheres_dropped": int(inner.sum()),
        "end_mortar_layers": end_mortar_layers, "end_layer_sites": int(ends.sum()),
        "end_faces": faces,
    }
    log.info("fill: %d sites, %d aggregate, %d mortar, %d removed, %d bonds", n, n_agg,
             stats["mortar_spheres"], n_remove, len(pairs))
    return FillResult(xyz, body, pairs, btype, stats, interior_xyz, interior_body)


def end_faces(sites: np.ndarray, owner: np.ndarray, d: float) -> dict[str, dict[str, float]]:
    """The stones at the bottom and top faces: in the lattice layer at each face, how many
    aggregates own a site (``clumps``) and the share of the layer's sites they own
    (``aggregate_share``; removed sites count as mortar). The fill cuts a stone that reaches a
    face flush with it, and a platen pressing on stones flush with both faces loads the stone
    skeleton directly (docs/specimen.md "Stones at the faces")."""
    z = sites[:, 2]
    out = {}
    for name, layer in (("bottom", z < z.min() + d / 2), ("top", z > z.max() - d / 2)):
        own = owner[layer]
        out[name] = {"clumps": int(len(np.unique(own[own >= 0]))),
                     "aggregate_share": float((own >= 0).mean()) if len(own) else 0.0}
    return out


def _interior_sites(sites: np.ndarray, owner: np.ndarray, d: float, radius_m: float,
                    height_m: float) -> np.ndarray:
    """Aggregate sites whose every site within ``sqrt(3) d`` has the same owner, at least that
    far from the cylinder's side, bottom and top (so no neighbour site is missing)."""
    reach = math.sqrt(3.0) * d * 1.001
    agg = np.nonzero(owner >= 0)[0]
    rr = np.hypot(sites[agg, 0], sites[agg, 1])
    z = sites[agg, 2]
    deep = (rr < radius_m - reach) & (z > reach) & (z < height_m - reach)
    out = np.zeros(len(sites), bool)
    tree = cKDTree(sites)
    for i in agg[deep]:
        near = tree.query_ball_point(sites[i], reach)
        out[i] = bool((owner[near] == owner[i]).all())
    return out
