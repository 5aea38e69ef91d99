"""Classical stereology on any image stack: point counts and line intercepts (MODEL.md section 8).

Works on our voxel renderings and on real images (a thresholded micro-CT stack, a watershed label
image of grains, an SEM section). Everything is counted on the image lattice itself: test points
are voxel centres, test lines are lattice lines, so no interpolation enters any estimate.
"""

from __future__ import annotations

import itertools
import math
import warnings

import numpy as np

from voxsinter.core.errors import UnderResolvedWarning
from voxsinter.core.measures import Measures
from voxsinter.core.validation import as_image, as_int, as_rng, as_spacing

__all__ = [
    "LATTICE_WEIGHTS_13",
    "UnderResolvedWarning",
    "direction_weights",
    "image_measures",
    "lattice_directions",
    "section_measures",
]

#: Crofton (Voronoi solid-angle) weight of one of the 13 lattice directions of a cubic lattice
#: with isotropic spacing, by type: axis (1,0,0), face diagonal (1,1,0), body diagonal (1,1,1).
#: 3 * w_axis + 6 * w_face + 4 * w_body = 1. Each is twice the solid-angle fraction of the
#: spherical Voronoi cell of +u (and of -u) among the 26 unit vectors u of the lattice neighbours.
LATTICE_WEIGHTS_13 = {"axis": 0.0915557824, "face": 0.0739612558, "body": 0.0703912796}

#: Mean chord length (in voxels) below which the image is called under-resolved.
MIN_CHORD_VOXELS = 3.0

# Lines of "iur" are divided into this many independent sets for the standard error.
_IUR_SETS = 10


