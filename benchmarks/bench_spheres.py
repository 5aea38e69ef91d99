"""Error against time of sphere_measures (mc and qmc) on the simple cubic cell and a green RVE.

Cases
-----
* ``sc``: the simple cubic cell, R = 0.6 (closed forms in voxsinter.core.reference): true errors.
* ``rve``: a green compact of 14,301 spheres, ``vs.pack(14301, cv=0.24, mean_overlap=0.005)``
  (cached in the temp directory; a Boolean-model stand-in with independent uniform centres if
  voxsinter.packing.deposition is unavailable, said so in the rows): errors against a long qmc run.

Methods: ``mc`` (random points, the reference study's method), ``qmc`` (scrambled Sobol; V_V^S by
exact vertical lines), and the two peers that separate the gains: ``mc-lines`` and
``qmc-points``. Every timing is the median of repeats after a warm-up call that compiles the
numba kernels (compile time reported apart).

Rows: name, value, unit (and target, passed where the issue names one) plus context columns.
Run ``python -m benchmarks.bench_spheres [--quick | --tiny] [--out DIR]``; writes spheres.csv
and spheres_error_time.png. ``--tiny``: a 2,000-sphere stand-in, small budgets, no targets.
"""

from __future__ import annotations

import csv
import hashlib
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import voxsinter as vs

from ._common import Run, script_main

FIELDS = ("vv", "sv_sv", "sv_ss")
METHODS = {  # label -> (method, volume)
    "mc": ("mc", "points"),
    "qmc": ("qmc", "lines"),
    "mc-lines": ("mc", "lines"),
    "qmc-points": ("qmc", "points"),
}
N_RVE = 14301
SEED = 2026


def _stand_in(n):
    """Independent uniform centres (a Boolean model), not a deposited packing."""
    rng = np.random.default_rng(SEED)
    r = vs.lognormal_radii(n, cv=0.24, rng=rng)
    r *= (0.6 * 1.2**3 / (4 / 3 * math.pi * np.sum(r**3))) ** (1 / 3)
    c = r[:, None] + rng.random((n, 3)) * (1.2 - 2 * r[:, None])
    return vs.Compact(c, r)


def _rve(tiny: bool):
    """The 14,301-sphere green RVE (packed once, cached) and a note on how it was made."""
    if tiny:
        return _stand_in(2000), "Boolean-model stand-in, 2000 spheres (--tiny)"
    try:  # the cache is keyed by the packing code, so a changed packer packs afresh
        import voxsinter.packing.deposition as packing

        key = hashlib.sha1(Path(packing.__file__).read_bytes()).hexdigest()[:10]
    except ImportError:
        key = "none"
    cache = Path(tempfile.gettempdir()) / f"voxsinter-bench-spheres-rve-{N_RVE}-{SEED}-{key}.npz"
    if cache.exists():
        try:
            return vs.Compact.load(cache), "vs.pack (cached)"
        except ValueError:
            pass
    try:
        t0 = time.perf_counter()
        comp = vs.pack(N_RVE, cv=0.24, mean_overlap=0.005, rng=SEED)
        note = f"vs.pack ({time.perf_counter() - t0:.0f} s)"
        comp.save(cache)
        return comp, note
    except (ImportError, AttributeError, NotImplementedError):
        return _stand_in(N_RVE), "Boolean-model stand-in (vs.pack unavailable)"


def _run(comp, label, n, seed):
    method, volume = METHODS[label]
    t0 = time.perf_counter()
    m = vs.sphere_measures(comp, method=method, volume=volume, n_points=int(n), rng=seed)
    return m, time.perf_counter() - t0


def _run_vv(comp, label, n, seed):
    """V_V^S alone: (value, standard error, points used, seconds including the setup)."""
    from voxsinter.core.progress import progress_bar
    from voxsinter.measure.spheres.sampling import _estimate, _Setup

    method, volume = METHODS[label]
    t0 = time.perf_counter()
    setup = _Setup(comp, comp.rve, lines=volume == "lines")
    with progress_bar(total=n, enabled=False) as bar:
        v, e, used = _estimate(setup, "vv", method, int(n), np.random.default_rng(seed), 16, bar)
    return v, e, used, time.perf_counter() - t0


