"""Benchmark: exact topology of compacts (Betti numbers, closed pores), image estimates against
it, and where the pores close (issue 26).

    python -m benchmarks.bench_topology [--quick | --tiny] [--out DIR]

1. Time of ``vs.sphere_topology`` (weighted alpha complex, Betti numbers, void components and
   closed-pore volumes; the spanning test timed apart) against n: the default compact
   (``vs.pack(14301, cv=0.24, mean_overlap=0.005)``) and 100,000 requested spheres, isotropically
   sintered to V_V^S 0.90. Targets: 14,301 under 5 s, 100,000 under 60 s.
2. The table V_V^S against b0, b1, b2, chi, closed and open porosity and spanning on the default
   compact at 0.80, 0.85, 0.90, 0.95, 0.98.
3. Image estimates against exact against R/h: the whole compact (a smaller one, 3,000
   requested; quick 400) voxelized with a void margin at R/h 3 .. 12 (R the mean radius), Euler
   numbers of both connectivity pairs and closed pores of both void connectivities, against
   the exact chi and b2, at V_V^S 0.85 and 0.95; the error's rate from a log-log fit.
4. Pore closure (``vs.pore_closure``): V_V^S where the closed porosity reaches half the
   porosity, and where the void stops spanning the RVE, over 6 realizations of the default
   compact (seeds 0-5): mean and seed-to-seed standard deviation. Published value for the
   grain-consolidation model (uniform growth of the spheres of a dense random packing): the
   pore space was reported to stop percolating near porosity 0.03 (Roberts and Schwartz,
   Phys. Rev. B 31, 5990, 1985, as recalled; we could not check the number against the paper
   with the tools at hand, so it is quoted as unverified).

Measured (results/topology.csv, 2026-12-19; the timing rows at load average 3 on the 2 cores,
beside two LPR benchmark runs; the other rows are not timings):

* time at V_V^S 0.90, CPU (the work is single-threaded, so this is its wall time on an idle
  machine): 3.97 s for 13,857 spheres (target 5 s: pass; 5.7 s wall at load 3), 26.3 s for
  98,351 (target 60 s: pass; 37 s wall); void_spanning 1.7 s and 14.6 s more. The round before
  measured 12.4 s and 61.2 s wall at load 9-11, with a slower walk over gudhi's simplices and
  void_spanning in "safe" precision (15.7 s and 67.3 s);
* default compact, seed 0 (13,857 spheres): b0 = 1 at every state; b1 35,937 / 23,875 /
  14,129 / 4,059 / 445, b2 0 / 552 / 2,323 / 4,358 / 5,632, chi -35,936 / -23,322 / -11,805 /
  300 / 5,188 at V_V^S 0.80 / 0.85 / 0.90 / 0.95 / 0.98; closed porosity 0 / 1.3e-4 / 7.2e-5 /
  1.5e-3 / 1.78e-2 of 0.20 / 0.15 / 0.10 / 0.05 / 0.02; the void spans the RVE up to 0.95, not
  at 0.98;
* images (3,000 requested, whole compact): |chi_6_26 - chi| falls as (R/h)^-0.84 (V_V 0.85) and
  (R/h)^-0.70 (0.95) over R/h 3-12; chi_26_6 and the closed-pore counts do not converge;
* pore closure (vv_tol 1e-3), 6 realizations (seeds 0-5): closed porosity = porosity / 2 at
  V_V^S 0.9710 +- 0.0006 (seed-to-seed std; porosity 0.0290), the void stops spanning the RVE
  at 0.9700 +- 0.0012 (porosity 0.0300); per seed 0.9709 0.9716 0.9710 0.9699 0.9712 0.9715
  and 0.9709 0.9691 0.9710 0.9686 0.9712 0.9690. The unverified published value for the
  grain-consolidation model, pore percolation near porosity 0.03, agrees.

``--quick``: 3,000 spheres for 1, 2 and 4 (2 realizations), the 400-sphere compact for 3, R/h up
to 12; ``--tiny``: 1,000 spheres, 1 realization, R/h 3 and 6.
"""

from __future__ import annotations

import os
import sys
import time

import numpy as np

from ._common import Run, print_rows, script_main

DEFAULT_N = 14301
TABLE_VV = (0.80, 0.85, 0.90, 0.95, 0.98)
TARGETS_S = {14301: 5.0, 100000: 60.0}


def _sizes(ctx: Run) -> dict:
    if ctx.tiny:
        return dict(n=(1000,), table_n=1000, img_n=400, rh=(3, 6), seeds=(0,), n_points=2**14)
    if ctx.quick:
        return dict(
            n=(3000,), table_n=3000, img_n=400, rh=(3, 4, 6, 8, 12), seeds=(0, 1), n_points=2**15
        )
    return dict(
        n=(DEFAULT_N, 100000),
        table_n=DEFAULT_N,
        img_n=3000,
        rh=(3, 4, 6, 8, 12),
        seeds=tuple(range(6)),
        n_points=2**16,
    )


