"""The method's Gauss peak form: fits (least squares and maximum likelihood) and sampling.

The fitted form (docs/method.md section 3) is the "Gauss" peak form

    y = y0 + A / (w * sqrt(pi/2)) * exp(-2 (x - xc)^2 / w^2)

whose peak has area ``A`` and standard deviation ``sigma = w / 2``. ``y`` is the fraction of
particles per histogram bin (bin width 1 for PGF; the published SAR values are consistent
with bins of 0.5: ``5 * y0 + A / 0.5`` is close to 1 for every SAR row but 19.0 mm).

Sampling reading (what "drawing from a fit" means)
--------------------------------------------------
``y0`` is read as the baseline of the least-squares fit, not as probability mass: some SAR
rows have ``y0 < 0`` (no density can be negative), and spreading the PGF baseline over
3..10 would put only ~26 % on PGF 5 for the 26.5 mm row, contradicting the method's finding
that PGF 5 and PGF 6 each exceed 30 % in every sieve. So samples come from the peak alone:

* SAR: a continuous Gaussian ``N(xc, (w/2)^2)`` truncated to ``[lo, hi]`` (default 1.0-3.5,
  the method's ``grand()`` range), drawn by inverse CDF.
* PGF: an integer ``k`` in ``[lo, hi]`` (default 3-10) drawn with probability proportional to
  the peak evaluated at ``k`` (not a rounded Gaussian: rounding would widen the distribution by
  a variance of 1/12 and the refit would not return ``w``).

With this reading, refitting the samples returns ``xc`` and ``w``: :func:`fit_samples` does it
by maximum likelihood (most precise); a histogram of the samples (PGF: fractions at integer
``k``; SAR: narrow bins inside ``[lo, hi]``) fitted by :func:`fit_gauss` with ``y0=0.0`` does
it by least squares.

>>> f = GaussFit(y0=0.0, xc=5.5, w=1.4, A=0.6)
>>> k = sample_pgf(f, 1000, np.random.default_rng(1))
>>> abs(fit_samples(k, "pgf").xc - 5.5) < 0.1
True
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..checks import check_number
from ..errors import InputError

log = logging.getLogger(__name__)

__all__ = [
    "GaussFit",
    "gauss_peak",
    "fit_gauss",
    "fit_samples",
    "sample_pgf",
    "sample_sar",
    "MIN_STABLE_SAMPLE",
]

#: The method's stability threshold: statistics settle within 10 % above about 100 particles.
MIN_STABLE_SAMPLE = 100

_SQRT_HALF_PI = math.sqrt(math.pi / 2.0)


def gauss_peak(x: Any, y0: float, xc: float, w: float, A: float) -> np.ndarray:
    """The method's Gauss peak form ``y0 + A/(w sqrt(pi/2)) exp(-2 (x-xc)^2 / w^2)``.

    >>> float(gauss_peak(5.0, 0.0, 5.0, 2.0, 1.0))  # doctest: +ELLIPSIS
    0.3989...
    """
    x = np.asarray(x, dtype=float)
    return y0 + A / (w * _SQRT_HALF_PI) * np.exp(-2.0 * (x - xc) ** 2 / w**2)


@dataclass(frozen=True)
class GaussFit:
    """One Gauss peak fit: baseline ``y0``, centre ``xc``, width ``w`` (= 2 sigma), area ``A``.

    ``R`` is the correlation coefficient between the histogram and the fitted curve, ``n`` the
    number of particles behind the histogram (``None`` when unknown, as for published rows).

    >>> f = GaussFit(y0=0.0, xc=2.0, w=1.0, A=1.0)
    >>> round(float(f.pdf(2.0)), 4)
    0.7979
    """

    y0: float
    xc: float
    w: float
    A: float
    R: float | None = None
    n: int | None = None

    @property
    def sigma(self) -> float:
        """Standard deviation of the peak, ``w / 2``."""
        return self.w / 2.0

    def pdf(self, x: Any) -> np.ndarray:
        """The fitted curve (baseline included) at ``x``; same form as :func:`gauss_peak`."""
        return gauss_peak(x, self.y0, self.xc, self.w, self.A)

    def peak(self, x: Any) -> np.ndarray:
        """The curve without its baseline ``y0`` (what the samplers draw from)."""
        return gauss_peak(x, 0.0, self.xc, self.w, self.A)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict for JSON."""
        return {"y0": self.y0, "xc": self.xc, "w": self.w, "A": self.A, "R": self.R, "n": self.n}

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> GaussFit:
        """Inverse of :meth:`to_dict`."""
        return cls(
            y0=float(d["y0"]), xc=float(d["xc"]), w=float(d["w"]), A=float(d["A"]),
            R=None if d.get("R") is None else float(d["R"]),
            n=None if d.get("n") is None else int(d["n"]),
        )


def _check_fit(fit: GaussFit, what: str) -> None:
    if not isinstance(fit, GaussFit):
        raise InputError(f"{what}: expected a GaussFit, got {type(fit).__name__}.")
    check_number(f"{what}.w", fit.w, lo=0.0, lo_open=True)
    check_number(f"{what}.xc", fit.xc)


