"""Error against run time of every estimator of V_V^S, S_V^SV, S_V^SS, Sbar_SS (issue 9, item 2).

    python -m benchmarks.bench_error_vs_time [--quick | --tiny] [--out DIR]

Scenes (fixed, deterministic):

* ``sc``: the simple cubic cell at R = 0.6 (``voxsinter.core.reference``); the reference is the
  closed form ``vs.simple_cubic_measures(0.6)``.
* ``green``: ``vs.pack(14301, cv=0.24, mean_overlap=0.005, rng=1)`` (``--quick``: 3000 requested);
  the reference is the exact geometry ``vs.sphere_measures(c, method="exact")``.
* ``sintered``: the same compact after ``vs.sinter_isotropic(c, vv=[0.90])`` (full mode only);
  reference exact.

Estimators: voxels at N = 64, 128, 256, 512 (``--quick``: up to 128), rendered with
``vs.voxelize(c, N, labels=True)`` and measured by ``vs.image_measures`` with 3 and 13
directions (time = render + measure); sphere ``mc`` and ``qmc`` at 10^4 .. 10^8 points (quick:
up to 10^6; a series stops once a run takes more than 60 s, or when the next run is predicted to
take more than 180 s); and ``exact`` (on ``sc`` compared with the closed form, on the other
scenes it *is* the reference: error 0, drawn a decade below the smallest non-zero error). The
error is the relative error |estimate - reference| / |reference|; for mc / qmc it is one draw
(seed 0), so it scatters about the reported standard error, which is written beside it.

Each (scene, quantity) gets its Pareto front: the estimators that no other estimator beats in
both time and error (column ``pareto`` of the CSV, black step line on the plots).
Writes error_vs_time.csv and error_vs_time_<scene>.png (4 log-log panels).
Times are medians of repeats (9 for runs under 0.2 s) after a warm-up (numba compile /
cache-load time reported apart); the minimum is in ``seconds_min``: on a loaded machine the
parallel numba kernels of millisecond runs scatter by 10-100x between repeats. ``--tiny``
shrinks everything to a few seconds (smoke test).
"""

from __future__ import annotations

import math
import statistics
import sys
import time
import warnings
from pathlib import Path

from ._common import Run, repeat_times, script_main

QUANTITIES = ("vv", "sv_sv", "sv_ss", "sss")
LABELS = {"vv": "V_V^S", "sv_sv": "S_V^SV", "sv_ss": "S_V^SS", "sss": "Sbar_SS"}
RUN_LIMIT = 60.0  # a series stops after a run longer than this (s)
PREDICT_LIMIT = 180.0  # ... or when the next run is predicted to take longer than this (s)
FLOOR = 1e-17  # where zero errors are drawn when a panel has no non-zero error


def settings(ctx: Run) -> dict:
    if ctx.tiny:
        return dict(n_green=300, sintered=False, voxels=(32, 64), points=(10**4, 10**5))
    if ctx.quick:
        return dict(n_green=3000, sintered=False, voxels=(64, 128), points=(10**4, 10**5, 10**6))
    return dict(
        n_green=14301,
        sintered=True,
        voxels=(64, 128, 256, 512),
        points=tuple(10**k for k in range(4, 9)),
    )


def _values(m) -> dict:
    return dict(vv=float(m.vv), sv_sv=float(m.sv_sv), sv_ss=float(m.sv_ss), sss=float(m.sss))


def _ses(m) -> dict:
    """Reported standard errors (Sbar_SS: first-order propagation of the two S_V errors)."""
    tot = m.sv_ss + m.sv_sv
    if tot > 0:
        sss_se = math.hypot(m.sv_sv * m.sv_ss_err, m.sv_ss * m.sv_sv_err) / tot**2
    else:
        sss_se = 0.0
    return dict(
        vv=float(m.vv_err), sv_sv=float(m.sv_sv_err), sv_ss=float(m.sv_ss_err), sss=float(sss_se)
    )


def scenes(cfg: dict) -> tuple[list[tuple[str, object, object]], list[dict]]:
    """[(name, compact, reference Measures)] and the set-up rows (not timed against targets)."""
    import voxsinter as vs

    rows = []
    out = [("sc", vs.simple_cubic(0.6), vs.simple_cubic_measures(0.6))]
    t0 = time.perf_counter()
    green = vs.pack(cfg["n_green"], cv=0.24, mean_overlap=0.005, rng=1)
    rows.append(
        dict(
            name=f"green packing (set-up, {cfg['n_green']} requested)",
            value=time.perf_counter() - t0,
            unit="s",
            n_placed=green.n,
            n_in_rve=int(green.meets().sum()),
            summary=False,
        )
    )
    t0 = time.perf_counter()
    ref = vs.sphere_measures(green, method="exact")
    rows.append(
        dict(
            name="green exact reference (set-up)",
            value=time.perf_counter() - t0,
            unit="s",
            summary=False,
        )
    )
    out.append(("green", green, ref))
    if cfg["sintered"]:
        t0 = time.perf_counter()
        (sint,) = vs.sinter_isotropic(green, vv=[0.90])
        ref = vs.sphere_measures(sint, method="exact")
        rows.append(
            dict(
                name="sintering to V_V^S = 0.90 + exact reference (set-up)",
                value=time.perf_counter() - t0,
                unit="s",
                vv=float(ref.vv),
                summary=False,
            )
        )
        out.append(("sintered", sint, ref))
    return out, rows


