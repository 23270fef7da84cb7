"""Built-in fits, sampling and the sample -> refit round trip (lmpdem.shape.stats)."""

from __future__ import annotations

import numpy as np
import pytest

from lmpdem.errors import InputError
from lmpdem.shape.stats import (
    GaussFit,
    fit_gauss,
    fit_samples,
    gauss_peak,
    published_statistics,
    sample_pgf,
    sample_sar,
)

N = 2000


def test_published_tables():
    s = published_statistics()
    assert sorted(s) == [4.75, 9.5, 13.2, 16.0, 19.0, 26.5]
    assert [s[k].upper_mm for k in sorted(s)] == [9.5, 13.2, 16.0, 19.0, 26.5, 31.5]
    assert s[26.5].pgf == GaussFit(0.084, 5.577, 1.160, 0.584, 0.998)
    assert s[19.0].sar.y0 == -0.235
    # missing 4.75 SAR row: copy of the 9.5 row, no R, said in source
    assert (s[4.75].sar.xc, s[4.75].sar.w) == (s[9.5].sar.xc, s[9.5].sar.w)
    assert s[4.75].sar.R is None and "filled" in s[4.75].source


def test_pdf_is_the_method_form():
    f = GaussFit(y0=0.1, xc=5.0, w=2.0, A=1.0)
    x = np.array([4.0, 5.0, 6.5])
    expect = 0.1 + 1.0 / (2.0 * np.sqrt(np.pi / 2)) * np.exp(-2 * (x - 5.0) ** 2 / 4.0)
    np.testing.assert_allclose(f.pdf(x), expect)
    # area of the peak is A
    xs = np.linspace(-20, 30, 20001)
    assert abs(np.trapezoid(f.peak(xs), xs) - 1.0) < 1e-6


def test_pgf5_and_pgf6_above_30_percent_in_every_sieve():
    """The method's finding holds under the sampling reading (baseline ignored)."""
    for s in published_statistics().values():
        k = np.arange(3, 11)
        p = s.pgf.peak(k) / s.pgf.peak(k).sum()
        assert p[2] > 0.30 and p[3] > 0.30


def test_samples_in_range_and_types():
    rng = np.random.default_rng(0)
    for s in published_statistics().values():
        k = sample_pgf(s.pgf, 500, rng)
        assert k.dtype == np.int64 and k.min() >= 3 and k.max() <= 10
        x = sample_sar(s.sar, 500, rng)
        assert x.min() >= 1.0 and x.max() <= 3.5
    k = sample_pgf(published_statistics()[9.5].pgf, 100, rng, lo=4, hi=6)
    assert set(k) <= {4, 5, 6}


SEED = 7  # fixed; bench/shape_accuracy.py reports the pass rate over 200 seeds


@pytest.mark.parametrize("sieve", [4.75, 9.5, 13.2, 16.0, 19.0, 26.5])
def test_round_trip_pgf(sieve):
    f = published_statistics()[sieve].pgf
    rng = np.random.default_rng(SEED)
    g = fit_samples(sample_pgf(f, N, rng), "pgf")
    assert abs(g.xc / f.xc - 1) < 0.05 and abs(g.w / f.w - 1) < 0.05
    # the method's own route, least squares on the histogram (fractions at integer k)
    k = sample_pgf(f, N, rng)
    x = np.arange(3, 11)
    h = fit_gauss(x, [(k == v).mean() for v in x], n=N, y0=0.0)
    assert abs(h.xc / f.xc - 1) < 0.05 and abs(h.w / f.w - 1) < 0.05


@pytest.mark.parametrize("sieve", [4.75, 9.5, 13.2, 16.0, 26.5])
def test_round_trip_sar(sieve):
    f = published_statistics()[sieve].sar
    g = fit_samples(sample_sar(f, N, np.random.default_rng(SEED)), "sar")
    assert abs(g.xc / f.xc - 1) < 0.05 and abs(g.w / f.w - 1) < 0.05


def test_round_trip_sar_19mm_row():
    """The 19.0 mm SAR row (sigma 1.04 around 1.955, cut to [1, 3.5]) is so truncated that w
    has a 6 % spread at 2,000 samples even by maximum likelihood (docs/shape.md): xc is
    checked at 2,000 samples, w at 20,000."""
    f = published_statistics()[19.0].sar
    g = fit_samples(sample_sar(f, N, np.random.default_rng(SEED)), "sar")
    assert abs(g.xc / f.xc - 1) < 0.05
    g = fit_samples(sample_sar(f, 20000, np.random.default_rng(SEED)), "sar")
    assert abs(g.xc / f.xc - 1) < 0.05 and abs(g.w / f.w - 1) < 0.05


def test_fit_gauss_exact_and_R():
    x = np.arange(3, 11, dtype=float)
    y = gauss_peak(x, 0.05, 5.4, 1.5, 0.7)
    f = fit_gauss(x, y, n=150)
    assert abs(f.xc - 5.4) < 1e-4 and abs(f.w - 1.5) < 1e-4 and abs(f.y0 - 0.05) < 1e-4
    assert f.R is not None and f.R > 0.9999 and f.n == 150


def test_fit_gauss_warns_under_100(caplog):
    x = np.arange(3, 11, dtype=float)
    fit_gauss(x, gauss_peak(x, 0.0, 5.5, 1.4, 1.0), n=50)
    assert "below the method's 100" in caplog.text


def test_bad_fit_and_sampling_input():
    with pytest.raises(InputError, match="at least 4"):
        fit_gauss([1, 2, 3], [0.1, 0.2, 0.1])
    with pytest.raises(InputError):
        sample_sar(GaussFit(0, 2, 0.0, 1), 10, np.random.default_rng(0))
    with pytest.raises(InputError, match="no probability"):
        sample_sar(GaussFit(0, 50.0, 0.1, 1), 10, np.random.default_rng(0))


def test_19mm_sar_refit_spread_vs_sample_size():
    """Quantified (docs/shape.md, bench/shape_accuracy.json refit_19mm_sar_vs_n): the ML
    refit's w has a relative sd of ~6-7 % at 2,000 samples for the 19.0 mm row, falling as
    1/sqrt(n) to ~2 % at 20,000, where 5 % holds for about 99 % of seeds."""
    f = published_statistics()[19.0].sar

    def w_err(n, seeds):
        return np.array([fit_samples(sample_sar(f, n, np.random.default_rng(s)), "sar").w / f.w - 1
                         for s in seeds])

    e2k = w_err(2000, range(40))
    e20k = w_err(20000, range(40))
    assert 0.04 < e2k.std() < 0.09
    assert e20k.std() < 0.025 and (np.abs(e20k) < 0.05).mean() >= 0.95
    assert 2.0 < e2k.std() / e20k.std() < 4.5  # ~ sqrt(10)


def test_fit_samples_sar_is_the_truncated_normal_mle():
    """fit_samples("sar") maximises the truncated-Gaussian likelihood (scipy's truncnorm):
    no better estimator of that family is left on the table."""
    from scipy.stats import truncnorm

    f = published_statistics()[19.0].sar
    v = sample_sar(f, 2000, np.random.default_rng(4))
    g = fit_samples(v, "sar")

    def ll(xc, s):
        return truncnorm.logpdf(v, (1.0 - xc) / s, (3.5 - xc) / s, loc=xc, scale=s).sum()

    best = ll(g.xc, g.w / 2)
    for dx, ds in ((0.01, 0), (-0.01, 0), (0, 0.01), (0, -0.01), (0.01, 0.01), (-0.01, -0.01)):
        assert ll(g.xc + dx, g.w / 2 + ds) < best