def lattice_directions(directions, ndim: int = 3) -> np.ndarray:
    """Integer lattice steps (z, y, x) of the test-line directions.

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
            return _primitive_steps(1, 3)
    elif ndim == 2:
        if directions == 2:
            return np.array([[0, 1, 0], [0, 0, 1]], dtype=np.int64)
        if directions == 4:
            return np.array([[0, 1, 0], [0, 0, 1], [0, 1, 1], [0, 1, -1]], dtype=np.int64)
    allowed = "3, 13 or 'iur'" if ndim == 3 else "2 or 4"
    raise ValueError(f"directions must be {allowed}, got {directions!r}")


def _primitive_steps(kmax: int, ndim: int) -> np.ndarray:
    """Primitive integer vectors with |components| <= kmax, one of each +-pair, sorted by length
    then lexicographically (axes first)."""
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


def direction_weights(steps, spacing) -> np.ndarray:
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


def _group_axis(step, shape) -> int:
    """Axis (0 z or 1 y) along which parallel planes of lines are told apart (standard error):
    an axis the step does not move along when there is one, else z."""
    if shape[0] > 1 and step[0] == 0:
        return 0
    if shape[1] > 1 and step[1] == 0:
        return 1
    return 0 if shape[0] > 1 else 1


def _ratio_se(num, den) -> float:
    """Standard error of sum(num)/sum(den) from the spread between groups (ratio estimator)."""
    keep = den > 0
    num = num[keep].astype(np.float64)
    den = den[keep].astype(np.float64)
    g = num.size
    if g < 2:
        return math.nan
    r = num.sum() / den.sum()
    return math.sqrt(g / (g - 1) * np.sum((num - r * den) ** 2)) / den.sum()


def _prepare(image, ndim, name="image"):
    arr = as_image(image, name, ndim=ndim)
    arr = np.asarray(arr)
    if arr.dtype == np.bool_:
        is_labels = False
        arr = arr.view(np.uint8)
    else:
        is_labels = True
        if np.issubdtype(arr.dtype, np.signedinteger) and arr.min() < 0:
            raise ValueError(f"{name} labels must be >= 0 (0 = void), got a minimum of {arr.min()}")
    return np.ascontiguousarray(arr), is_labels


def _point_count(img3, gaxis):
    from voxsinter.measure.image import _stereology_kernels as K

    if gaxis != 0:
        img3 = np.ascontiguousarray(np.moveaxis(img3, gaxis, 0))
    return _point_from_planes(K.solid_per_plane(img3), img3.size)


def _point_from_planes(per_plane, n_total):
    """V_V and its standard error from the solid count of each plane (int64 (nplanes,))."""
    vv = per_plane.sum() / n_total
    den = np.full(per_plane.shape, n_total // per_plane.size)
    return float(vv), _ratio_se(per_plane, den)


def _lattice_counts(img3, steps, spacing3):
    """Per-direction P_L of both kinds with standard errors; returns arrays (m,)."""
    from voxsinter.measure.image import _stereology_kernels as K

    grouped = []
    for st in steps:
        im, stp = img3, st
        if img3.shape[0] == 1 and st[0] == 0 and st[2] == 0:
            # lines along y of a 2-D image: count them as rows of the transposed image so that
            # the parallel lines fall in different groups
            im, stp = np.ascontiguousarray(img3.transpose(0, 2, 1)), st[[0, 2, 1]]
        gaxis = _group_axis(stp, im.shape)
        sv, ss, npair = K.count_direction(im, int(stp[0]), int(stp[1]), int(stp[2]))
        other = 1 - gaxis
        grouped.append((sv.sum(axis=other), ss.sum(axis=other), npair.sum(axis=other)))
    return _lattice_from_groups(grouped, img3.shape, steps, spacing3)


def _lattice_from_groups(grouped, shape, steps, spacing3):
    """P_L per direction and its standard error from the per-group integer counts
    ``grouped[d] = (sv, ss, npair)`` (1-D, one entry per plane of lines; see `_group_axis`).
    Shared by the in-memory and the chunked (dask) paths, so both give the same floats."""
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
        se_sv[d] = _ratio_se(sv, den)
        se_ss[d] = _ratio_se(ss, den)
    return pl_sv, pl_ss, se_sv, se_ss, n_pairs


def _combine(weights, pl, se):
    value = 2.0 * float(np.dot(weights, pl))
    err = 2.0 * math.sqrt(float(np.sum((weights * se) ** 2)))
    return value, err


def _warn_resolution(vv, sv_sv, spacing, what, stacklevel=3):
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


def _measures(
    vv,
    vv_err,
    sv_sv,
    sv_err,
    sv_ss,
    ss_err,
    *,
    is_labels,
    spacing,
    what,
    method,
    n_points,
    stacklevel=4,
):
    """The Measures of an image: S_V^SS is NaN for bool solids (no grain boundaries to see), and
    an under-resolved image warns (``stacklevel`` points at the public caller)."""
    if not is_labels:
        sv_ss = ss_err = math.nan
    _warn_resolution(vv, sv_sv, spacing, what, stacklevel=stacklevel)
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


def _is_dask(image) -> bool:
    """True for a dask array (checked without importing dask)."""
    return type(image).__module__.startswith("dask.") and hasattr(image, "chunks")


def image_measures(
    image, /, *, spacing=None, directions=3, rng=None, n_lines: int = 20_000, client=None
) -> Measures:
    """V_V^S, S_V^SV and S_V^SS of a 3-D image by point counts and lattice test lines.

    Parameters
    ----------
    image : (P, M, N) ndarray or dask.array.Array
        bool (True = solid) or integer labels (0 = void, k > 0 = grain k). Axes (z, y, x).
        A dask array (from ``voxelize(..., chunks=...)`` or :func:`voxsinter.read_zarr`) is
        measured block by block (:func:`~voxsinter.measure.image.chunked.image_measures_chunked`)
        with the
        same result, float for float, as the in-memory path.
    spacing : float or (3,) array_like, optional
        Voxel size per axis in image order (z, y, x); default 1 (results per voxel length).
    directions : {3, 13, "iur"}
        Test-line directions: the 3 axes, the 13 directions of the cubic lattice with Crofton
        weights, or isotropic uniform random lines (see Notes).
    rng : numpy.random.Generator, int or None
        Only used by ``directions="iur"``.
    n_lines : int
        Number of random lines for ``"iur"`` (ignored otherwise).
    client : dask.distributed.Client, optional
        For a dask ``image`` only: the cluster that computes the blocks (default: dask's
        default scheduler, i.e. a default client when one exists, else local threads).

    Returns
    -------
    Measures
        ``method`` is "voxels-3", "voxels-13" or "voxels-iur"; ``n_points`` is the number of
        line steps (point pairs) examined. For a bool image sv_ss and sv_ss_err are NaN.

    Warns
    -----
    UnderResolvedWarning
        When the mean chord of the solid or the void is below 3 voxels.

    Notes
    -----
    V_V^S = P_P, the fraction of voxel centres that are solid; its standard error is the spread
    of the fraction between z-planes (a ratio estimator; correlation between neighbouring planes
    is ignored, so it is a rough figure).

    A test line of lattice step v (integer (dz, dy, dx)) joins voxel centres p, p + v, p + 2v,
    ...; each pair (p, p + v) with both voxels inside the image is a segment of length
    |v * spacing|. No transition is counted across the image edge. With N transitions on a total
    length L, P_L(v) = N / L; a solid/void transition is a change between 0 and nonzero, a
    solid/solid one a change between two different nonzero labels. Then
    S_V = 2 sum_d w_d P_L(v_d) (Crofton; see :func:`direction_weights` for the w_d). For 3 axes
    w_d = 1/3; for 13 directions with isotropic spacing w = 0.0915558 (axes), 0.0739613 (face
    diagonals), 0.0703913 (body diagonals). For each direction the exact P_L of a flat interface
    of normal n is |n . v_d| S_V-per-area: the only bias is the quadrature over directions
    (axis-aligned surfaces exact with 3 directions; at most a few percent for 13) plus
    boundaries closer than one step.

    Standard errors of S_V: for each direction the transitions are grouped by the plane of
    lines they lie in (planes normal to an axis the step does not move along; body diagonals by
    the z-plane of the first voxel), the spread between groups gives the error of P_L(v_d)
    (ratio estimator), and directions are combined as if independent.

    ``"iur"``: ``n_lines`` lines with isotropic uniform random directions u and uniform random
    positions. Nearest-voxel sampling of a line that is not a lattice line counts crossings of
    the voxel staircase, whose area exceeds the true surface by up to sqrt(3) for oblique
    planes; to stay unbiased each random direction is therefore snapped to the nearest (in
    angle, physical units) of the 49 primitive lattice directions with |components| <= 2, and
    the line is that lattice line through a uniformly chosen entry voxel (every lattice line of
    that direction equally likely, as for IUR lines). In expectation this is the Voronoi
    quadrature over 49 directions (finer than 13, error well under 1% for smooth orientation
    distributions); the lines are random, so an anisotropic structure has no preferred
    quadrature error. S_V = 2 sum_d (m_d / m) N_d / L_d with m_d of the m lines snapped to
    direction d, N_d their transitions and L_d their total length; the standard error is the
    spread of that estimate between 10 independent sets of lines. Its longer steps (up to 3
    voxels for (2, 2, 1)) miss more pairs of boundaries closer than one step than the 13 unit
    steps do, so on fine features it is biased lower than 13 directions (see below).

    Known biases of voxel images of sphere packings (measured in tests/test_stereology.py
    against exact sphere geometry; lengths in voxels):

    - Isolated balls are fine: S_V^SV within 0.5% for radius 6 to 32 with 13 directions.
    - Near-touching spheres: the gap between two spheres is thinner than a voxel over a disc of
      radius ~ sqrt(R h) around each contact, where the voxel image closes it and both free
      surfaces vanish: about -0.13 h / R of a sphere's S_V^SV per contact (two spheres with
      0.5% overlap: -2.9%, -1.3%, -0.6% at R = 5, 10, 20 voxels). A green compact (mean
      overlap 0.5%, ~6 contacts per sphere) is therefore biased low, about linearly in h / R:
      -23%, -12%, -6% at R = 2.7, 5.3, 10.6 voxels (13 directions; "iur" -35%, -19%, -10%);
      the 12,278-sphere RVE of benchmarks/bench_voxels.py: -37%, -20%, -10%, -5% at 64, 128,
      256, 512 voxels per side.
    - The same closed gaps join voxels of different labels with no void between them, which
      counts as grain boundary: S_V^SS of a green compact is biased high by many times its tiny
      true value (x32, x17, x9.6 at the same resolutions). S_V^SS of small necks is not
      measurable on such images; use :func:`voxsinter.sphere_measures`.
    - Axis-aligned grain boundaries (the simple cubic cell) carry the quadrature factor of the
      direction set: 2 sum_d w_d |n . u_d| = 0.927 for 13 directions (-7%), about -0.5% for
      "iur" at 256^3.

    Examples
    --------
    >>> im = np.zeros((8, 8, 8), bool)
    >>> im[:, :, :4] = True                      # a slab: one plane x = 4 of area 64 in 512
    >>> m = image_measures(im, directions=3)
    >>> m.vv, m.method
    (0.5, 'voxels-3')
    >>> round(m.sv_sv, 6)        # 2 * (1/3) * (1 transition per 7 unit steps of an x-line)
    0.095238
    """
    from voxsinter.measure.image import _stereology_kernels as K

    if _is_dask(image):
        from voxsinter.measure.image.chunked import image_measures_chunked

        return image_measures_chunked(
            image,
            spacing=spacing,
            directions=directions,
            rng=rng,
            n_lines=n_lines,
            client=client,
        )
    if client is not None:
        raise ValueError("client= is for dask array images; this image is in memory")
    img, is_labels = _prepare(image, 3)
    sp = as_spacing(spacing, 3)
    vv, vv_err = _point_count(img, 0)
    if directions == "iur":
        n_lines = as_int(n_lines, "n_lines", min_value=_IUR_SETS)
        gen = as_rng(rng)
        steps = _primitive_steps(2, 3)
        phys = steps * sp
        phys /= np.linalg.norm(phys, axis=1)[:, None]
        u = gen.normal(size=(n_lines, 3))
        u /= np.linalg.norm(u, axis=1)[:, None]
        dots = u @ phys.T
        best = np.argmax(np.abs(dots), axis=1)
        sign = np.sign(dots[np.arange(n_lines), best]).astype(np.int64)
        line_steps = steps[best] * sign[:, None]
        starts = _entry_voxels(line_steps, img.shape, gen)
        counts = K.count_lines(img, starts, np.ascontiguousarray(line_steps))
        length = np.linalg.norm(line_steps * sp, axis=1) * counts[:, 2]
        if length.sum() <= 0:
            raise ValueError(f"image of shape {img.shape} is too small for random test lines")
        sets = np.arange(n_lines) % _IUR_SETS
        sv_sv = _iur_estimate(best, counts[:, 0], length, len(steps))
        sv_ss = _iur_estimate(best, counts[:, 1], length, len(steps))
        per_set = np.array(
            [
                [
                    _iur_estimate(best[sets == q], c[sets == q], length[sets == q], len(steps))
                    for c in (counts[:, 0], counts[:, 1])
                ]
                for q in range(_IUR_SETS)
            ]
        )
        sv_err = float(np.std(per_set[:, 0], ddof=1) / math.sqrt(_IUR_SETS))
        ss_err = float(np.std(per_set[:, 1], ddof=1) / math.sqrt(_IUR_SETS))
        n_points = int(counts[:, 2].sum())
        method = "voxels-iur"
    else:
        if isinstance(directions, bool) or directions not in (3, 13):
            raise ValueError(f"directions must be 3, 13 or 'iur', got {directions!r}")
        steps = lattice_directions(directions, 3)
        w = direction_weights(steps, sp)
        pl_sv, pl_ss, se_sv, se_ss, n_points = _lattice_counts(img, steps, sp)
        sv_sv, sv_err = _combine(w, pl_sv, se_sv)
        sv_ss, ss_err = _combine(w, pl_ss, se_ss)
        method = f"voxels-{directions}"
    return _measures(
        vv,
        vv_err,
        sv_sv,
        sv_err,
        sv_ss,
        ss_err,
        is_labels=is_labels,
        spacing=sp,
        what="image_measures",
        method=method,
        n_points=n_points,
    )


def _iur_estimate(direction, crossings, length, m) -> float:
    """2 sum_d (m_d / m) P_L,d: lines pooled per snapped direction d, directions weighted by
    their share of the lines (pooling all lines at once would weight each direction by the
    mean length of its lines in the image box, which is not isotropic)."""
    n_d = np.bincount(direction, minlength=m).astype(np.float64)
    c_d = np.bincount(direction, crossings.astype(np.float64), minlength=m)
    l_d = np.bincount(direction, length, minlength=m)
    ok = l_d > 0
    if not np.any(ok):
        return math.nan
    share = n_d[ok] / n_d[ok].sum()
    return float(2.0 * np.sum(share * c_d[ok] / l_d[ok]))


def _entry_voxels(steps, shape, gen) -> np.ndarray:
    """A uniformly chosen entry voxel (p with p - step outside the image) for each step.

    The entry set of step s is the disjoint union of: the |s_z| first (or last) z-planes; then,
    outside those, the |s_y| entry rows; then the |s_x| entry columns. Pick a part in proportion
    to its size, then a voxel uniformly in it.
    """
    m = len(steps)
    shape = np.asarray(shape, dtype=np.int64)
    a = np.abs(steps)
    nz, ny, nx = shape
    size_z = a[:, 0] * ny * nx
    size_y = (nz - a[:, 0]) * a[:, 1] * nx
    size_x = (nz - a[:, 0]) * (ny - a[:, 1]) * a[:, 2]
    sizes = np.stack([size_z, size_y, size_x], axis=1).astype(np.float64)
    sizes = np.clip(sizes, 0, None)
    total = sizes.sum(axis=1)
    pick = gen.random(m) * total
    part = np.where(pick < sizes[:, 0], 0, np.where(pick < sizes[:, 0] + sizes[:, 1], 1, 2))
    r = gen.random((m, 3))
    out = np.empty((m, 3), dtype=np.int64)
    for ax in range(3):
        band = np.maximum(a[:, ax], 1)
        inner = np.maximum(shape[ax] - a[:, ax], 1)
        # coordinate within the entry band (first |s| planes if s > 0, last |s| if s < 0)
        band_c = np.floor(r[:, ax] * band).astype(np.int64)
        band_c = np.where(steps[:, ax] >= 0, band_c, shape[ax] - 1 - band_c)
        # coordinate outside the band
        inner_c = np.floor(r[:, ax] * inner).astype(np.int64)
        inner_c = np.where(steps[:, ax] >= 0, inner_c + a[:, ax], inner_c)
        # any coordinate
        any_c = np.floor(r[:, ax] * shape[ax]).astype(np.int64)
        out[:, ax] = np.where(part == ax, band_c, np.where(part > ax, inner_c, any_c))
    return np.clip(out, 0, shape - 1)


def section_measures(section, /, *, spacing=None, directions=4) -> Measures:
    """A_A and S_V of a 2-D section (an SEM image, a slice of a stack) from lattice test lines.

    Parameters
    ----------
    section : (M, N) ndarray
        bool (True = solid) or integer labels (0 = void). Axes (y, x).
    spacing : float or (2,) array_like, optional
        Pixel size per axis (y, x); default 1.
    directions : {2, 4}
        Test-line directions in the plane: the 2 axes, or also the 2 diagonals.

    Returns
    -------
    Measures
        vv = A_A (= V_V for an IUR section); sv_sv and sv_ss = 2 P_L; ``method``
        "section-2" or "section-4".

    Notes
    -----
    S_V is computed as 2 P_L from test lines in the section plane, P_L = sum_d w_d N_d / L_d
    with the weights the arc fractions of the directions' Voronoi cells on the unit circle
    (1/2 each for 2 axes; 1/4 each for 4 directions with square pixels). This equals
    (4 / pi) L_A in expectation (L_A = (pi / 2) P_L for isotropic lines in the plane), and it
    estimates the 3-D S_V when the section is isotropic uniform random, or the structure is
    isotropic. A_A's standard error is the spread between rows; P_L's between parallel lines.

    Examples
    --------
    >>> s = np.zeros((10, 10), bool)
    >>> s[:, :5] = True
    >>> m = section_measures(s, directions=2)
    >>> m.vv, round(m.sv_sv, 6)                  # x-lines: P_L = 1/9 per pixel, weight 1/2
    (0.5, 0.111111)
    """
    img, is_labels = _prepare(section, 2, "section")
    sp2 = as_spacing(spacing, 2)
    if isinstance(directions, bool) or directions not in (2, 4):
        raise ValueError(f"directions must be 2 or 4, got {directions!r}")
    img3 = img[None]
    sp3 = np.array([1.0, sp2[0], sp2[1]])
    vv, vv_err = _point_count(img3, 1 if img.shape[0] > 1 else 2)
    steps = lattice_directions(directions, 2)
    w = direction_weights(steps, sp3)
    pl_sv, pl_ss, se_sv, se_ss, n_points = _lattice_counts(img3, steps, sp3)
    sv_sv, sv_err = _combine(w, pl_sv, se_sv)
    sv_ss, ss_err = _combine(w, pl_ss, se_ss)
    return _measures(
        vv,
        vv_err,
        sv_sv,
        sv_err,
        sv_ss,
        ss_err,
        is_labels=is_labels,
        spacing=sp2,
        what="section_measures",
        method=f"section-{directions}",
        n_points=n_points,
    )
