"""Cuboid-cut aggregate clumps drawn from a sieve group's shape statistics (docs/method.md s. 4).

A :class:`CuboidCutGenerator` draws clump ``i`` of a seed reproducibly: SAR and PGF once
from the group's fits, then R and the cuts (:mod:`lmpdem.clumps.cuboid_cut`, which states
both sizing rules, the published one and the default correction) until a clump is accepted;
the rejections are redrawn and counted (:class:`GenerationReport`). Every clump is put
through the virtual sieve of its group (``sieve_check``).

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

from ..checks import check_choice, check_number, check_positive
from ..errors import GeometryError, InputError
from ..shape.gauss import sample_pgf, sample_sar
from ..shape.stats import SieveStatistics, published_statistics
from .cuboid_cut import RULES, SIZE_CHECKS, CutRecipe
from .massprops import LIMESTONE_DENSITY_KG_M3
from .model import Clump

log = logging.getLogger(__name__)

__all__ = [
    "CuboidCutGenerator", "GenerationReport", "resolve_statistics", "default_r_e",
    "DEFAULT_SIZE_OVER_R_E",
]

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
        rule: ``"sieve"`` (default, the corrected sizing) or ``"published"``
            (:mod:`~lmpdem.clumps.cuboid_cut`).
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
        lower_m = self.stats.lower_mm * 1e-3
        if r_e_m is None:
            self.r_e_rule = f"mean opening / {float(size_over_r_e):g}"
            r_e_m = default_r_e(self.stats, size_over_r_e)
        else:
            self.r_e_rule = "given"
        r_e = check_positive("r_e_m", r_e_m, unit="m")
        half = 0.5 * lower_m
        if r_e >= half:
            raise GeometryError(
                f"r_e = {r_e * 1e3:g} mm is not smaller than half the lower sieve of the "
                f"{self.stats.lower_mm:g}-{self.stats.upper_mm:g} mm group ({half * 1e3:g} mm): "
                "a clump would be a single sphere; choose r_e < "
                f"{half * 1e3:g} mm, or leave r_e out for the default "
                f"({default_r_e(self.stats) * 1e3:.3g} mm, mean opening / 10, resolves the shape)."
            )
        self.seed = int(check_number("seed", seed, lo=0, integer=True))
        density = check_positive("density_kg_m3", density_kg_m3, unit="kg/m^3")
        rule = check_choice("rule", rule, RULES)
        size_check = check_choice("size_check", size_check, SIZE_CHECKS)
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
        min_edge = check_number("min_edge_r_e", min_edge_r_e, lo=0.0) * r_e
        if inset_r_e is None:
            inset_r_e = 1.0 if rule == "published" else 0.75
        inset = check_number("inset_r_e", inset_r_e, lo=0.0, hi=1.0) * r_e
        self.max_tries = int(check_number("max_tries", max_tries, lo=1, integer=True))
        passes = int(check_number("calibration_passes", calibration_passes, lo=0, integer=True))
        #: How each clump is drawn and filled; the settings below read it.
        self.recipe = CutRecipe(
            self.stats.lower_mm, self.stats.upper_mm, r_e=r_e, rule=rule, size_check=size_check,
            sieve_check=bool(sieve_check), min_edge=min_edge, inset=inset,
            calibration_passes=passes, density=density,
        )
        self.report = GenerationReport()

    # ------------------------------------------------------------------ the recipe's settings
    @property
    def lower_m(self) -> float:
        """Lower sieve opening, m."""
        return self.recipe.lower_m

    @property
    def upper_m(self) -> float:
        """Upper sieve opening, m."""
        return self.recipe.upper_m

    @property
    def r_e(self) -> float:
        """Sphere radius and lattice spacing, m."""
        return self.recipe.r_e

    @property
    def density(self) -> float:
        """Density of the solid, kg/m^3."""
        return self.recipe.density

    @property
    def rule(self) -> str:
        """Sizing rule, "sieve" or "published"."""
        return self.recipe.rule

    @property
    def size_check(self) -> str:
        """Eq. 3 reading of the published rule."""
        return self.recipe.size_check

    @property
    def sieve_check(self) -> bool:
        """Whether clumps that fail the virtual sieve are redrawn."""
        return self.recipe.sieve_check

    @property
    def min_edge(self) -> float:
        """Shortest outline edge a cut may leave, m."""
        return self.recipe.min_edge

    @property
    def inset(self) -> float:
        """How far inside every face the sphere centres stay, m."""
        return self.recipe.inset

    @property
    def calibration_passes(self) -> int:
        """Height and size corrections measured on the sphere clump (rule "sieve")."""
        return self.recipe.calibration_passes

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
            result = self.recipe.draw(rng, sar, pgf, relax)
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


def _clump_range(job: tuple[CuboidCutGenerator, int, int]) -> tuple[list[Clump], GenerationReport]:
    """Worker of :meth:`CuboidCutGenerator.generate`: clumps ``a .. b-1`` and their counts."""
    gen, a, b = job
    gen.report = GenerationReport()
    return [gen.clump(i) for i in range(a, b)], gen.report

