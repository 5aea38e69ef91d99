"""An agglomerated compact with 14,301 spheres in the RVE sintered by the finite-neck LPR law.

    python -m benchmarks.bench_lpr_neck_rve [--quick | --tiny] [--out DIR] [--work DIR]
                                            [--seed S] [--until VV] [--box B] [--summary]

The reference asked for about 10,000 spheres in the RVE for agglomerated compacts; with the room
LPR needs around the RVE that is tens of thousands of particles, hours per realization with the
point-contact law and a direct solver. Here, for realization S (default 1): ``vs.pack`` of 39,242
spheres in the 1.4 box (CV 0.24, 0.5% overlap, rng S), so that about 14,301 lie in the RVE
[0.2, 1.2]^3 (2.744 times fewer), agglomerated with ``vs.agglomerate(n_voids=25,
void_radius=0.08, rng=100 + S)`` (voids of about 3.7 mean radii), then

* LPR with ``contact_law="neck"`` (``solver="auto"``: AMG-CG at this size), mu_n 0.1,
  mu_t 0.01, max_move 0.05, exact measures of the fixed RVE at every step, from green to
  V_V^S 0.95 or the boundary rule, checkpointed to ``--work`` (default ``lpr-neck-rve/``) every
  2 minutes so that a stopped run continues (run the same command again); the states at the map
  targets are kept there too, as they are passed;
* isotropic sintering of the same compact (``vs.densification_curve``, 25 states from green);
* Sbar_SS against V_V^S of both, and SAF-CA maps (``vs.tessellate_sections`` at R/h 12, 4
  planes per axis, edge cells out; ``vs.saf_ca_maps``, 20 bins, SAF 0.6 .. 1, by number) at
  those of V_V^S 0.75, 0.85, 0.90, 0.95 the run reached, for both, with the peak paths
  (``vs.peak_path``) and the standard deviation of log10 CA/SA over each map's cells.

The compact shrinks by about 17% on the way to 0.95, and the RVE's margin of 0.2 in the 1.4 box
does not last: realization 1 stopped by the boundary rule (the outer surface within one mean
radius of the RVE) at V_V^S 0.932, step 551 (2026-12-20). Reaching 0.95 with 14,301 spheres in the
RVE needs a box of about 1.6 (some 58,000 spheres): ``--box 1.6`` packs 14,301 x 1.6^3 = 58,577
spheres in the 1.6 box, RVE [0.3, 1.3]^3 (the unit cube at the centre of any box), with 37 voids,
as many per volume as 25 in the 1.4 box; its files are tagged ``box1p6seedS``.

Every call ends with the summary (``--summary`` alone runs nothing else): every realization's
Sbar_SS(LPR neck) - Sbar_SS(isotropic) beside the 5,000-sphere agglomerated departure of
docs/model.md §11 item 6 (lpr_paths_curves.csv of the same folder, when there: item 6's recipe
on vs.pack's roll packing, as here) and its 95% prediction interval for one new realization
(lpr_neck_rve.csv and lpr_neck_rve.png).

Quick: 3,000 spheres in the box, to 0.85; tiny: 800, to 0.75. Writes, per realization,
lpr_neck_rve_seedS.csv, lpr_neck_rve_seedS_paths.csv (both paths), lpr_neck_rve_seedS_paths.png
(the paths and their difference) and lpr_neck_rve_seedS_maps.png.

Measured (results/, one core each on the shared 2-core machine): 1.4 box, seeds 1 and 2
(2026-12-19/20): the boundary rule at 0.932 (551 steps) and 0.90 (501 steps); 1.6 box, seeds 1
and 2 (2026-12-25): 55,311 and 55,667 spheres, 765 and 879 steps to 0.95 in 49 and 53 min.
Departure at V_V^S 0.70 / 0.80 / 0.90 (0.95): seed 1 -0.0008 / -0.0007 / +0.0103, seed 2 +0.0024 /
+0.0069 / +0.0180; box 1.6: seed 1 -0.0013 / -0.0049 / -0.0038 (+0.0128), seed 2 +0.0018 /
+0.0087 / +0.0278 (+0.0518). The four together: +0.0005 / +0.0025 / +0.0131 (s 0.0018 / 0.0064
/ 0.0133), against item 6's recipe on the same (roll) packer Welch t 2.4-2.9 (p 0.02-0.05;
against item 6's Monte Carlo-packed compacts, results/lpr_paths_mc_curves.csv, 3.0-3.5). Spread
of log10 CA/SA at 0.75, LPR over isotropic: 0.99, 0.99, 1.02 (seed 2; box 1.6 seeds 1, 2).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from ._common import Run, context, headless, parser, print_rows
from .bench_lpr_paths import departure
from .bench_tessellation_paths import _spread

BOX = 1.4  # the default box; the RVE is the Compact's default, the unit cube at its centre
IN_RVE = 14_301
SAF_RANGE = (0.6, 1.0)
PLANES = 4
RH = 12
TARGETS = (0.75, 0.85, 0.90, 0.95)


def _sizes(ctx: Run, box: float) -> dict:
    # the number in the box scales with its volume, so the RVE holds as many in any box
    scale = (box / BOX) ** 3
    if ctx.tiny:
        return dict(n=round(800 * scale), until=0.75)
    if ctx.quick:
        return dict(n=round(3000 * scale), until=0.85)
    return dict(n=round(IN_RVE * box**3), until=0.95)


def _maps(states, vvs):
    import voxsinter as vs

    r = vs.pixels_per_radius(states[0], 1.0)
    tables = []
    for c in states:
        n = vs.grid_shape(c, pixel_size=r / RH)[0]
        tables.append(vs.tessellate_sections(c, pixel_size=r / RH, every=max(1, n // PLANES)))
    maps = vs.saf_ca_maps(tables, vv=vvs, bins=(20, 20), saf_range=SAF_RANGE, weight="number")
    # the width of the distribution (item 9: the reference saw it wider with LPR at 0.75)
    spreads = [_spread(t)[0] for t in tables]
    return maps, vs.peak_path(maps), spreads


def _save_compact(path: Path, c) -> None:
    tmp = path.with_suffix(".part.npz")
    np.savez(tmp, centers=c.centers, radii=c.radii, box=c.box, rve=c.rve)
    tmp.replace(path)  # a stopped run never leaves a half-written state behind


def _load_compact(path: Path):
    import voxsinter as vs

    with np.load(path) as d:
        return vs.Compact(d["centers"], d["radii"], box=d["box"], rve=d["rve"])


def run(
    ctx: Run,
    work: str | None = None,
    seed: int = 1,
    until: float | None = None,
    box: float = BOX,
) -> list[dict]:
    """The benchmark (module docstring) for one realization, ``seed``, in the cube of side
    ``box`` (RVE: the unit cube at its centre); ``until``: stop the LPR run at this V_V^S instead
    (a resumed run already past it stops at once)."""
    import voxsinter as vs

    z = _sizes(ctx, box)
    if until is not None:
        z["until"] = until
    work = Path(work or "lpr-neck-rve")
    work.mkdir(parents=True, exist_ok=True)
    tag = f"seed{seed}" if box == BOX else f"box{box:g}seed{seed}".replace(".", "p")
    t0 = time.perf_counter()
    green = vs.pack(z["n"], box=box, cv=0.24, mean_overlap=0.005, rng=seed)
    rve = green.rve  # the unit cube at the centre of the box
    # as many voids per unit volume in any box
    voids = round(25 * (box / BOX) ** 3)
    green = vs.agglomerate(green, n_voids=voids, void_radius=0.08, rng=100 + seed)
    in_rve = int(np.sum(np.all((green.centers >= rve[0]) & (green.centers <= rve[1]), axis=1)))
    rows = [
        dict(name=f"{tag}: box", value=box, unit="box"),
        dict(name=f"{tag}: agglomerate voids", value=voids, unit="voids"),
        dict(name=f"{tag}: spheres in the box", value=green.n, unit="spheres"),
        dict(name=f"{tag}: sphere centres in the RVE", value=in_rve, unit="spheres"),
        dict(name=f"{tag}: mean radius", value=float(np.mean(green.radii)), unit="box"),
        dict(name=f"{tag}: packing + agglomeration", value=time.perf_counter() - t0, unit="s"),
    ]
    targets = [v for v in TARGETS if v <= z["until"] + 1e-9]
    t0 = time.perf_counter()
    run = vs.sinter_lpr(
        green,
        mu_n=0.1,
        mu_t=0.01,
        contact_law="neck",
        until_vv=z["until"],
        max_move=0.05,
        vv_method="exact",
        rng=0,
        checkpoint=work / f"lpr_neck_rve_{tag}_checkpoint.npz",
        resume=True,
        progress=True,
        lazy=True,
    )
    # the states at the map targets are kept in the work folder as they are passed, so that a
    # resumed run (whose states start at its checkpoint) still has them all
    picked_file = {g: work / f"lpr_neck_rve_{tag}_vv{g:.2f}.npz" for g in targets}
    for st in run:
        # only the state that crosses a target is kept: the one before it (in the history,
        # which a resumed run restores) lies below it
        before = [h["vv"] for h in run.history if h["step"] == st.step - 1]
        for g in targets:
            if before and before[0] < g <= st.vv and not picked_file[g].exists():
                _save_compact(picked_file[g], st.compact)
    picked = [_load_compact(picked_file[g]) for g in targets if picked_file[g].exists()]
    lpr_path = np.array([(h["vv"], h["sss"]) for h in run.history], dtype=float)
    rows += [
        dict(name=f"{tag}: LPR neck: status", value=run.status, unit=""),
        dict(name=f"{tag}: LPR neck: steps", value=run.last.step, unit="steps"),
        dict(name=f"{tag}: LPR neck: V_V^S reached", value=run.last.vv, unit="V_V^S"),
        dict(
            name=f"{tag}: LPR neck: wall time of this call",
            value=time.perf_counter() - t0,
            unit="s",
        ),
    ]
    green_vv = float(lpr_path[0, 0])  # the history starts at the green state, resumed or not
    top = max(z["until"], run.last.vv)  # a resumed run may be past ``until``
    iso = vs.densification_curve(green, vv=np.linspace(green_vv, top, 25)[1:], method="exact")
    iso_path = np.r_[[lpr_path[0]], np.c_[iso.column("spheres_vv"), iso.column("spheres_sss")]]
    for g in np.round(np.arange(0.65, run.last.vv + 1e-9, 0.05), 2):
        d = departure(lpr_path, iso_path, g)
        rows.append(
            dict(
                name=f"{tag}: Sbar_SS(LPR neck) - Sbar_SS(isotropic) at V_V^S {g:.2f}",
                value=float(d),
                unit="",
            )
        )
    curves = [dict(path="LPR neck", vv=a, sss=b) for a, b in lpr_path]
    curves += [dict(path="isotropic", vv=a, sss=b) for a, b in iso_path]
    ctx.write_csv(curves, f"{tag}_paths")
    vvs = targets[: len(picked)]
    maps = {}
    if len(vvs) >= 2:
        maps["LPR neck"] = _maps(picked, vvs)
        maps["isotropic"] = _maps(list(vs.sinter_isotropic(green, vv=vvs)), vvs)
        for name, (_, path, spreads) in maps.items():
            rows.append(
                dict(name=f"{tag}: {name}: SAF-CA peak moves", value=" ".join(path.moves), unit="")
            )
            rows += [
                dict(name=f"{tag}: {name}: std of log10 CA/SA over the cells at V_V^S {g:.2f}",
                     value=sp, unit="")
                for g, sp in zip(vvs, spreads, strict=True)
            ]  # fmt: skip
    ctx.write_csv(rows, tag)
    print_rows(rows)
    _figures(ctx, tag, lpr_path, iso_path, maps, vvs)
    summary(ctx)
    return rows


def _figures(ctx, tag, lpr_path, iso_path, maps, vvs):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(10, 4.2))
    ax.plot(lpr_path[:, 0], lpr_path[:, 1], "-", label="LPR, finite necks")
    ax.plot(iso_path[:, 0], iso_path[:, 1], "--", label="isotropic")
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("Sbar_SS")
    ax.legend()
    # the departure is a few per cent of Sbar_SS: beside the paths, it is drawn on its own
    lo, hi = max(lpr_path[0, 0], iso_path[0, 0]), min(lpr_path[:, 0].max(), iso_path[-1, 0])
    g = np.linspace(lo, hi, 200)
    ax2.plot(g, departure(lpr_path, iso_path, g), "-", color="C2")
    ax2.axhline(0.0, color="0.6", lw=0.8)
    ax2.set_xlabel("V_V^S")
    ax2.set_ylabel("Sbar_SS(LPR) - Sbar_SS(isotropic)")
    fig.suptitle(f"agglomerated compact, 14,301 spheres requested in the RVE ({tag})")
    fig.tight_layout()
    fig.savefig(ctx.file("png", f"{tag}_paths"), dpi=110)
    plt.close(fig)
    if not maps:
        return
    from voxsinter.viz import plot

    fig, axes = plt.subplots(len(maps), len(vvs), figsize=(3.2 * len(vvs), 3.0 * len(maps)))
    axes = np.atleast_2d(axes)
    for row, (name, (ms, path, _)) in zip(axes, maps.items(), strict=True):
        for k, (ax, m) in enumerate(zip(row, ms, strict=True)):
            plot.plot_saf_ca_map(m, ax=ax, title=f"{name}, V_V^S {vvs[k]:.2f}")
            ax.plot(path.log_ca, path.saf, "-", color="w", lw=1.2)
            ax.plot([path.log_ca[k]], [path.saf[k]], "o", mfc="none", mec="r", ms=9)
    fig.tight_layout()
    fig.savefig(ctx.file("png", f"{tag}_maps"), dpi=100)
    plt.close(fig)


def summary(ctx: Run) -> list[dict]:
    """Every realization's Sbar_SS(LPR neck) - Sbar_SS(isotropic) beside the 5,000-sphere
    agglomerated departure of docs/model.md §11 item 6 (bench_lpr_paths: paired over 6 seeds,
    point law; when its CSV is in the same folder), with the 95% prediction interval of one new
    realization drawn from those seeds, mean +- t(0.975, 5) s sqrt(1 + 1/6), and Welch's t of
    the realizations together against those seeds."""
    import csv

    from scipy import stats

    ref: dict[str, dict[float, float]] = {"mean": {}, "std": {}}
    ref_file = ctx.out / "lpr_paths_curves.csv"
    if ref_file.exists():
        with open(ref_file, newline="") as fh:
            for r in csv.DictReader(fh):
                for key in ref:
                    which = "mean" if key == "mean" else "seed std"
                    if r["path"] == f"paired LPR - iso {which}, agglomerated":
                        ref[key][round(float(r["vv"]), 2)] = float(r["sss"])
    grid = sorted(ref["mean"]) or [round(v, 2) for v in np.arange(0.65, 0.951, 0.05)]
    half = stats.t.ppf(0.975, 5) * np.sqrt(1 + 1 / 6)
    rows, seeds = [], {}
    for f in sorted(ctx.out.glob("lpr_neck_rve_*seed*_paths.csv")):
        tag = f.name.split("_")[3]
        paths: dict[str, list] = {}
        with open(f, newline="") as fh:
            for r in csv.DictReader(fh):
                paths.setdefault(r["path"], []).append((float(r["vv"]), float(r["sss"])))
        lpr, iso = (np.array(paths[k]) for k in ("LPR neck", "isotropic"))
        seeds[tag] = {}
        for g in grid:
            if g > lpr[:, 0].max() + 1e-9:
                continue
            d = float(departure(lpr, iso, g))
            seeds[tag][g] = d
            row = dict(name=f"{tag}: departure at V_V^S {g:.2f}", value=d, unit="")
            if g in ref["mean"]:
                m, sd = ref["mean"][g], ref["std"][g]
                row.update(
                    ref_mean=m, ref_std=sd, z=(d - m) / sd, inside_95=bool(abs(d - m) <= half * sd)
                )
            rows.append(row)
    for g in grid:  # the realizations together against item 6: Welch's t (item 6 has 6 seeds)
        d = np.array([v[g] for v in seeds.values() if g in v])
        if len(d) < 2 or g not in ref["mean"]:
            continue
        m, sd = ref["mean"][g], ref["std"][g]
        a, b = d.var(ddof=1) / len(d), sd**2 / 6
        t = (d.mean() - m) / np.sqrt(a + b)
        dof = (a + b) ** 2 / (a**2 / (len(d) - 1) + b**2 / 5)
        rows.append(
            dict(
                name=f"all {len(d)}: mean departure at V_V^S {g:.2f}",
                value=float(d.mean()),
                unit="",
                std=float(d.std(ddof=1)),
                ref_mean=m,
                ref_std=sd,
                welch_t=float(t),
                welch_dof=float(dof),
                p_two_sided=float(2 * stats.t.sf(abs(t), dof)),
            )
        )
    ctx.write_csv(rows)
    print_rows(rows)
    if not ref["mean"]:
        return rows
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    g = np.array(sorted(ref["mean"]))
    m = np.array([ref["mean"][v] for v in g])
    sd = np.array([ref["std"][v] for v in g])
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.fill_between(
        g, m - half * sd, m + half * sd, color="0.85", label="one new 5,000-sphere realization, 95%"
    )
    ax.plot(g, m, "k-", label="5,000 spheres, mean of 6 (point law)")
    for tag, d in seeds.items():
        ax.plot(list(d), list(d.values()), "o-", label=f"14,301 in the RVE, neck law, {tag}")
    ax.axhline(0.0, color="0.5", lw=0.7)
    ax.set_xlabel("V_V^S")
    ax.set_ylabel("Sbar_SS(LPR) - Sbar_SS(isotropic), same compact")
    ax.set_title("agglomerated compacts: the LPR departure")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(ctx.file("png"), dpi=110)
    plt.close(fig)
    return rows


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument("--work", default=None, help="folder of the run's checkpoint")
    ap.add_argument("--seed", type=int, default=1, help="realization (packing rng; voids 100 + it)")
    ap.add_argument("--until", type=float, default=None, help="stop the LPR run at this V_V^S")
    ap.add_argument(
        "--box",
        type=float,
        default=BOX,
        help="side of the cube; the RVE is the unit cube at its centre",
    )
    ap.add_argument(
        "--summary",
        action="store_true",
        help="run nothing: every realization's departure beside the 5,000-sphere one",
    )
    args = ap.parse_args(argv)
    headless()
    if args.summary:
        summary(context(args, __file__))
        return 0
    if not args.box > 1.0:
        ap.error(f"--box must be larger than the unit RVE, got {args.box}")
    run(context(args, __file__), work=args.work, seed=args.seed, until=args.until, box=args.box)
    return 0


if __name__ == "__main__":
    sys.exit(main())
