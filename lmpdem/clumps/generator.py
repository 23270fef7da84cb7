"""Cuboid-cut aggregate clumps drawn from a sieve group's shape statistics (docs/method.md s. 4).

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

The default r_e is :func:`default_r_e` (mean opening / 10); an r_e given is used as is.

>>> gen = CuboidCutGenerator(13.2, r_e_m=1.25e-3, seed=1)
>>> c = gen.generate(2)
>>> all(x.passes(13.2e-3, 16.0e-3) for x in c)
True
"""

from __future__ import annotations

import logging
import math
import time
from collections import Counter
from dataclasses import dataclass, field
from itertools import pairwise
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull

from ..checks import check_choice, check_number, check_positive
from ..errors import GeometryError, InputError
from ..shape.gauss import sample_pgf, sample_sar
from ..shape.stats import SieveStatistics, published_statistics
from .geometry import clip_polytope, hull_mesh, max_feret, outline_2d, passage_size, polygon_edges
from .massprops import LIMESTONE_DENSITY_KG_M3, mesh_mass_properties
from .model import Clump

log = logging.getLogger(__name__)

__all__ = [
    "CuboidCutGenerator", "GenerationReport", "resolve_statistics", "default_r_e",
    "DEFAULT_SIZE_OVER_R_E",
]

RULES = ("sieve", "published")
SIZE_CHECKS = ("diameter", "radius", "none")
SQRT2 = math.sqrt(2.0)


def resolve_statistics(
    sieve_mm: float, stats: SieveStatistics | dict[float, SieveStatistics] | None = None
) -> SieveStatistics:
    """The :class:`SieveStatistics` of the group named by its lower sieve ``sieve_mm``.

    >>> resolve_statistics(9.5).upper_mm
    13.2
    """
    if isinstance(stats, SieveStatistics):
        if not math.isclose(stats.lower_mm, float(sieve_mm)):
            raise InputError(
                f"sieve = {sieve_mm!r} mm but the statistics given are for the "
                f"{stats.lower_mm:g}-{stats.upper_mm:g} mm group ({stats.source})."
            )
        return stats
    table = published_statistics() if stats is None else stats
    check_number("sieve_mm", sieve_mm, lo=0.0, lo_open=True, unit="mm")
    for k, v in table.items():
        if math.isclose(float(k), float(sieve_mm), abs_tol=1e-9):
            return v
    src = "the published statistics" if stats is None else "the statistics given"
    raise InputError(
        f"sieve = {sieve_mm:g} mm is not a sieve group of {src}; groups (lower sieve, mm): "
        f"{', '.join(f'{k:g}' for k in sorted(table))}."
    )


#: Default resolution: r_e = mean opening of the group / this (docs/clumps.md, "Resolution").
DEFAULT_SIZE_OVER_R_E = 10.0


def default_r_e(
    sieve: float | SieveStatistics, size_over_r_e: float = DEFAULT_SIZE_OVER_R_E
) -> float:
    """Default sphere radius r_e (m) of a sieve group: ``(lower + upper) / 2 / size_over_r_e``.

    The clump's passage size is drawn uniform between the openings, so their mean is the
    mean clump size: every group gets clumps about ``size_over_r_e`` radii (5 spheres) across
    and ~450 spheres, fine enough for the measured PGF and SAR to follow the fits
    (docs/clumps.md) and the same cost per clump in every group. ``sieve`` is a lower sieve
    of the published statistics (mm) or a :class:`SieveStatistics`.

    >>> round(default_r_e(4.75) * 1e3, 4), round(default_r_e(26.5) * 1e3, 4)
    (0.7125, 2.9)
    """
    st = sieve if isinstance(sieve, SieveStatistics) else resolve_statistics(sieve)
    n = check_number("size_over_r_e", size_over_r_e, lo=2.0, lo_open=True)
    return 0.5 * (st.lower_mm + st.upper_mm) * 1e-3 / n


@dataclass
class GenerationReport:
    """Counts of one :meth:`CuboidCutGenerator.generate` call."""

    accepted: int = 0
    attempts: int = 0
    rejected: Counter = field(default_factory=Counter)
    seconds: float = 0.0

    @property
    def rejection_rate(self) -> float:
        """Rejected draws over all draws."""
        return 0.0 if self.attempts == 0 else 1.0 - self.accepted / self.attempts

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return {
            "accepted": self.accepted, "attempts": self.attempts,
            "rejection_rate": self.rejection_rate, "rejected": dict(self.rejected),
            "seconds": self.seconds,
        }


