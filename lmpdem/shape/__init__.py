"""Aggregate shape from images: PGF and SAR per sieve, and the method's Gaussian fits.

Importing this package is cheap (no OpenCV): the Gauss fits and sampling live in
:mod:`lmpdem.shape.gauss`, the published tables and statistics files in
:mod:`lmpdem.shape.stats`;
the image pipeline (:mod:`lmpdem.shape.image`, :mod:`lmpdem.shape.segment`,
:mod:`lmpdem.shape.polygon`, :mod:`lmpdem.shape.indices`) and the batch analyzer
(:mod:`lmpdem.shape.batch`) import OpenCV when used. See ``docs/shape.md``.
"""

from .gauss import GaussFit, fit_gauss, fit_samples, sample_pgf, sample_sar
from .stats import SieveStatistics, published_statistics

__all__ = [
    "GaussFit",
    "SieveStatistics",
    "fit_gauss",
    "fit_samples",
    "published_statistics",
    "sample_pgf",
    "sample_sar",
]
