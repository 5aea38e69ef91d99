"""Contact lists: all overlapping pairs of spheres with their radical-plane geometry.

The one neighbour search for pairs of spheres in the package: :func:`find_contacts` lists
candidate pairs with scipy's cKDTree (local, cost ~ n log n; one cutoff per pair of radius
classes, or :func:`close_pairs` with one cutoff for all) and turns them into a
:class:`Contacts` list; the sphere measures, the exact geometry, the voxel renderer, the
packing statistics and both sintering models all take their pairs from here.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from voxsinter.core.geometry import PairGeometry, pair_geometry
from voxsinter.core.validation import as_float, as_float_array

__all__ = ["Contacts", "close_pairs", "find_contacts"]


@dataclass(frozen=True, slots=True)
class Contacts:
    """Pairs (i < j) of spheres closer than R_i + R_j + skin.

    Attributes
    ----------
    i, j : (m,) int64
        Pair indices, i < j, sorted by (i, j).
    dist : (m,) float64
        Centre distances CDIST.
    normal : (m, 3) float64
        Unit vectors e_ij = (x_j - x_i) / CDIST (zero for concentric pairs).
    geometry : PairGeometry
        Radical-plane geometry of every pair.
    n : int
        Number of spheres.
    skin : float
        Extra search distance used (0: real overlaps only).
    """

    i: np.ndarray
    j: np.ndarray
    dist: np.ndarray
    normal: np.ndarray
    geometry: PairGeometry
    n: int
    skin: float

    def __len__(self) -> int:
        return len(self.i)

    @property
    def overlapping(self) -> np.ndarray:
        """Mask of pairs with a real contact disc (|R_i - R_j| < D < R_i + R_j)."""
        return self.geometry.overlapping

    def coordination(self) -> np.ndarray:
        """(n,) number of overlapping or contained partners of every sphere."""
        real = self.geometry.overlapping | self.geometry.contained
        return np.bincount(self.i[real], minlength=self.n) + np.bincount(
            self.j[real], minlength=self.n
        )

    def adjacency(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Symmetric CSR adjacency for kernels: (indptr (n+1,), neighbour (2m,), pair (2m,)).

        Neighbours of sphere k are ``neighbour[indptr[k]:indptr[k+1]]``; ``pair`` gives the row
        of each in this contact list.
        """
        m = len(self.i)
        src = np.concatenate([self.i, self.j])
        dst = np.concatenate([self.j, self.i])
        pair = np.concatenate([np.arange(m), np.arange(m)])
        order = np.lexsort((dst, src))
        indptr = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(src, minlength=self.n), out=indptr[1:])
        return indptr, dst[order].astype(np.int64), pair[order].astype(np.int64)

    def touching(self, radii: ArrayLike) -> Contacts:
        """The pairs of this (skin-padded) list that touch with other radii, for those radii.

        Parameters
        ----------
        radii : (n,) array_like
            New radii of the same n spheres (the centres are unchanged).

        Returns
        -------
        Contacts
            The pairs with CDIST < R_i + R_j, their geometry for ``radii``, ``skin`` 0. Complete
            (every touching pair) while no radius grew by more than ``skin / 2``.

        Examples
        --------
        >>> c = find_contacts([[0, 0, 0], [2.5, 0, 0]], [1.0, 1.0], skin=1.0)
        >>> len(c), len(c.touching([1.0, 1.0])), len(c.touching([1.3, 1.3]))
        (1, 0, 1)
        """
        radii = as_float_array(radii, "radii", shape=(self.n,), positive=True)
        keep = self.dist < radii[self.i] + radii[self.j]
        i, j, d = self.i[keep], self.j[keep], self.dist[keep]
        geom = pair_geometry(radii[i], radii[j], d)
        return Contacts(i, j, d, self.normal[keep], geom, self.n, 0.0)


