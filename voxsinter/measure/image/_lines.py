"""Test lines of the image lattice: directions, Crofton weights, and the counts -> Measures step.

Private helpers shared by the in-memory image measures (:mod:`~voxsinter.measure.image._counts`,
:mod:`~voxsinter.measure.image.stereology`) and the chunked ones
(:mod:`~voxsinter.measure.image.chunked`): both reduce their integer counts to floats here, with
the same code, so that their values and standard errors are equal float for float. The public
:func:`lattice_directions`, :func:`direction_weights` and :data:`LATTICE_WEIGHTS_13` are
re-exported by :mod:`~voxsinter.measure.image.stereology`. Nothing here imports another module of
:mod:`voxsinter.measure.image`.
"""

from __future__ import annotations

import itertools
import math
import warnings
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from voxsinter.core.errors import UnderResolvedWarning
from voxsinter.core.measures import Measures

__all__ = [
    "LATTICE_WEIGHTS_13",
    "MIN_CHORD_VOXELS",
    "combine",
    "direction_weights",
    "group_axis",
    "lattice_directions",
    "lattice_from_groups",
    "measures",
    "point_from_planes",
    "primitive_steps",
    "ratio_se",
    "warn_resolution",
]

#: Crofton (Voronoi solid-angle) weight of one of the 13 lattice directions of a cubic lattice
#: with isotropic spacing, by type: axis (1,0,0), face diagonal (1,1,0), body diagonal (1,1,1).
#: 3 * w_axis + 6 * w_face + 4 * w_body = 1. Each is twice the solid-angle fraction of the
#: spherical Voronoi cell of +u (and of -u) among the 26 unit vectors u of the lattice neighbours.
LATTICE_WEIGHTS_13 = {"axis": 0.0915557824, "face": 0.0739612558, "body": 0.0703912796}

#: Mean chord length (in voxels) below which the image is called under-resolved.
MIN_CHORD_VOXELS = 3.0


def lattice_directions(directions: int, ndim: int = 3) -> np.ndarray:
    """Integer lattice steps (z, y, x) of the test-line directions.

    This is the one check of a ``directions`` argument of the lattice (3, 13; 2-D: 2, 4): any
    other value (True included) is a ValueError naming ``directions``.

    Parameters
    ----------
    directions : int
        3-D: 3 (the axes) or 13 (axes, face and body diagonals). 2-D: 2 (axes) or 4 (axes and
        the two diagonals); the 2-D steps have dz = 0.
    ndim : int
        3 or 2.

    Returns
    -------
    (m, 3) int64 ndarray
        One step per direction; the opposite direction is the same set of lines.

    Raises
    ------
    ValueError
        For any other ``directions`` (the message lists the allowed values).

    Examples
    --------
    >>> lattice_directions(3).tolist()
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    >>> len(lattice_directions(13)), len(lattice_directions(4, ndim=2))
    (13, 4)
    """
    if ndim == 3:
        if directions == 3:
            return np.eye(3, dtype=np.int64)
        if directions == 13:
            return primitive_steps(1, 3)
    elif ndim == 2:
        if directions == 2:
            return np.array([[0, 1, 0], [0, 0, 1]], dtype=np.int64)
        if directions == 4:
            return np.array([[0, 1, 0], [0, 0, 1], [0, 1, 1], [0, 1, -1]], dtype=np.int64)
    allowed = "3, 13 or 'iur'" if ndim == 3 else "2 or 4"
    raise ValueError(f"directions must be {allowed}, got {directions!r}")


def primitive_steps(kmax: int, ndim: int) -> np.ndarray:
    """Primitive integer vectors with |components| <= kmax, one of each +-pair, sorted by length
    then lexicographically (axes first).

    Parameters
    ----------
    kmax : int
        Largest |component|.
    ndim : {2, 3}
        2: in-plane (y, x) vectors, returned with dz = 0.

    Returns
    -------
    (m, 3) int64 ndarray
        Steps (z, y, x).

    Examples
    --------
    >>> len(primitive_steps(1, 3)), len(primitive_steps(2, 3))
    (13, 49)
    """
    out = []
    for p in itertools.product(range(-kmax, kmax + 1), repeat=ndim):
        if not any(p) or math.gcd(*map(abs, p)) != 1:
            continue
        first = next(c for c in p if c != 0)
        if first < 0:
            continue
        out.append(p)
    out.sort(key=lambda p: (sum(c * c for c in p), [-abs(c) for c in p], [-c for c in p]))
    arr = np.array(out, dtype=np.int64)
    if ndim == 2:
        arr = np.column_stack([np.zeros(len(arr), np.int64), arr])
    return arr


