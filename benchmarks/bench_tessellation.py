"""SKIZ tessellation of sections (issue 7): speed on a 512^3 RVE, and the SAF-CA maps of a
densification series with the path of their peak.

    python -m benchmarks.bench_tessellation [--quick | --tiny] [--out DIR]

1. Distance-transform backend: ``edt.edtsq`` against ``scipy.ndimage.distance_transform_edt`` on
   the 512^2 sections of the RVE, and one whole `vs.tessellate` with each (same run, medians).
   The faster one is what ``backend="auto"`` uses.
2. Target: 3 x 64 sections (every 8th plane normal to z, y and x) of a 512^3 voxel RVE of the
   ``vs.pack(14301, cv=0.24, mean_overlap=0.005)`` compact sintered isotropically to
   V_V^S = 0.90 (`vs.sinter_isotropic`), tessellated in < 30 s (`vs.tessellate_sections`).
3. Series: the same compact, non-agglomerated and agglomerated (``vs.agglomerate(n_voids=30,
   void_radius=0.05)``), sintered to V_V^S = 0.75, 0.85, 0.90, 0.95 (all radii times one factor),
   voxelised (256^3), tessellated (every 4th plane, 3 axes), mapped with one common CA range, and
   the peak path classified into the moves (a)-(e) of docs/model.md section 9.

``--quick``: 4000 spheres requested, a 256^3 RVE for the timing (3 x 32 sections), 128^3 series
images tessellated every 4th plane. Figures: tessellation_maps_{plain,agglomerated}.png,
tessellation_maps3d_{plain,agglomerated}.png, tessellation_peak_path.png,
tessellation_section.png; table: tessellation.csv.
"""

from __future__ import annotations

import os
import statistics
import sys
import time

import numpy as np

from ._common import Run, script_main

TARGET_SECONDS = 30.0
SERIES_VV = (0.75, 0.85, 0.90, 0.95)
SEED = 2005
# Voxel sections of compacts at V_V >= 0.75 have nearly all cells at SAF > 0.6: bin 0.6-1 (SAF
# bins of 0.02) so that SAF moves of the peak are resolved; cells below are counted in n_outside.
SAF_RANGE = (0.6, 1.0)


def _median_time(fn, repeats, cpu=False):
    """Median wall time of ``repeats`` calls (and median CPU time of this process if ``cpu``)."""
    times, cpus = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        times.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    if cpu:
        return statistics.median(times), statistics.median(cpus)
    return statistics.median(times)