def _at_time(times, errs, t):
    """Relative error at time t by log-log interpolation (extrapolated as err ~ t^-1/2 past the
    ends); returns (value, extrapolated?)."""
    lt, le = np.log(np.asarray(times)), np.log(np.asarray(errs))
    order = np.argsort(lt)
    lt, le = lt[order], le[order]
    x = math.log(t)
    if x < lt[0]:
        return float(np.exp(le[0] - 0.5 * (x - lt[0]))), True
    if x > lt[-1]:
        return float(np.exp(le[-1] - 0.5 * (x - lt[-1]))), True
    return float(np.exp(np.interp(x, lt, le))), False


def run(ctx: Run) -> list[dict]:
    quick, tiny = ctx.quick, ctx.tiny
    rows: list[dict] = []
    load = os.getloadavg()[0]
    budgets = (
        [10**5, 3 * 10**5, 10**6]
        if quick
        else [10**5, 3 * 10**5, 10**6, 3 * 10**6, 10**7, 3 * 10**7]
    )
    peer_max = 10**6 if quick else 3 * 10**6  # the peers only show where the gain comes from
    n_ref = 2 * 10**6 if quick else 5 * 10**7
    n_target = 10**6 if quick else 4 * 10**6
    max_reps = 1 if quick else 3
    if tiny:
        budgets, peer_max, n_ref, n_target = [20_000, 60_000], 60_000, 200_000, 60_000

    sc = vs.simple_cubic(0.6)
    rve, note = _rve(tiny)
    rows.append(
        dict(
            name="rve spheres in the box",
            value=rve.n,
            unit="spheres",
            case="rve",
            note=f"{note}; {N_RVE} requested",
        )
    )
    rows.append(
        dict(
            name="rve spheres meeting the RVE",
            value=int(rve.meets().sum()),
            unit="spheres",
            case="rve",
        )
    )
    # ---- warm-up: numba compilation (cache=True makes later processes faster)
    t0 = time.perf_counter()
    for label in METHODS:
        _run(sc, label, 2000, 0)
    rows.append(
        dict(
            name="compile+first call",
            value=time.perf_counter() - t0,
            unit="s",
            case="sc",
            note="numba JIT of all kernels (or cache load)",
        )
    )

    curves = {}
    for case, comp in (("sc", sc), ("rve", rve)):
        if case == "sc":
            ref = vs.simple_cubic_measures(0.6)
            ref_note = "closed form"
        else:
            ref, t_ref = _run(comp, "qmc", n_ref, 999)
            ref_rve = ref
            ref_note = f"qmc run of {ref.n_points} points ({t_ref:.0f} s)"
            rows.append(
                dict(
                    name="rve reference time",
                    value=t_ref,
                    unit="s",
                    case=case,
                    n_points=ref.n_points,
                    note=note,
                )
            )
            for f in FIELDS:
                rows.append(
                    dict(
                        name=f"rve reference {f}",
                        value=getattr(ref, f),
                        unit="1/L" if f != "vv" else "1",
                        case=case,
                        rel_err=getattr(ref, f + "_err") / getattr(ref, f),
                    )
                )
        for label in METHODS:
            pts = []
            for n in budgets:
                if label in ("mc-lines", "qmc-points") and n > peer_max:
                    continue
                reps = max_reps if n <= 10**6 else 1
                runs = [_run(comp, label, n, 10 * k + 1) for k in range(reps)]
                t = float(np.median([r[1] for r in runs]))
                m = runs[0][0]
                row = dict(
                    name=f"{case} {label} time",
                    value=t,
                    unit="s",
                    case=case,
                    method=label,
                    n_requested=n,
                    n_points=m.n_points,
                    repeats=reps,
                    points_per_s=m.n_points / t,
                    summary=False,
                )
                for f in FIELDS:
                    v = getattr(m, f)
                    row[f"{f}_rel_se"] = getattr(m, f + "_err") / v
                    # true error: rms over the repeats, relative to the reference
                    row[f"{f}_rel_err"] = math.sqrt(
                        np.mean([(getattr(r[0], f) - getattr(ref, f)) ** 2 for r in runs])
                    ) / getattr(ref, f)
                row["reference"] = ref_note
                rows.append(row)
                pts.append(row)
            curves[(case, label)] = pts
            rows.append(
                dict(
                    name=f"{case} {label} points per second",
                    value=float(np.median([p["points_per_s"] for p in pts])),
                    unit="points/s",
                    case=case,
                    method=label,
                )
            )
            for t in (1.0, 10.0):
                for f in FIELDS:
                    e, extra = _at_time(
                        [p["value"] for p in pts], [p[f"{f}_rel_se"] for p in pts], t
                    )
                    rows.append(
                        dict(
                            name=f"{case} {label} {f} rel. std. error at {t:g} s",
                            value=e,
                            unit="1",
                            case=case,
                            method=label,
                            extrapolated=extra,
                            summary=label in ("mc", "qmc") and f == "vv",
                        )
                    )

    # ---- V_V^S alone (setup + the volume estimator only): the like-for-like comparison
    vv_curves = {}
    for case, comp in (("sc", sc), ("rve", rve)):
        ref_vv = vs.simple_cubic_measures(0.6).vv if case == "sc" else ref_rve.vv
        for label in METHODS:
            pts = []
            for n in budgets:
                if label in ("mc-lines", "qmc-points") and n > peer_max:
                    continue
                reps = max_reps if n <= 10**6 else 1
                runs = [_run_vv(comp, label, n, 10 * k + 3) for k in range(reps)]
                t = float(np.median([r[3] for r in runs]))
                v, e, used, _ = runs[0]
                true = math.sqrt(np.mean([(r[0] - ref_vv) ** 2 for r in runs])) / ref_vv
                row = dict(
                    name=f"{case} {label} vv-only time",
                    value=t,
                    unit="s",
                    case=case,
                    method=label,
                    n_requested=n,
                    n_points=used,
                    repeats=reps,
                    points_per_s=used / t,
                    vv_rel_se=e / v,
                    vv_rel_err=true,
                    summary=False,
                )
                rows.append(row)
                pts.append(row)
            vv_curves[(case, label)] = pts
            rows.append(
                dict(
                    name=f"{case} {label} vv-only points per second",
                    value=float(np.median([p["points_per_s"] for p in pts])),
                    unit="points/s",
                    case=case,
                    method=label,
                )
            )
            for t in (1.0, 10.0):
                e, extra = _at_time([p["value"] for p in pts], [p["vv_rel_se"] for p in pts], t)
                rows.append(
                    dict(
                        name=f"{case} {label} vv-only rel. std. error at {t:g} s",
                        value=e,
                        unit="1",
                        case=case,
                        method=label,
                        extrapolated=extra,
                    )
                )

    # ---- targets on the RVE
    for label in ("qmc", "mc"):
        m, t = _run(rve, label, n_target, 7)
        rows.append(
            dict(
                name=f"rve {label} target run time",
                value=t,
                unit="s",
                target="< 30",
                passed=bool(t < 30),
                case="rve",
                method=label,
                n_points=m.n_points,
            )
        )
        for f, lim in (("vv", 1e-3), ("sv_sv", 3e-3), ("sv_ss", 3e-3)):
            rel = getattr(m, f + "_err") / getattr(m, f)
            rows.append(
                dict(
                    name=f"rve {label} {f} rel. std. error (target run)",
                    value=rel,
                    unit="1",
                    target=f"< {lim:g}",
                    passed=bool(rel < lim and t < 30),
                    case="rve",
                    method=label,
                    time_s=t,
                )
            )
    for case in ("rve", "sc"):
        for kind, cv in (("vv-only", vv_curves), ("all three", curves)):
            for t in (1.0, 10.0):
                e_mc, x1 = _at_time(
                    [p["value"] for p in cv[(case, "mc")]],
                    [p["vv_rel_se"] for p in cv[(case, "mc")]],
                    t,
                )
                e_q, x2 = _at_time(
                    [p["value"] for p in cv[(case, "qmc")]],
                    [p["vv_rel_se"] for p in cv[(case, "qmc")]],
                    t,
                )
                row = dict(
                    name=f"{case} vv accuracy gain qmc/mc at {t:g} s ({kind})",
                    value=e_mc / e_q,
                    unit="x",
                    case=case,
                    extrapolated=x1 or x2,
                )
                if case == "rve" and kind == "vv-only":
                    row.update(target=">= 5", passed=bool(e_mc / e_q >= 5))
                rows.append(row)
    for r in rows:
        if tiny:  # a smoke run on a small stand-in: the targets do not apply
            r.pop("target", None)
            r.pop("passed", None)
        r.setdefault("load_avg_1min", load)
        r.setdefault("quick", quick)
        r.setdefault("rve_source", note)

    _write(rows, ctx.file("csv"))
    _plot(curves, vv_curves, ctx.file("png", "error_time"))
    _print(rows)
    return rows