def direction_weights(steps: npt.ArrayLike, spacing: npt.ArrayLike) -> np.ndarray:
    """Crofton weights of lattice directions: the solid-angle (3-D) or arc (2-D) fraction of the
    Voronoi cells of the physical unit vectors +-u on the unit sphere (circle).

    Parameters
    ----------
    steps : (m, 3) int array
        Lattice steps (z, y, x), from :func:`lattice_directions`.
    spacing : (3,) array
        Voxel size per axis (z, y, x).

    Returns
    -------
    (m,) ndarray
        Weights summing to 1.

    Notes
    -----
    Crofton: for test lines of direction u, S_V P_L(u) / S_V = E_n |n . u| and the mean of
    E_n |n . u| over isotropic u is 1/2, so S_V = 2 * integral over the sphere of P_L(u) du / 4 pi.
    The lattice gives P_L only at the directions u_d = step_d * spacing / |...|; the integral is
    replaced by the quadrature sum_d w_d P_L(u_d) with w_d the fraction of the sphere nearer to
    +-u_d than to any other lattice direction (Voronoi cells; spherical polygons, exact areas
    from ``scipy.spatial.SphericalVoronoi``). With isotropic spacing this gives
    :data:`LATTICE_WEIGHTS_13`; anisotropic spacing tilts the physical directions and changes
    the cells, and the weights follow. 2-D sections use the arcs of the unit circle likewise.

    Examples
    --------
    >>> w = direction_weights(lattice_directions(13), np.ones(3))
    >>> round(float(w[0]), 6), round(float(w.sum()), 12)
    (0.091556, 1.0)
    """
    steps = np.asarray(steps, dtype=np.float64)
    u = steps * np.asarray(spacing, dtype=np.float64)
    u /= np.linalg.norm(u, axis=1)[:, None]
    m = len(u)
    if np.all(steps[:, 0] == 0):  # in-plane (y, x) directions: arcs of the circle
        ang = np.arctan2(u[:, 1], u[:, 2])
        both = np.concatenate([ang, ang + math.pi]) % (2 * math.pi)
        order = np.argsort(both)
        srt = both[order]
        gaps = np.diff(np.concatenate([srt, [srt[0] + 2 * math.pi]]))
        arc = 0.5 * (gaps + np.roll(gaps, 1))
        w = np.empty(2 * m)
        w[order] = arc / (2 * math.pi)
        return w[:m] + w[m:]
    if m == 3 and np.count_nonzero(steps) == 3:  # the three axes: octants, 1/3 each
        return np.full(3, 1.0 / 3.0)
    from scipy.spatial import SphericalVoronoi

    pts = np.concatenate([u, -u])
    area = SphericalVoronoi(pts).calculate_areas() / (4.0 * math.pi)
    return area[:m] + area[m:]


def group_axis(step: Sequence[int], shape: Sequence[int]) -> int:
    """Axis (0 z or 1 y) along which parallel planes of lines are told apart (standard error):
    an axis the step does not move along when there is one, else z.

    Examples
    --------
    >>> group_axis((1, 0, 0), (5, 6, 7)), group_axis((1, 1, 1), (5, 6, 7))
    (1, 0)
    """
    if shape[0] > 1 and step[0] == 0:
        return 0
    if shape[1] > 1 and step[1] == 0:
        return 1
    return 0 if shape[0] > 1 else 1


def ratio_se(num: np.ndarray, den: np.ndarray) -> float:
    """Standard error of sum(num)/sum(den) from the spread between groups (ratio estimator).

    Groups with ``den`` = 0 are left out; fewer than two groups give NaN.

    Examples
    --------
    >>> float(ratio_se(np.array([1, 3]), np.array([2, 2])))  # ratio 1, groups 0.5 and 1.5
    0.5
    """
    keep = den > 0
    num = num[keep].astype(np.float64)
    den = den[keep].astype(np.float64)
    g = num.size
    if g < 2:
        return math.nan
    r = num.sum() / den.sum()
    return math.sqrt(g / (g - 1) * np.sum((num - r * den) ** 2)) / den.sum()


