"""LPR against isotropic sintering: Sbar_SS vs V_V^S paths, green to 0.95 (issue 6).

    python -m benchmarks.bench_lpr_paths [--quick | --tiny] [--out DIR] [--reanalyse]

The reference study could not ask whether rearrangement changes how agglomerated compacts
densify (800 particles at most). Here, on one green compact of about 5,000 spheres (``vs.pack``,
CV 0.24, 0.5% overlap, box 1.4, RVE [0.3, 1.1]^3, which stays more than a particle radius inside
the compact's outer surface while it shrinks) and on the same compact with agglomerate voids
(``vs.agglomerate``, 25 voids of radius 0.08, about 7% of the particles removed):

* four LPR runs from green to V_V^S = 0.95 (mu_n = 0.1, mu_t = 0.01 and 0.1, v0 = "size",
  max_move = 0.05, exact sphere measures of the fixed RVE at every step), each timed
  (target: under 10 minutes each);
* the isotropic (radius growth) paths of the same two compacts, and of five more seeds of each,
  whose spread at equal V_V^S is the realisation error bar of a path (exact measures have no
  sampling error);
* the departure of every LPR path from the isotropic one of its compact, at V_V^S 0.70..0.95,
  against that error bar;
* the paired departure: LPR (mu_t = 0.01) and isotropic paths of the same compact for all six
  seeds, mean and seed-to-seed std of Sbar_SS(LPR) - Sbar_SS(iso) and its t statistic. Most of
  a path's seed-to-seed spread is shared by both models on the same compact, so this is the
  error bar that tells whether LPR departs (computed by
  ``voxsinter.core.statistics.paired_differences``, as for the paired table of an ensemble
  scene: the seeds are the realizations, the paths interpolated at each grid V_V^S the rows);
* a step-size check on a 1,500-sphere compact: the path at max_move 0.05 against max_move 0.025
  (largest Sbar_SS difference at equal V_V^S), so the 5,000-sphere paths are known to be
  converged in dt.

Measured (results/lpr_paths.csv, 2026-12-25, ``vs.pack``'s drop and roll; AMD EPYC, one core,
the other busy): all four runs reach 0.95, in 100-142 s (the ten more seeds' 92-268 s). Paired
departure over 6 seeds: agglomerated -0.0066 (0.70), -0.0164 (0.80), -0.0234 (0.90), t -2.2 to
-2.5 from 0.70 to 0.90, +0.0015 at 0.95; plain +0.0001 to -0.0017, |t| <= 1.1. mu_t 0.01 and
0.1 differ by < 0.0005 (249 / 249 and 359 / 357 steps). dt check (1,482 spheres): 1.1e-5. The
paired rows equal those of bench_lpr_agglomeration ``--voids 25,0`` on the same compacts to
every printed digit.

Measured (results/lpr_paths_mc.csv, 2026-12-13, on compacts of ``--packer mc``, the potential
Monte Carlo that was ``vs.pack``'s default until 2026-12-16; isotropic paths re-read by PCHIP with
``--reanalyse`` on 2026-12-25): all four runs reach 0.95, in 205-335 s. Paired departure over 6
seeds: agglomerated -0.008 (0.70), -0.020 (0.80), -0.029 (0.90), t -2.7 to -3.4 from 0.70 to 0.90
(5 degrees of freedom), back to -0.004 at 0.95: LPR fills the voids with less grain boundary than
isotropic shrinkage. Plain: -0.001 to -0.0025, within 0.88 sigma of the isotropic path's spread
(small but systematic: t -3.9 at 0.80), a tenth of the agglomerated departure. mu_t 0.01 and 0.1
differ by < 0.0003. dt check: 1.7e-5. (With the RVE [0.2, 1.2]^3 and a bounding-box stop, the
agglomerated runs had peaked at 0.909: the compact's looser surface layer entered the RVE.)

Writes lpr_paths.csv (summary rows), lpr_paths_curves.csv (every path) and lpr_paths.png (the
six paths in one figure); with ``--packer mc``, lpr_paths_mc*. ``--reanalyse`` refuses stored
paths that did not start from the compacts packed here (their green V_V^S must match).
``--quick``: 400 spheres, paths to 0.75, a 300-sphere dt check (in benchmarks/results/quick/);
``--tiny``: 150 spheres, paths to 0.70.
"""

from __future__ import annotations

import dataclasses
import sys
import time

import numpy as np

from ._common import Run, context, headless, parser, print_rows

