"""Helpers shared by the benchmark scripts: timing, CSV writing, machine description."""

from __future__ import annotations

import csv
import os
import platform
import statistics
import time
from pathlib import Path

#: Where results go: benchmarks/results, or the folder named by VOXSINTER_BENCH_RESULTS (the smoke
#: test uses a temporary folder so that it never overwrites the committed results).
RESULTS = Path(
    os.environ.get("VOXSINTER_BENCH_RESULTS") or Path(__file__).resolve().parent / "results"
)


def tiny() -> bool:
    """True when VOXSINTER_BENCH_TINY=1: scripts that honour it shrink to a few seconds each."""
    return os.environ.get("VOXSINTER_BENCH_TINY", "") not in ("", "0")


def timed(fn, *args, repeats=3, warmup=True, **kwargs):
    """(median seconds, first-call seconds, result): the first call (JIT) is timed apart."""
    t0 = time.perf_counter()
    result = fn(*args, **kwargs)
    first = time.perf_counter() - t0
    times = []
    for _ in range(repeats if warmup else 0):
        t0 = time.perf_counter()
        result = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return (statistics.median(times) if times else first), first, result


def repeat_times(fn, *args, repeats=5, **kwargs):
    """(list of seconds of ``repeats`` calls, last result); no warm-up (call ``timed`` first)."""
    times, result = [], None
    for _ in range(max(1, repeats)):
        t0 = time.perf_counter()
        result = fn(*args, **kwargs)
        times.append(time.perf_counter() - t0)
    return times, result


def write_csv(name: str, rows: list[dict]) -> Path:
    """Write rows to benchmarks/results/<name>.csv (columns = union of keys, in order)."""
    RESULTS.mkdir(parents=True, exist_ok=True)
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    path = RESULTS / f"{name}.csv"
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols, lineterminator="\n")
        w.writeheader()
        w.writerows(rows)
    return path


def machine() -> str:
    """One line naming this machine (for the summary)."""
    try:
        with open("/proc/cpuinfo") as fh:
            model = next(
                (ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), ""
            )
    except OSError:
        model = platform.processor()
    mem = ""
    try:
        with open("/proc/meminfo") as fh:
            kb = int(next(ln for ln in fh if ln.startswith("MemTotal")).split()[1])
            mem = f", {kb / 1024**2:.0f} GiB"
    except (OSError, StopIteration):
        pass
    return f"{platform.system()} {platform.machine()}, {os.cpu_count()} cores{mem}, {model}".strip(
        ", "
    )


def print_rows(rows: list[dict]) -> None:
    """Print result rows as an aligned table, with the pass/fail mark of rows that have a target."""
    w = max(len(r["name"]) for r in rows)
    for r in rows:
        v = r["value"]
        v = f"{v:.5g}" if isinstance(v, float) else str(v)
        tgt = (
            f"  target {r['target']}: {'pass' if r['passed'] else 'FAIL'}"
            if r.get("target")
            else ""
        )
        print(f"{r['name']:<{w}}  {v:>12} {r['unit']}{tgt}", flush=True)
