"""The ``voxsinter`` command line: run, pack, measure, view, bench, scene."""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
import time
from pathlib import Path

from voxsinter import __version__


def _log(msg: str) -> None:
    print(f"[voxsinter] {msg}", file=sys.stderr, flush=True)


def _cmd_run(args) -> int:
    from voxsinter.workflow.study import run_scene

    t0 = time.perf_counter()
    res = run_scene(
        args.scene,
        out=args.out,
        quick=args.quick,
        resume=args.resume,
        progress=not args.no_progress,
        log=_log,
    )
    rows = res.rows
    print(f"results in {res.out} ({len(rows)} steps, {time.perf_counter() - t0:.1f} s)")
    _print_rows(rows)
    return 0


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


def _cmd_measure(args) -> int:
    import numpy as np

    import voxsinter as vs
    from voxsinter.core.atomic import write_text

    image, spacing = vs.read_tiff(args.image)
    if image.ndim != 3:
        raise ValueError(f"image {args.image} must be a 3-D stack, got shape {image.shape}")
    out = Path(args.out)
    directions = args.directions if args.directions == "iur" else int(args.directions)
    m = vs.image_measures(image, spacing=spacing, directions=directions, rng=args.seed)
    row = {
        "image": str(args.image),
        "shape": "x".join(map(str, image.shape)),
        "spacing": " ".join(repr(float(s)) for s in spacing),
    }
    for key in ("vv", "vv_err", "sv_ss", "sv_ss_err", "sv_sv", "sv_sv_err"):
        row[f"voxels_{key}"] = getattr(m, key)
    row["voxels_sss"], row["voxels_sss_err"] = m.sss, m.sss_err
    solid = image > 0 if image.dtype != bool else image
    if not args.no_tessellation:
        cells = vs.tessellate_sections(solid, every=args.every, spacing=spacing)
        cmap = vs.saf_ca_map(cells, saf_range=(0.6, 1.0))
        row["n_cells"] = len(cells.ca)
        from voxsinter.viz import plot

        fig = plot.plot_saf_ca_map(cmap)
        from voxsinter.core.atomic import atomic_path

        with atomic_path(out / "figures" / "saf_ca_map.png", suffix=".png") as tmp:
            fig.savefig(tmp, dpi=110, bbox_inches="tight")
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(row), lineterminator="\n")
    w.writeheader()
    w.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    write_text(out / "measures.csv", buf.getvalue())
    print(
        json.dumps(
            {k: (float(v) if isinstance(v, (float, np.floating)) else v) for k, v in row.items()},
            indent=2,
        )
    )
    return 0


def _cmd_view(args) -> int:
    from voxsinter.core.compact import Compact
    from voxsinter.viz import view

    compact = Compact.load(args.compact)
    out = args.output or str(Path(args.compact).with_suffix(".png"))
    backend = view.write_compact_view(compact, out, color_by=args.color_by)
    print(f"view written to {out} ({backend})")
    return 0


def _cmd_bench(args) -> int:
    import os

    if os.path.isfile(os.path.join(os.getcwd(), "benchmarks", "__main__.py")):
        sys.path.insert(0, os.getcwd())  # the suite lives in the clone, not in the package
    try:
        from benchmarks.__main__ import main as bench_main
    except ImportError:
        raise SystemExit(  # noqa: B904 - a message, not a chained error
            "voxsinter bench runs from a clone of the repository (benchmarks/ is "
            "not installed with the package): cd into it and run python -m benchmarks"
        )
    return bench_main(["--quick"] if args.quick else [])


def _cmd_scene(args) -> int:
    from voxsinter.workflow.scene import load_scene, scene_reference, scene_to_toml

    if args.reference:
        print(scene_reference())
    else:
        print(scene_to_toml(load_scene(args.scene)))
    return 0


def build_parser() -> argparse.ArgumentParser:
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
    r.set_defaults(func=_cmd_run)

    k = sub.add_parser("pack", help="pack a green compact and write it as .npz")
    k.add_argument("-n", "--n", type=int, default=14301)
    k.add_argument("--cv", type=float, default=0.24)
    k.add_argument("--overlap", type=float, default=0.005, help="mean overlap to calibrate to")
    k.add_argument("--box", type=float, default=1.2)
    k.add_argument("--seed", type=int, default=0)
    k.add_argument("--voids", type=int, default=0, help="agglomeration: number of voids")
    k.add_argument("--void-radius", type=float, default=0.0)
    k.add_argument("-o", "--output", default="compact.npz")
    k.add_argument("--no-progress", action="store_true")
    k.set_defaults(func=_cmd_pack)

    m = sub.add_parser("measure", help="stereology and tessellation of any 3-D TIFF stack")
    m.add_argument("image", help="TIFF stack (bool/0-255 solid or integer labels)")
    m.add_argument("--out", default="voxsinter-measure")
    m.add_argument("--directions", default="13", choices=["3", "13", "iur"])
    m.add_argument("--every", type=int, default=8, help="voxels between tessellated sections")
    m.add_argument("--no-tessellation", action="store_true")
    m.add_argument("--seed", type=int, default=0)
    m.set_defaults(func=_cmd_measure)

    v = sub.add_parser("view", help="render a compact .npz to a PNG")
    v.add_argument("compact")
    v.add_argument("-o", "--output", default=None)
    v.add_argument("--color-by", default="radius", choices=["radius", "cluster"])
    v.set_defaults(func=_cmd_view)

    b = sub.add_parser("bench", help="run the benchmark suite (from a clone)")
    b.add_argument("--quick", action="store_true")
    b.set_defaults(func=_cmd_bench)

    s = sub.add_parser("scene", help="print a scene with every default filled in")
    s.add_argument("scene", nargs="?", default=None)
    s.add_argument("--reference", action="store_true", help="print the table of scene keys")
    s.set_defaults(func=_cmd_scene)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except KeyboardInterrupt:
        _log("interrupted")
        return 130
    except (ValueError, TypeError, FileNotFoundError) as exc:
        _log(f"error: {exc}")
        return 2
    except OSError as exc:  # a full disk, a quota, a read-only folder
        _log(
            f"error: {exc}. Every file already written is complete (writes are atomic); "
            "make room and rerun with --resume to continue"
        )
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