TARGET_SECONDS = 600.0
MU_N = 0.1
MU_TS = (0.01, 0.1)
MAX_MOVE = 0.05
# The RVE: 0.8 wide in the 1.4 box. The agglomerated compacts shrink by about 17% linearly on
# the way to 0.95, and the RVE must stay a mean radius inside the compact's outer surface.
RVE = np.array([[0.3, 0.3, 0.3], [1.1, 1.1, 1.1]])


def _pack(n_wanted, seed, method="roll"):
    """About ``n_wanted`` spheres placed in the 1.4 box by ``vs.pack(method=method)`` (one pilot
    run sets the request)."""
    import voxsinter as vs

    kw = dict(box=1.4, cv=0.24, mean_overlap=0.005, rng=seed, method=method)
    c = vs.pack(n_wanted, **kw)
    if abs(c.n - n_wanted) > 0.01 * n_wanted:
        c = vs.pack(round(n_wanted**2 / c.n), **kw)
    return c.replace(rve=RVE)


def _agglomerated(c, seed):
    import voxsinter as vs

    return vs.agglomerate(c, n_voids=25, void_radius=0.08, rng=100 + seed)


def _iso_path(c, until):
    """(vv, Sbar_SS) of the isotropic radius-growth path (exact measures), green first."""
    import voxsinter as vs

    g = vs.sphere_measures(c, method="exact")
    cu = vs.densification_curve(c, vv=np.linspace(g.vv, until, 25)[1:], method="exact")
    vv = np.r_[g.vv, cu.column("spheres_vv")]
    sss = np.r_[g.sss, cu.column("spheres_sss")]
    return vv, sss


def _lpr_path(c, mu_t, until, max_move):
    """(vv, Sbar_SS, seconds, steps, status, solve seconds) of one LPR run."""
    import voxsinter as vs

    t0 = time.perf_counter()
    run = vs.sinter_lpr(
        c, mu_n=MU_N, mu_t=mu_t, until_vv=until, max_move=max_move, vv_method="exact", rng=0
    )
    sec = time.perf_counter() - t0
    vv = np.array([s.vv for s in run.states])
    sss = np.array([s.measures.sss for s in run.states])
    solve = sum(s.solve.seconds for s in run.states if s.solve is not None)
    return vv, sss, sec, run.last.step, run.status, solve


def _at(vv, y, grid):
    """y interpolated at grid values of V_V^S (vv made non-decreasing first): for LPR paths,
    which hold a state every step (V_V^S 0.001 apart or less)."""
    return np.interp(grid, np.maximum.accumulate(vv), y)


def _iso_at(vv, y, grid):
    """y of an isotropic path (about 25 nodes of exact measures) at grid values of V_V^S.

    By monotone cubic (PCHIP) interpolation, not linear: Sbar_SS is convex in V_V^S, and between
    nodes 0.015 apart a chord overstates it. Measured against the path evaluated at the grid
    itself (5,000 spheres, plain and agglomerated, seeds 1-2): linear overstated it by 0.4e-4 to
    5.1e-4 (largest at 0.90), PCHIP erred by at most 3.3e-5. Grid values outside the nodes take
    the end nodes' values, as with np.interp.
    """
    from scipy.interpolate import PchipInterpolator

    vv, y = np.asarray(vv, dtype=float), np.asarray(y, dtype=float)
    keep = np.r_[True, np.diff(vv) > 0]  # PCHIP needs strictly increasing nodes
    vv, y = vv[keep], y[keep]
    if len(vv) < 2:
        return np.interp(grid, vv, y)
    return PchipInterpolator(vv, y)(np.clip(grid, vv[0], vv[-1]))


def departure(lpr, iso, grid):
    """Sbar_SS(LPR) - Sbar_SS(iso) at grid values of V_V^S; each path an (m, 2) array of
    (V_V^S, Sbar_SS), the LPR one read as :func:`_at`, the isotropic one as :func:`_iso_at`."""
    lpr, iso = np.asarray(lpr, dtype=float), np.asarray(iso, dtype=float)
    return _at(lpr[:, 0], lpr[:, 1], grid) - _iso_at(iso[:, 0], iso[:, 1], grid)


