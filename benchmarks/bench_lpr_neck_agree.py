"""The neck law's AMG-CG solve against its direct solve over a whole LPR run.

    python -m benchmarks.bench_lpr_neck_agree [--quick | --tiny] [--out DIR] [--n N]
                                              [--minutes M] [--until VV] [--compact KIND]

Two LPR runs of the same green compact (full: 10,000 requested spheres, quick 2,000, tiny 700)
with the finite-neck law, one solved by ``solver="amg"`` and one by
``solver="direct"`` (PARDISO), stepped in lockstep from green towards ``--until`` (0.95),
max_move 0.05, exact V_V^S and Sbar_SS of the fixed RVE at every step. After every step: the
largest distance between the two runs' particle centres in units of the mean radius, and the
differences of V_V^S and Sbar_SS. Both runs stop when either reaches ``until`` or after
``--minutes`` of wall time (full: 60; the CPU time of an evening on the shared machine may not
reach 0.95 at 10,000 particles, and the CSV says how far it got). The tolerance stated in
docs/model.md §6: the AMG-CG translations agree with the direct ones to ~3e-7 of the largest
speed per step, i.e. ~3e-8 R per step at max_move 0.05 at most, and over a run of k steps at
most about k times that. ``--compact rve`` (the default) is benchmarks/bench_lpr_paths.py's
compact (``vs.pack`` in the 1.4 box, CV 0.24, 0.5% overlap, RVE [0.3, 1.1]^3), whose RVE stays a
mean radius inside the shrinking compact up to 0.95; ``--compact pack`` is ``vs.pack(n, rng=0)``,
whose RVE meets that boundary rule at V_V^S 0.80 (measured 2026-12-20: 165 steps). Writes
lpr_neck_agree.csv (summary rows and one row per step; rewritten every 10 steps, so a stopped
run leaves its steps so far) and lpr_neck_agree.png.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from ._common import Run, context, headless, parser, print_rows

MAX_MOVE = 0.05


def run(ctx: Run, n=None, minutes=None, until=0.95, compact="rve") -> list[dict]:
    """The benchmark (module docstring)."""
    import voxsinter as vs

    from .bench_lpr_paths import _pack

    n = n or (700 if ctx.tiny else (2000 if ctx.quick else 10_000))
    minutes = minutes or (1.0 if ctx.tiny else (10.0 if ctx.quick else 60.0))
    c = _pack(n, 0) if compact == "rve" else vs.pack(n, rng=0)
    kw = dict(contact_law="neck", until_vv=until, max_move=MAX_MOVE, vv_method="exact", lazy=True)
    runs = {s: vs.sinter_lpr(c, solver=s, **kw) for s in ("amg", "direct")}
    rmean = float(np.mean(c.radii))
    steps, t0 = [], time.perf_counter()
    while all(r.status == "running" for r in runs.values()):
        a, d = (runs[s].step() for s in ("amg", "direct"))
        for r in runs.values():
            r._done()  # sets the status once a limit is reached
        dx = float(np.max(np.linalg.norm(a.compact.centers - d.compact.centers, axis=1)))
        steps.append(
            dict(
                name=f"step {a.step}",
                value=dx / rmean,
                unit="R",
                step=a.step,
                vv_amg=a.vv,
                vv_direct=d.vv,
                dvv=a.vv - d.vv,
                dsss=float(a.measures.sss - d.measures.sss),
                iterations=a.solve.iterations,
                solver_amg=a.solve.solver,
                seconds_amg=a.solve.seconds,
                seconds_direct=d.solve.seconds,
                summary=False,
            )
        )
        if a.step % 10 == 0:
            print(f"step {a.step}: V_V^S {a.vv:.4f}, max |dx| {dx / rmean:.2e} R", flush=True)
            ctx.write_csv(_summary(c, runs, steps, compact) + steps)
        if time.perf_counter() - t0 > 60 * minutes:
            break
    rows = _summary(c, runs, steps, compact)
    rows += steps
    ctx.write_csv(rows)
    print_rows(rows[:10])
    _figure(steps, ctx.file("png"))
    return rows


def _summary(c, runs, steps, compact):
    last = steps[-1] if steps else {}
    dx = np.array([s["value"] for s in steps])
    return [
        dict(name="spheres", value=c.n, unit="", note=f"compact: {compact}"),
        dict(
            name="steps taken (both runs)",
            value=len(steps),
            unit="steps",
            note=f"stopped: amg {runs['amg'].status}, direct {runs['direct'].status}",
        ),
        dict(name="V_V^S reached", value=last.get("vv_direct", float("nan")), unit="V_V^S"),
        dict(
            name="largest centre distance amg - direct over the run",
            value=float(dx.max()),
            unit="R",
        ),
        dict(
            name="largest |V_V^S(amg) - V_V^S(direct)|",
            value=float(max(abs(s["dvv"]) for s in steps)),
            unit="",
        ),
        dict(
            name="largest |Sbar_SS(amg) - Sbar_SS(direct)|",
            value=float(max(abs(s["dsss"]) for s in steps)),
            unit="",
        ),
        dict(
            name="steps solved directly after an AMG failure",
            value=sum(s["solver_amg"] != "amg" for s in steps),
            unit="steps",
        ),
        dict(
            name="median AMG iterations",
            value=float(np.median([s["iterations"] for s in steps])),
            unit="",
        ),
        dict(
            name="median solve seconds, amg",
            value=float(np.median([s["seconds_amg"] for s in steps])),
            unit="s",
        ),
        dict(
            name="median solve seconds, direct",
            value=float(np.median([s["seconds_direct"] for s in steps])),
            unit="s",
        ),
    ]


def _figure(steps, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.semilogy([s["vv_direct"] for s in steps], [max(s["value"], 1e-18) for s in steps], "-")
    ax.set_xlabel("V_V^S (direct run)")
    ax.set_ylabel("max centre distance, AMG - direct (R)")
    ax.set_title("neck law: AMG-CG against PARDISO over a run")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument("--n", type=int, default=None, help="requested spheres")
    ap.add_argument("--minutes", type=float, default=None, help="wall-time budget")
    ap.add_argument("--until", type=float, default=0.95, help="final V_V^S")
    ap.add_argument(
        "--compact", choices=("rve", "pack"), default="rve", help="green compact (docstring)"
    )
    args = ap.parse_args(argv)
    headless()
    run(
        context(args, __file__),
        n=args.n,
        minutes=args.minutes,
        until=args.until,
        compact=args.compact,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
