"""Log-normal particle sizes: sampling and maximum-likelihood fitting (docs/model.md §1)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from voxsinter.core.validation import as_float, as_float_array, as_int, as_rng

__all__ = ["cv_from_sigma", "fit_lognormal", "lognormal_radii", "sigma_from_cv"]


def sigma_from_cv(cv: float) -> float:
    """Standard deviation of ln R for a coefficient of variation of R: sqrt(ln(1 + CV^2))."""
    return float(np.sqrt(np.log1p(cv * cv)))


def cv_from_sigma(sigma: float) -> float:
    """Coefficient of variation of R for a log-normal with ln R ~ N(., sigma^2)."""
    return float(np.sqrt(np.expm1(sigma * sigma)))


def lognormal_radii(
    n: int,
    *,
    median: float = 1.0,
    cv: float | None = None,
    sigma: float | None = None,
    rng: np.random.Generator | int | None = None,
) -> np.ndarray:
    """Draw ``n`` log-normal radii.

    Parameters
    ----------
    n : int
        Number of radii, >= 0.
    median : float
        Median radius m (ln m is the mean of ln R), > 0.
    cv, sigma : float, optional
        Width, either as the coefficient of variation of R (``cv``) or as the standard deviation
        of ln R (``sigma``); give at most one. Neither, ``cv=0`` or ``sigma=0`` gives equal radii.
    rng : numpy.random.Generator, int or None
        Source of randomness.

    Returns
    -------
    radii : (n,) ndarray of float64

    Notes
    -----
    ln R ~ Normal(ln m, sigma^2) and CV^2 = exp(sigma^2) - 1.

    Examples
    --------
    >>> r = lognormal_radii(5, median=2.0, cv=0, rng=1)
    >>> r.tolist()
    [2.0, 2.0, 2.0, 2.0, 2.0]
    """
    n = as_int(n, "n", min_value=0)
    median = as_float(median, "median", min_value=0.0, min_inclusive=False)
    if cv is not None and sigma is not None:
        raise ValueError("give either cv or sigma, not both")
    if cv is not None:
        sigma = sigma_from_cv(as_float(cv, "cv", min_value=0.0))
    elif sigma is not None:
        sigma = as_float(sigma, "sigma", min_value=0.0)
    else:
        sigma = 0.0
    gen = as_rng(rng)
    if sigma == 0.0:
        return np.full(n, median)
    return median * np.exp(sigma * gen.standard_normal(n))


def fit_lognormal(radii: ArrayLike) -> tuple[float, float]:
    """Maximum-likelihood (median, sigma) of a log-normal fitted to measured radii.

    Parameters
    ----------
    radii : (n,) array_like
        Positive sizes, n >= 1 (any unit; the median comes back in it).

    Returns
    -------
    median, sigma : float
        exp(mean(ln R)) and the maximum-likelihood (1/n) standard deviation of ln R.

    Examples
    --------
    >>> fit_lognormal([1.0, 1.0, 1.0])
    (1.0, 0.0)
    """
    r = as_float_array(radii, "radii", ndim=1, positive=True, allow_empty=False)
    logs = np.log(r)
    mu = logs.mean()
    sigma = float(np.sqrt(np.mean((logs - mu) ** 2)))
    return float(np.exp(mu)), sigma
