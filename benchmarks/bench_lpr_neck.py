"""Benchmark: LPR time per step, point contacts against finite necks, direct against AMG-CG.

    python -m benchmarks.bench_lpr_neck [--quick | --tiny] [--out DIR] [--sizes N,N,..]
                                        [--steps K] [--long K]

For each size (full: 10,000, 30,000 and 100,000 requested particles; quick: 2,000 and 10,000;
tiny: 500) three LPR runs of the same ``vs.pack(n, rng=0)`` compact, each in its own process (so
that its peak resident memory is its own): the point-contact law with PARDISO, the finite-neck
law with PARDISO, the neck law with the AMG-CG solve (``solver="amg"``). Each takes ``--steps``
steps (default 6, at every size) and the median over the steps after the first is kept of: the
contacts + assembly + solve time, the solve alone, the whole step's wall time (with the V_V^S
measure, "qmc" with 2^16 points), and the AMG iterations. ``--long K``: the 100,000-particle
neck AMG run takes K steps instead (default 50 in full mode) and its mean V_V^S gain per step
over them projects the steps and hours to V_V^S = 0.95 at the default max_move 0.01 (a
projection, stated as one: densification slows down as it goes on). ``--summary-only`` runs
nothing and writes the CSV from the finished runs and, for a run still going, from its steps so
far in the log.

Background runs use one thread (MKL_NUM_THREADS = OMP_NUM_THREADS = 1, set before numpy loads)
on a shared 2-core machine; PARDISO with both cores is faster than here. Targets (issue 25): the
neck AMG step at 100,000 under 15 s and at least 5x faster than PARDISO on the same compact;
peak RSS at 100,000 under 8 GB. Every finished run is appended to lpr_neck_runs.jsonl and
reused by a later call with the same sizes and steps (so a stopped benchmark continues). Writes
lpr_neck.csv, lpr_neck.png, lpr_neck_runs.jsonl and lpr_neck.log (every step).

Measured (results/lpr_neck.csv; one thread per run, all nine in one call on 2026-12-25, load
about 2 on the 2 cores): median s/step point PARDISO / neck PARDISO / neck AMG-CG: 9,590: 0.85 /
1.02 / 0.24 (12 iterations); 29,247: 6.82 / 7.02 / 0.68 (11); 98,351: 76.1 / 77.2 / 3.99 (50
steps at max_move 0.01; mean whole step 4.26 s; 19 iterations; AMG-CG 19.4x neck PARDISO: target
5x pass; target 15 s: pass). Peak RSS at 98,351: 5.54 / 5.53 / 1.89 GB (target 8 GB: pass).
This round's machine (AMD EPYC, 2 cores) ran them 3-5 times faster than the Intel Xeon of earlier
rounds (the same calls on 2026-12-19/20 at load 2-4: 2.39 / 3.82 / 1.21, 22.1 / 25.4 / 2.21,
252 / 224 / 11.5 s).

results/lpr_neck_long.csv, .png and .log: ``--only neck:amg --sizes 100000 --long 3000
--long-max-move 0.05 --long-inset 0.1 --out DIR`` (2026-12-25, AMD EPYC, one thread, the other
core busy with other LPR benchmarks). It went green to V_V^S 0.95 in one run: 781 steps, 1.18 h
(the sum of the steps' wall times; packing 5 s more), median 4.33 s a step (13 iterations), mean
whole step 5.44 s, 95 hierarchy builds, no direct fallback. (That run was made before a long run
stopped at 0.95 by itself: it went on past it and was stopped by hand at step 798, so its CSV
comes from ``--summary-only``, which reads the step log up to the first step at 0.95, and it has
no peak RSS.) Up to 0.88 a step took 4.58 s on average, from 0.88 on 7.82 s: the iterations
alternate about 26 / 12 from step to step. The run before it, without the inset, met the
boundary rule at step 456 and V_V^S 0.830 after 36.3 min (peak RSS 3.65 GB): ``vs.pack(n)``'s
RVE [0.1, 1.1]^3 lies only 7 mean radii inside the compact's outer surface. On the Xeon of
earlier rounds 50 steps of this run took 15.8 s a step in the median (2026-12-20).
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
import time

from ._common import Run, context, headless, parser, write_csv

THREADS = dict(OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1", MKL_NUM_THREADS="1")
CONFIGS = (("point", "pardiso"), ("neck", "pardiso"), ("neck", "amg"))


def one(
    n: int, law: str, solver: str, steps: int, max_move: float = 0.01, inset: float = 0.0
) -> dict:
    """Run ``steps`` LPR steps on vs.pack(n, rng=0); per-step timings and peak RSS (GB).

    ``inset`` > 0 measures a window that much inside the compact's RVE on every side, so that a
    run to 0.95 keeps its outer surface a radius away (the boundary rule)."""
    import resource

    import numpy as np

    import voxsinter as vs

    t = time.perf_counter()
    c = vs.pack(n, rng=0)
    if inset > 0:
        c = c.replace(rve=c.rve + np.array([[inset], [-inset]]))
    pack_s = time.perf_counter() - t
    run = vs.sinter_lpr(
        c,
        contact_law=law,
        solver=solver,
        max_steps=steps,
        until_vv=0.95,  # where a long run stops, as a user's would; short runs stop well before
        max_move=max_move,
        vv_method="qmc",
        n_points=2**16,
        rng=0,
        lazy=True,
    )
    rows = []
    while run.status == "running" and run.last.step < steps:
        t = time.perf_counter()
        st = run.step()
        wall = time.perf_counter() - t
        s = st.solve
        rows.append(
            dict(
                step=st.step,
                vv=st.vv,
                wall=wall,
                contacts=st.contacts_seconds,
                assembly=st.assembly_seconds,
                solve=s.seconds,
                setup=s.setup_seconds,
                iterations=s.iterations,
                solver=s.solver,
                backend=s.backend,
                residual=s.residual,
                n_contacts=st.n_contacts,
            )
        )
        print(json.dumps(rows[-1]), file=sys.stderr, flush=True)
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024**2
    after = rows[1:] if len(rows) > 1 else rows

    def med(key):
        return float(np.median([r[key] for r in after])) if after else float("nan")

    return dict(
        n=c.n,
        law=law,
        solver=solver,
        steps=len(rows),
        pack_seconds=pack_s,
        step=float(
            np.median([r["contacts"] + r["assembly"] + r["solve"] for r in after])
            if after
            else float("nan")
        ),
        solve=med("solve"),
        wall=med("wall"),
        mean_wall=float(np.mean([r["wall"] for r in after])) if after else float("nan"),
        iterations=med("iterations"),
        first_solve=rows[0]["solve"] if rows else float("nan"),
        vv0=run.states[0].vv,
        vv=run.last.vv,
        status=run.status,
        max_move=max_move,
        inset=inset,
        rebuilds=int(sum(r["setup"] > 0.2 * r["solve"] for r in rows if r["solver"] == "amg")),
        peak_rss_gb=rss,
        backends=sorted({r["backend"] for r in rows}),
    )


def _done(path):
    """Runs of an earlier call (lpr_neck_runs.jsonl), by (n, law, solver, steps): a stopped
    benchmark continues where it was."""
    out = {}
    if path.exists():
        for line in path.read_text().splitlines():
            r = json.loads(line)
            if "error" not in r:
                out[(r["requested_n"], r["law"], r["solver"], r["requested_steps"])] = r
    return out


def _log_runs(log) -> dict:
    """The per-step rows of each run in the step log, by (n, law, solver, steps, max_move,
    inset); a run started again replaces its earlier rows."""
    out: dict = {}
    cur = None
    if not log.exists():
        return out
    for line in log.read_text().splitlines():
        if line.startswith("# ") and "--one" in line:
            n, law, solver, k, *opt = line.split("--one", 1)[1].split()[0].split(",")
            mm = float(opt[0]) if opt else 0.01
            inset = float(opt[1]) if len(opt) > 1 else 0.0
            cur = out.setdefault((int(n), law, solver, int(k), mm, inset), [])
            cur.clear()
        elif line.startswith("{") and cur is not None:
            cur.append(json.loads(line))
    return out


def _to_095(rows) -> tuple[list, bool]:
    """A run's step rows up to its first step at V_V^S 0.95, where ``until_vv`` stops it, and
    whether it got there."""
    first = next((k for k, r in enumerate(rows) if r["vv"] >= 0.95), None)
    return (rows, False) if first is None else (rows[: first + 1], True)


def _long_figure(log, path) -> bool:
    """V_V^S against hours, and the wall time and iterations of every step, of the long
    100,000-particle AMG runs in the step log (those of more than 50 steps), each to its first
    step at 0.95 as the CSV reads it; False if none."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    runs = {k: v for k, v in _log_runs(log).items() if k[0] >= 100_000 and len(v) > 50}
    if not runs:
        return False
    fig, (ax, ax2) = plt.subplots(1, 2, figsize=(12, 4.5))
    ax3 = ax2.twinx()  # the iterations on the right-hand axis of the per-step panel
    for (_n, law, solver, _k, mm, inset), steps_logged in runs.items():
        rows, _ = _to_095(steps_logged)
        hours = np.cumsum([r["wall"] for r in rows]) / 3600
        label = f"{law} {solver}, max_move {mm:g}, window inset {inset:g}"
        ax.plot(hours, [r["vv"] for r in rows], lw=1.2, label=label)
        steps = [r["step"] for r in rows]
        ax2.plot(steps, [r["wall"] for r in rows], lw=0.6, color="tab:blue")
        ax3.plot(steps, [r["iterations"] for r in rows], lw=0.6, color="tab:orange", alpha=0.6)
    ax3.set_ylabel("CG iterations", color="tab:orange")
    ax.axhline(0.95, color="k", lw=0.8, ls="--")
    ax.set_xlabel("hours (sum of the steps' wall times)")
    ax.set_ylabel("V_V^S of the window (qmc, 2^16 points)")
    ax.set_title("100,000 particles from green", fontsize=10)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    ax2.set_xlabel("step")
    ax2.set_ylabel("wall time of the step, s", color="tab:blue")
    ax2.set_title("per step (a new AMG hierarchy costs a set-up; a kept one, iterations)",
                  fontsize=10)  # fmt: skip
    ax2.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return True


