"""Contact lists: all overlapping pairs of spheres with their radical-plane geometry.

Found with scipy's cKDTree (local neighbour search, cost ~ n log n); reused by the sphere
measures, the voxel renderer, packing statistics and both sintering models.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from voxsinter.core.geometry import PairGeometry, pair_geometry
from voxsinter.core.validation import as_float, as_float_array

__all__ = ["Contacts", "find_contacts"]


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


def find_contacts(centers, radii, *, skin=0.0) -> Contacts:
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
    tree = cKDTree(centers)
    pairs = tree.query_pairs(2.0 * radii.max() + skin, output_type="ndarray").astype(np.int64)
    if len(pairs) == 0:
        pairs = np.zeros((0, 2), dtype=np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    vec = centers[j] - centers[i]
    dist = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    keep = dist < radii[i] + radii[j] + skin
    i, j, vec, dist = i[keep], j[keep], vec[keep], dist[keep]
    lo, hi = np.minimum(i, j), np.maximum(i, j)
    swap = i > j
    vec[swap] *= -1
    order = np.lexsort((hi, lo))
    i, j, vec, dist = lo[order], hi[order], vec[order], dist[order]
    with np.errstate(invalid="ignore", divide="ignore"):
        normal = np.where(dist[:, None] > 0, vec / np.where(dist > 0, dist, 1.0)[:, None], 0.0)
    geom = pair_geometry(radii[i], radii[j], dist)
    return Contacts(i, j, dist, normal, geom, n, skin)
