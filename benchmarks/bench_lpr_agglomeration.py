"""LPR against isotropic sintering at a chosen degree of agglomeration (docs/model.md §11 item 6).

    python -m benchmarks.bench_lpr_agglomeration [--quick | --tiny] [--out DIR]
                                                 [--voids K[@RV],K[@RV],..] [--seeds S]
                                                 [--first-seed S0] [--until VV] [--resume]

Why: the 14,301-in-RVE compacts of benchmarks/bench_lpr_neck_rve.py (25 voids of radius 0.08 in
the 1.4 box, spheres half the size of the 5,000-sphere ones) departed from isotropic sintering
by +0.002..+0.018 in Sbar_SS, where item 6's 5,000-sphere compacts (the same voids) depart by
-0.008..-0.029. Their green V_V^S deficit from the voids is 0.022 against about 0.056: a void
removes the spheres it meets, so a hole is about r_v + R across and half-size spheres leave
smaller holes. This benchmark changes only the degree of agglomeration, on the 5,000-sphere
compacts of item 6 (``vs.pack`` in the 1.4 box, CV 0.24, 0.5% overlap, RVE [0.3, 1.1]^3, as
benchmarks/bench_lpr_paths.py): ``--voids`` voids of radius 0.08 (default 10, which gives about
the 14,301-sphere compacts' deficit; 25 is item 6's recipe). A recipe ``K@RV`` takes K voids of
radius RV instead (``3@0.156``: holes of 4 mean radii, as in the 14,301-sphere compacts, at
about the same deficit as 10 of 0.08, whose holes are 2 mean radii).

Per seed and void count: the green V_V^S deficit (plain minus agglomerated, exact, in the RVE),
one LPR run (the reference's point-contact law, PARDISO, mu_n = 0.1, mu_t = 0.01, max_move 0.05,
exact measures; as item 6) from green to ``--until`` (0.95), and the isotropic path of the same
compact. Rows: per void count the paired departure Sbar_SS(LPR) - Sbar_SS(iso) at V_V^S 0.70,
0.75, ... (mean over seeds, seed-to-seed std, t; ``vs.paired_differences``), and over every run
the correlation of the departure at 0.80 with the deficit (Pearson r and its two-sided p); with
two recipes or more, each one's departure paired by seed against the first recipe's (mean
difference, std, t).
Results are written after every run; ``--resume`` keeps the runs an earlier call left in the
folder (so two calls over different seeds, their CSVs concatenated, can be summarised together
by a third with ``--resume``). Full: 6 seeds from 1; quick: 400 spheres, 2 seeds to 0.75;
tiny: 150 spheres to 0.70. Writes lpr_agglomeration.csv, lpr_agglomeration_runs.csv (per run),
lpr_agglomeration_curves.csv and lpr_agglomeration.png (departure against deficit).

Measured (results/lpr_agglomeration.csv): ``--voids 10`` (2026-12-20, seeds 1-3 and 4-6 in two
calls, one core each, summarised by a third with ``--resume``; 274-463 s a run): green deficit
0.022 on average (s 0.016, 0.004-0.048), the 14,301-sphere compacts' 0.022. Paired departure
-0.0009 (0.70), -0.0035 (0.80), -0.0109 (0.90), -0.0130 (0.95), t -0.9 to -1.3 (isotropic path
read by PCHIP since 2026-12-25): an eighth to two fifths of item 6's (25 voids: -0.008, -0.020,
-0.029). ``--voids 10,3@0.156`` (2026-12-25, the same way, 107-169 s a run): holes of 4 mean
radii at the deficit 0.024 (s 0.015) depart by +0.0006 (0.70), +0.0012 (0.80), +0.0004 (0.85),
-0.0019 (0.90), t -0.2 to 0.6; paired against the 10 voids of the same seeds, +0.0015 to +0.0090
at 0.70-0.90, t 0.6-1.4: no effect of the hole size that 6 seeds resolve. ``--voids
10,3@0.156,25,0 --resume`` (2026-12-25, 94-185 s a run): item 6's own recipe (25) and the plain
compacts (0) on the same roll-packed compacts. Item 6's runs (bench_lpr_paths --packer mc) were
packed by the Monte Carlo; on these the 25 voids take 0.052 (s 0.024) of the green V_V^S and
depart by -0.0066 (0.70), -0.0164 (0.80), -0.0234 (0.90), +0.0015 (0.95), t -2.2 to -2.5 from 0.70
to 0.90, within the spread of item 6's -0.008 to -0.029 (Welch t 0.3-0.5); the plain ones by
+0.0001 to -0.0017 (|t| <= 1.1). Over all 24 runs the departure at 0.80 goes with the deficit
(Pearson r -0.75, p 2e-5; Spearman -0.58, p 0.003; without the one run at 0.095, r -0.54).
"""

from __future__ import annotations

import csv
import sys

import numpy as np

from ._common import Run, context, headless, parser, write_csv
from .bench_lpr_neck_paths import _path, plan
from .bench_lpr_paths import _at, _iso_at, _iso_path, _pack