def _from_log(log) -> dict:
    """Runs still going (or stopped) when the summary is written: their steps so far, read from
    the per-step log, summarised as a finished run would be (``steps`` says how many). A run
    that got to V_V^S 0.95 is read up to the first step there, as ``until_vv`` would stop it, and
    its ``seconds`` are the sum of those steps' wall times."""
    import numpy as np

    res = {}
    for (n, law, solver, k, mm, inset), steps_logged in _log_runs(log).items():
        rows, reached = _to_095(steps_logged)
        after = rows[1:] if len(rows) > 1 else rows
        if not after:
            continue
        res[(n, law, solver, k)] = dict(
            n=n,
            law=law,
            solver=solver,
            steps=len(rows),
            requested_n=n,
            requested_steps=k,
            step=float(np.median([r["contacts"] + r["assembly"] + r["solve"] for r in after])),
            solve=float(np.median([r["solve"] for r in after])),
            wall=float(np.median([r["wall"] for r in after])),
            mean_wall=float(np.mean([r["wall"] for r in after])),
            iterations=float(np.median([r["iterations"] for r in after])),
            max_move=mm,
            inset=inset,
            rebuilds=int(sum(r["setup"] > 0.2 * r["solve"] for r in rows if r["solver"] == "amg")),
            vv0=float("nan"),
            vv=rows[-1]["vv"],
            peak_rss_gb=float("nan"),
            gain=(rows[-1]["vv"] - rows[0]["vv"]) / (len(rows) - 1) if len(rows) > 1 else 0.0,
            note=f"unfinished: {len(rows)} of {k} steps (read from the step log)",
        )
        if reached:
            res[(n, law, solver, k)].update(
                seconds=float(sum(r["wall"] for r in rows)),
                seconds_note="the sum of the steps' wall times in the step log (packing and "
                "start-up not included)",
                note=f"green to 0.95 in {len(rows)} steps (read from the step log)",
            )
    return res


