"""Finite-neck against point-contact LPR: paired Sbar_SS - V_V^S paths on the same compacts.

    python -m benchmarks.bench_lpr_neck_paths [--quick | --tiny] [--out DIR] [--n N]
                                              [--seeds K] [--first-seed S] [--until VV]
                                              [--resume]

For each seed (full: 6) one green compact (``vs.pack`` in the 1.4 box, CV 0.24, 0.5% overlap,
RVE [0.3, 1.1]^3, as benchmarks/bench_lpr_paths.py) and the same compact with agglomerate voids
(``vs.agglomerate``, 25 voids of radius 0.08) are sintered by LPR from green to ``--until``
(default 0.95) twice, with the point-contact law (the reference model) and with the finite-neck
law, both solved directly (PARDISO) so that only the contact law differs; mu_n = 0.1,
mu_t = 0.01, v0 = "size", max_move = 0.05, exact sphere measures of the fixed RVE at every step.
Each path's Sbar_SS is interpolated at V_V^S = 0.70, 0.75, ..., and
``vs.paired_differences`` gives per kind and V_V^S the mean neck - point difference over the
seeds, its seed-to-seed std and its t statistic (the seeds are the realizations). Full mode
uses ``--n`` = 2,000 requested spheres, quick 400 and 2 seeds to 0.75, tiny 150 to 0.70. The issue
asked for 5,000: the 24 runs of 2,000 took 31 minutes of one core at load about 3 (35-226 s a
run, 146-604 steps), so 5,000 (~2.5x per step) is about an hour and a half of one core, more
than this round's shared machine had beside the other runs. The agglomerated compacts of
2,000 stop at the boundary rule (the compact's surface a mean radius from the RVE) at V_V^S
0.935-0.95, so their 0.95 row has one seed. Results are written after every run (partial files
are usable), and ``--resume`` continues a stopped call in the same folder: the runs it finished
are read back (their curves and times), the others are run; calls over different seeds
(``--first-seed``), their CSVs concatenated into one folder, are summarised by a call there with
``--resume``.

Measured (results/lpr_neck_paths.csv, 2026-12-19, 6 seeds of 2,000 requested spheres): the
neck - point difference of Sbar_SS is at most 5e-6 in magnitude at V_V^S 0.70-0.85 plain and
2e-5 at 0.90-0.95 (|t| <= 2.4), and at most 4.3e-4 agglomerated (t <= 1.6): a hundred times
below the LPR - isotropic difference of the same kind of compacts (-0.02 to -0.03
agglomerated). Writes lpr_neck_paths.csv (the paired table and the run times),
lpr_neck_paths_curves.csv (every path) and lpr_neck_paths.png.

At 5,000 spheres (``--n 5000``; results/lpr_neck_paths_n5000*.csv and .png, 2026-12-20, seeds 1-6
in six calls, ``--first-seed S --seeds 1``, summarised with ``--resume``; 24 runs of 237-713 s
at load 2-4): at most 5.3e-5 plain (|t| <= 1.3); agglomerated -1.1e-4 to -2.5e-4 at 0.70-0.85
(|t| <= 1.7), -7.6e-4 at 0.90 (t -3.0, p 0.03: 2.6% of the LPR - isotropic departure there) and
-1.9e-4 at 0.95; every run reaches 0.95 with this RVE.
"""

from __future__ import annotations

import csv
import sys
import time

import numpy as np

from ._common import Run, context, headless, parser, write_csv
from .bench_lpr_paths import _agglomerated, _pack

MU_N, MU_T, MAX_MOVE = 0.1, 0.01, 0.05
LAWS = ("point", "neck")


def plan(ctx: Run, n_seeds, first_seed, until):
    """(until, seeds, grid) of a paths benchmark: the final V_V^S (full 0.95, quick 0.75, tiny
    0.70), the seeds (full 6, else 2, from ``first_seed``) and the V_V^S grid 0.70, 0.75, ..."""
    until = until or (0.70 if ctx.tiny else (0.75 if ctx.quick else 0.95))
    k = n_seeds or (2 if (ctx.quick or ctx.tiny) else 6)
    seeds = tuple(range(first_seed, first_seed + k))
    return until, seeds, np.round(np.arange(0.70, until + 1e-9, 0.05), 2)


def _path(c, law, until):
    import voxsinter as vs

    t0 = time.perf_counter()
    run = vs.sinter_lpr(
        c,
        mu_n=MU_N,
        mu_t=MU_T,
        contact_law=law,
        solver="direct",
        until_vv=until,
        max_move=MAX_MOVE,
        vv_method="exact",
        rng=0,
    )
    vv = np.array([s.vv for s in run.states])
    sss = np.array([s.measures.sss for s in run.states])
    return vv, sss, time.perf_counter() - t0, run.last.step, run.status