def sample_pgf(
    fit: GaussFit, n: int, rng: np.random.Generator, lo: int = 3, hi: int = 10
) -> np.ndarray:
    """Draw ``n`` integer PGFs in ``[lo, hi]`` with probability proportional to the peak at k.

    The baseline ``y0`` is ignored (module docstring). Returns an ``int64`` array.

    >>> from lmpdem.shape.stats import published_statistics
    >>> f = published_statistics()[9.5].pgf
    >>> sample_pgf(f, 3, np.random.default_rng(0)).dtype
    dtype('int64')
    """
    _check_fit(fit, "PGF fit")
    n = int(check_number("n", n, lo=0, integer=True))
    lo = int(check_number("lo", lo, lo=3, integer=True))
    hi = int(check_number("hi", hi, lo=lo, integer=True))
    k = np.arange(lo, hi + 1)
    p = fit.peak(k)
    total = float(p.sum())
    if not total > 0.0 or not math.isfinite(total):
        raise InputError(
            f"PGF fit xc={fit.xc:g}, w={fit.w:g} puts no probability on PGF {lo}..{hi}; "
            "widen [lo, hi] or check the fit."
        )
    return rng.choice(k, size=n, p=p / total).astype(np.int64)


def sample_sar(
    fit: GaussFit, n: int, rng: np.random.Generator, lo: float = 1.0, hi: float = 3.5
) -> np.ndarray:
    """Draw ``n`` SARs from ``N(xc, (w/2)^2)`` truncated to ``[lo, hi]`` (baseline ignored).

    >>> from lmpdem.shape.stats import published_statistics
    >>> f = published_statistics()[26.5].sar
    >>> s = sample_sar(f, 1000, np.random.default_rng(0))
    >>> bool((s >= 1.0).all() and (s <= 3.5).all())
    True
    """
    from scipy.special import ndtr, ndtri

    _check_fit(fit, "SAR fit")
    n = int(check_number("n", n, lo=0, integer=True))
    lo = check_number("lo", lo, lo=0.0, lo_open=True)
    hi = check_number("hi", hi, lo=lo, lo_open=True)
    s = fit.sigma
    a, b = ndtr((lo - fit.xc) / s), ndtr((hi - fit.xc) / s)
    if not b - a > 1e-12:
        raise InputError(
            f"SAR fit xc={fit.xc:g}, w={fit.w:g} puts no probability on [{lo:g}, {hi:g}]; "
            "widen the range or check the fit."
        )
    u = rng.uniform(a, b, size=n)
    x = fit.xc + s * ndtri(u)
    return np.clip(x, lo, hi)


def fit_gauss(
    x_centres: Any, y: Any, *, n: int | None = None, y0: float | None = None
) -> GaussFit:
    """Least-squares fit of the Gauss peak form to a histogram (bin centres, bin values).

    ``y0=None`` (default) fits the baseline with the other three parameters, as the method
    did; a number holds the baseline at that value (``y0=0.0`` is the consistent refit of
    samples drawn by :func:`sample_sar` / :func:`sample_pgf`, which ignore the baseline; a
    free baseline and a wide peak are nearly interchangeable on a truncated range).

    ``y`` is whatever the histogram holds (the method uses the fraction per bin). ``R`` is the
    Pearson correlation between ``y`` and the fitted curve. ``n`` (the particle count) is
    stored on the fit; under :data:`MIN_STABLE_SAMPLE` a warning is logged.

    >>> x = np.arange(3, 11)
    >>> f = fit_gauss(x, gauss_peak(x, 0.05, 5.5, 1.4, 0.6))
    >>> round(f.xc, 3), round(f.w, 3)
    (5.5, 1.4)
    """
    from scipy.optimize import curve_fit

    x = np.asarray(x_centres, dtype=float).ravel()
    yy = np.asarray(y, dtype=float).ravel()
    if x.shape != yy.shape:
        raise InputError(f"fit_gauss: {x.size} bin centres but {yy.size} values; give one per bin.")
    if x.size < 4:
        raise InputError(
            f"fit_gauss: {x.size} bins given; the Gauss form has 4 parameters, give at least 4."
        )
    if not (np.isfinite(x).all() and np.isfinite(yy).all()):
        raise InputError("fit_gauss: bin centres and values must be finite.")
    if n is not None:
        n = int(check_number("n", n, lo=0, integer=True))
        if n < MIN_STABLE_SAMPLE:
            log.warning(
                "fit from %d particles: below the method's %d, the fit may be off by more "
                "than 10 %%", n, MIN_STABLE_SAMPLE,
            )
    span = float(x.max() - x.min()) or 1.0
    base = float(yy.min())
    h = yy - base
    if h.sum() > 0:
        xc0 = float((h * x).sum() / h.sum())
        sd0 = math.sqrt(max(float((h * (x - xc0) ** 2).sum() / h.sum()), (span / 20) ** 2))
    else:
        xc0, sd0 = float(x.mean()), span / 4
    w0 = 2.0 * sd0
    dx = span / max(x.size - 1, 1)
    A0 = max(float(h.sum()) * dx, 1e-9)
    lower = [float(x.min()) - span, 1e-6 * span, 0.0]
    upper = [float(x.max()) + span, 20.0 * span, np.inf]
    try:
        if y0 is None:
            popt, _ = curve_fit(
                gauss_peak, x, yy, p0=[base, xc0, w0, A0],
                bounds=([-np.inf, *lower], [np.inf, *upper]), maxfev=20000,
            )
        else:
            y0_fixed = check_number("y0", y0)
            A0 = max(float((yy - y0_fixed).clip(0).sum()) * dx, 1e-9)
            popt3, _ = curve_fit(
                lambda xx, c, ww, aa: gauss_peak(xx, y0_fixed, c, ww, aa), x, yy,
                p0=[xc0, w0, A0], bounds=(lower, upper), maxfev=20000,
            )
            popt = [y0_fixed, *popt3]
    except (RuntimeError, ValueError) as exc:
        raise InputError(f"fit_gauss: the Gauss fit did not converge ({exc}).") from exc
    y0, xc, w, A = (float(v) for v in popt)
    fitted = gauss_peak(x, y0, xc, w, A)
    R: float | None
    if np.std(yy) > 0 and np.std(fitted) > 0:
        R = float(np.corrcoef(yy, fitted)[0, 1])
    else:
        R = None
    return GaussFit(y0=y0, xc=xc, w=w, A=A, R=R, n=n)