VOID_RADIUS = 0.08  # of a recipe given as a count alone
AT = 0.80  # the V_V^S of the deficit-departure correlation


def recipe_name(nv: int, rv: float) -> str:
    """The label of a void recipe: the count alone for radius 0.08 (the older files' form)."""
    return str(nv) if rv == VOID_RADIUS else f"{nv}@{rv:g}"


def parse_recipes(text: str) -> tuple[tuple[int, float], ...]:
    """``"10,3@0.156"`` -> ((10, 0.08), (3, 0.156)); a clear ValueError on a bad entry."""
    out = []
    for part in text.split(","):
        count, _, radius = part.strip().partition("@")
        try:
            nv, rv = int(count), float(radius) if radius else VOID_RADIUS
        except ValueError:
            raise ValueError(f"--voids: {part!r} is not K or K@RADIUS") from None
        if nv < 0 or not 0.0 < rv < 1.0:
            raise ValueError(f"--voids: {part!r} needs K >= 0 and 0 < RADIUS < 1")
        out.append((nv, rv))
    return tuple(out)


def run(ctx: Run, voids=((10, VOID_RADIUS),), n_seeds=None, first_seed=1, until=None,
        resume=False) -> list[dict]:  # fmt: skip
    """The benchmark (module docstring); ``voids`` holds (count, radius) recipes."""
    import voxsinter as vs

    n = 150 if ctx.tiny else (400 if ctx.quick else 5000)
    until, seeds, grid = plan(ctx, n_seeds, first_seed, until)
    runs, curves = _finished(ctx) if resume else ([], [])
    table: list[dict] = []
    for seed in seeds:
        c = green_vv = None
        for nv, rv in voids:
            name = recipe_name(nv, rv)
            old = [r for r in runs if (r["seed"], r["voids"]) == (seed, name)]
            if old:
                mine = [q for q in curves if (q["seed"], q["voids"]) == (seed, name)]
                vv, sss = (
                    np.array([q[k] for q in mine if q["model"] == "lpr"]) for k in ("vv", "sss")
                )
                iv, isss = (
                    np.array([q[k] for q in mine if q["model"] == "isotropic"])
                    for k in ("vv", "sss")
                )
                runs.remove(old[0])
                deficit, steps, status, sec = (
                    old[0][k] for k in ("deficit", "steps", "status", "seconds")
                )
                curves = [q for q in curves if (q["seed"], q["voids"]) != (seed, name)]
            else:
                if c is None:
                    c = _pack(n, seed)
                    green_vv = vs.sphere_measures(c, method="exact").vv
                a = vs.agglomerate(c, n_voids=nv, void_radius=rv, rng=100 + seed)
                deficit = green_vv - vs.sphere_measures(a, method="exact").vv
                vv, sss, sec, steps, status = _path(a, "point", until)  # the reference law, direct
                iv, isss = _iso_path(a, until)
            dep = {}
            for g in grid[grid <= vv.max() + 1e-9]:
                lpr_g, iso_g = float(_at(vv, sss, g)), float(_iso_at(iv, isss, g))
                dep[float(g)] = lpr_g - iso_g
                for model, val in (("lpr", lpr_g), ("isotropic", iso_g)):
                    table.append(
                        dict(
                            realization=seed,
                            variant=model,
                            label=f"voids {name} {g:.2f}",
                            voids=name,
                            target_vv=float(g),
                            sss=val,
                        )
                    )
            spheres = old[0]["spheres"] if old else a.n
            runs.append(
                dict(
                    seed=seed,
                    voids=name,
                    void_radius=rv,
                    spheres=spheres,
                    deficit=deficit,
                    steps=steps,
                    status=status,
                    seconds=sec,
                    vv_reached=float(vv.max()),
                    **{f"departure_{g:.2f}": d for g, d in dep.items()},
                )
            )
            curves += [
                dict(seed=seed, voids=name, model="lpr", vv=x, sss=y) for x, y in zip(vv, sss)
            ]
            curves += [
                dict(seed=seed, voids=name, model="isotropic", vv=x, sss=y)
                for x, y in zip(iv, isss)
            ]
            print(
                f"seed {seed} voids {name}: {spheres} spheres, deficit {deficit:.4f}, "
                f"{steps} steps, {sec:.0f} s, {status}; departure "
                + " ".join(f"{g:.2f} {d:+.4f}" for g, d in dep.items()),
                flush=True,
            )
            rows = _summary(runs, table, [recipe_name(*v) for v in voids])
            write_csv(ctx.file("csv"), rows)
            write_csv(ctx.file("csv", "runs"), runs)
            write_csv(ctx.file("csv", "curves"), curves)
    _figure(runs, ctx.file("png"))
    return rows