def _compare(rows, label, vv, sss, iso, sigma, grid):
    """Rows comparing one LPR path with the isotropic one, on the grid points it reached."""
    reached = float(np.max(vv))
    rows.append(dict(name=f"{label}: V_V^S reached", value=reached, unit="V_V^S"))
    on = grid <= reached + 1e-9
    if not on.any():
        return
    d = departure(np.column_stack([vv, sss]), np.column_stack(iso), grid[on])
    z = d / np.maximum(sigma[on], 1e-12)
    for g, dg, zg in zip(grid[on], d, z):
        rows.append(
            dict(
                name=f"{label}: Sbar_SS(LPR) - Sbar_SS(iso) at V_V^S {g:.2f}",
                value=float(dg),
                unit="",
                sigma=float(zg),
                summary=False,
            )
        )
    k = int(np.argmax(np.abs(d)))
    rows.append(
        dict(
            name=f"{label}: Sbar_SS(LPR) - Sbar_SS(iso), mean over V_V^S "
            f"{grid[0]:.2f}..{grid[on][-1]:.2f}",
            value=float(d.mean()),
            unit="",
        )
    )
    rows.append(
        dict(
            name=f"{label}: largest difference {d[k]:+.4f} at V_V^S {grid[on][k]:.2f}, "
            "in seed-to-seed std of the isotropic path",
            value=float(abs(z[k])),
            unit="sigma",
        )
    )


def _load_previous(ctx: Run):
    """LPR paths and timing rows of an earlier run in the same folder (for ``--reanalyse``)."""
    import csv

    with open(ctx.file("csv", "curves"), newline="") as fh:
        curves = [r for r in csv.DictReader(fh) if r["path"].startswith("LPR")]
    with open(ctx.file("csv"), newline="") as fh:
        old = list(csv.DictReader(fh))
    keep = [
        r
        for r in old
        if ("green to" in r["name"] or "of which" in r["name"] or r["name"].startswith("dt "))
    ]
    for r in keep:
        r["value"] = float(r["value"])
        if r.get("passed") in ("True", "False"):
            r["passed"] = r["passed"] == "True"
    paths = {}
    for r in curves:
        paths.setdefault(r["path"], []).append((float(r["vv"]), float(r["sss"])))
    return {k: np.array(v).T for k, v in paths.items()}, keep


def _same_green(previous, label, iso_path):
    """Refuse a stored LPR path that did not start from this compact: its green state must be
    the first node of the isotropic path computed here (both exact measures of the same RVE)."""
    stored, here = previous[label][0][0], iso_path[0][0]
    if abs(stored - here) > 1e-12:
        raise SystemExit(
            f"--reanalyse: the stored path {label!r} starts at V_V^S {stored:.10f}, the compact "
            f"packed here at {here:.10f}: the runs in that folder were made on other compacts "
            "(another packer or version); run without --reanalyse, or pick the matching --packer"
        )