def _pack(n, seed):
    import voxsinter as vs

    return vs.pack(n, cv=0.24, mean_overlap=0.005, rng=seed)


def run(ctx: Run) -> list[dict]:
    import matplotlib.pyplot as plt

    import voxsinter as vs

    sz = _sizes(ctx)
    rows: list[dict] = []
    greens: dict[tuple[int, int], vs.Compact] = {}

    def green(n, seed):
        if (n, seed) not in greens:
            t0 = time.perf_counter()
            greens[(n, seed)] = _pack(n, seed)
            print(f"packed {n} (seed {seed}) in {time.perf_counter() - t0:.1f} s", flush=True)
        return greens[(n, seed)]

    # ---- 1. time against n --------------------------------------------------------------
    vs.sphere_topology(vs.simple_cubic(0.8), spanning=False)  # compile the numba kernel
    for n in sz["n"]:
        c = vs.sinter_isotropic(green(n, 0), vv=[0.90])[0]
        load = os.getloadavg()[0]
        w0, c0 = time.perf_counter(), time.process_time()
        t = vs.sphere_topology(c, spanning=False)
        dt, dt_cpu = time.perf_counter() - w0, time.process_time() - c0
        w0, c0 = time.perf_counter(), time.process_time()
        vs.void_spanning(c)
        ds, ds_cpu = time.perf_counter() - w0, time.process_time() - c0
        target = TARGETS_S.get(n)
        # the work is single-threaded (gudhi, numpy): its CPU time is its wall time on an idle
        # machine, and it stays so on a shared one, where the wall time does not
        row = dict(
            name=f"sphere_topology, {n} requested ({c.n} spheres), V_V 0.90, CPU time",
            value=dt_cpu,
            unit="s",
            wall_s=dt,
            load=load,
            b0=t.b0,
            b1=t.b1,
            b2=t.b2,
        )
        if target is not None:
            row.update(target=f"< {target:g} s", passed=bool(dt_cpu < target))
        rows.append(row)
        rows.append(
            dict(
                name=f"void_spanning, {n} requested, V_V 0.90, CPU time",
                value=ds_cpu,
                unit="s",
                wall_s=ds,
                load=load,
            )
        )

    ctx.write_csv(rows)  # every part is saved as it completes
    print_rows(rows)

    # ---- 2. the table on the default compact ----------------------------------------------
    c0 = green(sz["table_n"], 0)
    table = []
    for vv, c in zip(TABLE_VV, vs.sinter_isotropic(c0, vv=list(TABLE_VV))):
        t = vs.sphere_topology(c, n_points=sz["n_points"] * 4)
        table.append((vv, t))
        rows.append(
            dict(
                name=f"table {sz['table_n']}: V_V {vv:.2f}",
                value=float(t.euler),
                unit="chi",
                b0=t.b0,
                b1=t.b1,
                b2=t.b2,
                porosity=t.porosity,
                closed_porosity=t.closed_porosity,
                closed_porosity_err=t.closed_porosity_err,
                open_porosity=t.open_porosity,
                euler_density=t.euler_density,
                closed_pore_density=t.closed_pore_density,
                spans="".join("xyz"[k] for k in range(3) if t.spans[k]) or "-",
            )
        )

    ctx.write_csv(rows)
    print_rows(rows[-len(TABLE_VV) :])

    # ---- 3. image estimates against R/h ---------------------------------------------------
    ci = green(sz["img_n"], 0)
    img_rows = []
    for vv, c in zip((0.85, 0.95), vs.sinter_isotropic(ci, vv=[0.85, 0.95])):
        ex = vs.sphere_topology(c, spanning=False, n_points=sz["n_points"])
        r = float(c.radii.mean())
        pad = 1.05 * float(c.radii.max())
        win = np.array([c.box[0] - pad, c.box[1] + pad])
        for rh in sz["rh"]:
            img = vs.voxelize(c, window=win, pixels_per_radius=rh)
            it = vs.image_topology(img, spacing=r / rh, radius=r)
            rec = dict(
                vv=vv,
                rh=rh,
                chi_exact=ex.euler,
                b2_exact=ex.b2,
                chi_26_6=it.euler_26_6,
                chi_6_26=it.euler_6_26,
                pores_6=it.closed_pores_6,
                pores_26=it.closed_pores_26,
            )
            img_rows.append(rec)
            for key in ("chi_26_6", "chi_6_26"):
                rows.append(
                    dict(
                        name=f"image {sz['img_n']}, V_V {vv:.2f}, R/h {rh}: {key} rel. error",
                        value=(rec[key] - ex.euler) / abs(ex.euler),
                        unit="",
                        summary=False,
                        exact=ex.euler,
                        image=rec[key],
                    )
                )
            for key in ("pores_6", "pores_26"):
                rows.append(
                    dict(
                        name=f"image {sz['img_n']}, V_V {vv:.2f}, R/h {rh}: {key} / b2",
                        value=rec[key] / max(ex.b2, 1),
                        unit="",
                        summary=False,
                        exact=ex.b2,
                        image=rec[key],
                    )
                )
        sel = [x for x in img_rows if x["vv"] == vv]
        rh_ = np.array([x["rh"] for x in sel], float)
        err = np.array([abs(x["chi_6_26"] - x["chi_exact"]) for x in sel], float)
        ok = err > 0
        if ok.sum() >= 2:
            slope = float(np.polyfit(np.log(rh_[ok]), np.log(err[ok]), 1)[0])
            rows.append(
                dict(
                    name=f"image, V_V {vv:.2f}: |chi_6_26 - chi| ~ (R/h)^p, p",
                    value=slope,
                    unit="",
                )
            )

    ctx.write_csv(rows)

    # ---- 4. pore closure over realizations ------------------------------------------------
    half, stop = [], []
    for seed in sz["seeds"]:
        t0 = time.perf_counter()
        pc = vs.pore_closure(
            green(sz["table_n"], seed), vv_tol=1e-3, n_points=sz["n_points"], rng=seed
        )
        print(
            f"pore closure seed {seed}: half closed at V_V {pc.vv_closed_half}, stops spanning "
            f"at {pc.vv_stop_spanning} ({pc.evaluations} states, "
            f"{time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
        if pc.vv_closed_half is not None:
            half.append(pc.vv_closed_half)
        if pc.vv_stop_spanning is not None:
            stop.append(pc.vv_stop_spanning)
        rows.append(
            dict(
                name=f"pore closure, seed {seed}",
                value=pc.vv_closed_half if pc.vv_closed_half is not None else float("nan"),
                unit="V_V",
                summary=False,
                vv_stop_spanning=pc.vv_stop_spanning,
                states=pc.evaluations,
            )
        )
        ctx.write_csv(rows)
    for label, vals in (("closed porosity = porosity / 2", half), ("void stops spanning", stop)):
        if vals:
            a = np.array(vals)
            rows.append(
                dict(
                    name=f"pore closure ({label}), V_V^S mean of {len(a)}",
                    value=float(a.mean()),
                    unit="V_V",
                    std=float(a.std(ddof=1)) if len(a) > 1 else 0.0,
                    porosity=float(1 - a.mean()),
                    values=" ".join(f"{v:.4f}" for v in a),
                )
            )
    rows.append(
        dict(
            name="published: grain consolidation pore percolation porosity (unverified)",
            value=0.03,
            unit="porosity",
            summary=True,
        )
    )

    # ---- figures ------------------------------------------------------------------------
    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    vv = [v for v, _ in table]
    ax[0].plot(vv, [t.porosity for _, t in table], "k-o", label="porosity")
    ax[0].errorbar(
        vv,
        [t.closed_porosity for _, t in table],
        yerr=[2 * t.closed_porosity_err for _, t in table],
        fmt="r-s",
        label="closed",
    )
    ax[0].plot(vv, [t.open_porosity for _, t in table], "b-^", label="open")
    ax[0].set(xlabel="V_V^S", ylabel="porosity (RVE)", title="open and closed porosity")
    ax[0].legend()
    for key, m in (("b1", "o"), ("b2", "s")):
        ax[1].plot(vv, [getattr(t, key) for _, t in table], marker=m, label=key)
    ax[1].set(xlabel="V_V^S", ylabel="count (whole compact)", yscale="log", title="Betti numbers")
    ax[1].legend()
    fig.tight_layout()
    fig.savefig(ctx.file("png"), dpi=120)
    plt.close(fig)
    if img_rows:
        fig, ax = plt.subplots(figsize=(5, 4))
        for vv in (0.85, 0.95):
            sel = [x for x in img_rows if x["vv"] == vv]
            rh = [x["rh"] for x in sel]
            for key, m in (("chi_26_6", "o"), ("chi_6_26", "s")):
                e = [abs(x[key] - x["chi_exact"]) / max(abs(x["chi_exact"]), 1) for x in sel]
                ax.loglog(rh, e, marker=m, label=f"{key}, V_V {vv}")
        ax.set(xlabel="R/h", ylabel="|chi_image - chi| / |chi|", title="voxel Euler number")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(ctx.file("png", "images"), dpi=120)
        plt.close(fig)
    ctx.write_csv(rows)
    print_rows(rows)
    return rows


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
