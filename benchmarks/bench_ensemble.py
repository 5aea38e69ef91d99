"""Ensembles: seed-to-seed bands, realizations in parallel, paired tables (issue 21).

    python -m benchmarks.bench_ensemble [--quick | --tiny] [--out DIR]

Runs the three ensemble scenes shipped in ``data/`` with ``run_ensemble`` (each into a
temporary results folder) and measures

* (a) ``data/ensemble_default.toml``, the default scene (14,301 spheres requested, isotropic,
  voxels 256^3 with tessellation) on 6 realizations: the wall time of the ensemble run serially
  and with ``jobs=2`` (two realizations at once in local processes) and the speed-up (target
  >= 1.5 on this 2-core machine), whether both give the same results.csv byte for byte, and the
  mean Sbar_SS path with its seed-to-seed band: the band's width (the standard deviation of the
  exact Sbar_SS over realizations) and the standard error of the mean at each target;
* (b) ``data/ensemble_overlap.toml``, 0.5% against 5.7% mean overlap (each variant packs its own
  compact from the realization's seed): the paired table Sbar_SS(5.7%) - Sbar_SS(0.5%) per
  target, with its seed-to-seed std, standard error and t statistic (n - 1 degrees of freedom);
* (c) ``data/ensemble_lpr.toml``, LPR against isotropic sintering on the same agglomerated green
  compacts: the paired table Sbar_SS(LPR) - Sbar_SS(isotropic) per target, and the wall time of
  its 12 studies with ``jobs=2`` (target < 10 minutes).

The ensembles' own numbers (rows, summary, paired differences) are those an ensemble writes
(results.csv, summary.csv, paired.csv); this script only runs them, times them and collects
them. A JIT / cache load (a tiny study) runs first and is reported apart. MKL runs one thread
per process (``MKL_NUM_THREADS=1`` unless set), so that the LPR ensemble's rows are the same
from run to run. Each timing row also gives the CPU seconds per wall second of the run
(``cores_used``: a serial study already uses numba's threads) and the machine's load before and
after it.

Writes ensemble.csv (summary rows), ensemble_default_band.csv (per target: mean, std and
standard error over realizations), ensemble_overlap_paired.csv and ensemble_lpr_paired.csv (per
target: mean paired difference of Sbar_SS, its std, se, t and n; and of V_V^S), the
per-realization rows of each ensemble (ensemble_<scene>_rows.csv), and one figure per ensemble
(ensemble_default.png, ensemble_overlap.png, ensemble_lpr.png: the mean paths with their bands
and every realization faintly, and the band widths or the paired differences).
``--quick``: 2,000 / 3,000 / 400 spheres requested, 4 / 4 / 3 realizations, LPR to 0.75, voxels
96^3 (benchmarks/results/quick/); ``--tiny``: 400 / 400 / 150 spheres, 2 realizations each,
voxels 32^3, LPR to 0.70.
"""

from __future__ import annotations

import os
import resource
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ._common import Run, print_rows, script_main, set_thread_defaults

DATA = Path(__file__).resolve().parents[1] / "data"
SCENES = ("default", "overlap", "lpr")
SPEEDUP_TARGET = 1.5
LPR_SECONDS_TARGET = 600.0
SOURCE = "spheres_exact"
#: Per mode and scene: overrides of the shipped scene (section -> key -> value).
SIZES = {
    "full": {"default": {}, "overlap": {}, "lpr": {}},
    "quick": {
        "default": {"scene": {"realizations": 4}, "packing": {"n": 2000},
                    "measures": {"voxels": 96, "tessellation_every": 12}},
        "overlap": {"scene": {"realizations": 4}, "packing": {"n": 3000}},
        "lpr": {"scene": {"realizations": 3}, "packing": {"n": 400},
                "sintering": {"vv": [0.70, 0.75]}},
    },
    "tiny": {
        "default": {"scene": {"realizations": 2}, "packing": {"n": 400},
                    "measures": {"voxels": 32, "tessellation_every": 8}},
        "overlap": {"scene": {"realizations": 2}, "packing": {"n": 400}},
        "lpr": {"scene": {"realizations": 2}, "packing": {"n": 150},
                "sintering": {"vv": [0.70]}},
    },
}  # fmt: skip
#: The paired-table columns written per target.
PAIRED_COLUMNS = ("variant", "reference", "label", "target_vv", "n")
PAIRED_MEASURES = (
    f"{SOURCE}_sss_diff",
    f"{SOURCE}_sss_diff_std",
    f"{SOURCE}_sss_diff_se",
    f"{SOURCE}_sss_t",
    f"{SOURCE}_vv_diff",
)