def _finished(ctx: Run):
    """The runs and curves of an earlier call in the same folder (``--resume``)."""
    try:
        with open(ctx.file("csv", "runs"), newline="") as fh:
            runs = [
                {k: (v if k in ("status", "voids") else float(v)) for k, v in r.items() if v != ""}
                for r in csv.DictReader(fh)
            ]
        with open(ctx.file("csv", "curves"), newline="") as fh:
            curves = [
                dict(r, seed=int(r["seed"]), vv=float(r["vv"]), sss=float(r["sss"]))
                for r in csv.DictReader(fh)
            ]  # fmt: skip
    except FileNotFoundError:
        return [], []
    for r in runs:
        for k in ("seed", "spheres", "steps"):
            r[k] = int(r[k])
        r.setdefault("void_radius", VOID_RADIUS)  # files written before recipes had radii
    return runs, curves


def _summary(runs, table, names):
    """Per recipe (``names``): deficit, paired departure; then against the first recipe."""
    from scipy import stats

    import voxsinter as vs
    from voxsinter.core.results import ResultsTable

    rows = []
    for nv in names:
        mine = [r for r in runs if r["voids"] == nv]
        if not mine:
            continue
        d = np.array([r["deficit"] for r in mine])
        rows.append(
            dict(
                name=f"voids {nv}: green V_V^S deficit, mean of {len(d)} seeds",
                value=float(d.mean()),
                std=float(d.std(ddof=1)) if len(d) > 1 else "",
                n=len(d),
            )
        )
        part = [r for r in table if r["voids"] == nv]
        both = [
            r
            for r in part
            if sum(q["label"] == r["label"] and q["realization"] == r["realization"] for q in part)
            == 2
        ]
        if len({r["realization"] for r in both}) < 2:
            continue
        pd = vs.paired_differences(ResultsTable(both), reference="isotropic")
        for r in pd.rows:
            rows.append(
                dict(
                    name=f"LPR - isotropic Sbar_SS, {r['label']}",
                    value=r["sss_diff"],
                    std=r["sss_diff_std"],
                    se=r["sss_diff_se"],
                    t=r["sss_t"],
                    n=r["n"],
                )
            )
    rows += _against_first(runs, names)
    key = f"departure_{AT:.2f}"
    pts = [(r["deficit"], r[key]) for r in runs if key in r]
    if len(pts) >= 3:
        x, y = np.array(pts).T
        res = stats.pearsonr(x, y)
        rows.append(
            dict(
                name=f"correlation of the departure at V_V^S {AT:.2f} with the deficit "
                f"(Pearson r, {len(x)} runs)",
                value=float(res.statistic),
                p=float(res.pvalue),
                n=len(x),
            )
        )
    return rows


def _against_first(runs, names):
    """Each later recipe's departure minus the first's, paired by seed (same packing)."""
    if len(names) < 2:
        return []
    first = {r["seed"]: r for r in runs if r["voids"] == names[0]}
    keys = sorted({k for r in runs for k in r if k.startswith("departure_")})
    rows = []
    for nv in names[1:]:
        for key in keys:
            d = np.array(
                [
                    r[key] - first[r["seed"]][key]
                    for r in runs
                    if r["voids"] == nv and r["seed"] in first and key in r
                    and key in first[r["seed"]]
                ]
            )  # fmt: skip
            if len(d) < 2:
                continue
            sd = float(d.std(ddof=1))
            rows.append(
                dict(
                    name=f"voids {nv} - voids {names[0]}: departure at V_V^S {key[-4:]}, "
                    "paired by seed",
                    value=float(d.mean()),
                    std=sd,
                    se=sd / np.sqrt(len(d)),
                    t=float(d.mean() / (sd / np.sqrt(len(d)))) if sd > 0 else "",
                    n=len(d),
                )
            )
    return rows


def _figure(runs, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    key = f"departure_{AT:.2f}"
    fig, ax = plt.subplots(figsize=(5.5, 4))
    for k, nv in enumerate(sorted({r["voids"] for r in runs})):
        mine = [r for r in runs if r["voids"] == nv and key in r]
        if mine:
            rv = mine[0]["void_radius"]
            ax.scatter([r["deficit"] for r in mine], [r[key] for r in mine], color=f"C{k}",
                       label=f"{nv.partition('@')[0]} voids of radius {rv:g}")  # fmt: skip
    ax.axhline(0.0, color="0.6", lw=0.8)
    drawn = bool(ax.collections)
    ax.set_xlabel("green V_V^S deficit from the voids (plain - agglomerated)")
    ax.set_ylabel(f"Sbar_SS(LPR) - Sbar_SS(iso) at V_V^S {AT:.2f}")
    ax.set_title("5,000-sphere compacts, one point per seed")
    if drawn:
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument(
        "--voids",
        default="10",
        help="void recipes, comma-separated: a count (radius 0.08) or COUNT@RADIUS (default 10)",
    )
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--until", type=float, default=None, help="final V_V^S")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="keep the runs an earlier call finished in the same folder (their runs and curves "
        "CSVs, which may be the concatenation of several calls'); run only the others",
    )
    args = ap.parse_args(argv)
    try:
        voids = parse_recipes(args.voids)
    except ValueError as exc:
        ap.error(str(exc))
    headless()
    run(
        context(args, __file__),
        voids=voids,
        n_seeds=args.seeds,
        first_seed=args.first_seed,
        until=args.until,
        resume=args.resume,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