def fit_samples(
    values: Any,
    kind: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
) -> GaussFit:
    """Maximum-likelihood refit of samples drawn the way :func:`sample_pgf` / :func:`sample_sar`
    draw them (the inverse of sampling; the round-trip check uses it).

    ``kind="pgf"``: integers in ``[lo, hi]`` (default 3..10) with ``p(k)`` proportional to the
    peak at ``k``. ``kind="sar"``: a Gaussian truncated to ``[lo, hi]`` (default 1.0..3.5).
    Returns ``y0 = 0`` and ``A = 1`` (a normalised peak), ``n`` = number of samples and ``R``
    the correlation of the sample histogram with the fitted curve. Maximum likelihood is
    used rather than a least-squares fit of a histogram because it is the most precise
    estimator at a given sample size (it needs no binning).

    >>> from lmpdem.shape.stats import published_statistics
    >>> rng = np.random.default_rng(3)
    >>> f = published_statistics()[16.0].sar
    >>> g = fit_samples(sample_sar(f, 5000, rng), "sar")
    >>> abs(g.xc / f.xc - 1) < 0.02
    True
    """
    from scipy.optimize import minimize
    from scipy.special import ndtr

    v = np.asarray(values, dtype=float).ravel()
    if v.size < 10:
        raise InputError(f"fit_samples: {v.size} samples; give at least 10.")
    if kind == "pgf":
        lo_i = int(3 if lo is None else lo)
        hi_i = int(10 if hi is None else hi)
        k = np.arange(lo_i, hi_i + 1)
        counts = np.array([(v == q).sum() for q in k], float)

        def nll(p: np.ndarray) -> float:
            xc, lw = p
            logp = -2.0 * (k - xc) ** 2 / math.exp(2 * lw)
            m = logp.max()
            log_norm = math.log(float(np.exp(logp - m).sum()))
            return -float((counts * (logp - m)).sum() - counts.sum() * log_norm)

        x0 = [float(v.mean()), math.log(max(2 * v.std(), 0.3))]
        xc, lw = minimize(nll, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-9}).x
        w = math.exp(lw)
        x_hist, y_hist = k.astype(float), counts / counts.sum()
    elif kind == "sar":
        lo_f = 1.0 if lo is None else float(lo)
        hi_f = 3.5 if hi is None else float(hi)

        def nll(p: np.ndarray) -> float:
            xc, ls = p
            s = math.exp(ls)
            z = (v - xc) / s
            Z = float(ndtr((hi_f - xc) / s) - ndtr((lo_f - xc) / s))
            if Z <= 0:
                return 1e300
            return 0.5 * float((z**2).sum()) + v.size * (ls + math.log(Z))

        x0 = [float(v.mean()), math.log(max(float(v.std()), 1e-3))]
        xc, ls = minimize(nll, x0, method="Nelder-Mead", options={"xatol": 1e-7, "fatol": 1e-9}).x
        w = 2.0 * math.exp(ls)
        edges = np.linspace(lo_f, hi_f, 26)
        c, _ = np.histogram(v, edges)
        x_hist, y_hist = 0.5 * (edges[1:] + edges[:-1]), c / max(c.sum(), 1) / (edges[1] - edges[0])
    else:
        raise InputError(f"fit_samples: kind = {kind!r} is not one of: pgf, sar.")
    fit = GaussFit(y0=0.0, xc=float(xc), w=float(w), A=1.0, n=int(v.size))
    model = fit.peak(x_hist)
    R = None
    if np.std(y_hist) > 0 and np.std(model) > 0:
        R = float(np.corrcoef(y_hist, model)[0, 1])
    return GaussFit(y0=0.0, xc=float(xc), w=float(w), A=1.0, R=R, n=int(v.size))

