"""matplotlib figures: tessellated sections, SAF-CA maps (2-D and 3-D), peak paths.

Every function takes an optional matplotlib ``Axes`` and returns the ``Figure`` it drew on. When no
axes are given a new ``matplotlib.figure.Figure`` is made directly (not through pyplot), so
nothing here touches pyplot's global state or the backend; save the figure with
``fig.savefig(path)``, or atomically with :func:`save_figure`. Add new figure functions at the end
of this module in the same shape.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from numpy.typing import ArrayLike

from voxsinter.core.atomic import atomic_path
from voxsinter.core.results import ResultsTable

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from voxsinter.measure.image.maps import SafCaMap
    from voxsinter.measure.image.peak_path import PeakPath
    from voxsinter.measure.image.tessellation import CellTable

__all__ = [
    "plot_betti_numbers",
    "plot_densification",
    "plot_ensemble",
    "plot_image_comparison",
    "plot_open_closed_porosity",
    "plot_peak_path",
    "plot_saf_ca_map",
    "plot_saf_ca_map_3d",
    "plot_saf_ca_maps",
    "plot_section_cells",
    "plot_size_distribution",
    "save_figure",
]


def _figure_axes(ax, *, projection=None, figsize=(5.5, 4.5)):
    """(figure, axes): the given axes and their figure, or a fresh pyplot-free figure."""
    if ax is not None:
        if projection == "3d" and getattr(ax, "name", "") != "3d":
            raise ValueError("ax must be a 3-D Axes (projection='3d') for this plot")
        return ax.figure, ax
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot(projection=projection) if projection else fig.add_subplot()
    return fig, ax


def _check_map(m):
    from voxsinter.measure.image.maps import SafCaMap

    if not isinstance(m, SafCaMap):
        raise TypeError(f"m must be a SafCaMap (from vs.saf_ca_map), got {type(m).__name__}")


def _isopores(ax, ca_edges, levels, saf_min=0.0):
    """Isopore lines PA/SA = c: SAF = 1 - c / (CA/SA), drawn over log10(CA/SA)."""
    x = np.linspace(ca_edges[0], ca_edges[-1], 200)
    if levels is None:
        lo, hi = int(np.floor(ca_edges[0])), int(np.ceil(ca_edges[-1]))
        levels = [10.0**k for k in range(lo, hi + 1)]
    for c in levels:
        saf = 1.0 - c / 10.0**x
        keep = saf >= saf_min
        if keep.sum() < 2:
            continue
        ax.plot(x[keep], saf[keep], color="0.35", lw=0.8, ls="--")
        ax.annotate(
            f"PA/SA={c:.0e}",
            (x[keep][0], saf[keep][0]),
            fontsize=6,
            color="0.3",
            ha="left",
            va="bottom",
            rotation=80,
        )


def plot_section_cells(
    section: ArrayLike,
    cells: CellTable | None = None,
    *,
    ax: Axes | None = None,
    spacing: float | ArrayLike | None = None,
    connectivity: int = 1,
    title: str | None = None,
) -> Figure:
    """A section with its SKIZ cell outlines over the pores.

    Parameters
    ----------
    section : (H, W) array_like of bool
        Solid image, True = solid.
    cells : CellTable, optional
        `vs.tessellate` of this section (its ``cell_labels`` are drawn); computed when omitted
        (with ``spacing`` and ``connectivity``).
    ax : matplotlib Axes, optional
    spacing, connectivity
        Passed to `vs.tessellate` when ``cells`` is omitted.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Pores black, solid light grey; cells whose pore touches the section edge (left out of the
    statistics) tinted; cell boundaries (pixels with a 4-neighbour in another cell) in red.

    Examples
    --------
    >>> import numpy as np
    >>> from voxsinter.viz.plot import plot_section_cells
    >>> section = np.ones((30, 30), bool)
    >>> section[5::10, 5::10] = False
    >>> fig = plot_section_cells(section)
    >>> fig.savefig("cells.png")  # doctest: +SKIP
    """
    from voxsinter.core.validation import as_section
    from voxsinter.measure.image.tessellation import CellTable, tessellate

    solid = as_section(section)
    if cells is None:
        cells = tessellate(solid, spacing=spacing, connectivity=connectivity)
    elif not isinstance(cells, CellTable):
        raise TypeError(f"cells must be a CellTable, got {type(cells).__name__}")
    if cells.cell_labels is None or cells.cell_labels.shape != solid.shape:
        raise ValueError("cells must be the tessellate() of this very section (cell_labels shape)")
    lab = cells.cell_labels
    fig, ax = _figure_axes(ax)
    h, w = solid.shape
    sy, sx = (float(s) for s in cells.spacing)
    extent = (0, w * sx, h * sy, 0)
    rgb = np.where(solid[..., None], 0.85, 0.0) * np.ones(3)
    counted = np.zeros(int(lab.max()) + 1, bool)
    counted[cells.label] = True
    counted[0] = True
    edge_cells = ~counted[lab]
    rgb[edge_cells & solid] = (0.95, 0.85, 0.6)
    boundary = np.zeros(lab.shape, bool)
    boundary[1:] |= lab[1:] != lab[:-1]
    boundary[:, 1:] |= lab[:, 1:] != lab[:, :-1]
    rgb[boundary] = (0.85, 0.1, 0.1)
    ax.imshow(rgb, extent=extent, interpolation="nearest")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title or f"{cells.n} cells counted, {cells.n_edge} edge cells (tinted)")
    return fig


def plot_saf_ca_map(
    m: SafCaMap,
    *,
    ax: Axes | None = None,
    isopores: Sequence[float] | None = None,
    log_counts: bool = False,
    title: str | None = None,
) -> Figure:
    """The SAF vs CA map as a 2-D image, with isopore lines and the peak marked.

    Parameters
    ----------
    m : SafCaMap
        From `vs.saf_ca_map`.
    ax : matplotlib Axes, optional
    isopores : sequence of float, optional
        PA/SA values of the isopore lines; default every decade in the map's CA range.
    log_counts : bool
        Colour by log10(1 + count).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Horizontal axis log10(CA/SA), vertical SAF. Isopore lines PA/SA = c are
    SAF = 1 - c / (CA/SA). The raw peak is a white cross, the smoothed peak a white circle.

    Examples
    --------
    >>> import numpy as np
    >>> import voxsinter as vs
    >>> from voxsinter.viz.plot import plot_saf_ca_map
    >>> section = np.ones((60, 60), bool)
    >>> section[5::10, 5::10] = False
    >>> fig = plot_saf_ca_map(vs.saf_ca_map(vs.tessellate(section)))
    >>> len(fig.axes)
    2
    """
    _check_map(m)
    fig, ax = _figure_axes(ax)
    by_area = m.weight == "area"
    # saf_ca_map always sets frequency
    freq, what = (
        (cast("np.ndarray", m.frequency), "area fraction") if by_area else (m.counts, "cells")
    )
    c = np.log10(1 + freq) if log_counts else freq
    mesh = ax.pcolormesh(m.ca_edges, m.saf_edges, c.T, cmap="viridis", shading="flat")
    fig.colorbar(mesh, ax=ax, label=f"log10(1 + {what})" if log_counts else what)
    _isopores(ax, m.ca_edges, isopores, m.saf_edges[0])
    if m.peak is not None:
        ax.plot(*m.peak, "x", color="w", ms=9, mew=2, label="peak")
        # peak and peak_smoothed are None together
        ax.plot(
            *cast("tuple[float, float]", m.peak_smoothed),
            "o",
            mfc="none",
            mec="w",
            ms=11,
            mew=1.5,
            label="smoothed",
        )
        ax.legend(loc="lower right", fontsize=7)
    ax.set_xlim(m.ca_edges[0], m.ca_edges[-1])
    ax.set_ylim(m.saf_edges[0], m.saf_edges[-1])
    ax.set_xlabel("log10(CA/SA)")
    ax.set_ylabel("SAF")
    vv = f", V_V = {m.vv:.3f}" if m.vv is not None else ""
    ax.set_title(title or f"SAF vs CA ({m.n_cells} cells{vv})")
    return fig


def plot_saf_ca_map_3d(m: SafCaMap, *, ax: Axes | None = None, title: str | None = None) -> Figure:
    """The SAF vs CA map as 3-D bars (height = cells per bin).

    Parameters
    ----------
    m : SafCaMap
    ax : 3-D matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> import voxsinter as vs
    >>> from voxsinter.viz.plot import plot_saf_ca_map_3d
    >>> section = np.ones((60, 60), bool)
    >>> section[5::10, 5::10] = False
    >>> fig = plot_saf_ca_map_3d(vs.saf_ca_map(vs.tessellate(section), bins=5))
    >>> fig.axes[0].name
    '3d'
    """
    _check_map(m)
    from matplotlib import colormaps

    fig, ax = _figure_axes(ax, projection="3d", figsize=(6, 5))
    # _figure_axes checked (or made) a 3-D Axes; mpl_toolkits.mplot3d ships no type hints
    ax3: Any = ax
    xc, yc = np.meshgrid(m.ca_edges[:-1], m.saf_edges[:-1], indexing="ij")
    dx = np.diff(m.ca_edges)[:, None] * np.ones_like(xc) * 0.9
    dy = np.diff(m.saf_edges)[None, :] * np.ones_like(yc) * 0.9
    h = m.counts.astype(float)
    keep = h.ravel() > 0
    if keep.any():
        top = h.max()
        colours = colormaps["viridis"](h.ravel()[keep] / top)
        ax3.bar3d(
            xc.ravel()[keep],
            yc.ravel()[keep],
            np.zeros(keep.sum()),
            dx.ravel()[keep],
            dy.ravel()[keep],
            h.ravel()[keep],
            color=colours,
            shade=True,
        )
    ax.set_xlim(m.ca_edges[0], m.ca_edges[-1])
    ax.set_ylim(m.saf_edges[0], m.saf_edges[-1])
    ax.set_xlabel("log10(CA/SA)")
    ax.set_ylabel("SAF")
    ax3.set_zlabel("cells")
    vv = f", V_V = {m.vv:.3f}" if m.vv is not None else ""
    ax.set_title(title or f"SAF vs CA ({m.n_cells} cells{vv})")
    return fig


def plot_peak_path(
    path: PeakPath,
    maps: Sequence[SafCaMap] | None = None,
    *,
    ax: Axes | None = None,
    isopores: Sequence[float] | None = None,
    title: str | None = None,
) -> Figure:
    """The peak of each map across densification steps, with each move's class.

    Parameters
    ----------
    path : PeakPath
        From `vs.peak_path`.
    maps : sequence of SafCaMap, optional
        The maps of the path; when given, the last one is drawn faintly underneath and the axes
        span its bins.
    ax : matplotlib Axes, optional
    isopores : sequence of float, optional
        PA/SA values of isopore lines (default every decade in range).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Points are labelled with V_V (when known); arrows are labelled with the move's class
    (a)-(e) of docs/model.md §9, "none", "other" or "n/a".

    Examples
    --------
    >>> import numpy as np
    >>> import voxsinter as vs
    >>> from voxsinter.viz.plot import plot_peak_path
    >>> def grid(period, hole):
    ...     s = np.ones((120, 120), bool)
    ...     for y in range(period // 2, 120, period):
    ...         for x in range(period // 2, 120, period):
    ...             s[y:y + hole, x:x + hole] = False
    ...     return s
    >>> kw = dict(bins=(12, 20), ca_range=(1e-3, 1e-1))
    >>> maps = [vs.saf_ca_map(vs.tessellate(grid(p, h)), **kw) for p, h in [(12, 6), (24, 3)]]
    >>> fig = plot_peak_path(vs.peak_path(maps), maps)
    """
    from voxsinter.measure.image.peak_path import PeakPath

    if not isinstance(path, PeakPath):
        raise TypeError(f"path must be a PeakPath (from vs.peak_path), got {type(path).__name__}")
    fig, ax = _figure_axes(ax)
    ok = np.isfinite(path.log_ca) & np.isfinite(path.saf)
    if maps is not None:
        maps = list(maps)
        last = maps[-1]
        _check_map(last)
        ax.pcolormesh(last.ca_edges, last.saf_edges, last.counts.T, cmap="Greys", alpha=0.35)
        edges = last.ca_edges
        saf_lim = (last.saf_edges[0], last.saf_edges[-1])
    elif ok.any():
        lo, hi = path.log_ca[ok].min(), path.log_ca[ok].max()
        edges = np.array([lo - 0.5, hi + 0.5])
    else:
        edges = np.array([-6.0, 0.0])
    if maps is None:
        saf_lim = (0.0, 1.0)
    _isopores(ax, edges, isopores, saf_lim[0])
    ax.plot(path.log_ca[ok], path.saf[ok], "-", color="0.7", lw=0.8, zorder=1)
    if path.vv is not None:
        sc = ax.scatter(path.log_ca[ok], path.saf[ok], c=path.vv[ok], cmap="plasma", zorder=3, s=40)
        fig.colorbar(sc, ax=ax, label="V_V")
        for x, y, v in zip(path.log_ca[ok], path.saf[ok], path.vv[ok]):
            ax.annotate(f"{v:.2f}", (x, y), textcoords="offset points", xytext=(5, -10), fontsize=7)
    else:
        ax.scatter(path.log_ca[ok], path.saf[ok], color="C0", zorder=3, s=40)
        for k in np.flatnonzero(ok):
            ax.annotate(
                f"{k}",
                (path.log_ca[k], path.saf[k]),
                textcoords="offset points",
                xytext=(5, -10),
                fontsize=7,
            )
    for step, mv in enumerate(path.moves):
        if not (ok[step] and ok[step + 1]):
            continue
        p0 = (path.log_ca[step], path.saf[step])
        p1 = (path.log_ca[step + 1], path.saf[step + 1])
        ax.annotate("", p1, p0, arrowprops=dict(arrowstyle="->", color="C3", lw=1.5), zorder=2)
        mid = (0.5 * (p0[0] + p1[0]), 0.5 * (p0[1] + p1[1]))
        ax.annotate(
            f"({mv})", mid, textcoords="offset points", xytext=(4, 4), fontsize=8, color="C3"
        )
    ax.set_xlim(edges[0], edges[-1])
    ax.set_ylim(*saf_lim)
    ax.set_xlabel("log10(CA/SA)")
    ax.set_ylabel("SAF")
    kind = "smoothed peak" if path.smoothed else "peak"
    ax.set_title(title or f"{kind} path: " + " ".join(path.moves))
    return fig


def plot_densification(
    curve_or_curves: ResultsTable | Sequence[ResultsTable] | Mapping[str, ResultsTable],
    *,
    ax: Axes | None = None,
    measure: str | Sequence[str] | None = None,
    labels: Sequence[str] | None = None,
    errorbars: bool = True,
    title: str | None = None,
) -> Figure:
    """Sbar_SS against V_V^S along one or more densification curves, with error bars.

    Parameters
    ----------
    curve_or_curves : DensificationCurve or ResultsTable, a sequence of them, or dict {label: curve}
        From `vs.densification_curve`, or any results table with measure columns (a study's
        results.csv read with `ResultsTable.read_csv`).
    ax : matplotlib Axes, optional
    measure : str or sequence of str, optional
        Measure source(s) to draw (column prefixes: "spheres", "voxels", "spheres_exact", ...).
        Default: every source of a single curve; the first source of each curve when several
        are given.
    labels : sequence of str, optional
        One label per curve (default the dict keys, else "curve 1", "curve 2", ...).
    errorbars : bool
        Draw one-standard-error bars on both axes (a NaN error draws no bar).
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    Sbar_SS = S_V^SS / (S_V^SS + S_V^SV) (docs/model.md §8); x is the measured V_V^S of the
    same source.

    Examples
    --------
    >>> from voxsinter.sintering.curve import DensificationCurve
    >>> rows = [{"spheres_vv": 0.6 + 0.1 * k, "spheres_vv_err": 0.0, "spheres_sss": 0.1 * k,
    ...          "spheres_sss_err": 0.0} for k in range(3)]
    >>> c = DensificationCurve(rows=rows, measures=("spheres",))
    >>> fig = plot_densification(c)
    >>> fig.axes[0].get_xlabel()
    'V_V^S'
    """
    if isinstance(curve_or_curves, ResultsTable):
        curves, names = [curve_or_curves], None
    elif isinstance(curve_or_curves, Mapping):
        curves, names = list(curve_or_curves.values()), [str(k) for k in curve_or_curves]
    else:
        curves, names = list(curve_or_curves), None
    if not curves:
        raise ValueError("curve_or_curves must hold at least one DensificationCurve")
    for c in curves:
        if not isinstance(c, ResultsTable):
            raise TypeError(
                "curve_or_curves must be DensificationCurve or ResultsTable objects (from "
                f"vs.densification_curve or ResultsTable.read_csv), got {type(c).__name__}"
            )
    if labels is not None:
        names = [str(s) for s in labels]
        if len(names) != len(curves):
            raise ValueError(
                f"labels must have one entry per curve ({len(curves)}), got {len(names)}"
            )
    wanted = [measure] if isinstance(measure, str) else measure
    fig, ax = _figure_axes(ax)
    single = len(curves) == 1
    for k, c in enumerate(curves):
        available = tuple(getattr(c, "measures", ()) or c.sources)
        if wanted is not None:
            for src in wanted:
                if src not in available:
                    raise ValueError(
                        f"measure must be one of {available} for curve {k}; got {src!r}"
                    )
            sources = list(wanted)
        else:
            sources = list(available) if single else list(available[:1])
        for src in sources:
            x, y = c.column(f"{src}_vv"), c.column(f"{src}_sss")
            name = names[k] if names is not None else (None if single else f"curve {k + 1}")
            label = src if name is None else (name if len(sources) == 1 else f"{name} ({src})")
            if errorbars:
                ax.errorbar(
                    x,
                    y,
                    xerr=np.nan_to_num(c.column(f"{src}_vv_err")),
                    yerr=np.nan_to_num(c.column(f"{src}_sss_err")),
                    marker="o",
                    ms=3.5,
                    lw=1.2,
                    capsize=2,
                    label=label,
                )
            else:
                ax.plot(x, y, marker="o", ms=3.5, lw=1.2, label=label)
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("Sbar_SS")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title(title or "grain-boundary fraction along densification")
    return fig


def plot_size_distribution(
    radii: ArrayLike, *, ax: Axes | None = None, bins: int = 50, title: str | None = None
) -> Figure:
    """Histogram of particle radii with the fitted log-normal density.

    Parameters
    ----------
    radii : (n,) array_like of float
        Radii, e.g. ``compact.radii``.
    ax : matplotlib Axes, optional
    bins : int
        Histogram bins.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    The fit is :func:`voxsinter.fit_lognormal` (median and log-standard deviation sigma); the
    curve is drawn only when sigma > 0.

    Examples
    --------
    >>> import voxsinter as vs
    >>> fig = plot_size_distribution(vs.lognormal_radii(500, median=1.0, cv=0.24, rng=0))
    >>> fig.axes[0].get_xlabel()
    'radius (RVE units)'
    """
    from voxsinter.core.sizes import fit_lognormal

    r = np.asarray(radii, dtype=np.float64)
    if r.ndim != 1 or len(r) == 0:
        raise ValueError(f"radii must be a non-empty 1-D array, got shape {r.shape}")
    median, sigma = fit_lognormal(r)
    fig, ax = _figure_axes(ax, figsize=(5.5, 4.0))
    ax.hist(r, bins=bins, density=True, alpha=0.6, label=f"{len(r)} radii")
    if sigma > 0:
        x = np.linspace(r.min() * 0.9, r.max() * 1.1, 300)
        pdf = np.exp(-(np.log(x / median) ** 2) / (2 * sigma**2)) / (x * sigma * np.sqrt(2 * np.pi))
        ax.plot(x, pdf, "k-", label=f"log-normal fit: median {median:.4g}, sigma {sigma:.3f}")
    ax.set_xlabel("radius (RVE units)")
    ax.set_ylabel("probability density")
    ax.legend()
    if title:
        ax.set_title(title)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike, *, dpi: int = 110) -> Path:
    """Write a figure to ``path`` atomically (format from the suffix), cropped to its content.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : path
        The file to write (its folder is created).
    dpi : int
        Resolution of raster formats.

    Returns
    -------
    Path
    """
    path = Path(path)
    with atomic_path(path, suffix=path.suffix or ".png") as tmp:
        fig.savefig(tmp, dpi=dpi, bbox_inches="tight")
    return path


def _groups(table: ResultsTable, key: str) -> dict:
    """{value of ``key``: row indices}, in order of first appearance (one group, keyed None, when
    the table has no such column)."""
    if key not in table.columns:
        return {None: list(range(len(table)))}
    out: dict = {}
    for i, row in enumerate(table.rows):
        out.setdefault(row.get(key), []).append(i)
    return out


def _floats(table: ResultsTable, name: str) -> np.ndarray:
    """A column as float64, NaN where a cell is empty or not a number (e.g. an all-empty
    column read from CSV)."""
    col = table.column(name)
    if col.dtype != object:
        return col
    out = np.full(len(col), np.nan)
    for k, v in enumerate(col):
        try:
            out[k] = float(v)
        except (TypeError, ValueError):
            pass
    return out


def _n_text(n: np.ndarray) -> str:
    n = n[np.isfinite(n)].astype(int)
    if not len(n):
        return "n = ?"
    lo, hi = int(n.min()), int(n.max())
    return f"n = {lo}" if lo == hi else f"n = {lo}-{hi}"


def plot_ensemble(
    summary: ResultsTable,
    *,
    rows: ResultsTable | None = None,
    source: str = "spheres_exact",
    band: str = "std",
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """Mean Sbar_SS against mean V_V^S over the realizations of an ensemble, with a spread band.

    Parameters
    ----------
    summary : ResultsTable
        The ensemble summary (`voxsinter.core.statistics.summarize_realizations`, the
        ``summary.csv`` of an ensemble run): one row per variant and step with
        ``<source>_vv_mean``, ``<source>_sss_mean``, ``<source>_sss_std``, ``<source>_sss_se``
        and ``n``; a ``variant`` column (optional) draws one path per variant.
    rows : ResultsTable, optional
        The per-realization rows (an ensemble's ``results.csv``: ``realization``, ``variant``,
        ``<source>_vv``, ``<source>_sss``, ...); when given, every realization's path is drawn
        faintly in its variant's colour.
    source : str
        Measure source (column prefix): "spheres_exact", "voxels", "spheres_qmc", ...
    band : {"std", "se"}
        Half-width of the band: the seed-to-seed standard deviation of Sbar_SS (the spread of
        one realization) or its standard error (the uncertainty of the mean).
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    The band is vertical (Sbar_SS +- the chosen spread at each mean V_V^S); a NaN spread (fewer
    than two realizations) draws no width. The legend gives each variant's number of
    realizations (a range when some targets have fewer, e.g. after a failed realization).

    Examples
    --------
    >>> from voxsinter.core.results import ResultsTable
    >>> summary = ResultsTable([
    ...     {"variant": "iso", "label": lab, "n": 6, "spheres_exact_vv_mean": vv,
    ...      "spheres_exact_sss_mean": s, "spheres_exact_sss_std": 0.01,
    ...      "spheres_exact_sss_se": 0.004}
    ...     for lab, vv, s in [("green", 0.6, 0.0), ("vv=0.8", 0.8, 0.3), ("vv=0.9", 0.9, 0.5)]])
    >>> fig = plot_ensemble(summary)
    >>> [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    ['iso (n = 6)']
    """
    if not isinstance(summary, ResultsTable):
        raise TypeError(
            "summary must be a ResultsTable (summarize_realizations, or ResultsTable.read_csv of "
            f"an ensemble's summary.csv), got {type(summary).__name__}"
        )
    if band not in ("std", "se"):
        raise ValueError(f"band must be 'std' or 'se', got {band!r}")
    cols = (f"{source}_vv_mean", f"{source}_sss_mean", f"{source}_sss_{band}")
    missing = [c for c in cols if c not in summary.columns]
    if missing:
        have = sorted({c[: -len("_sss_mean")] for c in summary.columns if c.endswith("_sss_mean")})
        raise ValueError(
            f"source {source!r} has no column {', '.join(missing)} in summary (sources with a "
            f"mean Sbar_SS: {', '.join(have) or 'none'})"
        )
    if rows is not None:
        if not isinstance(rows, ResultsTable):
            raise TypeError(f"rows must be a ResultsTable or None, got {type(rows).__name__}")
        missing = [c for c in (f"{source}_vv", f"{source}_sss") if c not in rows.columns]
        if missing:
            raise ValueError(f"rows has no column {', '.join(missing)} (source {source!r})")
    fig, ax = _figure_axes(ax)
    groups = _groups(summary, "variant")
    colours = {v: f"C{k % 10}" for k, v in enumerate(groups)}
    if rows is not None:
        for v in _groups(rows, "variant"):
            colours.setdefault(v, f"C{len(colours) % 10}")
        x_all, y_all = _floats(rows, f"{source}_vv"), _floats(rows, f"{source}_sss")
        order = _floats(rows, "step") if "step" in rows.columns else None
        paths: dict = {}
        for i, row in enumerate(rows.rows):
            paths.setdefault((row.get("variant"), row.get("realization")), []).append(i)
        for (v, r), idx in paths.items():
            ii = np.array(idx)
            if order is not None:
                ii = ii[np.argsort(order[ii], kind="stable")]
            ii = ii[np.isfinite(x_all[ii]) & np.isfinite(y_all[ii])]
            (line,) = ax.plot(
                x_all[ii], y_all[ii], color=colours[v], lw=0.7, alpha=0.35, zorder=1,
                label="_nolegend_",
            )  # fmt: skip
            line.set_gid(f"realization {r}" + ("" if v is None else f" ({v})"))
    x_all, y_all, w_all = (_floats(summary, c) for c in cols)
    n_all = _floats(summary, "n") if "n" in summary.columns else np.full(len(summary), np.nan)
    for v, idx in groups.items():
        ii = np.array(idx)
        ii = ii[np.isfinite(x_all[ii]) & np.isfinite(y_all[ii])]
        ii = ii[np.argsort(x_all[ii], kind="stable")]
        x, y, w = x_all[ii], y_all[ii], np.nan_to_num(w_all[ii], nan=0.0)
        name = "ensemble" if v is None else str(v)
        band_artist = ax.fill_between(
            x, y - w, y + w, color=colours[v], alpha=0.25, lw=0, zorder=2, label="_nolegend_"
        )
        band_artist.set_gid(f"band {name}")
        (line,) = ax.plot(
            x, y, marker="o", ms=3.5, lw=1.6, color=colours[v], zorder=3,
            label=f"{name} ({_n_text(n_all[ii])})",
        )  # fmt: skip
        line.set_gid(f"mean {name}")
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("Sbar_SS")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    spread = "1 std (seed to seed)" if band == "std" else "1 standard error of the mean"
    ax.set_title(title or f"mean over realizations ({source}), band: +- {spread}", fontsize=10)
    return fig


def plot_saf_ca_maps(
    maps: Sequence[SafCaMap],
    *,
    titles: Sequence[str] | None = None,
    ncols: int = 4,
    log_counts: bool = False,
) -> Figure:
    """Several SAF-CA maps side by side (a densification series on common bins).

    Parameters
    ----------
    maps : sequence of SafCaMap
        One panel each, drawn by :func:`plot_saf_ca_map`.
    titles : sequence of str, optional
        One per map; default the map's V_V and cell count.
    ncols : int
        Panels per row.
    log_counts : bool
        Colour by log10(1 + count).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> import numpy as np
    >>> import voxsinter as vs
    >>> from voxsinter.viz.plot import plot_saf_ca_maps
    >>> section = np.ones((60, 60), bool)
    >>> section[5::10, 5::10] = False
    >>> m = vs.saf_ca_map(vs.tessellate(section), bins=5)
    >>> len(plot_saf_ca_maps([m, m, m], ncols=2).axes)      # 3 maps and their colour bars
    6
    """
    from matplotlib.figure import Figure

    maps = list(maps)
    if not maps:
        raise ValueError("maps must hold at least one SafCaMap")
    for m in maps:
        _check_map(m)
    if titles is not None and len(titles) != len(maps):
        raise ValueError(f"titles has {len(titles)} entries for {len(maps)} maps")
    if isinstance(ncols, bool) or not isinstance(ncols, int) or ncols < 1:
        raise ValueError(f"ncols must be a positive integer, got {ncols!r}")
    ncols = min(ncols, len(maps))
    nrows = -(-len(maps) // ncols)
    fig = Figure(figsize=(4.2 * ncols, 3.6 * nrows), layout="constrained")
    for k, m in enumerate(maps):
        ax = fig.add_subplot(nrows, ncols, k + 1)
        title = titles[k] if titles is not None else None
        plot_saf_ca_map(m, ax=ax, log_counts=log_counts, title=title)
        ax.title.set_fontsize(9)
    return fig


_COMPARE_PANELS = (
    ("sv_rel", "S_V / S_V(first measured V_V)"),
    ("saf_peak", "SAF of the map peak"),
    ("log_ca_peak", "log10(CA/SA) of the map peak"),
)


def plot_image_comparison(
    simulated: ResultsTable,
    measured: ResultsTable,
    *,
    labels: tuple[str, str] = ("simulated", "measured"),
    title: str | None = None,
) -> Figure:
    """A measured image series against a simulated study: three panels against V_V.

    Parameters
    ----------
    simulated, measured : ResultsTable
        Series tables (``vs.measure_series``, ``vs.compare_study``; the ``measures.csv`` of
        ``voxsinter compare``) with columns ``series_vv`` and, for each panel, the value and its
        ``_err``: ``sv_rel`` (S_V relative to the first measured image), ``saf_peak`` and
        ``log_ca_peak`` (the SAF-CA map peak on common bins, error half a bin).
    labels : (str, str)
        Legend names of the two series.
    title : str, optional

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    The simulated series is a line with error bars (standard errors of S_V; half a bin for the
    peaks), the measured series points with the same error bars. log10(CA/SA) depends on each
    section's area relative to the features, so the third panel compares like with like only
    when the fields of view hold similar numbers of particles.

    Examples
    --------
    >>> from voxsinter.core.results import ResultsTable
    >>> def table(vv, sv, saf):
    ...     return ResultsTable([{"series_vv": v, "sv_rel": s, "sv_rel_err": 0.02,
    ...                           "saf_peak": f, "saf_peak_err": 0.01, "log_ca_peak": -2.0,
    ...                           "log_ca_peak_err": 0.05} for v, s, f in zip(vv, sv, saf)])
    >>> fig = plot_image_comparison(table([0.7, 0.8, 0.9], [1.0, 0.8, 0.5], [0.8, 0.9, 0.95]),
    ...                             table([0.72, 0.88], [1.0, 0.55], [0.82, 0.94]))
    >>> len(fig.axes)
    3
    """
    from matplotlib.figure import Figure

    for name, t in (("simulated", simulated), ("measured", measured)):
        if not isinstance(t, ResultsTable):
            raise TypeError(f"{name} must be a ResultsTable, got {type(t).__name__}")
        need = ["series_vv"] + [c for p, _ in _COMPARE_PANELS for c in (p, f"{p}_err")]
        missing = [c for c in need if c not in t.columns]
        if missing:
            raise ValueError(f"{name} has no column {', '.join(missing)} (a series table)")
    fig = Figure(figsize=(13, 4), layout="constrained")
    axes = fig.subplots(1, len(_COMPARE_PANELS))
    xs, xm = _floats(simulated, "series_vv"), _floats(measured, "series_vv")
    for ax, (col, ylabel) in zip(axes, _COMPARE_PANELS):
        ys, es = _floats(simulated, col), _floats(simulated, f"{col}_err")
        ym, em = _floats(measured, col), _floats(measured, f"{col}_err")
        ax.errorbar(xs, ys, yerr=np.nan_to_num(es), fmt="-o", ms=3.5, lw=1.5, capsize=3,
                    color="C0", label=labels[0])  # fmt: skip
        ax.errorbar(xm, ym, yerr=np.nan_to_num(em), fmt="s", ms=6, capsize=3, color="C3",
                    mfc="none", mew=1.5, label=labels[1])  # fmt: skip
        ax.set_xlabel("V_V")
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.5)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


def _topology_x(table: ResultsTable) -> np.ndarray:
    if not isinstance(table, ResultsTable):
        raise TypeError(f"table must be a ResultsTable, got {type(table).__name__}")
    for c in ("vv_reference", "topology_porosity"):
        if c not in table.columns:
            raise ValueError(f"table has no column {c} (a study with measures.topology = true)")
    return _floats(table, "vv_reference")


def plot_open_closed_porosity(
    table: ResultsTable,
    *,
    closure: dict | None = None,
    ax: Axes | None = None,
    title: str | None = None,
) -> Figure:
    """The Archimedes chart: open and closed porosity of the RVE against V_V^S.

    Parameters
    ----------
    table : ResultsTable
        A study's results, with the ``topology_*`` columns of ``measures.topology = true``
        (exact porosity, closed porosity and its standard error, open porosity) and
        ``vv_reference``.
    closure : dict, optional
        :meth:`voxsinter.PoreClosure.as_row` of the study: its two events are drawn as
        vertical lines with their V_V^S brackets shaded.
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    Figure

    Examples
    --------
    >>> t = ResultsTable([{"vv_reference": v, "topology_porosity": 1 - v,
    ...                    "topology_closed_porosity": c, "topology_closed_porosity_err": 0.001,
    ...                    "topology_open_porosity": 1 - v - c}
    ...                   for v, c in ((0.8, 0.0), (0.9, 0.02), (0.95, 0.045))])
    >>> fig = plot_open_closed_porosity(t)
    >>> len(fig.axes)
    1
    """
    x = _topology_x(table)
    fig, ax = _figure_axes(ax)
    total = _floats(table, "topology_porosity")
    closed = _floats(table, "topology_closed_porosity")
    err = _floats(table, "topology_closed_porosity_err") if (
        "topology_closed_porosity_err" in table.columns) else np.zeros(len(x))  # fmt: skip
    order = np.argsort(x)
    x, total, closed, err = x[order], total[order], closed[order], err[order]
    ax.plot(x, total, "-o", color="k", ms=3.5, label="porosity (exact)")
    ax.errorbar(x, total - closed, yerr=2 * np.nan_to_num(err), fmt="-^", ms=4, capsize=3,
                color="C0", label="open")  # fmt: skip
    ax.errorbar(x, closed, yerr=2 * np.nan_to_num(err), fmt="-s", ms=4, capsize=3, color="C3",
                label="closed (±2 s.e.)")  # fmt: skip
    for name, what, color in (("closed_half", "closed = half", "C3"),
                              ("stop_spanning", "void stops spanning", "C2")):  # fmt: skip
        v = float((closure or {}).get(f"vv_{name}") or math.nan)
        if math.isfinite(v):
            lo, hi = closure[f"vv_{name}_low"], closure[f"vv_{name}_high"]  # type: ignore[index]
            ax.axvspan(lo, hi, color=color, alpha=0.12, lw=0)
            ax.axvline(v, color=color, ls="--", lw=1, label=f"{what}: V_V^S {v:.4f}")
            ax.set_xlim(right=max(float(np.max(x)), hi) + 0.01)  # the event off the edge
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("porosity of the RVE")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title(title or "open and closed porosity (exact topology)", fontsize=10)
    return fig


def plot_betti_numbers(
    table: ResultsTable, *, ax: Axes | None = None, title: str | None = None
) -> Figure:
    """Betti numbers b0, b1, b2 and the Euler characteristic of the whole compact against V_V^S.

    Parameters
    ----------
    table : ResultsTable
        A study's results with the ``topology_b0``, ``topology_b1``, ``topology_b2`` and
        ``topology_euler`` columns and ``vv_reference``.
    ax : matplotlib Axes, optional
    title : str, optional

    Returns
    -------
    Figure

    Examples
    --------
    >>> t = ResultsTable([{"vv_reference": v, "topology_porosity": 1 - v, "topology_b0": 1,
    ...                    "topology_b1": b1, "topology_b2": b2, "topology_euler": 1 - b1 + b2}
    ...                   for v, b1, b2 in ((0.8, 3000, 0), (0.9, 1200, 200), (0.95, 300, 400))])
    >>> fig = plot_betti_numbers(t)
    >>> len(fig.axes)
    1
    """
    x = _topology_x(table)
    fig, ax = _figure_axes(ax)
    order = np.argsort(x)
    for col, label, m in (
        ("topology_b0", "b0 (solid components)", "o"),
        ("topology_b1", "b1 (tunnels)", "^"),
        ("topology_b2", "b2 (closed pores)", "s"),
    ):
        if col in table.columns:
            ax.plot(x[order], _floats(table, col)[order], "-", marker=m, ms=4, label=label)
    if "topology_euler" in table.columns:
        chi = _floats(table, "topology_euler")[order]
        ax.plot(x[order], np.abs(chi), ":", color="k", label="|Euler characteristic|")
    ax.set_yscale("symlog", linthresh=1.0)
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("count (whole compact)")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(fontsize=8)
    ax.set_title(title or "Betti numbers (exact topology)", fontsize=10)
    return fig