def run(ctx: Run, reanalyse: bool = False, packer: str = "roll") -> list[dict]:
    """Run the benchmark; ``reanalyse``: reuse the LPR paths and timings of the last run and
    recompute only the isotropic paths, their seed spread and the comparison; ``packer``: the
    ``vs.pack`` method of the green compacts."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from voxsinter.core.results import ResultsTable
    from voxsinter.core.statistics import paired_differences

    quick, tiny = ctx.quick, ctx.tiny
    n = 150 if tiny else (400 if quick else 5000)
    until = 0.7 if tiny else (0.75 if quick else 0.95)
    grid = np.round(np.arange(0.70, until + 1e-9, 0.05), 2)
    seeds = (1, 2) if quick else (1, 2, 3, 4, 5, 6)
    rows: list[dict] = []
    curves: list[dict] = []

    def keep(label, vv, sss):
        curves.extend({"path": label, "vv": float(a), "sss": float(b)} for a, b in zip(vv, sss))

    green = {}
    for seed in seeds:
        c = _pack(n, seed, packer)
        green[("plain", seed)] = c
        green[("agglomerated", seed)] = _agglomerated(c, seed)
    for kind in ("plain", "agglomerated"):
        c = green[(kind, seeds[0])]
        rows.append(dict(name=f"{kind}: spheres", value=c.n, unit="spheres"))

    # ---- isotropic paths, and their realisation spread --------------------------------------
    iso = {}
    iso_seed = {}
    sigma = {}
    for kind in ("plain", "agglomerated"):
        at = []
        for seed in seeds:
            vv, sss = _iso_path(green[(kind, seed)], until)
            iso_seed[(kind, seed)] = (vv, sss)
            if seed == seeds[0]:
                iso[kind] = (vv, sss)
                keep(f"isotropic, {kind}", vv, sss)
            at.append(_iso_at(vv, sss, grid))
        sigma[kind] = np.std(np.array(at), axis=0, ddof=1)
        for g, sg in zip(grid, sigma[kind]):
            curves.append({"path": f"isotropic seed-to-seed std, {kind}", "vv": g, "sss": sg})
        rows.append(
            dict(
                name=f"isotropic {kind}: seed-to-seed std of Sbar_SS ({len(seeds)} seeds), "
                f"largest over V_V^S {grid[0]:.2f}..{grid[-1]:.2f}",
                value=float(sigma[kind].max()),
                unit="",
            )
        )
    rows.append(
        dict(
            name="isotropic: Sbar_SS(agglomerated) - Sbar_SS(plain), mean over the grid",
            value=float(
                np.mean(_iso_at(*iso["agglomerated"], grid) - _iso_at(*iso["plain"], grid))
            ),
            unit="",
        )
    )

    # ---- the four LPR runs ------------------------------------------------------------------
    previous, timing = _load_previous(ctx) if reanalyse else ({}, [])
    rows += [r for r in timing if not r["name"].startswith("dt ")]
    for kind in ("plain", "agglomerated"):
        for mu_t in MU_TS:
            c = green[(kind, seeds[0])]
            label = f"LPR {kind}, mu_t={mu_t:g}"
            if label in previous:
                _same_green(previous, label, iso[kind])
                vv, sss = previous[label]
            else:
                vv, sss, sec, steps, status, solve = _lpr_path(c, mu_t, until, MAX_MOVE)
                rows.append(
                    dict(
                        name=f"{label}: green to {until:g} ({c.n} spheres, {steps} steps, "
                        f"{status})",
                        value=sec,
                        unit="s",
                        target=f"< {TARGET_SECONDS:g} s" if not quick else "",
                        passed=bool(sec < TARGET_SECONDS and status == "until_vv")
                        if not quick
                        else "",
                    )
                )
                rows.append(dict(name=f"{label}: of which velocity solves", value=solve, unit="s"))
            previous[label] = (vv, sss)  # the paired section below reuses it
            keep(label, vv, sss)
            _compare(rows, label, vv, sss, iso[kind], sigma[kind], grid)

    # ---- paired differences over seeds ------------------------------------------------------
    # The seed-to-seed spread of a path is mostly common to LPR and isotropic sintering of the
    # same compact (the same voids, the same contacts): the error bar of the departure is the
    # spread of the paired difference LPR - iso over seeds (mu_t = MU_TS[0]).
    paired = {}
    for kind in ("plain", "agglomerated"):
        table = ResultsTable()  # one row per seed, model and grid point: paired by seed
        for seed in seeds:
            label = f"LPR {kind}, mu_t={MU_TS[0]:g}" + (
                f", seed {seed}" if seed != seeds[0] else ""
            )
            if label in previous:
                _same_green(previous, label, iso_seed[(kind, seed)])
                vv, sss = previous[label]
            else:
                vv, sss, sec, steps, status, _ = _lpr_path(green[(kind, seed)], MU_TS[0], until,
                                                           MAX_MOVE)  # fmt: skip
                rows.append(
                    dict(
                        name=f"{label}: green to {until:g} ({green[(kind, seed)].n} spheres, "
                        f"{steps} steps, {status})",
                        value=sec,
                        unit="s",
                    )
                )
            if seed != seeds[0]:
                keep(label, vv, sss)
            on = grid <= float(np.max(vv)) + 1e-9  # a grid point the LPR run did not reach: NaN
            lpr = np.full(len(grid), np.nan)
            lpr[on] = _at(vv, sss, grid[on])
            iso_at = _iso_at(*iso_seed[(kind, seed)], grid)
            for variant, values in (("isotropic", iso_at), ("lpr", lpr)):
                for g, v in zip(grid, values):
                    table.append(
                        dict(realization=seed, variant=variant, label=f"vv={g:.2f}",
                             target_vv=float(g), sss=float(v))
                    )  # fmt: skip
        d = paired_differences(table, reference="isotropic")
        mean, sd, t, n_pairs = (d.column(c) for c in ("sss_diff", "sss_diff_std", "sss_t", "n"))
        paired[kind] = (mean, sd)
        for g, m, e, tg, n_g in zip(grid, mean, sd, t, n_pairs):
            curves.append({"path": f"paired LPR - iso mean, {kind}", "vv": g, "sss": m})
            curves.append({"path": f"paired LPR - iso seed std, {kind}", "vv": g, "sss": e})
            rows.append(
                dict(
                    name=f"paired {kind}, mu_t={MU_TS[0]:g}: Sbar_SS(LPR) - Sbar_SS(iso) at "
                    f"V_V^S {g:.2f}, mean of {n_g:g} seeds (std {e:.2g}, t {tg:.1f})",
                    value=float(m),
                    unit="",
                    sigma=float(tg),
                    summary=bool(np.isclose(g, 0.8) or np.isclose(g, grid[-1])),
                )
            )
        k = int(np.nanargmax(np.abs(t))) if np.isfinite(t).any() else 0
        rows.append(
            dict(
                name=f"paired {kind}, mu_t={MU_TS[0]:g}: largest |t| of the mean difference "
                f"({mean[k]:+.4f} at V_V^S {grid[k]:.2f}, {len(seeds)} seeds)",
                value=float(abs(t[k])),
                unit="t",
            )
        )

    # ---- step-size check --------------------------------------------------------------------
    if reanalyse:
        rows += [r for r in timing if r["name"].startswith("dt ")]
    else:
        small = _pack(150 if tiny else (300 if quick else 1500), 4, packer)
        a = _lpr_path(small, MU_TS[0], until, MAX_MOVE)
        b = _lpr_path(small, MU_TS[0], until, MAX_MOVE / 2)
        lo = max(a[0][0], b[0][0])
        fine = np.linspace(lo, min(a[0][-1], b[0][-1]), 20)
        dd = np.abs(_at(a[0], a[1], fine) - _at(b[0], b[1], fine)).max()
        rows.append(
            dict(
                name=f"dt check ({small.n} spheres): max |Sbar_SS(max_move {MAX_MOVE:g}) - "
                f"Sbar_SS({MAX_MOVE / 2:g})|",
                value=float(dd),
                unit="",
            )
        )

    ctx.write_csv(curves, "curves")
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"width_ratios": [3, 2]})
    styles = {
        "isotropic, plain": ("k", "-"),
        "isotropic, agglomerated": ("k", "--"),
        f"LPR plain, mu_t={MU_TS[0]:g}": ("tab:blue", "-"),
        f"LPR plain, mu_t={MU_TS[1]:g}": ("tab:cyan", "-"),
        f"LPR agglomerated, mu_t={MU_TS[0]:g}": ("tab:red", "--"),
        f"LPR agglomerated, mu_t={MU_TS[1]:g}": ("tab:orange", "--"),
    }
    for label, (col, ls) in styles.items():
        pts = [(r["vv"], r["sss"]) for r in curves if r["path"] == label]
        if pts:
            x, y = np.array(pts).T
            lw = 2 if label.startswith("iso") else 1.4
            ax.plot(x, y, color=col, ls=ls, lw=lw, label=label)
    for kind in ("plain", "agglomerated"):
        base = _iso_at(*iso[kind], grid)
        ax.errorbar(grid, base, yerr=2 * sigma[kind], fmt="none", ecolor="0.4", capsize=3)
    ax.set_xlabel("V_V^S (RVE)")
    ax.set_ylabel("Sbar_SS = S_V^SS / (S_V^SS + S_V^SV)")
    ax.set_title(
        f"LPR vs isotropic sintering, {green[('plain', seeds[0])].n} spheres, mu_n = {MU_N:g}"
        "\n(error bars: 2 x seed-to-seed std of the isotropic path)",
        fontsize=10,
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    for kind, col in (("plain", "tab:blue"), ("agglomerated", "tab:red")):
        m, e = paired[kind]
        ax2.errorbar(grid, m, yerr=e, color=col, marker="o", capsize=3, label=kind)
    ax2.axhline(0.0, color="k", lw=0.8)
    ax2.set_xlabel("V_V^S (RVE)")
    ax2.set_ylabel("Sbar_SS(LPR) - Sbar_SS(isotropic), same compact")
    ax2.set_title(
        f"paired departure, mu_t = {MU_TS[0]:g}: mean and std over {len(seeds)} seeds",
        fontsize=10,
    )
    ax2.legend(fontsize=8)
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(ctx.file("png"), dpi=130)
    plt.close(fig)

    ctx.write_csv(rows)
    print_rows(rows)
    return rows


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument(
        "--reanalyse",
        action="store_true",
        help="reuse the LPR paths and timings of the last run (same folder); redo the isotropic "
        "side",
    )
    ap.add_argument(
        "--packer",
        choices=("roll", "mc"),
        default="roll",
        help="vs.pack method of the green compacts (default roll, vs.pack's default); mc writes "
        "lpr_paths_mc*",
    )
    args = ap.parse_args(argv)
    headless()
    ctx = context(args, __file__)
    if args.packer != "roll":
        ctx = dataclasses.replace(ctx, name=f"{ctx.name}_{args.packer}")
    run(ctx, reanalyse=args.reanalyse, packer=args.packer)
    return 0


if __name__ == "__main__":
    sys.exit(main())
