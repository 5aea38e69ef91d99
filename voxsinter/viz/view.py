"""3-D views: spheres as glyphs, the voxel RVE as a surface with a cut-away (pyvista, off-screen).

The VTK wheel links no OpenGL library and loads one at run time; with none present the process
segfaults instead of raising. So before the first render we probe off-screen rendering in a
subprocess; where it fails (no libEGL/libGL, no pyvista) the views fall back to matplotlib pictures
and say so in one line. ``scripts/install-gl.sh`` installs Debian's libegl1 + libgl1-mesa-dri,
which make EGL software rendering work.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from voxsinter.core.atomic import atomic_path
from voxsinter.core.compact import Compact

__all__ = [
    "pyvista_available",
    "write_compact_view",
    "write_slices_view",
    "write_views",
    "write_voxel_view",
]

_PROBE = """
import os
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
import pyvista as pv
p = pv.Plotter(off_screen=True, window_size=(64, 64))
p.add_mesh(pv.Sphere())
img = p.screenshot(return_img=True)
p.close()
print("ok" if img.std() > 0 else "blank")
"""


@functools.cache
def pyvista_available() -> tuple[bool, str]:
    """(works, reason): whether pyvista can render off-screen here, probed in a subprocess.

    Returns
    -------
    (bool, str)
        Whether it works, and a one-line reason (with the fix when it does not). Cached for
        the process.
    """
    env = dict(os.environ)
    env.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    try:
        r = subprocess.run(
            [sys.executable, "-c", _PROBE], capture_output=True, text=True, timeout=120, env=env
        )
    except (subprocess.TimeoutExpired, OSError) as exc:
        return False, f"off-screen rendering probe failed: {exc}"
    if r.returncode == 0 and r.stdout.strip().endswith("ok"):
        return True, "pyvista off-screen rendering works"
    if "No module named" in r.stderr:
        return False, "pyvista is not installed (pip install 'voxsinter[viz]')"
    why = r.stderr.strip().splitlines()[-1] if r.stderr.strip() else f"exit code {r.returncode}"
    return False, (
        f"pyvista cannot render off-screen ({why}); install an OpenGL library "
        "(bash scripts/install-gl.sh)"
    )


def _pv():
    os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista as pv

    return pv


def _cutaway_mask(points: np.ndarray, window: np.ndarray) -> np.ndarray:
    """True for points outside the front-top octant of the window (the part removed to look in)."""
    mid = window.mean(axis=0)
    return ~np.all(points > mid, axis=1)


def write_compact_view(
    compact: Compact,
    path: str | os.PathLike,
    *,
    color_by: str = "radius",
    size: tuple[int, int] = (900, 800),
    backend: str | None = None,
) -> str:
    """Render the spheres that meet the RVE as a PNG, with one octant cut away.

    Parameters
    ----------
    compact : Compact
    path : path
        PNG to write (atomically).
    color_by : {"radius", "cluster"}
        Colour spheres by radius or by connected cluster of overlapping spheres.
    size : (int, int)
        Picture size in pixels (pyvista).
    backend : {None, "pyvista", "matplotlib"}
        None picks pyvista when off-screen rendering works, else matplotlib.

    Returns
    -------
    str
        The backend used.
    """
    if color_by not in ("radius", "cluster"):
        raise ValueError(f"color_by must be 'radius' or 'cluster', got {color_by!r}")
    inside = compact.meets()
    centers, radii = compact.centers[inside], compact.radii[inside]
    keep = _cutaway_mask(centers, compact.rve)
    centers, radii = centers[keep], radii[keep]
    scalars = radii if color_by == "radius" else _clusters(compact)[inside][keep].astype(float)
    backend = _pick_backend(backend)
    with atomic_path(path, suffix=".png") as tmp:
        if backend == "pyvista":
            pv = _pv()
            cloud = pv.PolyData(centers)
            cloud["diameter"] = 2 * radii
            cloud[color_by] = scalars
            # software rendering: keep the triangle count near a million whatever the count
            res = 6 if len(radii) > 20000 else 8 if len(radii) > 3000 else 16
            glyphs = cloud.glyph(
                geom=pv.Sphere(radius=0.5, theta_resolution=res, phi_resolution=res),
                scale="diameter",
                orient=False,
            )
            p = _plotter(pv, size)
            p.add_mesh(
                glyphs,
                scalars=color_by,
                cmap="viridis",
                smooth_shading=True,
                scalar_bar_args={"title": color_by},
            )
            _finish(p, pv, compact.rve, tmp)
        else:
            _matplotlib_spheres(centers, radii, scalars, compact.rve, tmp, color_by)
    return backend


def write_voxel_view(
    solid: np.ndarray,
    path: str | os.PathLike,
    *,
    window: ArrayLike | None = None,
    size: tuple[int, int] = (900, 800),
    backend: str | None = None,
) -> str:
    """Render a 3-D bool solid image (z, y, x) as a surface with one octant cut away (PNG).

    Parameters
    ----------
    solid : (nz, ny, nx) ndarray of bool
    path : path
        PNG to write (atomically).
    window : (2, 3) array_like, optional
        The box the image spans (default the unit cube).
    size : (int, int)
        Picture size in pixels (pyvista).
    backend : {None, "pyvista", "matplotlib"}
        None picks pyvista when off-screen rendering works, else matplotlib (three mid
        sections).

    Returns
    -------
    str
        The backend used.
    """
    solid = np.asarray(solid)
    if solid.ndim != 3 or solid.dtype != bool:
        raise ValueError(
            f"solid must be a 3-D bool image, got shape {solid.shape} dtype {solid.dtype}"
        )
    window = np.array([[0, 0, 0], [1, 1, 1]], float) if window is None else np.asarray(window)
    backend = _pick_backend(backend)
    cut = solid.copy()
    nz, ny, nx = cut.shape
    cut[nz // 2 :, ny // 2 :, nx // 2 :] = False
    with atomic_path(path, suffix=".png") as tmp:
        if backend == "pyvista":
            pv = _pv()
            h = (window[1] - window[0]) / np.array([nx, ny, nz])
            grid = pv.ImageData(
                dimensions=(nx + 2, ny + 2, nz + 2),
                spacing=tuple(h),
                origin=tuple(window[0] - 0.5 * h),
            )
            padded = np.pad(cut, 1).astype(np.float32)
            grid.point_data["solid"] = padded.ravel(order="C")  # x fastest = C order of (z, y, x)
            surf = grid.contour([0.5], scalars="solid")
            p = _plotter(pv, size)
            p.add_mesh(surf, color="#c8b08a", smooth_shading=True)
            _finish(p, pv, window, tmp)
        else:
            _matplotlib_slices(solid, tmp)
    return backend


def write_views(
    green: Compact, final: Compact, outdir: str | os.PathLike, *, voxels: int = 128
) -> dict:
    """The standard views of a study: green and final compacts, and the final voxel RVE.

    Parameters
    ----------
    green, final : Compact
        The green and the last sintered compact.
    outdir : path
        Folder of the four PNGs: compact_green.png, compact_final.png, voxel_rve_final.png
        (the solid surface with an octant cut away) and voxel_slices_final.png (three cut
        planes through the grain labels).
    voxels : int
        Voxels per RVE side of the final compact's label image.

    Returns
    -------
    dict
        ``{"backend": "pyvista" or "matplotlib", "reason": why}``.

    Warns
    -----
    RuntimeWarning
        When pyvista cannot render off-screen here and the views fall back to matplotlib.
    """
    from voxsinter.measure.image.render import voxelize

    outdir = Path(outdir)
    ok, reason = pyvista_available()
    backend = "pyvista" if ok else "matplotlib"
    if not ok:
        warnings.warn(f"3-D views fall back to matplotlib: {reason}", RuntimeWarning, stacklevel=2)
    write_compact_view(green, outdir / "compact_green.png", backend=backend)
    write_compact_view(final, outdir / "compact_final.png", backend=backend)
    labels = voxelize(final, voxels, labels=True)
    write_voxel_view(labels > 0, outdir / "voxel_rve_final.png", window=final.rve, backend=backend)
    write_slices_view(labels, outdir / "voxel_slices_final.png", window=final.rve, backend=backend)
    return {"backend": backend, "reason": reason}


def write_slices_view(
    labels: np.ndarray,
    path: str | os.PathLike,
    *,
    window: ArrayLike | None = None,
    size: tuple[int, int] = (900, 800),
    backend: str | None = None,
) -> str:
    """Three orthogonal cut planes through a 3-D label (or solid) image, grains in random colours.

    Void is drawn black; each grain label gets a colour from a fixed shuffled palette so that
    neighbouring grains differ.

    Parameters
    ----------
    labels : (nz, ny, nx) ndarray of int or bool
    path : path
        PNG to write (atomically).
    window : (2, 3) array_like, optional
        The box the image spans (default the unit cube).
    size : (int, int)
        Picture size in pixels (pyvista).
    backend : {None, "pyvista", "matplotlib"}
        None picks pyvista when off-screen rendering works, else matplotlib (three mid
        sections).

    Returns
    -------
    str
        The backend used.
    """
    labels = np.asarray(labels)
    if labels.ndim != 3:
        raise ValueError(f"labels must be a 3-D image, got shape {labels.shape}")
    window = np.array([[0, 0, 0], [1, 1, 1]], float) if window is None else np.asarray(window)
    backend = _pick_backend(backend)
    # a deterministic shuffle of label values so that neighbours get distinct colours
    values = labels.astype(np.int64)
    shuffled = np.where(values > 0, (values * 2654435761) % 997 + 1, 0).astype(np.float32)
    nz, ny, nx = labels.shape
    with atomic_path(path, suffix=".png") as tmp:
        if backend == "pyvista":
            pv = _pv()
            h = (window[1] - window[0]) / np.array([nx, ny, nz])
            grid = pv.ImageData(
                dimensions=(nx + 1, ny + 1, nz + 1), spacing=tuple(h), origin=tuple(window[0])
            )
            grid.cell_data["grain"] = shuffled.ravel(order="C")
            slices = grid.slice_orthogonal(
                x=window[0][0] + 0.3 * (window[1][0] - window[0][0]),
                y=window[0][1] + 0.3 * (window[1][1] - window[0][1]),
                z=window[0][2] + 0.5 * (window[1][2] - window[0][2]),
            )
            p = _plotter(pv, size)
            p.add_mesh(
                slices,
                scalars="grain",
                cmap="tab20",
                clim=(0.5, 998),
                show_scalar_bar=False,
                below_color="black",
            )
            _finish(p, pv, window, tmp)
        else:
            _matplotlib_slices(shuffled, tmp)
    return backend


def _plotter(pv, size):
    return pv.Plotter(off_screen=True, window_size=size)


def _finish(plotter, pv, window, path):
    """Outline the window, turn the isometric camera a little (so the cut-away octant reads as a
    notch, not a cube), and write the PNG."""
    plotter.add_mesh(pv.Box(bounds=_bounds(window)), style="wireframe", color="black")
    plotter.camera_position = "iso"
    plotter.camera.azimuth = 25
    plotter.camera.elevation = 12
    plotter.screenshot(str(path))
    plotter.close()


def _pick_backend(backend):
    if backend is None:
        return "pyvista" if pyvista_available()[0] else "matplotlib"
    if backend not in ("pyvista", "matplotlib"):
        raise ValueError(f"backend must be None, 'pyvista' or 'matplotlib', got {backend!r}")
    return backend


def _bounds(w):
    return (w[0][0], w[1][0], w[0][1], w[1][1], w[0][2], w[1][2])


def _clusters(compact: Compact) -> np.ndarray:
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    from voxsinter.core.contacts import find_contacts

    c = find_contacts(compact.centers, compact.radii)
    g = coo_matrix((np.ones(len(c)), (c.i, c.j)), shape=(compact.n, compact.n))
    return connected_components(g, directed=False)[1]


def _matplotlib_spheres(centers, radii, scalars, window, path, label):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    # marker area ~ radius^2 scaled to the axes: a picture, not a measurement
    s = (radii / (window[1] - window[0]).max() * 900) ** 2
    sc = ax.scatter(
        centers[:, 0],
        centers[:, 1],
        centers[:, 2],
        s=s,
        c=scalars,
        cmap="viridis",
        depthshade=True,
        edgecolors="none",
    )
    fig.colorbar(sc, ax=ax, shrink=0.6, label=label)
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_zlabel("z")
    fig.savefig(path, dpi=110)


def _matplotlib_slices(solid, path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10, 3.6))
    axes = fig.subplots(1, 3)
    for ax, (name, sl) in zip(
        axes,
        (
            ("z", solid[solid.shape[0] // 2]),
            ("y", solid[:, solid.shape[1] // 2]),
            ("x", solid[:, :, solid.shape[2] // 2]),
        ),
    ):
        ax.imshow(
            sl,
            cmap="gray" if sl.dtype == bool else "tab20",
            origin="lower",
            interpolation="nearest",
        )
        ax.set_title(f"mid-{name} section")
        ax.set_axis_off()
    fig.savefig(path, dpi=110, bbox_inches="tight")
