"""Closed-form geometry of a pair of spheres (docs/model.md §6), vectorised over pairs.

For spheres i, j with radii R_i, R_j and centre distance D = CDIST:

* radical plane at d_ij = (R_i^2 - R_j^2 + D^2) / (2 D) from x_i along e_ij, d_ji = D - d_ij;
* contact radius a = sqrt(R_i^2 - d_ij^2), written in the product form
  a = sqrt((R_i+R_j-D)(R_i+R_j+D)(D-R_i+R_j)(D+R_i-R_j)) / (2 D) to avoid cancellation;
* cap of i = the part of ball i beyond the radical plane (inside j), height
  h_i = R_i - d_ij = (R_j - R_i + D)(R_i + R_j - D) / (2 D), volume pi h^2 (3R - h) / 3,
  area 2 pi R h; the lens (ball i intersected with ball j) is cap_i + cap_j.

Regimes, all finite:

* apart or tangent (D >= R_i + R_j): a = 0, no caps, lens 0;
* overlapping (|R_i - R_j| < D < R_i + R_j): as above;
* one inside the other (D <= |R_i - R_j|): a = 0, the smaller ball is one whole cap (h = 2R)
  and the lens is the smaller ball; the radical plane lies outside both balls (power-diagram
  ownership gives the larger particle everything);
* concentric (D = 0): d_ij = d_ji = 0; for equal radii the tie goes to i (j is the contained one).
* near-concentric unequal pairs (D tiny, R_i != R_j): |d_ij| grows like 1/D; it is capped at
  1e300 so that every field stays finite (d_ij + d_ji = D then holds only to rounding).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

#: Cap on |d_ij| (near-concentric unequal pairs put the radical plane near infinity).
_DMAX = 1e300

__all__ = [
    "PairGeometry",
    "cap_area",
    "cap_volume",
    "lens_volume",
    "own_volumes",
    "pair_geometry",
    "sphere_volume",
]


def sphere_volume(r: ArrayLike) -> np.ndarray:
    """Volume 4/3 pi r^3."""
    r = np.asarray(r, dtype=np.float64)
    return 4.0 / 3.0 * np.pi * r**3


def cap_volume(r: ArrayLike, h: ArrayLike) -> np.ndarray:
    """Volume of a spherical cap of height h (0 <= h <= 2r) of a ball of radius r."""
    r = np.asarray(r, dtype=np.float64)
    h = np.clip(np.asarray(h, dtype=np.float64), 0.0, 2.0 * r)
    return np.pi * h * h * (3.0 * r - h) / 3.0


def cap_area(r: ArrayLike, h: ArrayLike) -> np.ndarray:
    """Curved area 2 pi r h of a spherical cap of height h."""
    r = np.asarray(r, dtype=np.float64)
    h = np.clip(np.asarray(h, dtype=np.float64), 0.0, 2.0 * r)
    return 2.0 * np.pi * r * h


def lens_volume(ri: ArrayLike, rj: ArrayLike, dist: ArrayLike) -> np.ndarray:
    """Volume of the intersection of two balls (the textbook lens formula, any regime).

    Notes
    -----
    For |R_i - R_j| < D < R_i + R_j:
    V = pi (R_i + R_j - D)^2 (D^2 + 2 D (R_i + R_j) - 3 (R_i - R_j)^2) / (12 D).
    It is an independent check of cap_i + cap_j.
    """
    ri, rj, d = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (ri, rj, dist)))
    out = np.zeros(ri.shape)
    s = ri + rj
    over = (d < s) & (d > np.abs(ri - rj))
    inside = d <= np.abs(ri - rj)
    dd = np.where(over, d, 1.0)
    # (D^2 + 2 D s - 3 diff^2) / D divided out first: exact for tiny (even subnormal) D
    diff = ri - rj
    out[over] = (np.pi * (s - dd) ** 2 * (dd + 2 * s - 3 * diff * (diff / dd)) / 12)[over]
    out[inside] = sphere_volume(np.minimum(ri, rj))[inside]
    return out


@dataclass(frozen=True, slots=True)
class PairGeometry:
    """Geometry of pairs of spheres; every field is an array of the broadcast pair shape.

    Attributes
    ----------
    d_ij, d_ji : ndarray
        Signed distances from x_i (resp. x_j) to the radical plane along e_ij (resp. -e_ij).
    contact_radius, contact_area : ndarray
        a_ij and pi a_ij^2 (0 unless the spheres overlap properly).
    cap_height_i, cap_height_j : ndarray
        Heights of the parts of ball i (j) beyond the radical plane, in [0, 2R].
    cap_area_i, cap_area_j, cap_volume_i, cap_volume_j : ndarray
        Curved areas and volumes of those caps.
    lens_volume : ndarray
        Volume of ball i intersected with ball j (= cap_volume_i + cap_volume_j).
    overlapping : ndarray of bool
        |R_i - R_j| < D < R_i + R_j (a real contact disc).
    contained : ndarray of bool
        D <= |R_i - R_j| (one ball inside the other).
    """

    d_ij: np.ndarray
    d_ji: np.ndarray
    contact_radius: np.ndarray
    contact_area: np.ndarray
    cap_height_i: np.ndarray
    cap_height_j: np.ndarray
    cap_area_i: np.ndarray
    cap_area_j: np.ndarray
    cap_volume_i: np.ndarray
    cap_volume_j: np.ndarray
    lens_volume: np.ndarray
    overlapping: np.ndarray
    contained: np.ndarray


def pair_geometry(ri: ArrayLike, rj: ArrayLike, dist: ArrayLike) -> PairGeometry:
    """Radical-plane geometry of sphere pairs.

    Parameters
    ----------
    ri, rj : array_like
        Radii (> 0), broadcastable against each other and ``dist``.
    dist : array_like
        Centre distances CDIST (>= 0).

    Returns
    -------
    PairGeometry

    Examples
    --------
    >>> g = pair_geometry(1.0, 1.0, 1.0)
    >>> float(g.d_ij), round(float(g.contact_radius) ** 2, 12), round(float(g.cap_height_i), 12)
    (0.5, 0.75, 0.5)
    """
    ri, rj, d = np.broadcast_arrays(*(np.asarray(a, dtype=np.float64) for a in (ri, rj, dist)))
    if np.any(~np.isfinite(ri) | ~np.isfinite(rj) | ~np.isfinite(d)):
        raise ValueError("pair_geometry needs finite radii and distances")
    if np.any(ri <= 0) or np.any(rj <= 0):
        raise ValueError("pair_geometry needs radii > 0")
    if np.any(d < 0):
        raise ValueError("pair_geometry needs distances >= 0")
    s = ri + rj
    diff = ri - rj
    concentric = d == 0
    overlapping = (d < s) & (d > np.abs(diff))
    contained = d <= np.abs(diff)
    dd = np.where(concentric, 1.0, d)
    with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
        # Two forms of d_ij = (R_i^2 - R_j^2 + D^2) / (2D), each exact where the other cancels:
        # radii within a factor 2 (R_i - R_j exact): d_ij = D/2 + (R_i - R_j)(R_i + R_j)/(2D),
        # which keeps d_ij + d_ji = D for D << R; otherwise (R_i^2 + (D - R_j)(D + R_j))/(2D),
        # exact for a small sphere centred on a big one's surface. d_ji likewise, never as
        # D - d_ij. |d_ij| grows like 1/D for near-concentric unequal pairs, hence the cap.
        close = (ri <= 2.0 * rj) & (rj <= 2.0 * ri)
        shift = (diff / (2.0 * dd)) * s
        d_ij = np.where(close, 0.5 * d + shift, (ri * ri + (d - rj) * (d + rj)) / (2.0 * dd))
        d_ji = np.where(close, 0.5 * d - shift, (rj * rj + (d - ri) * (d + ri)) / (2.0 * dd))
    d_ij = np.where(concentric, 0.0, np.clip(d_ij, -_DMAX, _DMAX))
    d_ji = np.where(concentric, 0.0, np.clip(d_ji, -_DMAX, _DMAX))
    # product forms with bounded factors t_i = (D - (R_i - R_j)) / (2D) in [0, 1] for overlapping
    # pairs: no cancellation for tiny overlaps or very unequal radii, no overflow for tiny D
    do = np.where(overlapping, d, 1.0)
    # D - (R_i - R_j) when the radii are within a factor 2 (exact difference), else
    # (D - R_i) + R_j (exact when D ~ R_i: a small j centred on i's surface)
    t_i = np.where(overlapping, np.where(close, do - diff, (do - ri) + rj) / (2.0 * do), 0.0)
    t_j = np.where(overlapping, np.where(close, do + diff, (do - rj) + ri) / (2.0 * do), 0.0)
    # R_i + R_j - D as (R_big - D) + R_small: exact for tiny overlaps and very unequal radii
    gap = np.where(overlapping, (np.maximum(ri, rj) - d) + np.minimum(ri, rj), 0.0)
    a = np.sqrt(np.clip(gap * (s + d) * t_i * t_j, 0.0, None))
    h_i = gap * t_i
    h_j = gap * t_j
    # contained: the smaller ball (j on a tie) is one whole cap
    j_inside = contained & (rj <= ri)
    i_inside = contained & ~j_inside
    h_i = np.where(i_inside, 2 * ri, np.clip(h_i, 0.0, 2 * ri))
    h_j = np.where(j_inside, 2 * rj, np.clip(h_j, 0.0, 2 * rj))
    v_i = cap_volume(ri, h_i)
    v_j = cap_volume(rj, h_j)
    return PairGeometry(
        d_ij=d_ij,
        d_ji=d_ji,
        contact_radius=a,
        contact_area=np.pi * a * a,
        cap_height_i=h_i,
        cap_height_j=h_j,
        cap_area_i=cap_area(ri, h_i),
        cap_area_j=cap_area(rj, h_j),
        cap_volume_i=v_i,
        cap_volume_j=v_j,
        lens_volume=v_i + v_j,
        overlapping=overlapping,
        contained=contained,
    )


def own_volumes(
    radii: ArrayLike,
    i: ArrayLike,
    j: ArrayLike,
    dist: ArrayLike,
    *,
    geometry: PairGeometry | None = None,
) -> np.ndarray:
    """Each particle's own volume: its ball minus its caps beyond the radical planes of its pairs.

    Parameters
    ----------
    radii : (n,) array_like
        Radii (> 0).
    i, j : (m,) array_like of int
        The pairs (contacts) to cut by, indices into ``radii``.
    dist : (m,) array_like
        Their centre distances CDIST.
    geometry : PairGeometry, optional
        ``pair_geometry(radii[i], radii[j], dist)`` when the caller has it already (it is then
        used as given, not computed again).

    Returns
    -------
    (n,) ndarray
        V_i = 4/3 pi R_i^3 - sum_j cap_i(j). Pairs apart add nothing; of a pair one inside the
        other the inner ball is one whole cap (it owns nothing, as in the power diagram). Exact,
        a partition of the solid into power cells whose values add up to its volume, while no
        two caps of one particle overlap (three spheres sharing a point are double-counted).

    Notes
    -----
    The cap of i beyond the ij radical plane at distance d_ij from x_i has height
    h = R_i - d_ij and volume pi h^2 (3 R_i - h) / 3 (:func:`pair_geometry`).

    Examples
    --------
    >>> v = own_volumes([1.0, 1.0], [0], [1], [1.5])
    >>> bool(np.isclose(v.sum(), 2 * 4 / 3 * np.pi - np.pi * 0.5**2 * (1.5 + 4) / 12))
    True
    """
    radii = np.asarray(radii, dtype=np.float64)
    if radii.ndim != 1:
        raise ValueError(f"radii must be 1-D, got shape {radii.shape}")
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    if i.shape != j.shape or i.ndim != 1:
        raise ValueError(f"i and j must be 1-D of one length, got shapes {i.shape} and {j.shape}")
    n = len(radii)
    if len(i) and (min(i.min(), j.min()) < 0 or max(i.max(), j.max()) >= n):
        raise ValueError(f"i and j must index the {n} radii")
    g = pair_geometry(radii[i], radii[j], dist) if geometry is None else geometry
    caps = np.bincount(i, g.cap_volume_i, minlength=n) + np.bincount(j, g.cap_volume_j, minlength=n)
    return 4.0 / 3.0 * np.pi * radii**3 - caps