def run(ctx: Run, n=None, n_seeds=None, until=None, resume=False, first_seed=1) -> list[dict]:
    """The benchmark (module docstring)."""
    import voxsinter as vs
    from voxsinter.core.results import ResultsTable

    n = n or (150 if ctx.tiny else (400 if ctx.quick else 2000))
    until, seeds, grid = plan(ctx, n_seeds, first_seed, until)
    curves, timing = _finished(ctx) if resume else ([], [])
    table: list[dict] = []
    for seed in seeds:
        c = None
        for kind in ("plain", "agglomerated"):
            for law in LAWS:
                name = f"{kind} seed {seed} {law}: seconds"
                done = [t for t in timing if t["name"] == name]
                if done:
                    pts = [
                        q for q in curves if (q["kind"], q["seed"], q["law"]) == (kind, seed, law)
                    ]
                    vv = np.array([q["vv"] for q in pts])
                    sss = np.array([q["sss"] for q in pts])
                    print(f"{kind} seed {seed} {law}: kept from the earlier run", flush=True)
                else:
                    if c is None:
                        c = _pack(n, seed)
                    comp = c if kind == "plain" else _agglomerated(c, seed)
                    vv, sss, sec, steps, status = _path(comp, law, until)
                    print(
                        f"{kind} seed {seed} {law}: {steps} steps, {sec:.0f} s, {status}, "
                        f"V_V^S {vv[-1]:.4f}",
                        flush=True,
                    )
                    timing.append(
                        dict(name=name, value=sec, unit="s", steps=steps, status=status, n=comp.n)
                    )
                    curves += [
                        dict(kind=kind, seed=seed, law=law, vv=a, sss=b)
                        for a, b in zip(vv, sss, strict=True)
                    ]
                mono = np.maximum.accumulate(vv)
                for g in grid[grid <= vv.max() + 1e-9]:
                    table.append(
                        dict(
                            realization=seed,
                            variant=law,
                            label=f"{kind} {g:.2f}",
                            kind=kind,
                            target_vv=float(g),
                            sss=float(np.interp(g, mono, sss)),
                        )
                    )
            rows = _summary(table, timing, ResultsTable, vs)
            write_csv(ctx.file("csv"), rows)
            write_csv(ctx.file("csv", "curves"), curves)
    _figure(curves, grid, ctx.file("png"))
    return rows


def _finished(ctx: Run):
    """The paths and timing rows of an earlier, possibly stopped, run in the same folder."""
    try:
        with open(ctx.file("csv", "curves"), newline="") as fh:
            curves = [
                dict(r, seed=int(r["seed"]), vv=float(r["vv"]), sss=float(r["sss"]))
                for r in csv.DictReader(fh)
            ]
        with open(ctx.file("csv"), newline="") as fh:
            timing = [
                dict(r, value=float(r["value"]), steps=int(r["steps"]), n=int(r["n"]))
                for r in csv.DictReader(fh)
                if r["name"].endswith(": seconds")
            ]
    except FileNotFoundError:
        return [], []
    for t in timing:
        for k in ("std", "se", "t"):
            t.pop(k, None)
    return curves, timing


def _summary(table, timing, ResultsTable, vs):
    rows = list(timing)
    paired = [
        r
        for r in table
        if sum(
            1 for q in table if q["label"] == r["label"] and q["realization"] == r["realization"]
        )
        == 2
    ]
    if not paired:
        return rows
    d = vs.paired_differences(ResultsTable(paired), reference="point")
    for r in d.rows:
        rows.append(
            dict(
                name=f"neck - point Sbar_SS, {r['label']}",
                value=r["sss_diff"],
                unit="",
                std=r["sss_diff_std"],
                se=r["sss_diff_se"],
                t=r["sss_t"],
                n=r["n"],
            )
        )
    return rows


def _figure(curves, grid, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 4.2), sharey=True)
    for ax, kind in zip(axes, ("plain", "agglomerated"), strict=True):
        for law, color in (("point", "C0"), ("neck", "C3")):
            seeds = sorted({c["seed"] for c in curves if c["kind"] == kind and c["law"] == law})
            for k, seed in enumerate(seeds):
                pts = [
                    (c["vv"], c["sss"])
                    for c in curves
                    if c["kind"] == kind and c["law"] == law and c["seed"] == seed
                ]
                ax.plot(
                    *zip(*pts, strict=True),
                    color=color,
                    lw=0.8,
                    label=f"{law} contacts" if k == 0 else None,
                )
        ax.set_title(f"{kind}: LPR paths, every seed")
        ax.set_xlabel("V_V^S")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("Sbar_SS")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument("--n", type=int, default=None, help="requested spheres per compact")
    ap.add_argument("--seeds", type=int, default=None, help="number of seeds")
    ap.add_argument("--first-seed", type=int, default=1, help="first seed (default 1)")
    ap.add_argument("--until", type=float, default=None, help="final V_V^S")
    ap.add_argument(
        "--resume",
        action="store_true",
        help="keep the runs an earlier call finished in the same folder; run only the others",
    )
    args = ap.parse_args(argv)
    headless()
    run(context(args, __file__), n=args.n, n_seeds=args.seeds, until=args.until,
        resume=args.resume, first_seed=args.first_seed)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