def _child(n, law, solver, steps, log, max_move=0.01, inset=0.0):
    env = dict(os.environ, **THREADS)
    cmd = [
        sys.executable,
        "-m",
        "benchmarks.bench_lpr_neck",
        "--one",
        f"{n},{law},{solver},{steps},{max_move},{inset}",
    ]
    with open(log, "a") as fh:
        fh.write(f"# {' '.join(cmd)}\n")
        fh.flush()
        out = subprocess.run(cmd, env=env, stdout=subprocess.PIPE, stderr=fh, text=True)
    if out.returncode != 0:
        return dict(n=n, law=law, solver=solver, error=f"exit {out.returncode}")
    return json.loads(out.stdout.strip().splitlines()[-1])


_CARRIED = "carried from the earlier run"


def _carried(path, configs) -> dict:
    """Rows of the configurations not run this time, from the CSV of an earlier run, by
    (n, law, solver); each keeps its values and says where it came from."""
    out: dict = {}
    if not path.exists():
        return out
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            if not r.get("law") or (r["law"], r["solver"]) in configs:
                continue
            size = int(r["name"].rsplit("_n", 1)[1])
            r = {k: v for k, v in r.items() if v != ""}
            r["value"] = float(r["value"]) if r["unit"] != "" else r["value"]
            kept = [x for x in r.get("note", "").split("; ") if x and x != _CARRIED]
            r["note"] = "; ".join([*kept, _CARRIED])
            out.setdefault((size, r["law"], r["solver"]), []).append(r)
    return out


