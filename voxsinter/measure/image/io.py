"""Image exchange: ImageJ-compatible TIFF stacks, micrographs, and PoreSpy's conventions.

TIFF files written here open in ImageJ/Fiji with the right voxel size (axes ZYX, x/y pixel size
in the resolution tags, z spacing and unit in the ImageJ metadata), and read back exactly: a
``voxsinter`` marker in the metadata says whether 0/255 bytes were a bool solid, and the exact
float64 spacing is stored beside the (rational, hence rounded) resolution tags.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from voxsinter.core.atomic import atomic_path
from voxsinter.core.validation import as_float, as_spacing
from voxsinter.measure.image._grid import is_dask

__all__ = ["from_porespy", "read_micrograph", "read_tiff", "to_porespy", "write_tiff"]

_MARK = "voxsinter"  # metadata key: "bool", "labels", "grey"


def write_tiff(
    path: str | os.PathLike,
    image: Any,
    *,
    spacing: float | npt.ArrayLike | None = None,
    unit: str = "rve",
) -> Path:
    """Write a 2-D or 3-D image as a multi-page TIFF that ImageJ reads with its voxel size.

    Parameters
    ----------
    path : str or Path
        Target file (written atomically: a crash never leaves a truncated file under this name).
    image : (P, M, N) or (M, N) ndarray, or (P, M, N) dask.array.Array
        bool solid (written as uint8 0/255), non-negative integer labels (uint8/uint16 kept,
        larger types as uint16 when the maximum is below 65536, else uint32), or float grey
        levels (written as float32). Axes (z, y, x). A dask array (e.g. from
        ``voxelize(..., chunks=...)`` or ``read_zarr``) is written page by page, one z-slab of
        its chunks computed at a time, so the stack need not fit in memory (labels and grey
        levels take one extra pass for their range).
    spacing : float or sequence, optional
        Voxel size per axis in image order (z, y, x) (2-D: (y, x)); default 1.
    unit : str
        Length unit recorded for ImageJ ("rve" = RVE units by default; "um" for microns).

    Returns
    -------
    Path
        The path written.

    Notes
    -----
    ImageJ hyperstacks cannot hold 32-bit integers. A label image with labels >= 65536 is
    therefore written as a plain (non-ImageJ) BigTIFF whose JSON description holds the axes,
    spacing and unit; :func:`read_tiff` reads it back exactly, ImageJ/Fiji opens it as a 32-bit
    stack without the voxel size. Signed labels must be >= 0.

    Examples
    --------
    >>> import tempfile, os
    >>> im = np.zeros((3, 4, 5), bool); im[1, 2, 3] = True
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = write_tiff(os.path.join(d, "s.tif"), im, spacing=(0.5, 0.25, 0.25))
    ...     back, sp = read_tiff(p)
    >>> back.dtype, bool((back == im).all()), sp.tolist()
    (dtype('bool'), True, [0.5, 0.25, 0.25])
    """
    import tifffile

    lazy = is_dask(image)
    arr = image if lazy else np.asarray(image)
    if arr.ndim not in (2, 3):
        raise ValueError(f"image must be 2-D (y, x) or 3-D (z, y, x), got shape {arr.shape}")
    if arr.size == 0:
        raise ValueError(f"image must not be empty, got shape {arr.shape}")
    sp = as_spacing(spacing, arr.ndim)
    if not isinstance(unit, str) or not unit or any(c in unit for c in "\n\r="):
        raise ValueError(f"unit must be a non-empty one-line string without '=', got {unit!r}")
    if lazy and arr.ndim != 3:
        arr = arr.compute()
        lazy = False
    if arr.dtype == np.bool_:
        kind, out_dtype = "bool", np.dtype(np.uint8)

        def convert(a):
            return a.astype(np.uint8) * np.uint8(255)

    elif np.issubdtype(arr.dtype, np.integer):
        if lazy:
            import dask

            lo, hi = (int(v) for v in dask.compute(arr.min(), arr.max()))
        else:
            lo, hi = int(arr.min()), int(arr.max())
        if lo < 0:
            raise ValueError(f"image labels must be >= 0 to be written, got a minimum of {lo}")
        if hi >= 2**32:
            raise ValueError(f"image labels must be < 2**32 to be written, got {hi}")
        if arr.dtype in (np.uint8, np.uint16):
            out_dtype = arr.dtype
        else:
            out_dtype = np.dtype(np.uint16 if hi < 65536 else np.uint32)
        kind = "labels"

        def convert(a):
            return a.astype(out_dtype, copy=False)

    elif np.issubdtype(arr.dtype, np.floating):
        finite = (
            bool(arr.map_blocks(np.isfinite).all().compute())
            if lazy
            else bool(np.all(np.isfinite(arr)))
        )
        if not finite:
            raise ValueError("image must be finite (no NaN or inf) to be written")
        kind, out_dtype = "grey", np.dtype(np.float32)

        def convert(a):
            return a.astype(np.float32)

    else:
        raise TypeError(f"image must be bool, integer or float, got dtype {arr.dtype}")
    if lazy:
        # larger than memory: z-slab by z-slab (one row of dask chunks at a time), page by page
        from voxsinter.measure.image.chunked import tiff_pages

        data = tiff_pages(arr, out_dtype, convert)
        extra = {"shape": tuple(arr.shape), "dtype": out_dtype}
    else:
        data = np.ascontiguousarray(convert(arr))
        extra = {}
    ndim = arr.ndim
    axes = "ZYX" if ndim == 3 else "YX"
    sy, sx = float(sp[-2]), float(sp[-1])
    exact = json.dumps([float(s) for s in sp])
    path = Path(path)
    with atomic_path(path, suffix=path.suffix or ".tif") as tmp:
        if out_dtype == np.uint32:
            meta = {"axes": axes, "spacing": [float(s) for s in sp], "unit": unit, _MARK: kind}
            tifffile.imwrite(
                tmp,
                data,
                bigtiff=True,
                photometric="minisblack",
                metadata=meta,
                resolution=(1.0 / sx, 1.0 / sy),
                **extra,
            )
        else:
            meta = {"axes": axes, "unit": unit, _MARK: kind, "voxsinter_spacing": exact}
            if ndim == 3:
                meta["spacing"] = float(sp[0])
            tifffile.imwrite(
                tmp,
                data,
                imagej=True,
                photometric="minisblack",
                metadata=meta,
                resolution=(1.0 / sx, 1.0 / sy),
                **extra,
            )
    return path


def _resolution_spacing(page) -> tuple[float, float]:
    """(y, x) pixel size from a page's resolution tags (1 where absent)."""
    out = []
    for tag in ("YResolution", "XResolution"):
        t = page.tags.get(tag)
        size = 1.0
        if t is not None:
            num, den = t.value
            if num > 0 and den > 0:
                size = den / num
        out.append(size)
    return out[0], out[1]


