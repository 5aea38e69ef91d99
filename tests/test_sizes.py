"""Tests of voxsinter.core.sizes: log-normal sampling and maximum-likelihood fitting.

Statistical tolerances are 4 standard errors for the sample size (a false alarm about once in
16,000 runs; the seeds are fixed anyway, so a failure means a real change).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

import voxsinter as vs
from voxsinter.core.sizes import cv_from_sigma, sigma_from_cv

N = 40_000


@pytest.mark.parametrize("median, cv", [(1.0, 0.24), (0.03, 0.32), (2.5, 0.8)])
def test_sample_moments(median, cv):
    r = vs.lognormal_radii(N, median=median, cv=cv, rng=1)
    assert r.shape == (N,) and r.dtype == np.float64 and np.all(r > 0)
    s = math.sqrt(math.log(1 + cv * cv))
    logs = np.log(r)
    # mean of ln R: SE sigma / sqrt(n); sd of ln R: SE ~ sigma / sqrt(2 n) (normal theory)
    assert abs(logs.mean() - math.log(median)) < 4 * s / math.sqrt(N)
    assert abs(logs.std() - s) < 4 * s / math.sqrt(2 * N)
    # mean of R: E = m exp(s^2 / 2), Var = m^2 exp(s^2) (exp(s^2) - 1)
    mean = median * math.exp(s * s / 2)
    sd = median * math.sqrt(math.exp(s * s) * math.expm1(s * s))
    assert abs(r.mean() - mean) < 4 * sd / math.sqrt(N)
    # the sample median: SE = 1 / (2 f(m) sqrt(n)), f(m) = 1 / (m s sqrt(2 pi))
    se_med = median * s * math.sqrt(2 * math.pi) / (2 * math.sqrt(N))
    assert abs(np.median(r) - median) < 4 * se_med


@pytest.mark.parametrize("median, sigma", [(1.0, 0.237), (0.05, 0.31), (3.0, 1.0)])
def test_fit_recovers_parameters(median, sigma):
    r = vs.lognormal_radii(N, median=median, sigma=sigma, rng=2)
    m_hat, s_hat = vs.fit_lognormal(r)
    assert abs(math.log(m_hat / median)) < 4 * sigma / math.sqrt(N)
    assert abs(s_hat - sigma) < 4 * sigma / math.sqrt(2 * N)


def test_fit_is_the_maximum_likelihood_estimate():
    r = vs.lognormal_radii(2000, median=0.7, cv=0.3, rng=3)
    m_hat, s_hat = vs.fit_lognormal(r)
    # independent oracle: scipy's numerical MLE of the two-parameter log-normal
    s_sp, loc, scale = stats.lognorm.fit(r, floc=0)
    assert loc == 0
    assert m_hat == pytest.approx(scale, rel=1e-4)
    assert s_hat == pytest.approx(s_sp, rel=1e-4)

    # and no nearby parameters have a higher likelihood
    def loglik(m, s):
        return stats.lognorm.logpdf(r, s, scale=m).sum()

    best = loglik(m_hat, s_hat)
    for dm, ds in [(1.001, 1), (0.999, 1), (1, 1.001), (1, 0.999)]:
        assert loglik(m_hat * dm, s_hat * ds) < best


def test_fit_closed_form_small_sample():
    m, s = vs.fit_lognormal(np.exp([0.0, 1.0, 2.0]))
    assert m == pytest.approx(math.e, rel=1e-14)
    assert s == pytest.approx(math.sqrt(2 / 3), rel=1e-14)  # the 1/n (ML) variance


def test_cv_sigma_relation():
    for cv in (0.0, 0.24, 0.32, 1.5):
        s = sigma_from_cv(cv)
        assert s == pytest.approx(math.sqrt(math.log(1 + cv * cv)), rel=1e-15, abs=0)
        assert cv_from_sigma(s) == pytest.approx(cv, rel=1e-12, abs=1e-15)
    a = vs.lognormal_radii(50, cv=0.24, rng=9)
    b = vs.lognormal_radii(50, sigma=math.sqrt(math.log(1 + 0.24**2)), rng=9)
    np.testing.assert_allclose(a, b, rtol=1e-15)
    # the sample CV of R matches cv within 4 SE (delta method on the first two moments, with
    # the log-normal's closed-form moments E R^k = exp(k^2 s^2 / 2) for m = 1)
    cv, n = 0.32, N
    s = sigma_from_cv(cv)
    mom = [math.exp(k * k * s * s / 2) for k in range(5)]
    m1, m2 = mom[1], mom[2]
    sd = math.sqrt(m2 - m1 * m1)
    cov = np.array([[m2 - m1 * m1, mom[3] - m1 * m2], [mom[3] - m1 * m2, mom[4] - m2 * m2]]) / n
    grad = np.array([(-m1 * m1 / sd - sd) / (m1 * m1), 1 / (2 * sd * m1)])
    se = math.sqrt(grad @ cov @ grad)
    r = vs.lognormal_radii(n, cv=cv, rng=4)
    assert abs(r.std() / r.mean() - cv) < 4 * se


@pytest.mark.parametrize("kwargs", [dict(cv=0), dict(cv=0.0), dict(sigma=0.0), dict()])
def test_monosized(kwargs):
    r = vs.lognormal_radii(100, median=0.3, rng=0, **kwargs)
    assert np.all(r == 0.3)
    m, s = vs.fit_lognormal(r)
    assert m == pytest.approx(0.3, rel=1e-15) and s == pytest.approx(0.0, abs=1e-15)


def test_determinism():
    a = vs.lognormal_radii(10, cv=0.2, rng=5)
    b = vs.lognormal_radii(10, cv=0.2, rng=5)
    c = vs.lognormal_radii(10, cv=0.2, rng=6)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    g = np.random.default_rng(5)
    np.testing.assert_array_equal(vs.lognormal_radii(10, cv=0.2, rng=g), a)
    assert vs.lognormal_radii(0, cv=0.2, rng=1).shape == (0,)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        (dict(n=-1), "n"),
        (dict(cv=-0.1), "cv"),
        (dict(cv=float("nan")), "cv"),
        (dict(cv=float("inf")), "cv"),
        (dict(sigma=-1.0), "sigma"),
        (dict(median=0.0), "median"),
        (dict(median=-2.0), "median"),
        (dict(median=float("nan")), "median"),
        (dict(cv=0.1, sigma=0.1), "sigma"),
    ],
)
def test_bad_input(kwargs, name):
    kwargs = dict(kwargs)
    n = kwargs.pop("n", 10)
    with pytest.raises(ValueError, match=name):
        vs.lognormal_radii(n, **kwargs)


def test_bad_types():
    with pytest.raises(TypeError, match="n"):
        vs.lognormal_radii(2.5)
    with pytest.raises(TypeError, match="cv"):
        vs.lognormal_radii(3, cv="wide")


@pytest.mark.parametrize("radii", [[], [1.0, -1.0], [1.0, 0.0], [1.0, float("nan")], [[1.0, 2.0]]])
def test_fit_bad_input(radii):
    with pytest.raises(ValueError, match="radii"):
        vs.fit_lognormal(radii)