def close_pairs(centers: ArrayLike, cutoff: float) -> np.ndarray:
    """Every pair of points closer than ``cutoff``: the raw neighbour search.

    Parameters
    ----------
    centers : (n, 3) array_like
    cutoff : float
        Largest distance (>= 0; pairs at exactly ``cutoff`` may be listed too).

    Returns
    -------
    (m, 2) ndarray of int64
        Pairs (i, j), i < j, in the k-d tree's order (not sorted); :func:`find_contacts` sorts
        and annotates them. Callers that sum over this order (the packing's mean overlap) rely
        on it being the same from call to call.

    Examples
    --------
    >>> close_pairs([[0, 0, 0], [1, 0, 0], [5, 0, 0]], 2.0).tolist()
    [[0, 1]]
    """
    centers = as_float_array(centers, "centers", shape=(-1, 3))
    cutoff = as_float(cutoff, "cutoff", min_value=0.0)
    if len(centers) < 2:
        return np.zeros((0, 2), dtype=np.int64)
    pairs = cKDTree(centers).query_pairs(cutoff, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.int64)
    return pairs


# Candidate pairs come from one cutoff per pair of radius classes, not one 2 max(R) + skin for
# all: with log-normal radii (CV 0.24) max(R) is 3 mean radii, and that single cutoff listed 17
# candidates per contact (4.9 million for 287,389 contacts at 98,351 spheres, 1.2-2.3 s a
# search). Splitting off the largest tenth lists 2.6 per contact (0.36 s). The split is made
# only where it pays: when the largest radius exceeds the class edge by this factor.
_CLASS_QUANTILE = 0.9
_CLASS_GAIN = 1.25


def _candidate_pairs(centers: np.ndarray, radii: np.ndarray, skin: float) -> np.ndarray:
    """Unordered pairs (each once) that include every pair with CDIST < R_i + R_j + skin."""
    edge = float(np.quantile(radii, _CLASS_QUANTILE))
    big = radii > edge
    rmax = float(radii.max())
    if rmax <= _CLASS_GAIN * edge:  # also when every radius is equal: no big class
        return close_pairs(centers, 2.0 * rmax + skin)
    small_idx, big_idx = np.flatnonzero(~big), np.flatnonzero(big)
    small_tree, big_tree = cKDTree(centers[small_idx]), cKDTree(centers[big_idx])
    parts = []
    for idx, tree, cut in (
        (small_idx, small_tree, 2.0 * edge + skin),
        (big_idx, big_tree, 2.0 * rmax + skin),
    ):
        if len(idx) > 1:
            parts.append(idx[tree.query_pairs(cut, output_type="ndarray")])
    cross = big_tree.sparse_distance_matrix(small_tree, edge + rmax + skin, output_type="ndarray")
    parts.append(np.column_stack([big_idx[cross["i"]], small_idx[cross["j"]]]))
    return np.concatenate([p.reshape(-1, 2).astype(np.int64) for p in parts])


def find_contacts(centers: ArrayLike, radii: ArrayLike, *, skin: float = 0.0) -> Contacts:
    """All pairs of spheres with CDIST < R_i + R_j + skin.

    Parameters
    ----------
    centers : (n, 3) array_like
    radii : (n,) array_like
        Positive radii.
    skin : float
        Extra distance (>= 0): pairs up to ``skin`` apart are listed too (Verlet lists).

    Returns
    -------
    Contacts

    Examples
    --------
    >>> c = find_contacts([[0, 0, 0], [1.5, 0, 0], [5, 0, 0]], [1.0, 1.0, 1.0])
    >>> c.i.tolist(), c.j.tolist(), c.dist.tolist()
    ([0], [1], [1.5])
    """
    centers = as_float_array(centers, "centers", shape=(-1, 3))
    radii = as_float_array(radii, "radii", shape=(len(centers),), positive=True)
    skin = as_float(skin, "skin", min_value=0.0)
    n = len(radii)
    if n < 2:
        empty = np.zeros(0, dtype=np.int64)
        z = np.zeros(0)
        return Contacts(empty, empty, z, np.zeros((0, 3)), pair_geometry(z, z + 1, z), n, skin)
    pairs = _candidate_pairs(centers, radii, skin)
    i, j = np.minimum(pairs[:, 0], pairs[:, 1]), np.maximum(pairs[:, 0], pairs[:, 1])
    vec = centers[j] - centers[i]
    dist = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    keep = dist < radii[i] + radii[j] + skin
    i, j, vec, dist = i[keep], j[keep], vec[keep], dist[keep]
    order = np.lexsort((j, i))
    i, j, vec, dist = i[order], j[order], vec[order], dist[order]
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = np.where(dist[:, None] > 0, vec / np.where(dist > 0, dist, 1.0)[:, None], 0.0)
    geom = pair_geometry(radii[i], radii[j], dist)
    return Contacts(i, j, dist, normal, geom, n, skin)
