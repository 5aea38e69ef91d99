"""Voxel RVE and image stereology (issue 4): error against run time, voxelize speed, and
side-by-side runs with PoreSpy and scikit-image marching cubes.

    python -m benchmarks.bench_voxels [--quick | --tiny] [--out DIR]

The compact is ``vs.pack(14301, cv=0.24, mean_overlap=0.005, rng=1)`` (the RVE of
bench_exact; ``--quick``: 3000 requested and 128^3 only). The reference values are the exact
sphere geometry (``sphere_measures(method="exact")``). Rows:

1. Error against seconds: voxel estimates (voxelize labels + image_measures, 13 directions and
   "iur") at 64, 128, 256, 512 voxels per side, next to sphere Monte Carlo ("mc") and scrambled
   Sobol ("qmc") at several point budgets; ``voxels_error.png`` is the log-log plot.
2. voxelize 512^3 bool (target < 3 s) and labels (target < 5 s): median of 3 after a warm-up;
   the JIT/cache-load time is the first call on a tiny compact, reported apart.
3. PoreSpy ``generators.spheres_from_coords`` on the same spheres (voxel units: it rounds centres
   and radii to whole voxels) - time ratio and voxel agreement.
4. scikit-image marching cubes (level 0.5 on the bool solid, ``mesh_surface_area``) for S_V^SV:
   accuracy and time, next to the 13-direction line count on the same image.

Writes voxels.csv and voxels_error.png.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from ._common import Run, script_main, timed

FIELDS = ("vv", "sv_sv", "sv_ss")


def _row(name, value, unit, **extra):
    row = {"name": name, "value": float(value), "unit": unit, "target": "", "passed": ""}
    row.update(extra)
    return row


def _errors(m, exact):
    return {
        "vv": abs(m.vv - exact.vv),
        "sv_sv": abs(m.sv_sv / exact.sv_sv - 1),
        "sv_ss": abs(m.sv_ss / exact.sv_ss - 1) if exact.sv_ss > 0 else math.nan,
    }


def _quiet_measures(image, **kw):
    import warnings

    import voxsinter as vs

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", vs.UnderResolvedWarning)
        return vs.image_measures(image, **kw)


def porespy_spheres(compact, n):
    """PoreSpy's rendering of the spheres meeting the RVE on an n^3 grid, aligned to ours.

    PoreSpy places a sphere at integer voxel (round(X), round(Y), round(Z)) with integer radius
    round(R) (in voxels) and crops the result to the solid's bounding box; we shift coordinates
    so that all are positive, then undo the crop (its offset is the smallest round(c) - round(r)).
    """
    import porespy as ps

    w = compact.rve
    h = (w[1] - w[0]) / n
    if not np.allclose(h, h[0]):
        raise ValueError("porespy_spheres needs a cubic RVE")
    keep = compact.meets(w)
    c = (compact.centers[keep] - w[0]) / h - 0.5  # voxel index coordinates (x, y, z)
    h = float(h[0])  # a cubic grid of a cubic window
    r = compact.radii[keep] / h
    pad = math.ceil(r.max()) + 2
    c = c + pad
    t0 = time.perf_counter()
    im = ps.generators.spheres_from_coords(
        {"X": c[:, 0], "Y": c[:, 1], "Z": c[:, 2], "R": r}, mode="extended"
    )
    seconds = time.perf_counter() - t0
    ri = np.around(r).astype(int)
    lo = np.maximum(np.min(np.around(c).astype(int) - ri[:, None], axis=0), 0)
    full = np.zeros(np.asarray(im.shape) + lo + 2 * pad, bool)
    full[lo[0] : lo[0] + im.shape[0], lo[1] : lo[1] + im.shape[1], lo[2] : lo[2] + im.shape[2]] = im
    cut = full[pad : pad + n, pad : pad + n, pad : pad + n]
    return np.ascontiguousarray(cut.transpose(2, 1, 0)), seconds  # (x, y, z) -> (z, y, x)


def _rounded_like_porespy(compact, n):
    import voxsinter as vs

    w = compact.rve
    h = float((w[1, 0] - w[0, 0]) / n)
    keep = compact.meets(w)
    c = np.around((compact.centers[keep] - w[0]) / h - 0.5)
    r = np.maximum(np.around(compact.radii[keep] / h), 1e-6)
    return vs.Compact(w[0] + (c + 0.5) * h, r * h, box=compact.box, rve=w)


def marching_cubes_sv(solid, h):
    """S_V^SV from the marching-cubes surface (level 0.5) per volume of the voxel-centre hull."""
    from skimage.measure import marching_cubes, mesh_surface_area

    verts, faces, _, _ = marching_cubes(solid.view(np.uint8), level=0.5, spacing=(h, h, h))
    area = mesh_surface_area(verts, faces)
    return area / ((np.asarray(solid.shape) - 1).prod() * h**3)


def run(ctx: Run) -> list[dict]:
    import voxsinter as vs

    quick = ctx.quick
    rows: list[dict] = []
    n_req = 3000 if quick else 14301
    t0 = time.perf_counter()
    compact = vs.pack(n_req, cv=0.24, mean_overlap=0.005, rng=1)
    t_pack = time.perf_counter() - t0
    n_rve = int(np.count_nonzero(compact.meets()))
    rows.append(
        _row("compact_spheres", compact.n, "spheres", requested=n_req, in_rve=n_rve, seconds=t_pack)
    )
    exact = vs.sphere_measures(compact, method="exact")
    for f in FIELDS:
        rows.append(_row(f"exact_{f}", getattr(exact, f), "1/RVE" if f != "vv" else "1"))

    # JIT / cache load, apart from run time
    tiny = vs.Compact([[0.6, 0.6, 0.6]], [0.2])
    t0 = time.perf_counter()
    for lab in (False, True):
        _quiet_measures(vs.voxelize(tiny, 8, labels=lab), directions=13)
        _quiet_measures(vs.voxelize(tiny, 8, labels=lab), directions="iur", n_lines=100)
    for method in ("mc", "qmc"):
        vs.sphere_measures(tiny, method=method, n_points=10**4, rng=0)
    rows.append(_row("jit_load_seconds", time.perf_counter() - t0, "s"))
    rows.append(_row("load_average_1min", os.getloadavg()[0], "runnable tasks (2 cores)"))

    # 1. error against run time
    series = {}
    sizes = (128,) if quick else (64, 128, 256, 512)
    for n in sizes:
        t_vox, _, lab = timed(vs.voxelize, compact, n, labels=True, repeats=1)
        sp = 1.0 / n
        for d in (13, "iur"):
            t_m, _, m = timed(_quiet_measures, lab, spacing=sp, directions=d, rng=0, repeats=1)
            err = _errors(m, exact)
            key = f"voxels-{d}"
            series.setdefault(key, []).append((t_vox + t_m, err))
            for f in FIELDS:
                rows.append(
                    _row(
                        f"{key}_{n}_{f}_error",
                        err[f],
                        "abs" if f == "vv" else "rel",
                        method=key,
                        resolution=n,
                        seconds=t_vox + t_m,
                        estimate=getattr(m, f),
                        std_error=getattr(m, f + "_err"),
                    )
                )
        del lab
    budgets = (10**4, 10**5) if quick else (10**4, 10**5, 10**6, 10**7)
    for method in ("mc", "qmc"):
        for npts in budgets:
            t0 = time.perf_counter()
            m = vs.sphere_measures(compact, method=method, n_points=npts, rng=0)
            t = time.perf_counter() - t0
            err = _errors(m, exact)
            series.setdefault(method, []).append((t, err))
            for f in FIELDS:
                rows.append(
                    _row(
                        f"{method}_{npts}_{f}_error",
                        err[f],
                        "abs" if f == "vv" else "rel",
                        method=method,
                        n_points=npts,
                        seconds=t,
                        estimate=getattr(m, f),
                        std_error=getattr(m, f + "_err"),
                    )
                )

    # 2. voxelize speed (512^3 targets; quick: 128^3, no target)
    n = 128 if quick else 512
    for lab, target in ((False, 3.0), (True, 5.0)):
        med, first, _ = timed(vs.voxelize, compact, n, labels=lab, repeats=3)
        kind = "labels" if lab else "bool"
        row = _row(f"voxelize_{n}_{kind}_seconds", med, "s", first_call=first)
        if not quick:
            row.update(target=f"< {target:g} s", passed=bool(med < target))
        rows.append(row)

    # 3. PoreSpy on the same spheres, same grid
    solid = vs.voxelize(compact, n)
    t_ours, _, _ = timed(vs.voxelize, compact, n, repeats=1)
    try:
        porespy_spheres(compact, 32)  # warm PoreSpy's numba first
        ps_img, t_ps = porespy_spheres(compact, n)
        agree = float(np.mean(ps_img == solid))
        # alignment check: agreement after a one-voxel shift along each axis must be lower
        shifted = max(
            float(np.mean(np.roll(ps_img, s, axis=a)[2:-2, 2:-2, 2:-2] == solid[2:-2, 2:-2, 2:-2]))
            for a in range(3)
            for s in (-1, 1)
        )
        rows.append(_row(f"porespy_{n}_seconds", t_ps, "s"))
        rows.append(_row(f"porespy_{n}_time_ratio", t_ps / t_ours, "x (porespy / ours)"))
        rows.append(
            _row(f"porespy_{n}_voxel_agreement", agree, "fraction", best_one_voxel_shift=shifted)
        )
        rows.append(_row(f"porespy_{n}_vv_minus_exact", ps_img.mean() - exact.vv, "abs"))
        # the same spheres rounded as PoreSpy rounds them (centres to voxel centres, radii to
        # whole voxels), rendered by voxelize: what is left is the inclusion rule (PoreSpy
        # includes distance == R, voxelize does not)
        rounded = _rounded_like_porespy(compact, n)
        agree_r = float(np.mean(vs.voxelize(rounded, n) == ps_img))
        rows.append(_row(f"porespy_{n}_voxel_agreement_rounded_spheres", agree_r, "fraction"))
        del ps_img
    except ImportError:
        rows.append(_row("porespy_missing", math.nan, "pip install porespy"))

    # 4. marching cubes vs line counts for S_V^SV on the same solid
    n_mc = 128 if quick else 256
    solid = vs.voxelize(compact, n_mc)
    t_mc, _, sv_mc = timed(marching_cubes_sv, solid, 1.0 / n_mc, repeats=1)
    t_l, _, m13 = timed(_quiet_measures, solid, spacing=1.0 / n_mc, directions=13, repeats=1)
    rows.append(
        _row(
            f"marching_cubes_{n_mc}_sv_sv_error",
            abs(sv_mc / exact.sv_sv - 1),
            "rel",
            seconds=t_mc,
            estimate=sv_mc,
        )
    )
    rows.append(
        _row(
            f"lines13_{n_mc}_sv_sv_error",
            abs(m13.sv_sv / exact.sv_sv - 1),
            "rel",
            seconds=t_l,
            estimate=m13.sv_sv,
        )
    )

    ctx.write_csv(rows)
    _plot(series, quick, ctx.file("png", "error"))
    _print(rows)
    return rows


def _plot(series, quick, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    marks = {"voxels-13": "s-", "voxels-iur": "D-", "mc": "o--", "qmc": "^--"}
    for ax, f in zip(axes, FIELDS):
        for key, pts in series.items():
            t = [p[0] for p in pts]
            e = [max(p[1][f], 1e-9) for p in pts]
            ax.loglog(t, e, marks.get(key, "x-"), label=key)
        ax.set_xlabel("seconds")
        ax.set_ylabel(
            {"vv": "|V_V error|", "sv_sv": "|S_V^SV rel. error|", "sv_ss": "|S_V^SS rel. error|"}[f]
        )
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend()
    fig.suptitle(
        "voxel stereology vs sphere Monte Carlo, error against run time"
        + (" (quick)" if quick else "")
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _print(rows):
    print(f"{'name':44s} {'value':>12s} {'unit':18s} {'seconds':>9s} target")
    for r in rows:
        s = r.get("seconds", "")
        s = f"{s:9.3f}" if isinstance(s, float) else f"{s!s:>9s}"
        print(f"{r['name']:44s} {r['value']:12.5g} {r['unit']:18s} {s} {r['target']} {r['passed']}")


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