def point_from_planes(per_plane: np.ndarray, n_total: int) -> tuple[float, float]:
    """V_V and its standard error from the solid count of each plane (int64 (nplanes,)).

    Examples
    --------
    >>> vv, err = point_from_planes(np.array([2, 2]), 8)  # 2 of 4 voxels solid in each plane
    >>> vv, float(err)
    (0.5, 0.0)
    """
    vv = per_plane.sum() / n_total
    den = np.full(per_plane.shape, n_total // per_plane.size)
    return float(vv), ratio_se(per_plane, den)


def lattice_from_groups(
    grouped: Sequence[tuple[np.ndarray, np.ndarray, np.ndarray]],
    shape: Sequence[int],
    steps: np.ndarray,
    spacing3: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    """P_L per direction and its standard error from the per-group integer counts.

    Shared by the in-memory and the chunked (dask) paths, so both give the same floats.

    Parameters
    ----------
    grouped : sequence of (sv, ss, npair)
        Per direction: solid/void and solid/solid transitions and point pairs, 1-D int arrays
        with one entry per plane of lines (see :func:`group_axis`).
    shape : (3,) ints
        Image shape (z, y, x) (for the error message only).
    steps : (m, 3) int ndarray
        The directions' lattice steps.
    spacing3 : (3,) ndarray
        Voxel size (z, y, x).

    Returns
    -------
    pl_sv, pl_ss, se_sv, se_ss : (m,) ndarrays
        P_L of both kinds and their standard errors.
    n_pairs : int
        Point pairs examined over all directions.
    """
    m = len(steps)
    pl_sv = np.zeros(m)
    pl_ss = np.zeros(m)
    se_sv = np.zeros(m)
    se_ss = np.zeros(m)
    n_pairs = 0
    for d, st in enumerate(steps):
        length = float(np.linalg.norm(st * spacing3))
        sv, ss, npair = grouped[d]
        tot = npair.sum()
        if tot == 0:
            raise ValueError(
                f"image of shape {tuple(shape)} is too small for test lines of step {st.tolist()}"
                " (a single plane? use section_measures)"
            )
        n_pairs += int(tot)
        den = npair * length
        pl_sv[d] = sv.sum() / den.sum()
        pl_ss[d] = ss.sum() / den.sum()
        se_sv[d] = ratio_se(sv, den)
        se_ss[d] = ratio_se(ss, den)
    return pl_sv, pl_ss, se_sv, se_ss, n_pairs


def combine(weights: np.ndarray, pl: np.ndarray, se: np.ndarray) -> tuple[float, float]:
    """S_V = 2 sum_d w_d P_L,d and its standard error (directions taken as independent).

    Examples
    --------
    >>> combine(np.array([0.5, 0.5]), np.array([1.0, 3.0]), np.array([0.0, 0.0]))
    (4.0, 0.0)
    """
    value = 2.0 * float(np.dot(weights, pl))
    err = 2.0 * math.sqrt(float(np.sum((weights * se) ** 2)))
    return value, err


def warn_resolution(
    vv: float, sv_sv: float, spacing: np.ndarray, what: str, stacklevel: int = 3
) -> None:
    """Warn (:class:`~voxsinter.core.errors.UnderResolvedWarning`) when the mean chord of the
    solid or the void, 4 V_V / S_V or 4 (1 - V_V) / S_V in voxels (geometric mean of
    ``spacing``), is below :data:`MIN_CHORD_VOXELS`.

    ``what`` names the public function in the message; ``stacklevel`` is that of
    ``warnings.warn`` called here (2 = the caller of this function).
    """
    if not sv_sv > 0 or not 0 < vv < 1:
        return
    h = float(np.exp(np.mean(np.log(spacing))))
    chord = min(4.0 * vv / sv_sv, 4.0 * (1.0 - vv) / sv_sv) / h
    if chord < MIN_CHORD_VOXELS:
        lost = 1.0 - math.exp(-1.0 / chord)
        warnings.warn(
            f"{what}: the mean chord of the {'solid' if vv < 0.5 else 'void'} is only "
            f"{chord:.2f} voxels (< {MIN_CHORD_VOXELS:g}); surface densities are under-resolved "
            f"and may be biased low by roughly {100 * lost:.0f}% (exponential chord model); "
            "render at a finer resolution",
            UnderResolvedWarning,
            stacklevel=stacklevel,
        )


def measures(
    vv: float,
    vv_err: float,
    sv_sv: float,
    sv_err: float,
    sv_ss: float,
    ss_err: float,
    *,
    is_labels: bool,
    spacing: np.ndarray,
    what: str,
    method: str,
    n_points: int,
    stacklevel: int = 4,
) -> Measures:
    """The Measures of an image: S_V^SS is NaN for bool solids (no grain boundaries to see), and
    an under-resolved image warns.

    ``stacklevel`` is passed to :func:`warn_resolution`: the default 4 points at the caller of
    the function that calls this one (the user, for a public function calling it directly); add
    one per frame in between.
    """
    if not is_labels:
        sv_ss = ss_err = math.nan
    warn_resolution(vv, sv_sv, spacing, what, stacklevel=stacklevel)
    return Measures(
        vv=vv,
        sv_ss=float(sv_ss),
        sv_sv=float(sv_sv),
        vv_err=float(vv_err),
        sv_ss_err=float(ss_err),
        sv_sv_err=float(sv_err),
        method=method,
        n_points=n_points,
    )
