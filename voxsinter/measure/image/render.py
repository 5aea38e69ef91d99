"""Spheres -> voxels: solid and label images of a window of a compact (MODEL.md section 7)."""

from __future__ import annotations

import numbers

import numpy as np

from voxsinter.core.compact import Compact
from voxsinter.core.progress import progress_bar
from voxsinter.core.validation import as_int, as_window, check_memory

__all__ = ["voxel_spacing", "voxelize"]


def _as_shape(shape) -> tuple[int, int, int]:
    if isinstance(shape, numbers.Integral) and not isinstance(shape, bool):
        n = as_int(shape, "shape", min_value=1)
        return (n, n, n)
    try:
        items = tuple(shape)
    except TypeError:
        raise TypeError(f"shape must be an int or a tuple (nz, ny, nx), got {shape!r}") from None
    if len(items) != 3:
        raise ValueError(f"shape must be an int or a tuple (nz, ny, nx) of 3 ints, got {shape!r}")
    return tuple(as_int(v, "shape", min_value=1) for v in items)


def voxel_spacing(window, shape) -> np.ndarray:
    """Voxel size per image axis (z, y, x) of ``window`` sampled on ``shape`` voxels.

    Parameters
    ----------
    window : (2, 3) array_like
        ((x0, y0, z0), (x1, y1, z1)).
    shape : int or (nz, ny, nx)

    Returns
    -------
    (3,) ndarray
        (hz, hy, hx), in image axis order, ready for ``image_measures(spacing=...)``.

    Examples
    --------
    >>> voxel_spacing(((0, 0, 0), (1, 2, 4)), (4, 4, 4)).tolist()
    [1.0, 0.5, 0.25]
    """
    w = as_window(window)
    nz, ny, nx = _as_shape(shape)
    size = w[1] - w[0]
    return np.array([size[2] / nz, size[1] / ny, size[0] / nx])


