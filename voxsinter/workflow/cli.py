"""The ``voxsinter`` command line: run, pack, measure, compare, view, scene.

(The benchmarks are not part of the installed package: run them from a clone of the repository
with ``python -m benchmarks``.)
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path

from voxsinter import __version__
from voxsinter.core import defaults as D


def _log(msg: str) -> None:
    print(f"[voxsinter] {msg}", file=sys.stderr, flush=True)


def _cmd_run(args) -> int:
    from voxsinter.workflow.ensemble import EnsembleResult
    from voxsinter.workflow.study import run_scene

    t0 = time.perf_counter()
    res = run_scene(
        args.scene,
        out=args.out,
        quick=args.quick,
        resume=args.resume,
        progress=not args.no_progress,
        log=_log,
        realizations=args.realizations,
        jobs=args.jobs,
        scheduler=args.scheduler,
    )
    seconds = time.perf_counter() - t0
    if isinstance(res, EnsembleResult):
        m = res.manifest
        print(
            f"results in {res.out} ({res.status}: {m['realizations_used']} of "
            f"{len(m['realizations'])} realization(s) x {len(m['variants'])} variant(s), "
            f"{len(res.rows)} rows, {seconds:.1f} s)"
        )
        for rec in m["realizations"]:
            if rec["status"] != "complete":
                print(f"  r{rec['realization']:02d} {rec['status']}: {rec.get('error') or ''}")
        _print_summary(res.summary)
        return 1 if res.status == "failed" else 0
    rows = res.rows
    print(f"results in {res.out} ({len(rows)} steps, {seconds:.1f} s)")
    _print_rows(rows)
    _print_pore_closure(res.manifest.get("pore_closure"))
    return 0


def _print_summary(summary) -> None:
    """Mean V_V^S and Sbar_SS +- their seed-to-seed standard deviation, per variant and step."""
    if not len(summary):
        return
    cols = summary.columns
    prefixes = [c[: -len("_sss_mean")] for c in cols if c.endswith("_sss_mean")]
    prefixes = [p for p in prefixes if f"{p}_vv_mean" in cols]
    head = f"{'variant':>12} {'label':>9} {'n':>3} " + " ".join(
        f"{p + ' vv':>18} {p + ' sss (mean +- std)':>28}" for p in prefixes
    )
    print(head)
    for r in summary.rows:
        cells = " ".join(
            f"{r[p + '_vv_mean']:18.5f} {r[p + '_sss_mean']:17.5f} +- {r[p + '_sss_std']:<7.5f}"
            for p in prefixes
        )
        print(f"{r.get('variant', ''):>12} {r['label']:>9} {r['n']:>3} {cells}")


def _print_pore_closure(pc: dict | None) -> None:
    """The two pore events with their V_V^S brackets (pore_closure.csv)."""
    if not pc:
        return
    for name, what in (
        ("closed_half", "closed porosity = porosity / 2"),
        ("stop_spanning", "void stops spanning the RVE"),
    ):
        v, lo, hi = (pc[f"vv_{name}{s}"] for s in ("", "_low", "_high"))
        at = "not reached" if v is None else f"V_V^S {v:.4f} (between {lo:.4f} and {hi:.4f})"
        print(f"pore closure ({pc['method']}): {what}: {at}")


def _print_rows(rows) -> None:
    if not rows:
        return
    prefixes = sorted({k[: -len("_vv")] for k in rows[0] if k.endswith("_vv") and k != "target_vv"})
    head = f"{'step':>4} {'label':>9} " + " ".join(
        f"{p + ' vv':>18} {p + ' sss':>18}" for p in prefixes
    )
    print(head)
    for r in rows:
        cells = " ".join(f"{r[p + '_vv']:18.5f} {r[p + '_sss']:18.5f}" for p in prefixes)
        print(f"{r['step']:>4} {r['label']:>9} {cells}")


def _cmd_pack(args) -> int:
    import voxsinter as vs

    t0 = time.perf_counter()
    compact = vs.pack(
        args.n,
        cv=args.cv,
        method=args.method,
        mean_overlap=args.overlap,
        box=args.box,
        rng=args.seed,
        progress=not args.no_progress,
    )
    if args.voids:
        compact = vs.agglomerate(
            compact, n_voids=args.voids, void_radius=args.void_radius, rng=args.seed + 1
        )
    elapsed = time.perf_counter() - t0
    stats = vs.packing_stats(compact)
    path = compact.save(args.output)
    print(f"{compact!r}\nwritten to {path} in {elapsed:.1f} s")
    for k in stats.__dataclass_fields__:
        print(f"  {k:>16}: {getattr(stats, k)}")
    return 0


def _threshold(text: str):
    if text in ("otsu", "midpoint"):
        return text
    try:
        return float(text)
    except ValueError:
        raise ValueError(
            f"--threshold must be 'otsu', 'midpoint' or a grey level, got {text!r}"
        ) from None


def _image_options(args) -> dict:
    """The segmentation and measurement options shared by ``measure`` and ``compare``."""
    from voxsinter.measure.image.units import check_pixel_size, parse_length

    size = unit = None
    if args.pixel_size is not None:
        try:
            size, unit = parse_length(args.pixel_size, "--pixel-size")
        except ValueError as exc:
            if args.pixel_size.strip().startswith("-"):
                raise ValueError(
                    f"--pixel-size must be positive, got {args.pixel_size!r}"
                ) from None
            raise exc from None
        check_pixel_size(size, unit, "--pixel-size")
    return {
        "kind": args.kind,
        "pixel_size": size,
        "unit": unit,
        "threshold": _threshold(args.threshold),
        "denoise": args.denoise,
        "sigma": args.sigma,
        "invert": args.invert,
        "directions": args.directions if args.directions == "iur" else int(args.directions),
        "every": args.every,
        "rng": args.seed,  # 0 by default: results of the command line are reproducible
        "extrapolate": args.extrapolate,
    }


def _series_options(args) -> dict:
    out = {"bins": tuple(args.bins), "saf_range": tuple(args.saf_range)}
    if getattr(args, "ca_range", None) is not None:  # compare spans both series' cells
        out["ca_range"] = tuple(args.ca_range)
    return out


def _logged_warnings(caught) -> None:
    """Warnings met while measuring (under-resolution, colour converted): findings, told."""
    for w in caught:
        _log(f"warning: {w.message}")


def _print_images(rows) -> None:
    head = (
        f"{'image':>24} {'kind':>6} {'V_V':>7} {'S_V':>11} {'unit':>4} {'chord s/p px':>13} "
        f"{'pores':>6} {'SAF peak':>8} {'move':>4}"
    )
    print(head)
    for r in rows:
        name = Path(r["image"]).name[-24:]
        chords = f"{r['solid_chord_px']:.3g}/{r['pore_chord_px']:.3g}"
        print(
            f"{name:>24} {r['kind']:>6} {r['vv']:7.4f} {r['sv']:11.5g} {r['unit']:>4} "
            f"{chords:>13} {r['n_pores']:>6} {r['saf_peak']:8.3f} {r.get('move', ''):>4}"
            + ("  UNDER-RESOLVED" if r["under_resolved"] else "")
        )


def _disector(distance: str | None, results):
    """The disector table of consecutive 2-D sections, or None without --disector-distance."""
    if distance is None:
        return None
    from voxsinter.measure.image.units import convert_length, parse_length
    from voxsinter.workflow import image_study as study

    if len(results) < 2:
        raise ValueError("--disector-distance needs two or more 2-D sections")
    unit = results[0].data.unit
    try:
        d = float(distance)
    except ValueError:
        value, given = parse_length(distance, name="--disector-distance")
        try:
            d = convert_length(value, given, unit)
        except ValueError:
            raise ValueError(
                f"--disector-distance {distance!r} is in {given}, the sections in {unit}: "
                f"give it in {unit}"
            ) from None
    return study.disector_table(results, d)


def _cmd_measure(args) -> int:
    import warnings

    import numpy as np

    from voxsinter.core.results import ResultsTable
    from voxsinter.workflow import image_study as study

    paths, vv = study.series_sources(args.images, folder_as_series=args.series)
    options = _image_options(args)
    series = len(paths) > 1 or vv is not None or args.series
    if series and args.no_tessellation:
        raise ValueError("--no-tessellation is for one image; a series needs its SAF-CA maps")
    # everything is measured before anything is written: a bad image leaves no partial results
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        if series:
            res = study.measure_series(paths, vv=vv, **_series_options(args), **options)
            results, table, maps, path = res.results, res.table, res.maps, res.path
        else:
            one = study.measure_file(
                paths[0],
                tessellation=not args.no_tessellation,
                bins=tuple(args.bins),
                ca_range=None if args.ca_range is None else tuple(args.ca_range),
                saf_range=tuple(args.saf_range),
                **options,
            )
            results, table, path = [one], ResultsTable([one.row]), None
            maps = [one.map] if one.map is not None else []
    _logged_warnings(caught)
    disector = _disector(args.disector_distance, results)
    with _staged(args.out) as out:
        written = study.write_series(out, results, table=table, maps=maps, path=path)
        if disector is not None:
            written.append(disector.to_csv(out / "disector.csv"))
    written = [Path(args.out) / w.relative_to(out) for w in written]
    if series:
        _print_images(table.rows)
        assert path is not None  # a series result always carries its peak path
        for line in path.describe():
            print(f"  {line}")
    else:
        row = table.rows[0]
        print(
            json.dumps(
                {
                    k: (float(v) if isinstance(v, (float, np.floating)) else v)
                    for k, v in row.items()
                },
                indent=2,
            )
        )
    _log(f"{len(written)} files in {args.out}: {written[-1].name} and figures/, segmentation/")
    return 0


def _cmd_compare(args) -> int:
    import warnings

    from voxsinter.core.results import ResultsTable
    from voxsinter.viz import plot
    from voxsinter.workflow import image_study as study

    paths, vv = study.series_sources(args.images, folder_as_series=args.series)
    options = _image_options(args)
    series_opts = _series_options(args)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        measured = study.measure_series(paths, vv=vv, **series_opts, **options)
        simulated, sims, meas = study.compare_study(
            args.results,
            measured,
            variant=args.variant,
            every=args.every,
            directions=options["directions"],
            extrapolate=options["extrapolate"],
            **series_opts,
        )
    _logged_warnings(caught)
    rows = [{"series": "simulated", **r} for r in simulated] + [
        {"series": "measured", **r} for r in meas.table
    ]
    with _staged(args.out) as out:
        written = study.write_series(
            out / "measured", meas.results, table=meas.table, maps=meas.maps, path=meas.path
        )
        for k, sim in enumerate(sims):
            sub = out / "simulated" / (f"r{k:02d}" if len(sims) > 1 else "")
            written += study.write_series(
                sub, sim.results, table=sim.table, maps=sim.maps, path=sim.path
            )
        spread = f", error bars: spread of {len(sims)} realizations" if len(sims) > 1 else ""
        fig = plot.plot_image_comparison(
            simulated,
            meas.table,
            title=f"{Path(args.results).name} (simulated{spread}) vs the images",
        )
        written.append(plot.save_figure(fig, out / "figures" / "compare.png"))
        written.append(ResultsTable(rows).to_csv(out / "compare.csv"))
    out = Path(args.out)
    print("simulated:" if len(sims) == 1 else f"simulated (realization 0 of {len(sims)}):")
    _print_images(sims[0].table.rows)
    print("measured:")
    _print_images(meas.table.rows)
    _log(f"{len(written)} files in {out}: compare.csv, figures/compare.png, measured/, simulated/")
    return 0


@contextlib.contextmanager
def _staged(out: str | Path):
    """A fresh folder beside ``out`` to write into; its files are moved into ``out`` (replacing
    those of an earlier run) only when every write succeeded, so that a refused or failed run
    leaves ``out`` as it was."""
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        yield tmp
        for f in sorted(p for p in tmp.rglob("*") if p.is_file()):
            target = out / f.relative_to(tmp)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.replace(f, target)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _image_arguments(m: argparse.ArgumentParser) -> None:
    """Segmentation and measurement options of ``measure`` and ``compare``."""
    m.add_argument(
        "--kind",
        default="auto",
        choices=["auto", "binary", "label", "grey"],
        help="what the image holds (auto: bool/two values = binary, piecewise-constant "
        "integers with 0 = label, else grey; an ambiguous image asks for this flag)",
    )
    m.add_argument(
        "--pixel-size",
        default=None,
        metavar="SIZE",
        help="pixel (voxel) size with its unit, e.g. 0.05um, '50 nm', from 1e-6 nm to 1 m "
        "(default: the TIFF's resolution tags or ImageJ metadata, else 1 px)",
    )
    m.add_argument(
        "--threshold",
        default="otsu",
        metavar="otsu|midpoint|LEVEL",
        help="grey images: Otsu's threshold, the midpoint of the two phases' histogram modes "
        "(unbiased on partial-volume stacks), or a fixed grey level (above = solid)",
    )
    m.add_argument(
        "--denoise",
        default="none",
        choices=["none", "gaussian", "median"],
        help="grey images: filter before thresholding",
    )
    m.add_argument(
        "--sigma",
        type=float,
        default=1.0,
        help="filter size in pixels (Gaussian sigma, median radius)",
    )
    m.add_argument("--invert", action="store_true", help="the dark phase is the solid")
    m.add_argument(
        "--directions",
        default=str(D.DIRECTIONS),
        choices=["3", "13", "iur"],
        help="3-D stacks: test-line directions (2-D images use the 4 of the plane)",
    )
    m.add_argument(
        "--every",
        type=int,
        default=D.TESSELLATION_EVERY,
        help="3-D stacks: voxels between tessellated sections",
    )
    m.add_argument(
        "--bins",
        type=int,
        nargs=2,
        default=list(D.MAP_BINS),
        metavar=("NCA", "NSAF"),
        help="map bins",
    )
    m.add_argument(
        "--saf-range",
        type=float,
        nargs=2,
        default=list(D.SAF_RANGE),
        metavar=("LO", "HI"),
        help="SAF range of the map bins",
    )
    m.add_argument(
        "--series",
        action="store_true",
        help="a folder is a series of micrographs (not a stack of slices)",
    )
    m.add_argument(
        "--extrapolate",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="also measure the image coarsened by 2 and 4: S_V carries its resolution bias and "
        "error, and is the extrapolate to zero pixel size where the levels converge "
        "(--no-extrapolate: the single pixel size, about 1.3x faster)",
    )
    m.add_argument("--seed", type=int, default=0, help="random test lines (--directions iur)")


def _cmd_view(args) -> int:
    from voxsinter.core.compact import Compact
    from voxsinter.viz import view

    compact = Compact.load(args.compact)
    out = args.output or str(Path(args.compact).with_suffix(".png"))
    backend = view.write_compact_view(compact, out, color_by=args.color_by)
    print(f"view written to {out} ({backend})")
    return 0


def _cmd_scene(args) -> int:
    from voxsinter.workflow.scene import load_scene, scene_reference, scene_to_toml

    if args.reference:
        print(scene_reference())
    else:
        print(scene_to_toml(load_scene(args.scene)))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``voxsinter`` command (one subparser per command)."""
    p = argparse.ArgumentParser(
        prog="voxsinter",
        description=(
            "Virtual powder compacts: pack, sinter, render to voxels and measure, checked against "
            "exact sphere geometry."
        ),
    )
    p.add_argument("--version", action="version", version=f"voxsinter {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    r = sub.add_parser("run", help="run a scene (default: the built-in default scene)")
    r.add_argument("scene", nargs="?", default=None, help="scene TOML file")
    r.add_argument("--out", default="voxsinter-results", help="results folder")
    r.add_argument("--quick", action="store_true", help="a smaller, faster version of the scene")
    r.add_argument("--resume", action="store_true", help="continue an interrupted run in --out")
    r.add_argument("--no-progress", action="store_true", help="no progress bars")
    r.add_argument(
        "--realizations",
        type=int,
        default=None,
        metavar="K",
        help="realizations of the scene (overrides scene.realizations; > 1: an ensemble)",
    )
    r.add_argument(
        "--jobs",
        type=int,
        default=1,
        metavar="N",
        help="ensembles: realizations run at once in local processes",
    )
    r.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDR_OR_FILE",
        help="ensembles: run the realizations on a dask cluster (tcp://host:port or a "
        "scheduler file)",
    )
    r.set_defaults(func=_cmd_run)

    k = sub.add_parser("pack", help="pack a green compact and write it as .npz")
    k.add_argument("-n", "--n", type=int, default=14301)
    k.add_argument("--cv", type=float, default=D.CV)
    k.add_argument(
        "--method",
        choices=("roll", "mc"),
        default=D.PACKING_METHOD,
        help="deposition: drop and roll to rest (roll) or potential-function Monte Carlo (mc)",
    )
    k.add_argument(
        "--overlap", type=float, default=D.MEAN_OVERLAP, help="mean overlap to calibrate to"
    )
    k.add_argument("--box", type=float, default=D.PACKING_BOX)
    k.add_argument("--seed", type=int, default=0)
    k.add_argument("--voids", type=int, default=0, help="agglomeration: number of voids")
    k.add_argument("--void-radius", type=float, default=0.0)
    k.add_argument("-o", "--output", default="compact.npz")
    k.add_argument("--no-progress", action="store_true")
    k.set_defaults(func=_cmd_pack)

    m = sub.add_parser(
        "measure",
        help="stereology and tessellation of micrographs and stacks (one, or a series)",
        description="Measure 2-D micrographs (PNG, TIFF, JPEG) and 3-D stacks (TIFF, a folder "
        "of slices, zarr): bool, label or grey (segmented, Otsu by default). Several images, a "
        "--series folder or a CSV of path,V_V rows: a densification series, its SAF-CA maps on "
        "common bins and their peak path. Writes measures.csv, segmentation/ and figures/.",
    )
    m.add_argument("images", nargs="+", help="image file(s), folder(s), or one CSV of path,vv")
    m.add_argument("--out", default="voxsinter-measure")
    _image_arguments(m)
    m.add_argument(
        "--ca-range",
        type=float,
        nargs=2,
        default=None,
        metavar=("LO", "HI"),
        help="CA/SA range of the map bins (default: every cell of the series)",
    )
    m.add_argument("--no-tessellation", action="store_true")
    m.add_argument(
        "--disector-distance",
        default=None,
        metavar="LENGTH",
        help="2-D serial sections this far apart (e.g. 0.5um; a bare number is in the images' "
        "unit): the disector's connectivity per volume of consecutive pairs, in disector.csv",
    )
    m.set_defaults(func=_cmd_measure)

    c = sub.add_parser(
        "compare",
        help="a measured image series against a simulated study (voxsinter run results)",
        description="Measure the images as 'measure' does and the study's voxel stacks "
        "(RESULTS/tiff) the same way, on common map bins; writes compare.csv, "
        "figures/compare.png and measured/, simulated/.",
    )
    c.add_argument("results", help="results folder of 'voxsinter run' (with tiff/)")
    c.add_argument("images", nargs="+", help="image file(s), folder(s), or one CSV of path,vv")
    c.add_argument("--out", default="voxsinter-compare")
    c.add_argument(
        "--variant",
        default=None,
        help="ensembles: the variant compared (default the first); error bars are the spread "
        "over its realizations",
    )
    _image_arguments(c)
    c.set_defaults(func=_cmd_compare)

    v = sub.add_parser("view", help="render a compact .npz to a PNG")
    v.add_argument("compact")
    v.add_argument("-o", "--output", default=None)
    v.add_argument("--color-by", default="radius", choices=["radius", "cluster"])
    v.set_defaults(func=_cmd_view)

    s = sub.add_parser("scene", help="print a scene with every default filled in")
    s.add_argument("scene", nargs="?", default=None)
    s.add_argument("--reference", action="store_true", help="print the table of scene keys")
    s.set_defaults(func=_cmd_scene)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``voxsinter`` command line; returns the exit code.

    0 on success, 2 for a bad argument, scene or input file (with a message naming it), 1 for
    a failed write (a full disk: every file already written is complete, rerun with
    ``--resume``) or an internal error of ``measure`` / ``compare`` (a message, no traceback;
    set VOXSINTER_DEBUG=1 for one), 130 on Ctrl-C.
    """
    parser = build_parser()
    args = parser.parse_args(_joined_negative_sizes(sys.argv[1:] if argv is None else argv))
    # tifffile logs what it finds wrong in a damaged file before it raises; the reader's own
    # error names the file and the problem, so the user sees that one message, not both
    logging.getLogger("tifffile").setLevel(logging.CRITICAL)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except KeyboardInterrupt:
        _log("interrupted")
        return 130
    except (ValueError, TypeError, FileNotFoundError, ImportError) as exc:
        _log(f"error: {exc}")
        return 2
    except OSError as exc:  # a full disk, a quota, a read-only folder
        _log(
            f"error: {exc}. Every file already written is complete (writes are atomic); "
            "make room and rerun with --resume to continue"
        )
        return 1
    except Exception as exc:
        if args.command not in ("measure", "compare") or os.environ.get("VOXSINTER_DEBUG"):
            raise
        _log(
            f"internal error: {type(exc).__name__}: {exc} (a bug of voxsinter: please report it "
            "with the image; VOXSINTER_DEBUG=1 shows the traceback)"
        )
        return 1


def _joined_negative_sizes(argv: Sequence[str]) -> list[str]:
    """``--pixel-size -0.5um`` as ``--pixel-size=-0.5um``: argparse takes a value that starts
    with "-" for an option and would only say "expected one argument"; joined, the value is
    refused with a message about the value."""
    out, args = [], list(argv)
    k = 0
    while k < len(args):
        a = args[k]
        nxt = args[k + 1] if k + 1 < len(args) else None
        if a == "--pixel-size" and nxt is not None and nxt[:2] not in ("--",) and nxt[:1] == "-":
            out.append(f"{a}={nxt}")
            k += 2
            continue
        out.append(a)
        k += 1
    return out


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