def run(ctx: Run, sizes=None, steps=None, long_steps=None, summary_only=False, only=None,
        long_max_move=0.01, long_inset=0.0) -> list[dict]:  # fmt: skip
    """The benchmark (see the module docstring); ``summary_only``: run nothing, summarise the
    finished runs and, from the step log, the unfinished ones; ``only``: run these (law, solver)
    configurations and carry the others' rows from the earlier CSV; ``long_max_move``: the
    max_move of the long 100,000-particle AMG run; ``long_inset``: its window's inset (``one``)."""
    if sizes is None:
        sizes = [500] if ctx.tiny else ([2_000, 10_000] if ctx.quick else [10_000, 30_000, 100_000])
    steps = steps or (3 if ctx.tiny else 6)
    if long_steps is None:
        long_steps = 50 if ctx.mode == "full" else steps
    log = ctx.file("log")
    done = _done(ctx.file("jsonl", "runs"))
    partial = _from_log(log) if summary_only else {}
    rows: list[dict] = []
    results = {}
    carried = _carried(ctx.file("csv"), only) if only else {}
    for n in sizes:
        # at 100,000 the AMG run first: its long run matters more than the PARDISO steps
        for law, solver in CONFIGS if n < 100_000 else CONFIGS[::-1]:
            k, mm, inset = steps, 0.01, 0.0
            if n >= 100_000 and solver == "amg":
                k, mm, inset = long_steps, long_max_move, long_inset
            if only and (law, solver) not in only:
                old = carried.get((n, law, solver), [])
                rows += old
                step = [r["value"] for r in old if r["name"].startswith("step_")]
                if step:
                    results[(n, law, solver)] = dict(n=int(old[0]["n"]), step=step[0])
                continue
            prev = done.get((n, law, solver, k), {})
            if prev and (prev.get("max_move", 0.01), prev.get("inset", 0.0)) == (mm, inset):
                r = prev
            elif summary_only:
                if (n, law, solver, k) not in partial:
                    continue
                r = partial[(n, law, solver, k)]
            else:
                t = time.perf_counter()
                r = _child(n, law, solver, k, log, mm, inset)
                r["seconds"] = time.perf_counter() - t
                r["requested_n"], r["requested_steps"] = n, k
                with open(ctx.file("jsonl", "runs"), "a") as fh:
                    fh.write(json.dumps(r) + "\n")
            results[(n, law, solver)] = r
            print(json.dumps(r), flush=True)
            if "error" in r:
                rows.append(
                    dict(name=f"{law}_{solver}_n{n}", value=float("nan"), unit="s", note=r["error"])
                )
                continue
            common = dict(n=r["n"], law=law, solver=solver, steps=r["steps"])
            if "note" in r:
                common["status"] = r["note"]
            rows.append(
                dict(
                    name=f"step_{law}_{solver}_n{n}",
                    value=r["step"],
                    unit="s",
                    note="median contacts+assembly+solve, steps after the first",
                    **common,
                )
            )
            rows.append(
                dict(name=f"solve_{law}_{solver}_n{n}", value=r["solve"], unit="s", **common)
            )
            rows.append(
                dict(
                    name=f"wall_{law}_{solver}_n{n}",
                    value=r["wall"],
                    unit="s",
                    note="whole step with the qmc V_V^S measure",
                    **common,
                )
            )
            if solver == "amg":
                rows.append(
                    dict(
                        name=f"iterations_{law}_{solver}_n{n}",
                        value=r["iterations"],
                        unit="",
                        **common,
                    )
                )
            if r["peak_rss_gb"] == r["peak_rss_gb"]:  # not nan (an unfinished run)
                big = n >= 100_000
                rows.append(
                    dict(
                        name=f"peak_rss_{law}_{solver}_n{n}",
                        value=r["peak_rss_gb"],
                        unit="GB",
                        target=8.0 if big else "",
                        passed=bool(r["peak_rss_gb"] < 8.0) if big else "",
                        **common,
                    )
                )
            if n >= 100_000 and solver == "amg" and r["steps"] > 1:
                rows += _long_rows(r, law, solver, n, common)
        a, p = results.get((n, "neck", "amg"), {}), results.get((n, "neck", "pardiso"), {})
        if "step" in a and "step" in p:
            rows.append(
                dict(
                    name=f"speedup_neck_amg_vs_pardiso_n{n}",
                    value=p["step"] / a["step"],
                    unit="x",
                    target=5.0 if n >= 100_000 else "",
                    passed=bool(p["step"] / a["step"] >= 5.0) if n >= 100_000 else "",
                )
            )
        if n >= 100_000 and "step" in a:
            rows.append(
                dict(
                    name=f"target_neck_amg_step_n{n}",
                    value=a["step"],
                    unit="s",
                    target=15.0,
                    passed=bool(a["step"] < 15.0),
                )
            )
    write_csv(ctx.file("csv"), rows)
    _figure(results, ctx.file("png"))
    _long_figure(log, ctx.file("png", "long"))
    return rows