def warm_up() -> list[dict]:
    """Compile / load every kernel once on a tiny scene; the times are reported apart."""
    import voxsinter as vs

    c = vs.simple_cubic(0.6)
    rows = []
    for label, fn in (
        ("voxelize labels", lambda: vs.voxelize(c, 16, labels=True)),
        (
            "image_measures",
            lambda: [
                vs.image_measures(
                    vs.voxelize(c, 16, labels=True), spacing=(1 / 16,) * 3, directions=d
                )
                for d in (3, 13)
            ],
        ),
        ("sphere mc", lambda: vs.sphere_measures(c, method="mc", n_points=10**4, rng=0)),
        ("sphere qmc", lambda: vs.sphere_measures(c, method="qmc", n_points=10**4, rng=0)),
        ("exact", lambda: vs.sphere_measures(c, method="exact")),
    ):
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            fn()
        rows.append(
            dict(
                name=f"JIT/cache load: {label} (first call, tiny scene)",
                value=time.perf_counter() - t0,
                unit="s",
                summary=False,
            )
        )
    return rows


def _repeats(seconds: float) -> int:
    return 9 if seconds < 0.2 else 3 if seconds < 2.0 else 1


def _time(fn):
    """(median seconds, min seconds, result): one call, then repeats when it is short."""
    times, res = repeat_times(fn, repeats=1)
    if _repeats(times[0]) > 1:
        times, res = repeat_times(fn, repeats=_repeats(times[0]))
    return statistics.median(times), min(times), res


def run_voxels(compact, sizes) -> list[tuple[str, str, int, float, object]]:
    """[(family, label, N, seconds, Measures)] for voxels with 3 and 13 directions."""
    import voxsinter as vs

    out = []
    side = compact.rve[1] - compact.rve[0]
    with warnings.catch_warnings():  # untimed pass on this scene (first-touch, thread start-up)
        warnings.simplefilter("ignore")
        img = vs.voxelize(compact, sizes[0], labels=True)
        for d in (3, 13):
            vs.image_measures(img, spacing=tuple(side[::-1] / sizes[0]), directions=d)
    for n in sizes:

        def render(n=n):
            return vs.voxelize(compact, n, labels=True)

        t_r, m_r, img = _time(render)
        spacing = tuple(side[::-1] / n)  # image axes (z, y, x)
        for d in (3, 13):

            def meas(d=d, img=img, spacing=spacing):
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")  # under-resolution warnings at small N
                    return vs.image_measures(img, spacing=spacing, directions=d)

            t_m, m_m, m = _time(meas)
            out.append((f"voxels d={d}", f"voxels {n}^3 d={d}", n, t_r + t_m, m, m_r + m_m))
        del img
    return out


def run_points(compact, method, counts) -> tuple[list, list[dict]]:
    """[(family, label, n, seconds, Measures)] and rows for runs skipped by the time limit."""
    import voxsinter as vs

    out, skipped = [], []
    last = None
    for n in counts:
        if last is not None and (last[1] > RUN_LIMIT or last[1] * n / last[0] > PREDICT_LIMIT):
            skipped.append(
                dict(
                    name=f"{method} {n:.0e} points skipped",
                    value=last[1] * n / last[0],
                    unit="s (predicted)",
                    summary=False,
                    note=f"previous run {last[1]:.1f} s at {last[0]:.0e} points",
                )
            )
            continue

        def run(n=n):
            return vs.sphere_measures(compact, method=method, n_points=int(n), rng=0)

        t, tmin, m = _time(run)  # same seed: repeats give the same estimate, only time varies
        out.append((method, f"{method} {n:.0e}", n, t, m, tmin))
        last = (n, t)
    return out, skipped


def pareto(points: list[tuple[float, float]]) -> list[bool]:
    """Mask of the points (time, error) that no other point beats in both (ties kept)."""
    keep = []
    for k, (t, e) in enumerate(points):
        dominated = any(
            (t2 <= t and e2 <= e and (t2 < t or e2 < e))
            for m, (t2, e2) in enumerate(points)
            if m != k
        )
        keep.append(not dominated)
    return keep