def voxelize(
    compact: Compact,
    shape=256,
    *,
    window=None,
    labels: bool = False,
    supersample: int = 1,
    progress: bool = False,
    chunks=None,
    client=None,
):
    """Sample the spheres of ``compact`` on a grid of voxel centres.

    Parameters
    ----------
    compact : Compact
    shape : int or (nz, ny, nx)
        Number of voxels per axis in image order; an int means a cube of voxels.
    window : (2, 3) array_like, optional
        ((x0, y0, z0), (x1, y1, z1)) region imaged; default ``compact.rve``.
    labels : bool
        False: a bool solid image. True: an int32 label image (0 void, k = sphere k-1).
    supersample : int
        k >= 1. With k > 1 return a float32 partial-volume image: the fraction of k^3 evenly
        spaced sub-points of each voxel that lie inside a sphere (``labels`` must be False).
    progress : bool
        Show a progress bar over z-planes (the planes are then rendered in slabs of 16).
    chunks : int, (cz, cy, cx), dask-style chunks or "auto", optional
        Return a lazy ``dask.array`` of that chunking instead of an in-memory array (see
        :func:`~voxsinter.measure.image.chunked.voxelize_chunked`;
        needs the ``dask`` extra). Its voxels are
        bit for bit those of the in-memory image. ``supersample`` must be 1 and ``progress``
        False.
    client : dask.distributed.Client, optional
        With ``chunks``: the cluster to broadcast the sphere data to (default: dask's default
        client when one exists, else the data is one task of the graph).

    Returns
    -------
    (nz, ny, nx) ndarray or dask.array.Array
        bool, int32 or float32 (see above). Axes are (z, y, x).

    Notes
    -----
    With h = (window size) / shape per axis, voxel (k, j, i) has its centre at
    p = lo + ((i + 1/2) h_x, (j + 1/2) h_y, (k + 1/2) h_z). It is solid when
    |p - x_s|^2 < R_s^2 (strictly) for some sphere s. Its label is 1 + the index of the sphere
    of least power distance |p - x_s|^2 - R_s^2 among the spheres containing it, so grain
    boundaries lie on the radical planes; exact ties go to the lower sphere index.

    Only the spheres that meet the window are visited, and each touches only its own bounding
    box of voxels. The work is threaded over z-planes (numba ``prange``): each plane lists the
    spheres that cover it, so no two threads write the same voxel.

    Examples
    --------
    >>> from voxsinter.core.compact import Compact
    >>> c = Compact([[0.5, 0.5, 0.5]], [0.3], box=1.0)
    >>> im = voxelize(c, 8)
    >>> im.shape, im.dtype, int(im.sum())
    ((8, 8, 8), dtype('bool'), 56)
    >>> int(voxelize(c, 8, labels=True).max())
    1
    """
    from voxsinter.measure.image import _render_kernels as K

    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a Compact, got {type(compact).__name__}")
    shp = _as_shape(shape)
    w = compact.rve if window is None else as_window(window)
    ss = as_int(supersample, "supersample", min_value=1, max_value=64)
    if not isinstance(labels, (bool, np.bool_)):
        raise TypeError(f"labels must be True or False, got {labels!r}")
    if labels and ss > 1:
        raise ValueError("supersample > 1 gives a partial-volume image; it needs labels=False")
    nvox = shp[0] * shp[1] * shp[2]
    if labels and compact.n >= 2**31 - 1:
        raise ValueError(f"labels=True supports up to 2**31 - 2 spheres, got {compact.n}")
    if chunks is not None:
        if ss > 1:
            raise ValueError("chunks= supports supersample=1 only (bool or label images)")
        if progress:
            raise ValueError("chunks= returns a lazy array: use dask's diagnostics, not progress")
        from voxsinter.measure.image.chunked import voxelize_chunked

        return voxelize_chunked(compact, shp, window=w, labels=labels, chunks=chunks, client=client)
    elif client is not None:
        raise ValueError("client= needs chunks= (the in-memory path does not use dask)")

    itemsize = 4 if (labels or ss > 1) else 1
    check_memory(nvox * itemsize, "shape", what=f"{shp[0]}x{shp[1]}x{shp[2]} voxel image")
    if ss > 1:
        check_memory(shp[1] * shp[2] * (ss * ss + 8) * 2, "supersample", what="work buffer")

    keep = compact.meets(w)
    idx = np.flatnonzero(keep)
    centers = np.ascontiguousarray(compact.centers[idx])
    radii = np.ascontiguousarray(compact.radii[idx])
    cx, cy, cz = (np.ascontiguousarray(centers[:, a]) for a in range(3))
    lo = np.ascontiguousarray(w[0], dtype=np.float64)
    size = w[1] - w[0]
    h = np.array([size[0] / shp[2], size[1] / shp[1], size[2] / shp[0]])  # (hx, hy, hz)
    shape_arr = np.array(shp, dtype=np.int64)
    off = np.zeros(3, np.int64)

    if ss > 1:
        indptr, sph = K.plane_lists(cz, radii, lo[2], h[2] / ss, shp[0] * ss)
        out = np.empty(shp, np.float32)

        def run(k0, k1):
            K.fraction_kernel(cx, cy, cz, radii, lo, h, shape_arr, ss, indptr, sph, k0, k1, out)

    else:
        indptr, sph = K.plane_lists(cz, radii, lo[2], h[2], shp[0])
        if labels:
            out = np.zeros(shp, np.int32)
            # label = 1 + the sphere's index in the compact (not in the visited subset)
            label_of = (idx + 1).astype(np.int32)

            def run(k0, k1):
                K.label_kernel(
                    cx, cy, cz, radii, lo, h, off, shape_arr, indptr, sph, label_of, k0, k1, out
                )

        else:
            out = np.zeros(shp, np.bool_)

            def run(k0, k1):
                K.solid_kernel(cx, cy, cz, radii, lo, h, off, shape_arr, indptr, sph, k0, k1, out)

    if not progress:
        run(0, shp[0])
        return out
    chunk = 16
    with progress_bar(total=shp[0], desc="voxelize", enabled=True, unit="plane") as bar:
        for k0 in range(0, shp[0], chunk):
            k1 = min(k0 + chunk, shp[0])
            run(k0, k1)
            bar.update(k1 - k0)
    return out