def read_tiff(path: str | os.PathLike, *, ndim: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a TIFF stack and its voxel size.

    Parameters
    ----------
    path : str or Path
    ndim : {None, 2, 3}
        Required dimensionality; a file of another dimensionality is a ValueError.

    Returns
    -------
    image : ndarray
        As stored; uint8 0/255 written by :func:`write_tiff` from a bool image comes back bool.
    spacing : ndarray
        Voxel size per axis in image order (z, y, x) or (y, x): the exact values written by
        :func:`write_tiff`; else ImageJ's ``spacing`` and the resolution tags; else 1.

    Examples
    --------
    >>> import tempfile, os
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = write_tiff(os.path.join(d, "l.tif"), np.arange(24).reshape(2, 3, 4), spacing=2.0)
    ...     im, sp = read_tiff(p, ndim=3)
    >>> im.dtype, int(im.max()), sp.tolist()
    (dtype('uint16'), 23, [2.0, 2.0, 2.0])
    """
    import tifffile

    path = Path(path)
    if ndim is not None and ndim not in (2, 3):
        raise ValueError(f"ndim must be None, 2 or 3, got {ndim!r}")
    if not path.exists():
        raise FileNotFoundError(f"no such file: {path}")
    try:
        with tifffile.TiffFile(path) as tif:
            series = tif.series[0]
            image = series.asarray()
            ij = tif.imagej_metadata or {}
            shaped = tif.shaped_metadata[0] if tif.shaped_metadata else {}
            page = tif.pages[0]
            ry, rx = _resolution_spacing(page)
    except (tifffile.TiffFileError, ValueError, OSError, IndexError, KeyError, TypeError) as exc:
        raise ValueError(f"{path} is not a readable TIFF image: {exc}") from None
    image = np.squeeze(image) if image.ndim > 3 else image
    if image.ndim not in (2, 3):
        raise ValueError(f"{path} holds an image of shape {image.shape}; expected 2-D or 3-D")
    if ndim is not None and image.ndim != ndim:
        raise ValueError(
            f"{path} holds a {image.ndim}-D image of shape {image.shape}; need {ndim}-D"
        )
    kind = ij.get(_MARK, shaped.get(_MARK))
    spacing = None
    raw = ij.get("voxsinter_spacing")
    if raw is not None:
        try:
            spacing = np.array(json.loads(raw), dtype=np.float64)
        except (ValueError, TypeError):
            spacing = None
    if spacing is None and "spacing" in shaped and isinstance(shaped["spacing"], list):
        spacing = np.array(shaped["spacing"], dtype=np.float64)
    if spacing is None or spacing.shape != (image.ndim,):
        if image.ndim == 3:
            sz = float(ij.get("spacing", 1.0) or 1.0)
            spacing = np.array([sz, ry, rx])
        else:
            spacing = np.array([ry, rx])
    if not np.all(np.isfinite(spacing)) or np.any(spacing <= 0):
        raise ValueError(f"{path} records an invalid voxel size {spacing.tolist()}")
    if kind == "bool" and image.dtype == np.uint8:
        vals = np.unique(image)
        if not np.all(np.isin(vals, (0, 255))):
            raise ValueError(f"{path} is marked as a bool image but holds values other than 0/255")
        image = image == 255
    return image, spacing


def read_micrograph(
    path: str | os.PathLike,
    *,
    threshold: str | float = "otsu",
    invert: bool = False,
    pixel_size: float | npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Read a 2-D micrograph (PNG, TIFF, ...) and threshold it to a bool solid section.

    Parameters
    ----------
    path : str or Path
    threshold : "otsu" or float
        Grey level above which a pixel is solid; "otsu" uses ``skimage.filters.threshold_otsu``.
        Grey levels are the file's own (e.g. 0-255); colour images are converted to grey by
        ``skimage.color.rgb2gray`` (range 0-1) and an alpha channel is dropped.
    invert : bool
        True when the solid is dark (pores bright).
    pixel_size : float or (2,), optional
        Pixel size (y, x); default from the TIFF resolution tags, else 1.

    Returns
    -------
    solid : (M, N) bool ndarray
    spacing : (2,) ndarray

    Examples
    --------
    >>> import tempfile, os
    >>> grey = np.zeros((6, 8), np.uint8); grey[:, 4:] = 200
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = write_tiff(os.path.join(d, "g.tif"), grey, spacing=0.1)
    ...     solid, sp = read_micrograph(p)
    >>> int(solid.sum()), sp.tolist()
    (24, [0.1, 0.1])
    """
    from skimage.color import rgb2gray
    from skimage.filters import threshold_otsu

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"no such file: {path}")
    spacing = None
    if path.suffix.lower() in (".tif", ".tiff"):
        grey, spacing = read_tiff(path)
        if grey.ndim == 3 and grey.shape[-1] in (3, 4):
            spacing = spacing[:2]
    else:
        from PIL import Image, UnidentifiedImageError

        try:
            with Image.open(path) as im:
                grey = np.asarray(im)
        except (UnidentifiedImageError, OSError) as exc:
            raise ValueError(f"{path} is not a readable image: {exc}") from None
    grey = np.asarray(grey)
    if grey.ndim == 3 and grey.shape[-1] in (3, 4):
        grey = rgb2gray(grey[..., :3])
    if grey.ndim != 2:
        raise ValueError(f"{path} holds an image of shape {grey.shape}; a micrograph must be 2-D")
    if grey.dtype == np.bool_:
        solid = grey.copy()
    else:
        grey = grey.astype(np.float64)
        if isinstance(threshold, str):
            if threshold != "otsu":
                raise ValueError(f"threshold must be 'otsu' or a number, got {threshold!r}")
            if grey.min() == grey.max():
                raise ValueError(f"{path} has a single grey level; Otsu's threshold is undefined")
            t = float(threshold_otsu(grey))
        else:
            t = as_float(threshold, "threshold")
        solid = grey > t
    if invert:
        solid = ~solid
    if pixel_size is not None:
        spacing = as_spacing(pixel_size, 2, "pixel_size")
    elif spacing is None:
        spacing = np.ones(2)
    return solid, np.asarray(spacing, dtype=np.float64)


