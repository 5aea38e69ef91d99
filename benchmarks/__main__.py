"""Run every benchmark script and write a Markdown summary of the targets.

    python -m benchmarks            # full mode (long: tens of minutes)
    python -m benchmarks --quick    # a few minutes; results in benchmarks/results/quick/
    python -m benchmarks --only packing voxels

Each ``benchmarks/bench_<name>.py`` exposes ``main(quick=False) -> list[dict]``; rows that carry
``target`` and ``passed`` are the targets of the issues and go into
``benchmarks/results/summary[_quick].md`` with a pass/fail mark; other rows with ``name`` and
``value`` are listed below them unless they carry ``summary=False`` (detail rows kept in the CSV
only).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import time
import traceback
from pathlib import Path

HERE = Path(__file__).resolve().parent
if str(HERE.parent) not in sys.path:
    sys.path.insert(0, str(HERE.parent))

# Quick runs write into results/quick/ so they never overwrite the committed full-mode figures
# (scripts read the folder from VOXSINTER_BENCH_RESULTS when benchmarks._common is imported).
if "--quick" in sys.argv[1:] and not os.environ.get("VOXSINTER_BENCH_RESULTS"):
    os.environ["VOXSINTER_BENCH_RESULTS"] = str(HERE / "results" / "quick")

from benchmarks._common import RESULTS, machine  # noqa: E402


def discover() -> list[str]:
    return sorted(p.stem[len("bench_") :] for p in HERE.glob("bench_*.py"))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def summarise(results: dict[str, list[dict] | str], quick: bool, seconds: dict) -> str:
    lines = [
        f"# Benchmark summary ({'quick' if quick else 'full'} mode)",
        "",
        f"Machine: {machine()}. Date: {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}.",
        "Times are medians after a warm-up (JIT compile time reported apart).",
        "",
        "| benchmark | measure | value | unit | target | pass |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    others = []
    for name, rows in results.items():
        if isinstance(rows, str):
            lines.append(f"| {name} | (failed to run) | {rows} | | | FAIL |")
            continue
        for r in rows:
            if "target" in r and r.get("target") not in (None, ""):
                mark = "pass" if r.get("passed") else "FAIL"
                lines.append(
                    f"| {name} | {r.get('name', '')} | {_fmt(r.get('value', ''))} | "
                    f"{r.get('unit', '')} | {r.get('target')} | {mark} |"
                )
            elif "name" in r and "value" in r and r.get("summary", True):
                others.append(
                    f"| {name} | {r['name']} | {_fmt(r['value'])} | {r.get('unit', '')} |"
                )
    if others:
        lines += [
            "",
            "Other figures:",
            "",
            "| benchmark | measure | value | unit |",
            "| --- | --- | --- | --- |",
            *others,
        ]
    lines += [
        "",
        "Wall time per script: " + ", ".join(f"{k} {v:.0f} s" for k, v in seconds.items()),
    ]
    return "\n".join(lines) + "\n"


def _parse_cell(v: str):
    if v in ("True", "False"):
        return v == "True"
    try:
        return float(v)
    except ValueError:
        return v


def from_results() -> tuple[dict, dict]:
    """Rows of every script's committed CSV: the full-mode one, else the quick one (marked)."""
    import csv

    results, modes = {}, {}
    full_dir = HERE / "results"
    for name in discover():
        path = full_dir / f"{name}.csv"
        modes[name] = "full"
        if not path.exists():
            path, modes[name] = full_dir / "quick" / f"{name}_quick.csv", "quick"
        if not path.exists():
            results[name], modes[name] = "no results committed", "none"
            continue
        with open(path, newline="") as fh:
            rows = [
                {k: _parse_cell(v) for k, v in r.items() if v != ""} for r in csv.DictReader(fh)
            ]
        results[name] = rows
    return results, modes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m benchmarks",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--quick", action="store_true", help="small sizes, a few minutes in all")
    ap.add_argument("--only", nargs="*", default=None, help="run only these benchmarks")
    ap.add_argument(
        "--from-results",
        action="store_true",
        help="run nothing: summarise the committed CSVs in benchmarks/results/ "
        "(full mode where present, else quick) into summary.md",
    )
    args = ap.parse_args(argv)
    if args.from_results:
        results, modes = from_results()
        text = summarise(results, False, {})
        text = text.replace(
            "Wall time per script: ",
            "Mode of each script's committed CSV: "
            + ", ".join(f"{k} {v}" for k, v in modes.items())
            + ".",
        )
        text = text.replace(
            "# Benchmark summary (full mode)", "# Benchmark summary (committed results)"
        )
        (HERE / "results" / "summary.md").write_text(text)
        print(text)
        return 0
    os.environ.setdefault("MPLBACKEND", "Agg")
    names = args.only or discover()
    results: dict = {}
    seconds: dict = {}
    for name in names:
        print(f"== bench_{name} ({'quick' if args.quick else 'full'})", flush=True)
        t0 = time.perf_counter()
        try:
            mod = importlib.import_module(f"benchmarks.bench_{name}")
            results[name] = list(mod.main(quick=args.quick) or [])
        except Exception as exc:  # one broken script must not hide the others' figures
            traceback.print_exc()
            results[name] = f"{type(exc).__name__}: {exc}"
        seconds[name] = time.perf_counter() - t0
    RESULTS.mkdir(parents=True, exist_ok=True)
    text = summarise(results, args.quick, seconds)
    path = RESULTS / ("summary_quick.md" if args.quick else "summary.md")
    path.write_text(text)
    print(text)
    print(f"summary written to {path}")
    failed = [n for n, r in results.items() if isinstance(r, str)]
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