def scene_dict(name: str, mode: str = "full") -> dict:
    """The scene ``data/ensemble_<name>.toml`` (validated, every default filled in) with the
    sizes of ``mode`` applied."""
    import voxsinter as vs

    scene = vs.load_scene(DATA / f"ensemble_{name}.toml")
    for sec, values in SIZES[mode][name].items():
        scene[sec].update(values)
    return vs.load_scene(scene)


def _cpu_seconds() -> float:
    """CPU seconds of this process and of its children that have exited (the workers)."""
    own, kids = (
        resource.getrusage(resource.RUSAGE_SELF),
        resource.getrusage(resource.RUSAGE_CHILDREN),
    )
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _run(scene: dict, out: Path, jobs: int):
    """(seconds, EnsembleResult, conditions) of one ensemble run into a fresh folder;
    conditions: the CPU seconds per wall second it used (numba threads count) and the
    machine's 1-minute load average before and after (other jobs on the cores)."""
    from voxsinter.workflow.ensemble import run_ensemble

    load0, cpu0, t0 = os.getloadavg()[0], _cpu_seconds(), time.perf_counter()
    res = run_ensemble(scene, out=out, jobs=jobs)
    sec = time.perf_counter() - t0
    cond = dict(
        cores_used=round((_cpu_seconds() - cpu0) / sec, 3),
        load_before=round(load0, 2),
        load_after=round(os.getloadavg()[0], 2),
    )
    return sec, res, cond


def _failures(res) -> list[str]:
    """'r02/lpr: <error>' for every study of the ensemble that did not complete."""
    out = []
    for rec in res.manifest.get("realizations", []):
        for name, v in (rec.get("variants") or {}).items():
            if v.get("status") != "complete":
                out.append(f"r{rec['realization']:02d}/{name}: {v.get('error', v.get('status'))}")
        if not rec.get("variants"):
            out.append(f"r{rec['realization']:02d}: {rec.get('status')}")
    return out


def _health(rows: list[dict], key: str, res, k: int) -> None:
    fails = _failures(res)
    rows.append(dict(name=f"{key}: ensemble status ({k} realizations)", value=res.status, unit=""))
    n = res.summary.column("n") if len(res.summary) else np.zeros(1)
    rows.append(
        dict(name=f"{key}: realizations in the summary, fewest at any step", value=int(np.min(n)),
             unit="realizations")
    )  # fmt: skip
    for f in fails:
        rows.append(dict(name=f"{key}: failed study {f}", value=1, unit="", summary=False))


def band_table(summary) -> list[dict]:
    """Per variant and step: mean, seed-to-seed std and standard error of Sbar_SS (and of
    V_V^S) over the realizations, from an ensemble's summary."""
    out = []
    for r in summary.rows:
        out.append(
            {
                "variant": r.get("variant"),
                "label": r["label"],
                "target_vv": r["target_vv"],
                "n": r["n"],
                "vv_mean": r[f"{SOURCE}_vv_mean"],
                "vv_std": r[f"{SOURCE}_vv_std"],
                "sss_mean": r[f"{SOURCE}_sss_mean"],
                "sss_std": r[f"{SOURCE}_sss_std"],
                "sss_se": r[f"{SOURCE}_sss_se"],
            }
        )
    return out


def paired_table(paired) -> list[dict]:
    """The per-target rows of an ensemble's paired table, cut to Sbar_SS and V_V^S."""
    return [{c: r.get(c) for c in (*PAIRED_COLUMNS, *PAIRED_MEASURES)} for r in paired.rows]