def _long_rows(r, law, solver, n, common) -> list[dict]:
    """The long 100,000-particle AMG run: its wall time to 0.95 when it got there (target 3 h),
    else a projection from its mean V_V^S gain per step; the mean whole step either way."""
    mm = r.get("max_move", 0.01)
    mean_wall = r.get("mean_wall", r["wall"])
    mean = dict(
        name=f"mean_wall_{law}_{solver}_n{n}",
        value=mean_wall,
        unit="s",
        note=f"mean whole step over the steps after the first, hierarchy rebuilds "
        f"({r.get('rebuilds', 'n/a')}) included",
        **common,
    )
    if r["vv"] >= 0.95 and "seconds" in r:  # green to 0.95: its own time, not a projection
        hours = r["seconds"] / 3600
        return [
            dict(name=f"steps_green_to_0.95_{law}_{solver}_n{n}", value=r["steps"],
                 unit="steps", note=f"max_move {mm:g}", **common),
            mean,
            dict(name=f"hours_green_to_0.95_{law}_{solver}_n{n}", value=hours, unit="h",
                 note=r.get("seconds_note",
                            "the whole call: packing, every step and its V_V^S measure"),
                 target=3.0,
                 passed=bool(hours < 3.0), **common),
        ]  # fmt: skip
    why = []  # a run that ended before 0.95 for another reason than max_steps says why
    if r.get("status") not in (None, "until_vv", "max_steps"):
        why = [dict(name=f"status_{law}_{solver}_n{n}", value=r["status"], unit="",
                    note=f"stopped at V_V^S {r['vv']:.4f}", **common)]  # fmt: skip
    gain = r.get("gain", (r["vv"] - r["vv0"]) / r["steps"])
    left = (0.95 - r["vv"]) / gain + r["steps"] if gain > 0 else float("nan")
    return [
        *why,
        dict(name=f"projected_steps_to_0.95_{law}_{solver}_n{n}", value=left, unit="steps",
             note=f"from the mean V_V^S gain over {r['steps']} steps at max_move {mm:g}",
             **common),
        mean,
        dict(name=f"projected_hours_to_0.95_{law}_{solver}_n{n}", value=left * mean_wall / 3600,
             unit="h", **common),
    ]  # fmt: skip


