"""Statistics of a green compact (docs/model.md §2): density, mean overlap, coordination."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.contacts import close_pairs, find_contacts
from voxsinter.measure.spheres.sampling import sphere_measures

__all__ = ["PackingStats", "packing_stats"]


@dataclass(frozen=True, slots=True)
class PackingStats:
    """Statistics of a green compact.

    Attributes
    ----------
    density : float
        Green density: solid volume fraction of the union of the spheres inside the RVE.
    density_err : float
        Its standard error (0: the value is exact).
    density_method : str
        How it was obtained: "exact" (:func:`voxsinter.sphere_measures`, exact geometry).
    mean_overlap : float
        Mean over overlapping pairs of (R_i + R_j - CDIST) / min(R_i, R_j), whole box; 0 when no
        pair overlaps.
    coordination : float
        Mean number of overlapping partners of the spheres whose centre lies in the RVE (the RVE
        keeps the walls' and the lid's low coordination out); 0 when no centre lies in it.
    n_in_rve : int
        Number of sphere centres inside the RVE.
    n : int
        Number of spheres in the compact.
    """

    density: float
    density_err: float
    density_method: str
    mean_overlap: float
    coordination: float
    n_in_rve: int
    n: int


def _mean_overlap(centers: np.ndarray, radii: np.ndarray) -> float:
    """Mean over overlapping pairs of (R_i + R_j - CDIST) / min(R_i, R_j); 0 with no overlap.

    The packing's calibration steers the penalty C by this value, so its arithmetic is fixed:
    the pairs in :func:`~voxsinter.core.contacts.close_pairs` order, CDIST by ``np.linalg.norm``
    (a :class:`~voxsinter.core.contacts.Contacts` list, sorted and with its own CDIST, would
    change the mean in its last bit, and with it C).

    Examples
    --------
    >>> x = np.array([[0.5, 0.6, 0.6], [0.69, 0.6, 0.6]])
    >>> round(_mean_overlap(x, np.array([0.1, 0.1])), 12)
    0.1
    """
    if len(radii) < 2:
        return 0.0
    x, r = centers, radii
    pairs = close_pairs(x, 2.0 * r.max())
    if len(pairs) == 0:
        return 0.0
    i, j = pairs[:, 0], pairs[:, 1]
    gap = r[i] + r[j] - np.linalg.norm(x[j] - x[i], axis=1)
    ov = gap[gap > 0] / np.minimum(r[i], r[j])[gap > 0]
    return float(ov.mean()) if ov.size else 0.0


def packing_stats(compact: Compact) -> PackingStats:
    """Green density in the RVE, mean overlap, mean coordination and particles in the RVE.

    Parameters
    ----------
    compact : Compact

    Returns
    -------
    PackingStats

    Notes
    -----
    density = |RVE ∩ union of balls| / |RVE|, exact (:func:`voxsinter.sphere_measures` with
    ``method="exact"``).
    mean overlap = mean over pairs with CDIST < R_i + R_j of (R_i + R_j - CDIST) / min(R_i, R_j).
    coordination = mean over spheres with centre in the RVE of their number of overlapping
    partners (:meth:`voxsinter.Contacts.coordination`).

    Examples
    --------
    >>> from voxsinter.core.reference import simple_cubic
    >>> s = packing_stats(simple_cubic(0.55))
    >>> s.n_in_rve, round(s.mean_overlap, 6), s.coordination
    (1, 0.181818, 3.0)
    """
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a Compact, got {type(compact).__name__}")
    m = sphere_measures(compact, method="exact")
    x, r = compact.centers, compact.radii
    rve = compact.rve
    in_rve = np.all((x >= rve[0]) & (x < rve[1]), axis=1) if compact.n else np.zeros(0, bool)
    coordination = 0.0
    if in_rve.any() and compact.n > 1:
        coordination = float(find_contacts(x, r).coordination()[in_rve].mean())
    return PackingStats(
        density=float(m.vv),
        density_err=float(m.vv_err),
        density_method=m.method,
        mean_overlap=_mean_overlap(x, r),
        coordination=coordination,
        n_in_rve=int(in_rve.sum()),
        n=compact.n,
    )