def error_rows(scene, ref, results, exact_is_reference: bool) -> list[dict]:
    refv = _values(ref)
    rows = []
    for family, label, size, seconds, m, tmin in results:
        est, se = _values(m), _ses(m)
        for q in QUANTITIES:
            if refv[q] == 0:
                err = abs(est[q])  # absolute error where the reference is zero
                rse = se[q]
            else:
                err = abs(est[q] - refv[q]) / abs(refv[q])
                rse = se[q] / abs(refv[q])
            if family == "exact" and exact_is_reference:
                err = 0.0
            rows.append(
                dict(
                    name=f"{scene}: {label} {q} error",
                    value=float(err),
                    unit="relative",
                    scene=scene,
                    quantity=q,
                    estimator=label,
                    family=family,
                    size=size,
                    seconds=float(seconds),
                    seconds_min=float(tmin),
                    estimate=est[q],
                    reference=refv[q],
                    reported_rel_se=float(rse),
                    pareto=False,
                    summary=False,
                )
            )
    for q in QUANTITIES:
        sel = [r for r in rows if r["quantity"] == q]
        for r, p in zip(sel, pareto([(r["seconds"], r["value"]) for r in sel]), strict=True):
            r["pareto"] = bool(p)
    return rows


def plot(scene: str, rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    styles = {
        "voxels d=3": ("tab:blue", "s"),
        "voxels d=13": ("tab:cyan", "D"),
        "mc": ("tab:red", "o"),
        "qmc": ("tab:green", "^"),
        "exact": ("tab:purple", "*"),
    }
    fig, axes = plt.subplots(2, 2, figsize=(11, 8.5))
    for ax, q in zip(axes.ravel(), QUANTITIES, strict=True):
        sel = [r for r in rows if r["quantity"] == q]
        nonzero = [r["value"] for r in sel if r["value"] > 0]
        floor = 10.0 ** (math.floor(math.log10(min(nonzero))) - 1) if nonzero else FLOOR
        for fam, (col, mk) in styles.items():
            fr = [r for r in sel if r["family"] == fam]
            if not fr:
                continue
            t = [r["seconds"] for r in fr]
            e = [max(r["value"], floor) for r in fr]
            lab = (
                fam
                if fam != "exact" or any(r["value"] > 0 for r in fr)
                else "exact (= reference, drawn at floor)"
            )
            ax.loglog(
                t,
                e,
                marker=mk,
                color=col,
                ls="-" if len(fr) > 1 else "none",
                label=lab,
                ms=8 if fam == "exact" else 5,
            )
            if fam in ("mc", "qmc"):
                ax.loglog(
                    t, [max(r["reported_rel_se"], floor) for r in fr], color=col, ls=":", lw=1
                )
        front = sorted((r for r in sel if r["pareto"]), key=lambda r: r["seconds"])
        if front:
            ft = [r["seconds"] for r in front]
            fe = [max(r["value"], floor) for r in front]
            ax.step(ft, fe, where="post", color="k", lw=1.2, alpha=0.6, label="Pareto front")
            for r in front:
                ax.annotate(
                    r["estimator"],
                    (r["seconds"], max(r["value"], floor)),
                    fontsize=6,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set_xlabel("seconds (median; render + measure for voxels)")
        ax.set_ylabel(f"relative error of {LABELS[q]}")
        ax.set_title(f"{scene}: {LABELS[q]}")
        ax.grid(True, which="both", alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(f"Error vs time, scene '{scene}' (dotted: reported standard error of one run)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def run(ctx: Run) -> list[dict]:
    import voxsinter as vs

    cfg = settings(ctx)
    rows = warm_up()
    scene_list, setup_rows = scenes(cfg)
    rows += setup_rows
    detail: list[dict] = []
    for scene, compact, ref in scene_list:
        results = run_voxels(compact, cfg["voxels"])
        for method in ("mc", "qmc"):
            res, skipped = run_points(compact, method, cfg["points"])
            results += res
            rows += skipped
        t, tmin, m = _time(lambda c=compact: vs.sphere_measures(c, method="exact"))
        results.append(("exact", "exact", 0, t, m, tmin))
        er = error_rows(scene, ref, results, exact_is_reference=scene != "sc")
        detail += er
        for q in QUANTITIES:
            front = sorted(
                (r for r in er if r["quantity"] == q and r["pareto"]), key=lambda r: r["seconds"]
            )
            rows.append(
                dict(
                    name=f"{scene}: Pareto front of {LABELS[q]}",
                    value="; ".join(r["estimator"] for r in front),
                    unit="",
                    scene=scene,
                    quantity=q,
                )
            )
        if scene == "sc":
            worst = max(r["value"] for r in er if r["family"] == "exact")
            rows.append(
                dict(
                    name="sc: exact vs closed form, worst relative error",
                    value=worst,
                    unit="relative",
                    target="< 1e-12",
                    passed=bool(worst < 1e-12),
                )
            )
        plot(scene, er, ctx.file("png", scene))
    rows += detail
    ctx.write_csv(rows)
    _print_table([r for r in rows if r.get("summary", True)] + detail)
    return rows


def _print_table(rows: list[dict]) -> None:
    print(f"{'name':62s} {'value':>14s} {'seconds':>9s} pareto")
    for r in rows:
        v = r["value"]
        v = f"{v:14.4g}" if isinstance(v, float) else f"{v!s:>14s}"
        s = f"{r['seconds']:9.3g}" if "seconds" in r else " " * 9
        print(f"{r['name'][:62]:62s} {v} {s} {'*' if r.get('pareto') else ''}")


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