def to_porespy(solid: npt.ArrayLike) -> np.ndarray:
    """PoreSpy's image from a voxsinter solid: PoreSpy's ``im`` is True in the pores.

    Parameters
    ----------
    solid : ndarray of bool
        True = solid (voxsinter's convention).

    Returns
    -------
    ndarray of bool
        ``~solid`` (True = pore), ready for e.g. ``porespy.metrics.porosity``.

    Examples
    --------
    >>> to_porespy(np.array([True, False])).tolist()
    [False, True]
    """
    arr = np.asarray(solid)
    if arr.dtype != np.bool_:
        raise TypeError(f"solid must be a bool image (True = solid), got dtype {arr.dtype}")
    return ~arr


def from_porespy(im: npt.ArrayLike) -> np.ndarray:
    """A voxsinter solid from PoreSpy's ``im`` (True = pore): ``~im``.

    Parameters
    ----------
    im : ndarray of bool
        True = pore (PoreSpy's convention).

    Returns
    -------
    ndarray of bool
        ``~im`` (True = solid).

    Examples
    --------
    >>> from_porespy(np.array([True, False])).tolist()
    [False, True]
    """
    arr = np.asarray(im)
    if arr.dtype != np.bool_:
        raise TypeError(f"im must be a bool image (PoreSpy: True = pore), got dtype {arr.dtype}")
    return ~arr
