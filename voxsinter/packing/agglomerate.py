"""Agglomerate-like voids in a green compact by removing particles (docs/model.md §4)."""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from voxsinter.core.compact import Compact
from voxsinter.core.validation import as_float, as_int, as_rng

__all__ = ["agglomerate"]


def agglomerate(
    compact: Compact,
    *,
    n_voids: int,
    void_radius: float = 0.0,
    rng: np.random.Generator | int | None = None,
) -> Compact:
    """Make agglomerate-like voids by removing particles (docs/model.md §4).

    ``n_voids`` random points are drawn uniformly in the box; every particle that meets the ball
    of radius ``void_radius`` about one of them (with the default 0: that contains the point) is
    removed.

    Parameters
    ----------
    compact : Compact
    n_voids : int
        Number of void centres k, >= 0.
    void_radius : float
        Radius of each void ball (RVE units), >= 0.
    rng : numpy.random.Generator, int or None

    Returns
    -------
    Compact
        The remaining particles; ``info["agglomeration"]`` records the voids and how many
        particles were removed.

    Notes
    -----
    The void centres are points, not spheres, so this is a query of points against the sphere
    centres (a k-d tree over the centres, radius R_max + r_v per point, then the exact test
    |x_i - p| < R_i + r_v), not a pair list of :func:`voxsinter.find_contacts`.

    Examples
    --------
    >>> c = Compact([[0.6, 0.6, 0.6]], [0.5])
    >>> len(agglomerate(c, n_voids=20, rng=0))
    0
    """
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a Compact, got {type(compact).__name__}")
    k = as_int(n_voids, "n_voids", min_value=0)
    void_radius = as_float(void_radius, "void_radius", min_value=0.0)
    gen = as_rng(rng)
    box = compact.box
    points = box[0] + gen.random((k, 3)) * (box[1] - box[0])
    remove = np.zeros(compact.n, dtype=bool)
    if k and compact.n:
        tree = cKDTree(compact.centers)
        reach = compact.radii.max() + void_radius
        for p, cand in zip(points, tree.query_ball_point(points, reach)):
            cand = np.asarray(cand, dtype=np.intp)
            if cand.size:
                d = np.linalg.norm(compact.centers[cand] - p, axis=1)
                remove[cand[d < compact.radii[cand] + void_radius]] = True
    info = dict(compact.info)
    info["agglomeration"] = {
        "n_voids": k,
        "void_radius": void_radius,
        "removed": int(remove.sum()),
        "void_centers": points.tolist(),
    }
    keep = ~remove
    return Compact(compact.centers[keep], compact.radii[keep], box=box, rve=compact.rve, info=info)