def _figure(results, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (law, solver), mk in zip(CONFIGS, ("o-", "s-", "^-"), strict=True):
        pts = sorted(
            (r["n"], r["step"])
            for (_, la, so), r in results.items()
            if la == law and so == solver and "step" in r
        )
        if pts:
            ax.loglog(*zip(*pts, strict=True), mk, label=f"{law} contacts, {solver}")
    ax.axhline(15.0, color="0.6", lw=0.8)
    ax.set_xlabel("particles n")
    ax.set_ylabel("s per step (median after the first; 1 thread, shared machine)")
    ax.set_title("LPR step: contacts + assembly + solve")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    ap.add_argument("--one", default=None, help=argparse_help())
    ap.add_argument("--sizes", default=None, help="comma-separated sizes")
    ap.add_argument("--steps", type=int, default=None, help="steps per run")
    ap.add_argument("--long", type=int, default=None, help="steps of the 100,000 AMG run")
    ap.add_argument(
        "--only",
        default=None,
        help="comma-separated law:solver configurations to run (e.g. neck:amg); the others' "
        "rows are carried from the earlier lpr_neck.csv",
    )
    ap.add_argument(
        "--long-max-move", type=float, default=0.01, help="max_move of the long 100,000 AMG run"
    )
    ap.add_argument(
        "--long-inset",
        type=float,
        default=0.0,
        help="measure the long 100,000 AMG run in a window this much inside the RVE on every "
        "side (0.1: [0.2, 1.0]^3), so that it can reach 0.95 before the boundary rule",
    )
    ap.add_argument(
        "--summary-only",
        action="store_true",
        help="run nothing: summarise finished runs and the step log of the others",
    )
    args = ap.parse_args(argv)
    if args.one:
        n, law, solver, steps, mm, *inset = args.one.split(",")
        r = one(int(n), law, solver, int(steps), float(mm), float(inset[0]) if inset else 0.0)
        print(json.dumps(r), flush=True)
        return 0
    headless()
    sizes = None if args.sizes is None else [int(s) for s in args.sizes.split(",")]
    run(
        context(args, __file__),
        sizes=sizes,
        steps=args.steps,
        long_steps=args.long,
        summary_only=args.summary_only,
        only=None if args.only is None else [tuple(c.split(":")) for c in args.only.split(",")],
        long_max_move=args.long_max_move,
        long_inset=args.long_inset,
    )
    return 0


def argparse_help() -> str:
    return "internal: n,law,solver,steps,max_move[,inset] of one run in this process (prints JSON)"


if __name__ == "__main__":
    sys.exit(main())