def _figure(res, title: str, right: str):
    """The mean paths with their bands and every realization (left) and, on the right, the band
    widths per target (``right="band"``) or the paired differences with their error bars."""
    from matplotlib.figure import Figure

    from voxsinter.viz.plot import plot_ensemble

    fig = Figure(figsize=(12, 4.8), layout="constrained")
    ax, ax2 = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    plot_ensemble(res.summary, rows=res.rows, source=SOURCE, band="std", ax=ax, title=title)
    if right == "band":
        for k, (variant, sel) in enumerate(_by_variant(res.summary.rows).items()):
            x = np.array([r[f"{SOURCE}_vv_mean"] for r in sel])
            ax2.plot(x, [r[f"{SOURCE}_sss_std"] for r in sel], "o-", color=f"C{k}",
                     label=f"{variant}: std (band half-width)")  # fmt: skip
            ax2.plot(x, [r[f"{SOURCE}_sss_se"] for r in sel], "s--", color=f"C{k}", alpha=0.7,
                     label=f"{variant}: standard error of the mean")  # fmt: skip
        ax2.set_ylabel("seed-to-seed spread of Sbar_SS")
        ax2.set_title("band width per target", fontsize=10)
    else:
        for k, (variant, sel) in enumerate(_by_variant(res.paired.rows).items()):
            sel = [r for r in sel if np.isfinite(r["target_vv"])]
            x = np.array([r["target_vv"] for r in sel])
            d = np.array([r[f"{SOURCE}_sss_diff"] for r in sel])
            sd = np.nan_to_num([r[f"{SOURCE}_sss_diff_std"] for r in sel])
            se = np.nan_to_num([r[f"{SOURCE}_sss_diff_se"] for r in sel])
            c = f"C{k + 1}"
            ax2.fill_between(x, d - sd, d + sd, color=c, alpha=0.15, lw=0)
            label = f"{variant} - {sel[0]['reference']}: mean +- se (band: std)"
            ax2.errorbar(x, d, yerr=se, color=c, marker="o", capsize=3, label=label)
            for xi, di, r in zip(x, d, sel):
                t = r[f"{SOURCE}_sss_t"]
                ax2.annotate(
                    f"t {t:.1f}", (xi, di), textcoords="offset points", xytext=(4, 6),
                    fontsize=7, color=c,
                )  # fmt: skip
        ax2.axhline(0.0, color="k", lw=0.8)
        ax2.set_ylabel("paired difference of Sbar_SS (same realization)")
        n = int(np.min(res.paired.column("n"))) if len(res.paired) else 0
        ax2.set_title(f"paired difference per target ({n} realizations)", fontsize=10)
    ax2.set_xlabel("V_V^S")
    ax2.grid(True, lw=0.4, alpha=0.5)
    ax2.legend(fontsize=7)
    return fig


def _by_variant(rows: list[dict]) -> dict:
    out: dict = {}
    for r in rows:
        out.setdefault(r.get("variant"), []).append(r)
    return out


def _label_text(r: dict) -> str:
    return "green" if r["label"] == "green" else f"V_V^S {r['target_vv']:.2f}"


