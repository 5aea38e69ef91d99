"""A fixed point set in a window with every point's covering threshold (docs/model.md §5).

:func:`voxsinter.sphere_measures` estimates V_V^S afresh for every compact. The isotropic
root finder instead needs V_V^S(s) of the compact whose radii are all scaled by s, for many s,
as a deterministic function: :class:`CoveringLattice` gives it. Its points are a fixed scrambled
Sobol set (seed 0) in the window; for radii rho every point p has the covering threshold

    s*(p) = min_i |p - x_i| / rho_i,

the smallest factor s at which the balls of radii s rho cover it. The fraction of points with
s*(p) < s is then V_V^S(s) of that point set for every s at once (a step function of s, a
look-up after one sort), and with s = 1 the fraction of points inside the balls.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from voxsinter.core.validation import as_float, as_float_array, as_int, as_window

__all__ = ["CoveringLattice"]

#: Nearest centres kept per point at first (more are fetched where these do not decide).
_KNN = 12


class CoveringLattice:
    """Fixed scrambled-Sobol points in a window with their nearest sphere centres.

    Parameters
    ----------
    centers : (n, 3) array_like
        Sphere centres (n >= 1).
    window : (2, 3) array_like
        The window the points fill.
    m : int
        2**m points (1 <= m <= 30).

    Attributes
    ----------
    points : (2**m, 3) ndarray
        The points: ``scipy.stats.qmc.Sobol(d=3, scramble=True, seed=0).random_base2(m)``
        mapped to the window.
    n_points : int
        2**m.

    Notes
    -----
    Nearest centres come from a k-d tree over the centres, 12 per point at first. The ratio
    over the spheres beyond the k-th neighbour is at least d_k / rho_max, so a point is settled
    once its best ratio is below that bound or above ``cap``; for the others the query is
    repeated with 4 times as many neighbours. The queries run on all cores; every point's
    answer is independent of the others and of the number of threads.

    Examples
    --------
    >>> lat = CoveringLattice([[0.5, 0.5, 0.5]], [[0, 0, 0], [1, 1, 1]], m=12)
    >>> v = lat.vv(np.array([0.5]))  # one ball of volume pi / 6 in the unit cube
    >>> bool(abs(v - np.pi / 6) < 0.01)
    True
    """

    def __init__(self, centers: ArrayLike, window: ArrayLike, m: int = 18) -> None:
        from scipy.stats import qmc

        centers = as_float_array(centers, "centers", shape=(-1, 3))
        if len(centers) == 0:
            raise ValueError("centers must hold at least one sphere")
        window = as_window(window, "window")
        self.m = as_int(m, "m", min_value=1, max_value=30)
        # seed=, not rng=: the two give other scramblings, and this point set is fixed
        u = qmc.Sobol(d=3, scramble=True, seed=0).random_base2(self.m)
        self.points = window[0] + u * (window[1] - window[0])
        self.n_points = len(self.points)
        self.centers = centers
        self.tree = cKDTree(centers)
        k = min(_KNN, len(centers))
        dist, idx = self.tree.query(self.points, k=k, workers=-1)
        if k == 1:
            dist, idx = dist[:, None], idx[:, None]
        self.dist = dist.astype(np.float64)
        self.idx = idx.astype(np.int64)
        self.k = k

    def ratio(self, rho: ArrayLike, cap: float) -> np.ndarray:
        """Every point's covering threshold min_i |p - x_i| / rho_i.

        Parameters
        ----------
        rho : (n,) array_like
            Radii (> 0).
        cap : float
            Thresholds are exact wherever they are <= ``cap`` (> 0); points above it may carry
            any value > cap.

        Returns
        -------
        (n_points,) ndarray
        """
        rho = as_float_array(rho, "rho", shape=(len(self.centers),), positive=True)
        cap = as_float(cap, "cap", min_value=0.0, min_inclusive=False)
        r = np.min(self.dist / rho[self.idx], axis=1)
        n = len(self.centers)
        if self.k == n:
            return r
        # spheres beyond the k-th neighbour have ratio >= d_k / rho_max
        rho_max = float(rho.max())
        unsure = np.flatnonzero(
            (r > self.dist[:, -1] / rho_max) & (self.dist[:, -1] / rho_max < cap)
        )
        k = self.k
        while unsure.size and k < n:
            k = min(4 * k, n)
            dist, idx = self.tree.query(self.points[unsure], k=k, workers=-1)
            r[unsure] = np.minimum(r[unsure], np.min(dist / rho[idx], axis=1))
            bound = dist[:, -1] / rho_max
            unsure = unsure[(r[unsure] > bound) & (bound < cap)] if k < n else unsure[:0]
        return r

    def vv(self, rho: ArrayLike) -> float:
        """Fraction of the points inside the balls of radii ``rho`` (threshold < 1)."""
        return float(np.count_nonzero(self.ratio(rho, 1.0) < 1.0)) / self.n_points