class CuboidCutGenerator:
    """Seeded, reproducible generator of cuboid-cut clumps of one sieve group.

    Args:
        sieve_mm: the group's lower sieve (4.75, 9.5, 13.2, 16, 19, 26.5 for the published
            statistics).
        r_e_m: sphere radius r_e, m. Default (``None``): :func:`default_r_e`, the mean
            opening of the group over ``size_over_r_e`` (10), so that every group's clumps are
            about as many spheres across (~450 spheres each); a value given is used as is.
        stats: the group's :class:`SieveStatistics`, or a table of them; default the published.
        seed: clump ``i`` uses ``numpy.random.default_rng([seed, i])``: the same seed gives the
            same clumps whatever the count.
        density_kg_m3: density of the solid (default 2700, limestone).
        rule: ``"sieve"`` (default, the corrected sizing) or ``"published"`` (module docstring).
        size_check: Eq. 3 reading for the published rule: "diameter", "radius", "none".
        sieve_check: put each clump through the virtual sieve and redraw failures.
        sar_range, pgf_range: truncation of the SAR and PGF draws.
        min_edge_r_e: shortest outline edge a cut may leave, in r_e.
        max_tries: draws per clump before giving up with :class:`GeometryError`.
        calibration_passes: corrections of height and size measured on the sphere clump
            (rule "sieve"); one is as good as more, the lattice quantises the rest.
        size_over_r_e: the default rule's mean opening / r_e (used only without ``r_e_m``).

    >>> g = CuboidCutGenerator(26.5, r_e_m=2e-3, seed=3)
    >>> g.generate(1)[0].drawn["PGF"] == g.generate(1)[0].drawn["PGF"]
    True
    """

    def __init__(
        self,
        sieve_mm: float,
        r_e_m: float | None = None,
        *,
        stats: SieveStatistics | dict[float, SieveStatistics] | None = None,
        seed: int = 0,
        density_kg_m3: float = LIMESTONE_DENSITY_KG_M3,
        rule: str = "sieve",
        size_check: str = "diameter",
        sieve_check: bool = True,
        sar_range: tuple[float, float] = (1.0, 3.5),
        pgf_range: tuple[int, int] = (3, 10),
        min_edge_r_e: float = 2.0,
        inset_r_e: float | None = None,
        max_tries: int = 200,
        calibration_passes: int = 1,
        size_over_r_e: float = DEFAULT_SIZE_OVER_R_E,
    ) -> None:
        self.stats = resolve_statistics(sieve_mm, stats)
        self.sieve_mm = float(self.stats.lower_mm)
        self.lower_m = self.stats.lower_mm * 1e-3
        self.upper_m = self.stats.upper_mm * 1e-3
        if r_e_m is None:
            self.r_e_rule = f"mean opening / {float(size_over_r_e):g}"
            r_e_m = default_r_e(self.stats, size_over_r_e)
        else:
            self.r_e_rule = "given"
        self.r_e = check_positive("r_e_m", r_e_m, unit="m")
        half = 0.5 * self.lower_m
        if self.r_e >= half:
            raise GeometryError(
                f"r_e = {self.r_e * 1e3:g} mm is not smaller than half the lower sieve of the "
                f"{self.stats.lower_mm:g}-{self.stats.upper_mm:g} mm group ({half * 1e3:g} mm): "
                "a clump would be a single sphere; choose r_e < "
                f"{half * 1e3:g} mm, or leave r_e out for the default "
                f"({default_r_e(self.stats) * 1e3:.3g} mm, mean opening / 10, resolves the shape)."
            )
        self.seed = int(check_number("seed", seed, lo=0, integer=True))
        self.density = check_positive("density_kg_m3", density_kg_m3, unit="kg/m^3")
        self.rule = check_choice("rule", rule, RULES)
        self.size_check = check_choice("size_check", size_check, SIZE_CHECKS)
        self.sieve_check = bool(sieve_check)
        lo, hi = (float(x) for x in sar_range)
        if not (1.0 <= lo < hi):
            raise InputError(
                f"sar_range = ({lo:g}, {hi:g}) is empty or below 1 (SAR >= 1 by definition); "
                "give 1 <= low < high, e.g. (1.0, 3.5)."
            )
        self.sar_range = (lo, hi)
        plo, phi = (int(x) for x in pgf_range)
        if not (3 <= plo <= phi):
            raise InputError(
                f"pgf_range = ({plo}, {phi}) is empty or below 3 (a polygon has at least 3 "
                "edges); give 3 <= low <= high, e.g. (3, 10)."
            )
        self.pgf_range = (plo, phi)
        # fail now, not inside the loop, if a fit puts nothing in the range
        probe = np.random.default_rng(0)
        sample_sar(self.stats.sar, 1, probe, lo=lo, hi=hi)
        sample_pgf(self.stats.pgf, 1, probe, lo=plo, hi=phi)
        self.min_edge = check_number("min_edge_r_e", min_edge_r_e, lo=0.0) * self.r_e
        if inset_r_e is None:
            inset_r_e = 1.0 if self.rule == "published" else 0.75
        self.inset = check_number("inset_r_e", inset_r_e, lo=0.0, hi=1.0) * self.r_e
        self.max_tries = int(check_number("max_tries", max_tries, lo=1, integer=True))
        self.calibration_passes = int(
            check_number("calibration_passes", calibration_passes, lo=0, integer=True)
        )
        self.report = GenerationReport()

    # ------------------------------------------------------------------ public
    def describe(self) -> dict[str, Any]:
        """Parameters, for the record written next to a library."""
        return {
            "family": "cuboid-cut", "sieve_mm": [self.stats.lower_mm, self.stats.upper_mm],
            "r_e_m": self.r_e, "r_e_rule": self.r_e_rule, "seed": self.seed, "rule": self.rule,
            "size_check": self.size_check, "sieve_check": self.sieve_check,
            "density_kg_m3": self.density, "sar_range": list(self.sar_range),
            "pgf_range": list(self.pgf_range), "min_edge_m": self.min_edge,
            "inset_m": self.inset, "statistics": self.stats.to_dict(),
        }

    def generate(self, count: int, start: int = 0, workers: int = 1) -> list[Clump]:
        """``count`` clumps with indices ``start .. start+count-1``.

        ``workers`` > 1 spreads them over that many processes; every clump has its own
        seed, so the clumps (and the report's counts) are the same for any ``workers``.
        """
        count = int(check_number("count", count, lo=0, integer=True))
        workers = int(check_number("workers", workers, lo=1, integer=True))
        t0 = time.perf_counter()
        if workers == 1 or count < 2 * workers:
            out = [self.clump(start + i) for i in range(count)]
        else:
            out = self._generate_parallel(count, start, workers)
        self.report.seconds += time.perf_counter() - t0
        log.info(
            "sieve %g mm: %d clumps, %d draws, rejection rate %.1f %% (%s)", self.sieve_mm,
            self.report.accepted, self.report.attempts, 100 * self.report.rejection_rate,
            dict(self.report.rejected),
        )
        return out

    def _generate_parallel(self, count: int, start: int, workers: int) -> list[Clump]:
        import concurrent.futures as cf

        n_chunks = min(count, 4 * workers)  # a few chunks per worker evens out the load
        bounds = np.linspace(start, start + count, n_chunks + 1).round().astype(int)
        jobs = [(self, int(a), int(b)) for a, b in pairwise(bounds) if b > a]
        out: list[Clump] = []
        with cf.ProcessPoolExecutor(max_workers=workers) as ex:
            for clumps, rep in ex.map(_clump_range, jobs):
                out.extend(clumps)
                self.report.accepted += rep.accepted
                self.report.attempts += rep.attempts
                self.report.rejected.update(rep.rejected)
        return out

    def clump(self, index: int) -> Clump:
        """Clump number ``index`` of this generator's seed."""
        rng = np.random.default_rng([self.seed, int(index)])
        # SAR and PGF are drawn once per clump and kept through redraws, so that rejections
        # (sieve, unreachable outline) cannot bias their distributions; R and the cut
        # points are redrawn.
        sar = float(sample_sar(self.stats.sar, 1, rng, *self.sar_range)[0])
        pgf = int(sample_pgf(self.stats.pgf, 1, rng, *self.pgf_range)[0])
        reasons: Counter = Counter()
        for attempt in range(1, self.max_tries + 1):
            self.report.attempts += 1
            # an outline the lattice cannot resolve is still better than a biased PGF
            # distribution: after every 5 unreachable draws the shortest edge allowed halves
            relax = 0.5 ** (reasons["pgf-unreachable"] // 5)
            result = self._draw(rng, sar, pgf, relax)
            if isinstance(result, str):
                reasons[result] += 1
                self.report.rejected[result] += 1
                continue
            result.name = f"s{self.sieve_mm:g}_{self.seed}_{index}".replace(".", "p")
            result.drawn.update(index=int(index), seed=self.seed, draws=attempt)
            self.report.accepted += 1
            return result
        raise GeometryError(
            f"no clump of the {self.stats.lower_mm:g}-{self.stats.upper_mm:g} mm group after "
            f"{self.max_tries} draws (rule={self.rule!r}, size_check={self.size_check!r}, "
            f"r_e = {self.r_e * 1e3:g} mm); rejections: {dict(reasons)}. "
            + ("The published size check with radii cannot hold for this group; use "
               "size_check='diameter'." if reasons.get("size-check")
               and self.size_check == "radius" else
               "Use a smaller r_e" + (" or rule='sieve'." if self.rule != "sieve" else "."))
        )

    # ------------------------------------------------------------------ internals
    def _draw(
        self, rng: np.random.Generator, sar: float, pgf: int, relax: float = 1.0
    ) -> Clump | str:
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
                centres, ends = self._fill(base * stretch, planes, stretch)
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
            centres, ends = self._fill(verts, planes, stretch, parity)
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
            "sieve_mm": [self.stats.lower_mm, self.stats.upper_mm], "rule": self.rule,
            "R_m": R, "SAR": sar, "PGF": pgf, "l_b_m": l_b, "h_c_m": h_c, "cuts": cuts,
            "z_scale": z_scale, "scale": scale, "passage_size_m": s, "r_e_m": r_e,
            "inset_m": self.inset, "min_edge_m": relax * self.min_edge,
            "lattice_parity": list(parity),
        }
        return clump

    def _fill(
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


def _clump_range(job: tuple[CuboidCutGenerator, int, int]) -> tuple[list[Clump], GenerationReport]:
    """Worker of :meth:`CuboidCutGenerator.generate`: clumps ``a .. b-1`` and their counts."""
    gen, a, b = job
    gen.report = GenerationReport()
    return [gen.clump(i) for i in range(a, b)], gen.report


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