def run(ctx: Run) -> list[dict]:
    import voxsinter as vs
    from voxsinter.core.results import ResultsTable
    from voxsinter.viz.plot import save_figure

    # One MKL thread per process (a value the user set is kept): PARDISO on two threads sums in
    # a varying order, so LPR runs differ from run to run (by 1e-9 in V_V^S after 50 steps; by
    # 7e-4 in the paired mean of Sbar_SS at 0.80 between two full runs of this script), and two
    # workers of two threads each would oversubscribe the two cores. Workers inherit it.
    set_thread_defaults(MKL_NUM_THREADS=1)
    full = not ctx.quick
    rows: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="bench_ensemble_") as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        warm = scene_dict("default", "tiny")
        warm["scene"]["realizations"] = 1
        warm["outputs"].update(tiff=False, figures=False, views=False, save_compacts=False)
        vs.run_scene(warm, out=tmp / "warmup")
        rows.append(
            dict(name="JIT/cache load (one tiny study)", value=time.perf_counter() - t0, unit="s")
        )

        # ---- (a) the default scene: serial against two processes, and its band -------------
        scene = scene_dict("default", ctx.mode)
        k, n = scene["scene"]["realizations"], scene["packing"]["n"]
        t_serial, serial, c_serial = _run(scene, tmp / "default_serial", jobs=1)
        t_par, par, c_par = _run(scene, tmp / "default_jobs2", jobs=2)
        what = f"default scene, {k} realizations of {n} spheres requested"
        rows.append(dict(name=f"{what}: serial (jobs 1)", value=t_serial, unit="s", **c_serial))
        rows.append(dict(name=f"{what}: jobs 2", value=t_par, unit="s", **c_par))
        for label, c in (("serial", c_serial), ("jobs 2", c_par)):
            rows.append(
                dict(
                    name=f"default, {label}: CPU seconds per wall second (machine load "
                    f"{c['load_before']:.1f} before, {c['load_after']:.1f} after)",
                    value=c["cores_used"],
                    unit="cores",
                )
            )
        speedup = t_serial / t_par
        rows.append(
            dict(
                name=f"{what}: speed-up of jobs 2 over serial",
                value=speedup,
                unit="x",
                target=f">= {SPEEDUP_TARGET:g}" if full else "",
                passed=bool(speedup >= SPEEDUP_TARGET) if full else "",
            )
        )
        same = serial.rows.to_text() == par.rows.to_text()
        rows.append(
            dict(
                name="default: results.csv of jobs 2 equals the serial one byte for byte",
                value=same,
                unit="",
                target="identical",
                passed=bool(same),
            )
        )
        _health(rows, "default", serial, k)
        band = band_table(serial.summary)
        ctx.write_csv(band, "default_band")
        serial.rows.to_csv(ctx.file("csv", "default_rows"))
        for r in band:
            rows.append(
                dict(
                    name=f"default: seed-to-seed std of Sbar_SS at {_label_text(r)} "
                    f"(mean {r['sss_mean']:.4f}, se {r['sss_se']:.2g}, n {r['n']})",
                    value=r["sss_std"],
                    unit="",
                    mean=r["sss_mean"],
                    se=r["sss_se"],
                    n=r["n"],
                )
            )
        fig = _figure(serial, f"default scene, {k} realizations: mean +- seed-to-seed std", "band")
        save_figure(fig, ctx.file("png", "default"), dpi=130)

        # ---- (b) overlap and (c) LPR: paired tables ----------------------------------------
        for key, title in (
            ("overlap", "overlap 0.5% vs 5.7%, isotropic"),
            ("lpr", "LPR vs isotropic, same agglomerated green compacts"),
        ):
            scene = scene_dict(key, ctx.mode)
            k, n = scene["scene"]["realizations"], scene["packing"]["n"]
            sec, res, cond = _run(scene, tmp / key, jobs=2)
            studies = k * len(scene["variants"])
            is_lpr = key == "lpr"
            rows.append(
                dict(
                    name=f"{key}: {studies} studies ({k} realizations x {len(scene['variants'])} "
                    f"variants, {n} spheres requested), jobs 2",
                    value=sec,
                    unit="s",
                    target=f"< {LPR_SECONDS_TARGET:g} s" if full and is_lpr else "",
                    passed=bool(sec < LPR_SECONDS_TARGET) if full and is_lpr else "",
                    **cond,
                )
            )
            _health(rows, key, res, k)
            res.rows.to_csv(ctx.file("csv", f"{key}_rows"))
            paired = res.paired if res.paired is not None else ResultsTable()
            table = paired_table(paired)
            ctx.write_csv(table, f"{key}_paired")
            for r in table:
                d, se, t = (r[f"{SOURCE}_sss_diff"], r[f"{SOURCE}_sss_diff_se"],
                            r[f"{SOURCE}_sss_t"])  # fmt: skip
                rows.append(
                    dict(
                        name=f"{key}: Sbar_SS({r['variant']}) - Sbar_SS({r['reference']}) at "
                        f"{_label_text(r)}, mean of {r['n']} paired realizations "
                        f"(se {se:.2g}, t {t:.1f})",
                        value=d,
                        unit="",
                        se=se,
                        t=t,
                        n=r["n"],
                    )
                )
            if len(res.summary) and res.paired is not None and len(res.paired):
                fig = _figure(res, f"{title}, {k} realizations", "paired")
                save_figure(fig, ctx.file("png", key), dpi=130)

    ctx.write_csv(rows)
    print_rows(rows)
    return rows


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