def backend_rows(solid, repeats):
    """Time edt vs scipy on sections of ``solid`` (distance only, and a whole tessellate)."""
    from scipy import ndimage as ndi

    import voxsinter as vs

    n = solid.shape[0]
    planes = [np.ascontiguousarray(solid[k]) for k in range(n // 16, n, max(n // 4, 1))][:4]
    rows = []
    times = {}
    try:
        import edt
    except ImportError:
        edt = None
    for name in ("scipy", "edt"):
        if name == "edt" and edt is None:
            rows.append(dict(name="edt_available", value=False, unit=""))
            continue
        if name == "edt":
            dist = lambda p: edt.edtsq(p, parallel=1)  # noqa: E731
        else:
            dist = lambda p: ndi.distance_transform_edt(p)  # noqa: E731
        dist(planes[0])
        t = _median_time(lambda d=dist: [d(p) for p in planes], repeats) / len(planes)
        vs.tessellate(planes[0], backend=name)
        tt = _median_time(lambda b=name: [vs.tessellate(p, backend=b) for p in planes], repeats)
        times[name] = t
        rows.append(dict(name=f"distance_{name}_{n}x{n}", value=t * 1e3, unit="ms/section"))
        rows.append(
            dict(name=f"tessellate_{name}_{n}x{n}", value=tt / len(planes) * 1e3, unit="ms/section")
        )
    # the two backends must give identical cells
    if edt is not None:
        same = all(
            np.array_equal(
                vs.tessellate(p, backend="edt").cell_labels,
                vs.tessellate(p, backend="scipy").cell_labels,
            )
            for p in planes
        )
        rows.append(
            dict(
                name="backends_identical_cells",
                value=bool(same),
                unit="",
                target="identical",
                passed=bool(same),
            )
        )
        faster = min(times, key=times.get)
        rows.append(dict(name="faster_distance_backend", value=faster, unit=""))
    return rows


def run(ctx: Run) -> list[dict]:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    import voxsinter as vs
    from voxsinter.viz import plot

    quick = ctx.quick
    n_spheres = 4000 if quick else 14301
    n_time = 256 if quick else 512
    n_series = 128 if quick else 256
    every_series = 4
    repeats = 1 if quick else 3
    rows: list[dict] = []

    # JIT / cache load apart from run times
    t0 = time.perf_counter()
    tiny = np.ones((16, 16), bool)
    tiny[8, 8] = False
    vs.tessellate(tiny)
    rows.append(dict(name="jit_first_call", value=time.perf_counter() - t0, unit="s"))

    t0 = time.perf_counter()
    plain = vs.pack(n_spheres, cv=0.24, mean_overlap=0.005, rng=SEED)
    rows.append(dict(name="pack_time", value=time.perf_counter() - t0, unit="s"))
    rows.append(dict(name="spheres_placed", value=plain.n, unit=""))
    agg = vs.agglomerate(plain, n_voids=30, void_radius=0.05, rng=SEED + 1)
    rows.append(dict(name="spheres_agglomerated", value=agg.n, unit=""))

    # ---- target: 3 x (n/8) sections of an n^3 RVE at V_V = 0.90
    (c90,) = vs.sinter_isotropic(plain, vv=[0.90])
    t0 = time.perf_counter()
    solid = vs.voxelize(c90, n_time)
    rows.append(dict(name=f"voxelize_{n_time}", value=time.perf_counter() - t0, unit="s"))
    rows.append(dict(name=f"voxel_vv_{n_time}", value=float(solid.mean()), unit=""))
    rows += backend_rows(solid, repeats)
    load = os.getloadavg()[0]
    t_sections, cpu_sections = _median_time(
        lambda im=solid: vs.tessellate_sections(im, every=8), repeats, cpu=True
    )
    load = max(load, os.getloadavg()[0])
    cells = vs.tessellate_sections(solid, every=8)
    n_sec = len(cells.sections)
    label = f"tessellate_{n_sec}_sections_{n_time}^3"
    if n_time == 512:
        rows.append(
            dict(
                name=label,
                value=t_sections,
                unit="s",
                target=f"< {TARGET_SECONDS:g} s",
                passed=bool(t_sections < TARGET_SECONDS),
                load_average=load,
                cpu_s=cpu_sections,
            )
        )
    else:
        rows.append(
            dict(name=label, value=t_sections, unit="s", load_average=load, cpu_s=cpu_sections)
        )
    rows.append(dict(name=f"{label}_cpu", value=cpu_sections, unit="s (process CPU time)"))
    rows.append(dict(name=f"cells_{n_time}^3_vv0.90", value=cells.n, unit="cells"))
    rows.append(
        dict(
            name=f"ca_sum_equals_sa_{n_time}^3",
            value=bool(
                np.isclose(cells.total_ca, cells.section_areas[cells.section_has_pores].sum())
            ),
            unit="",
        )
    )
    sec = np.ascontiguousarray(solid[n_time // 2])
    fig = plot.plot_section_cells(
        sec, vs.tessellate(sec), title=f"z = {n_time // 2} of {n_time}^3, V_V = 0.90"
    )
    fig.savefig(ctx.file("png", "section"), dpi=110)
    del solid, cells

    # ---- series
    tables = {}
    vv_vox = {}
    for kind, compact in (("plain", plain), ("agglomerated", agg)):
        steps = vs.sinter_isotropic(compact, vv=list(SERIES_VV))
        tables[kind], vv_vox[kind] = [], []
        for target, c in zip(SERIES_VV, steps):
            img = vs.voxelize(c, n_series)
            vv_vox[kind].append(float(img.mean()))
            t0 = time.perf_counter()
            tables[kind].append(vs.tessellate_sections(img, every=every_series))
            rows.append(
                dict(
                    name=f"{kind}_vv{target:.2f}_tessellate_time",
                    value=time.perf_counter() - t0,
                    unit="s",
                )
            )
    allx = np.concatenate([np.log10(t.ca_sa) for ts in tables.values() for t in ts if t.n])
    # one common range for every map (quarter decades around all cells of both series)
    ca_range = (10 ** (np.floor(allx.min() * 4) / 4), 10 ** (np.ceil(allx.max() * 4) / 4))
    rows.append(
        dict(
            name="map_log_ca_range",
            value=f"{np.log10(ca_range[0]):.2f}..{np.log10(ca_range[1]):.2f}",
            unit="log10(CA/SA)",
        )
    )
    paths = {}
    for kind in tables:
        maps = [
            vs.saf_ca_map(t, bins=(20, 20), ca_range=ca_range, saf_range=SAF_RANGE, vv=v)
            for t, v in zip(tables[kind], vv_vox[kind])
        ]
        path = vs.peak_path(maps)
        paths[kind] = (path, maps)
        for target, m, t in zip(SERIES_VV, maps, tables[kind]):
            pk = m.peak_smoothed or (float("nan"), float("nan"))
            rows.append(
                dict(
                    name=f"{kind}_vv{target:.2f}_cells",
                    value=t.n,
                    unit="cells",
                    voxel_vv=m.vv,
                    outside_saf_range=m.n_outside,
                    peak_log_ca_sa=pk[0],
                    peak_saf=pk[1],
                    raw_peak_log_ca_sa=(m.peak or pk)[0],
                    raw_peak_saf=(m.peak or pk)[1],
                )
            )
        rows.append(
            dict(
                name=f"{kind}_peak_moves",
                value=" ".join(path.moves),
                unit="",
                directions=" ".join(path.directions),
            )
        )
        fig = Figure(figsize=(16, 4), layout="constrained")
        axes = fig.subplots(1, len(maps))
        for ax, m in zip(axes, maps):
            plot.plot_saf_ca_map(m, ax=ax, log_counts=False)
        fig.suptitle(f"SAF vs CA maps, {kind} compact ({n_series}^3, every {every_series})")
        fig.savefig(ctx.file("png", f"maps_{kind}"), dpi=100)
        fig = Figure(figsize=(18, 4.5), layout="constrained")
        for k, m in enumerate(maps):
            plot.plot_saf_ca_map_3d(m, ax=fig.add_subplot(1, len(maps), k + 1, projection="3d"))
        fig.savefig(ctx.file("png", f"maps3d_{kind}"), dpi=90)
    fig = Figure(figsize=(11, 4.5), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, (kind, (path, maps)) in zip(axes, paths.items()):
        plot.plot_peak_path(path, maps, ax=ax, title=f"{kind}: " + " ".join(path.moves))
    fig.savefig(ctx.file("png", "peak_path"), dpi=110)

    ctx.write_csv(rows)
    _print(rows)
    for kind, (path, _) in paths.items():
        print(f"{kind} peak path:")
        for line in path.describe():
            print("   ", line)
    return rows


def _print(rows):
    print(f"{'name':44s} {'value':>14s} unit")
    for r in rows:
        v = r["value"]
        v = f"{v:.4g}" if isinstance(v, float) else str(v)
        extra = f"  [{r['target']}: {'pass' if r['passed'] else 'FAIL'}]" if "target" in r else ""
        print(f"{r['name']:44s} {v:>14s} {r['unit']}{extra}")


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