def _write(rows, path):
    keys = ["name", "value", "unit", "target", "passed"]
    for r in rows:
        keys += [k for k in r if k not in keys]
    from voxsinter.core.atomic import atomic_path

    with atomic_path(path, suffix=".csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(rows)


def _plot(curves, vv_curves, path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(16, 4.8), sharey=True)
    colors = {"vv": "C0", "sv_sv": "C1", "sv_ss": "C2"}
    styles = {"mc": "o-", "qmc": "s-", "mc-lines": "^:", "qmc-points": "v--"}
    for ax, case in zip(axes, ("sc", "rve")):
        for label in METHODS:
            pts = curves[(case, label)]
            t = [p["value"] for p in pts]
            for f in FIELDS:
                if label in ("mc-lines", "qmc-points") and f != "vv":
                    continue  # these peers differ from mc / qmc only in V_V^S
                ax.loglog(
                    t,
                    [p[f"{f}_rel_se"] for p in pts],
                    styles[label],
                    color=colors[f],
                    ms=4,
                    label=f"{label} {f}",
                )
        ax.axhline(1e-3, color="k", lw=0.5, ls=":")
        ax.axhline(3e-3, color="k", lw=0.5, ls=":")
        ax.set_xlabel("wall time per call (s, loaded shared machine)")
        ax.set_title("simple cubic cell R = 0.6" if case == "sc" else f"green RVE, {N_RVE} spheres")
    ax = axes[2]
    for case, mk in (("sc", "--"), ("rve", "-")):
        for label in METHODS:
            pts = vv_curves[(case, label)]
            ax.loglog(
                [p["value"] for p in pts],
                [p["vv_rel_se"] for p in pts],
                mk,
                marker={"mc": "o", "qmc": "s", "mc-lines": "^", "qmc-points": "v"}[label],
                ms=4,
                label=f"{case} {label}",
            )
    ax.axhline(1e-3, color="k", lw=0.5, ls=":")
    ax.set_xlabel("wall time per call (s, loaded shared machine)")
    ax.set_title("V_V^S alone (setup + volume estimator)")
    ax.legend(fontsize=7, ncol=2)
    axes[0].set_ylabel("relative standard error")
    axes[1].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    from voxsinter.core.atomic import atomic_path

    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)


def _print(rows):
    print(f"{'name':58s} {'value':>12s} {'unit':10s} {'target':>8s} passed")
    for r in rows:
        v = r["value"]
        vs_ = f"{v:12.4g}" if isinstance(v, float) else f"{v!s:>12s}"
        print(
            f"{r['name']:58s} {vs_} {r['unit']:10s} {r.get('target', ''):>8s} {r.get('passed', '')}"
        )


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
