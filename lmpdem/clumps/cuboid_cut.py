"""Cuboid-cut solids (docs/method.md s. 4): one clump drawn from a sieve group's sizes, a
drawn SAR and PGF, and filled with a lattice of spheres.

:class:`CutRecipe` is the recipe of one group (both rules below);
:class:`~lmpdem.clumps.generator.CuboidCutGenerator` checks its settings, draws SAR and PGF
from the group's statistics and redraws what :meth:`CutRecipe.draw` rejects.

Published recipe (rule ``"published"``)
---------------------------------------
1. ``R ~ U[R_min, R_max]`` (half the sieve openings), ``l_b = int(sqrt(2) R / r_e) r_e``,
   ``h_c = int(sqrt(2) l_b / (SAR r_e)) r_e`` with SAR drawn from the sieve's SAR fit in
   [1.0, 3.5]; the cuboid ``l_b x l_b x h_c`` holds spheres of radius r_e on a simple cubic
   lattice of spacing r_e (centres r_e inside the faces).
2. Size check (Eq. 3) ``R_min^2 < l_b^2 + h_c^2 < R_max^2``. With R the *half* openings it
   can never hold when ``upper/lower < sqrt(2)`` (``l_b^2 ~ 2 R^2 >= 2 R_min^2 > R_max^2``),
   i.e. for five of the six groups; ``size_check="radius"`` keeps that literal reading,
   the default ``"diameter"`` reads the bounds as the sieve openings (the paper calls them
   "aggregate size"), which makes Eq. 3 a round-hole check of the l_b x h_c section.
3. Cuts: the plane ``(P - C).(X - P) = 0`` through ``P = C + (0.5 h_c cos 2 pi t,
   0.5 h_c sin 2 pi t, 0.5 h_c^2 / l_b u)`` removes what lies beyond it; a drawn plane is
   kept only if it adds one edge to the outline seen from above, until the outline has the
   drawn PGF edges (PGF 4: no cut). Spheres whose centres lie less than ``inset`` inside a
   face of the cut solid are removed.

Correction (rule ``"sieve"``, the default)
------------------------------------------
The published sizing makes the base *diagonal* equal to the sieve size (a round-hole
reading); on the square-mesh sieves of the gradation the base edge ``D / sqrt(2)`` passes
the lower sieve for every group with ``upper/lower < sqrt(2)``, and the published cuts
(at 0.5 h_c from the centre) shrink the outline so that the measured SAR falls below the drawn
one. The default therefore keeps the published shape recipe (Eqs. 1, 2, 4, 5, the same
random numbers) but fixes the two measured quantities on the continuous solid afterwards:
the height is rescaled so that (maximum axis of the outline) / thickness = the drawn SAR, then
the whole solid is scaled so that its passage size (geometry module) equals ``2 R`` with R
drawn as published, ``U[R_min, R_max]``. Only then is it filled with the lattice (centred,
centres ``inset = 0.75 r_e`` inside the faces, which makes the sphere envelope unbiased on
average). Every clump is then put through the virtual sieve; failures are redrawn and
counted.

Edges shorter than ``min_edge_r_e * r_e`` cannot be seen on a lattice of spacing r_e, so
cuts that make such an edge are refused (both rules). PGF 3 cannot be reached from the
square by planes that keep the body centre (a half-plane through the centre of a square keeps
at least two corners): for PGF 3 the three planes are drawn at directions 120 degrees apart
(jittered) at 0.22 l_b from the centre, vertical.

>>> import numpy as np
>>> recipe = CutRecipe(13.2, 16.0, r_e=1.25e-3, rule="sieve", size_check="diameter",
...                    sieve_check=True, min_edge=2.5e-3, inset=0.9375e-3,
...                    calibration_passes=1, density=2700.0)
>>> rng = np.random.default_rng(0)
>>> c = next(x for x in (recipe.draw(rng, 1.8, 6) for _ in range(50)) if not isinstance(x, str))
>>> c.drawn["PGF"], c.passes(13.2e-3, 16.0e-3)
(6, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from .geometry import clip_polytope, hull_mesh, max_feret, outline_2d, passage_size, polygon_edges
from .massprops import mesh_mass_properties
from .model import Clump

__all__ = ["CutRecipe", "RULES", "SIZE_CHECKS"]

#: Sizing rules: "sieve" (the correction, default) and "published".
RULES = ("sieve", "published")
#: Readings of the published size check (Eq. 3).
SIZE_CHECKS = ("diameter", "radius", "none")
SQRT2 = math.sqrt(2.0)


@dataclass(frozen=True)
class CutRecipe:
    """How the clumps of one sieve group are drawn and filled (module docstring).

    Attributes:
        lower_mm, upper_mm: the group's sieves.
        r_e: sphere radius and lattice spacing, m.
        rule: "sieve" or "published"; size_check: "diameter", "radius" or "none" (Eq. 3,
            rule "published").
        sieve_check: reject a clump that does not pass the virtual sieve of its group.
        min_edge: shortest outline edge a cut may leave, m.
        inset: how far inside every face the sphere centres stay, m.
        calibration_passes: corrections of height and size measured on the sphere clump
            (rule "sieve").
        density: of the solid, kg/m^3.
    """

    lower_mm: float
    upper_mm: float
    r_e: float
    rule: str
    size_check: str
    sieve_check: bool
    min_edge: float
    inset: float
    calibration_passes: int
    density: float

    @property
    def lower_m(self) -> float:
        """Lower sieve opening, m."""
        return self.lower_mm * 1e-3

    @property
    def upper_m(self) -> float:
        """Upper sieve opening, m."""
        return self.upper_mm * 1e-3

    def draw(
        self, rng: np.random.Generator, sar: float, pgf: int, relax: float = 1.0
    ) -> Clump | str:
        """One clump with the drawn ``sar`` and ``pgf``, or the reason it was rejected
        ("size-check", "pgf-unreachable", "sieve", ...); ``relax`` scales the shortest edge
        allowed. R and the cut planes are drawn from ``rng``."""
        r_min, r_max = 0.5 * self.lower_m, 0.5 * self.upper_m
        R = float(rng.uniform(r_min, r_max))
        r_e = self.r_e
        if self.rule == "published":
            l_b = math.floor(SQRT2 * R / r_e) * r_e
            h_c = math.floor(SQRT2 * l_b / (sar * r_e)) * r_e
            if h_c < 2 * r_e or l_b < 2 * r_e:
                return "smaller-than-a-sphere"
            s2 = l_b * l_b + h_c * h_c
            if self.size_check == "diameter" and not (4 * r_min**2 < s2 < 4 * r_max**2):
                return "size-check"
            if self.size_check == "radius" and not (r_min**2 < s2 < r_max**2):
                return "size-check"
            scale_guess = 1.0
        else:
            l_b = SQRT2 * R
            h_c = SQRT2 * l_b / sar
            scale_guess = 2 * R / l_b  # final / provisional size; cuts only make it larger
        # the cuboid: planes 0-5 are x+, x-, y+, y-, z+, z-; each vertex is on three of them
        normals = [np.array(v, float) for v in
                   ([1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1])]
        offsets = [0.5 * l_b, 0.5 * l_b, 0.5 * l_b, 0.5 * l_b, 0.5 * h_c, 0.5 * h_c]
        signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
        verts = signs * np.array([0.5 * l_b, 0.5 * l_b, 0.5 * h_c])
        inc = np.array([[0 if x > 0 else 1, 2 if y > 0 else 3, 4 if z > 0 else 5]
                        for x, y, z in signs], dtype=np.int64)
        cuts: list[dict[str, float | str]] = []
        min_edge_prov = relax * self.min_edge / scale_guess
        if pgf == 3:
            theta0 = rng.uniform()
            for k in range(3):
                t = theta0 + k / 3.0 + rng.uniform(-0.03, 0.03)
                u = 0.0  # vertical: a tilted plane would leave the square's corners below
                rho = 0.22 * l_b
                p = np.array([rho * math.cos(2 * math.pi * t), rho * math.sin(2 * math.pi * t),
                              0.0])
                n = p / np.linalg.norm(p)
                normals.append(n)
                offsets.append(float(np.linalg.norm(p)))
                cuts.append({"u": float(u), "t": float(t % 1.0), "kind": "triangle"})
                clipped = clip_polytope(verts, inc, n, offsets[-1], len(normals) - 1)
                if clipped is None:
                    return "pgf-unreachable"
                verts, inc = clipped
            edges = _outline_edges(verts)
            if len(edges) != 3 or edges.min() < min_edge_prov:
                return "pgf-unreachable"
        elif pgf > 4:
            k, shrink, misses = 4, 1.0, 0
            for _ in range(40 * (pgf - 4)):
                u, t = rng.uniform(size=2)
                # correction: when SAR is near 1 the published point (0.5 h_c from the
                # centre, near the corners at 0.71 l_b) barely clips the corners; after
                # every 10 planes that fail, the point moves 10 % closer to the centre
                if misses and misses % 10 == 0:
                    shrink *= 0.9
                a = 0.5 * h_c * shrink
                p = np.array([a * math.cos(2 * math.pi * t), a * math.sin(2 * math.pi * t),
                              0.5 * h_c**2 / l_b * u * shrink])
                n = p / np.linalg.norm(p)
                # exact clip of the (simple) polytope by the plane; a plane through a vertex
                # (probability ~0) counts as a miss
                clipped = clip_polytope(verts, inc, n, float(n @ p), len(normals))
                if clipped is None:
                    misses += 1
                    continue
                edges = _outline_edges(clipped[0])
                if len(edges) != k + 1 or edges.min() < min_edge_prov:
                    misses += 1
                    continue
                misses = 0
                normals.append(n)
                offsets.append(float(n @ p))
                cuts.append({"u": float(u), "t": float(t), "shrink": shrink,
                             "kind": "published" if shrink == 1.0 else "published-shrunk"})
                (verts, inc), k = clipped, k + 1
                if k == pgf:
                    break
            if k != pgf:
                return "pgf-unreachable"
        elif pgf < 3:  # pragma: no cover - pgf_range starts at 3
            return "pgf-unreachable"
        planes = np.array(normals), np.array(offsets)

        z_scale, scale = 1.0, 1.0
        if self.rule == "sieve":
            feret = max_feret(verts[:, :2])
            thick = float(np.ptp(verts[:, 2]))
            z_scale = feret / sar / thick
            scale = 2 * R / passage_size(verts * np.array([1.0, 1.0, z_scale]))
            # The lattice rounds the sphere envelope; correct height and size on the clump
            # itself (measured SAR and passage size of the spheres), a few passes. Only the
            # column ends of the lattice can be hull vertices, so SAR and passage size are
            # measured on them (the same values as on all the centres).
            base = verts
            for _ in range(self.calibration_passes):
                stretch = np.array([scale, scale, scale * z_scale])
                centres, ends = self.fill(base * stretch, planes, stretch)
                if len(centres) < 2:
                    break
                got_sar = _sphere_sar(ends, r_e)
                got_size = passage_size(ends, pad=r_e)
                z_scale *= got_sar / sar
                scale *= 2 * R / got_size
        stretch = np.array([scale, scale, scale * z_scale])
        verts = verts * stretch
        v, f = hull_mesh(verts)
        props = mesh_mass_properties(v, f, self.density)
        com = props.com
        # The lattice quantises the size (sd ~4 % of it at the default r_e): when the centred
        # lattice misses the group, the lattices of the other parity (half a spacing off in
        # x and y, in z, in all three; rule "sieve" only) are tried before the draw is
        # rejected. Only the first in the group is kept (recorded as "lattice_parity").
        parities = [(0, 0, 0)]
        if self.rule == "sieve" and self.sieve_check:
            parities += [(1, 1, 0), (0, 0, 1), (1, 1, 1)]
        s = math.nan
        for parity in parities:
            centres, ends = self.fill(verts, planes, stretch, parity)
            if len(centres) == 0:
                continue
            # = clump.passage_size(): the hull of the centres is the hull of the column ends
            s = passage_size(ends - com, pad=r_e)
            if not self.sieve_check or self.lower_m < s <= self.upper_m:
                break
        else:
            return "no-sphere-fits" if math.isnan(s) else "sieve"
        centres = centres - com
        v = v - com
        props = props.translated(-com)
        radii = np.full(len(centres), r_e)
        clump = Clump(centres, radii, props, solid="cut-polyhedron", family="cuboid-cut",
                      solid_vertices=v, solid_faces=f)
        clump.drawn = {
            "sieve_mm": [self.lower_mm, self.upper_mm], "rule": self.rule,
            "R_m": R, "SAR": sar, "PGF": pgf, "l_b_m": l_b, "h_c_m": h_c, "cuts": cuts,
            "z_scale": z_scale, "scale": scale, "passage_size_m": s, "r_e_m": r_e,
            "inset_m": self.inset, "min_edge_m": relax * self.min_edge,
            "lattice_parity": list(parity),
        }
        return clump

    def fill(
        self, verts: np.ndarray, planes: tuple[np.ndarray, np.ndarray] | None = None,
        stretch: np.ndarray | None = None, parity: tuple[int, int, int] = (0, 0, 0),
    ) -> tuple[np.ndarray, np.ndarray]:
        """Lattice points (spacing r_e, centred on the solid's box) at least ``inset`` inside
        every face of the convex solid with vertices ``verts``, and the lowest and highest
        point of every lattice column (the only candidates for vertices of their hull).

        ``planes`` (normals, offsets) are half-spaces of the solid before it was stretched by
        the diagonal ``stretch``; without them the faces come from the hull of ``verts``.
        The points are found per (x, y) column: each face bounds z from above or below (or,
        vertical, keeps or drops the column), so the cost is columns x faces. ``parity`` 1 on
        an axis puts the lattice half a spacing off the centred one (one more row, centred).
        """
        r_e, d = self.r_e, self.inset
        lo, hi = verts.min(0), verts.max(0)
        axes = []
        for k in range(3):
            span = hi[k] - lo[k] - 2 * d
            if span < -1e-12 * r_e:
                return np.zeros((0, 3)), np.zeros((0, 3))
            n = int(math.floor(max(span, 0.0) / r_e + 1e-9)) + 1 + int(parity[k])
            mid = 0.5 * (lo[k] + hi[k])
            axes.append(mid + (np.arange(n) - 0.5 * (n - 1)) * r_e)
        if planes is None:
            eq = ConvexHull(verts).equations  # unit outward normals: n.x + b <= 0 inside
            nrm, off = eq[:, :3], -eq[:, 3]
        else:
            nrm = planes[0] / stretch  # n.x <= o  ->  (n / S).(S x) <= o
            length = np.linalg.norm(nrm, axis=1)
            nrm, off = nrm / length[:, None], planes[1] / length
            # faces only: a plane that no longer touches the solid must not add an inset
            touch = (np.abs(verts @ nrm.T - off) <= 1e-9 * float(np.ptp(verts, axis=0).max()))
            nrm, off = nrm[touch.sum(0) >= 3], off[touch.sum(0) >= 3]
        lim = off - d + 1e-9 * r_e  # inside: n.x <= lim
        ax, ay, az = axes
        gx, gy = (g.ravel() for g in np.meshgrid(ax, ay, indexing="ij"))
        rest = lim[None, :] - gx[:, None] * nrm[:, 0] - gy[:, None] * nrm[:, 1]  # n_z z <= rest
        nz = nrm[:, 2]
        up, down, flat = nz > 1e-12, nz < -1e-12, np.abs(nz) <= 1e-12
        inf = np.full(len(gx), np.inf)
        zhi = (rest[:, up] / nz[up]).min(axis=1) if up.any() else inf
        zlo = (rest[:, down] / nz[down]).max(axis=1) if down.any() else -inf
        ok = (rest[:, flat] >= 0).all(axis=1) if flat.any() else np.ones(len(gx), bool)
        z0 = az[0]
        with np.errstate(invalid="ignore"):
            k0 = np.maximum(np.ceil((zlo - z0) / r_e - 1e-9), 0)
            k1 = np.minimum(np.floor((zhi - z0) / r_e + 1e-9), len(az) - 1)
        ok &= k1 >= k0
        k0, k1 = k0[ok].astype(np.int64), k1[ok].astype(np.int64)
        gx, gy = gx[ok], gy[ok]
        cnt = k1 - k0 + 1
        start = np.repeat(k0 - np.concatenate([[0], np.cumsum(cnt)[:-1]]), cnt)
        kz = start + np.arange(int(cnt.sum()))
        pts = np.column_stack([np.repeat(gx, cnt), np.repeat(gy, cnt), az[kz]])
        ends = np.vstack([np.column_stack([gx, gy, az[k0]]), np.column_stack([gx, gy, az[k1]])])
        return pts, ends


def _sphere_sar(centres: np.ndarray, r: float) -> float:
    """SAR of equal spheres: maximum axis from above over thickness (see model.measure_sar)."""
    return (max_feret(centres[:, :2]) + 2 * r) / (float(np.ptp(centres[:, 2])) + 2 * r)


def _outline_edges(verts: np.ndarray) -> np.ndarray:
    """Edge lengths of the outline from above, collinear vertices merged."""
    poly = outline_2d(verts[:, :2])
    # qhull drops exactly collinear points; merge nearly collinear ones (turn < 0.5 degree)
    u = poly - np.roll(poly, 1, axis=0)
    v = np.roll(poly, -1, axis=0) - poly
    cross = u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]
    keep = np.abs(cross) > _SIN_HALF_DEG * np.hypot(u[:, 0], u[:, 1]) * np.hypot(v[:, 0], v[:, 1])
    return polygon_edges(poly[keep])


_SIN_HALF_DEG = math.sin(math.radians(0.5))
