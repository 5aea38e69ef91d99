"""Out-of-core rendering and measurement (issue 11): a large RVE rendered block by block to zarr
and measured from it, with the peak memory of the process that does it; and the throughput of
the chunked path against the in-memory one at the same size, in the same run.

    python -m benchmarks.bench_chunked [--quick | --tiny] [--out DIR]

Full: a 1024^3 RVE of ``vs.pack(100000, cv=0.24, mean_overlap=0.005, rng=1)`` (target: peak RSS
< 2 GB), throughput at 512^3. Quick: 256^3 of a 14,301-sphere compact, throughput at 128^3;
tiny: 96^3 of 2,000, throughput at 64^3. The large run happens in a child process (its
``ru_maxrss`` is the peak RSS reported; the packing is part of it). JIT compile time is measured
apart on a tiny image first. Writes chunked.csv and chunked.png.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from ._common import Run, machine, script_main

_CHILD = r"""
import json, resource, sys, time, warnings
import numpy as np
import voxsinter as vs
warnings.simplefilter("ignore")
n, N, chunk = (int(a) for a in sys.argv[1:4])
out, cpath = sys.argv[4], sys.argv[5]
t = time.perf_counter()
warm = vs.Compact([[0.5, 0.5, 0.5]], [0.3], box=1.0)
for lab in (False, True):
    im = vs.voxelize(warm, 24, labels=lab, chunks=8)
    vs.image_measures(im, directions=3); vs.image_measures(im, directions=13)
jit = time.perf_counter() - t
t = time.perf_counter()
c = vs.pack(n, cv=0.24, mean_overlap=0.005, rng=1)
t_pack = time.perf_counter() - t
c.save(cpath)
sp = vs.voxel_spacing(c.rve, N)
t = time.perf_counter()
vs.write_zarr(out, vs.voxelize(c, N, chunks=chunk), spacing=sp, window=c.rve)
t_render = time.perf_counter() - t
t = time.perf_counter()
image, sp2 = vs.read_zarr(out)
m = vs.image_measures(image, spacing=sp2, directions=3)
t_measure = time.perf_counter() - t
t = time.perf_counter()
m13 = vs.image_measures(image, spacing=sp2, directions=13)
t_measure13 = time.perf_counter() - t
rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps(dict(jit=jit, pack=t_pack, n=c.n, render=t_render, measure=t_measure, rss=rss,
                      measure13=t_measure13, vv=m.vv, sv_sv=m.sv_sv, sv_sv13=m13.sv_sv,
                      n_points=m.n_points)))
"""


def _row(name, value, unit, **extra):
    return {"name": name, "value": value, "unit": unit, **extra}


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def run(ctx: Run) -> list[dict]:
    import voxsinter as vs

    n, big, small, chunk = (14_301, 256, 128, 64) if ctx.quick else (100_000, 1024, 512, 128)
    if ctx.tiny:
        n, big, small, chunk = 2_000, 96, 64, 32
    rows = []
    with tempfile.TemporaryDirectory() as d:
        store, cpath = str(Path(d) / "rve.zarr"), str(Path(d) / "compact.npz")
        t0 = time.perf_counter()
        res = subprocess.run(
            [sys.executable, "-c", _CHILD, str(n), str(big), str(chunk), store, cpath],
            capture_output=True,
            text=True,
            check=True,
        )
        wall = time.perf_counter() - t0
        info = json.loads(res.stdout.strip().splitlines()[-1])
        compact = vs.Compact.load(cpath)
    nvox = big**3
    rows += [
        _row("child_jit_compile", info["jit"], "s"),
        _row("pack_time", info["pack"], "s", n_requested=n, n_placed=info["n"]),
        _row(f"render_to_zarr_{big}", info["render"], "s", chunks=chunk),
        _row(
            f"measure_from_zarr_{big}",
            info["measure"],
            "s",
            directions=3,
            vv=info["vv"],
            sv_sv=info["sv_sv"],
        ),
        _row(
            f"measure13_from_zarr_{big}",
            info["measure13"],
            "s",
            directions=13,
            vv=info["vv"],
            sv_sv=info["sv_sv13"],
        ),
        _row(
            f"peak_rss_{big}",
            info["rss"] / 1e9,
            "GB",
            target=2.0,
            passed=bool(info["rss"] < 2e9),
            child_wall_s=wall,
        ),
        _row(f"chunked_render_rate_{big}", nvox / info["render"], "voxel/s"),
        _row(f"chunked_measure_rate_{big}", nvox / info["measure"], "voxel/s"),
    ]

    # throughput at `small`: in-memory vs chunked (threaded scheduler), same compact, same run
    warnings.simplefilter("ignore")
    ref = vs.voxelize(compact, small)  # warm-up (JIT)
    lazy = vs.voxelize(compact, small, chunks=chunk)
    got = lazy.compute()
    identical = bool(np.array_equal(got, ref))
    reps = 3
    t_mem = _median_time(lambda: vs.voxelize(compact, small), reps)
    t_chk = _median_time(lambda: vs.voxelize(compact, small, chunks=chunk).compute(), reps)
    m_mem = vs.image_measures(ref, directions=13)
    m_chk = vs.image_measures(lazy, directions=13)
    tm_mem = _median_time(lambda: vs.image_measures(ref, directions=13), reps)
    tm_chk = _median_time(lambda: vs.image_measures(da_from(ref, chunk), directions=13), reps)
    nv = small**3
    rows += [
        _row(f"inmemory_render_rate_{small}", nv / t_mem, "voxel/s"),
        _row(
            f"chunked_render_rate_{small}", nv / t_chk, "voxel/s", ratio_to_inmemory=t_mem / t_chk
        ),
        _row(
            f"chunked_voxels_identical_{small}",
            float(identical),
            "bool",
            target=1.0,
            passed=identical,
        ),
        _row(f"inmemory_measure13_rate_{small}", nv / tm_mem, "voxel/s"),
        _row(
            f"chunked_measure13_rate_{small}",
            nv / tm_chk,
            "voxel/s",
            ratio_to_inmemory=tm_mem / tm_chk,
        ),
        _row(
            f"chunked_measures_identical_{small}",
            float(m_mem == m_chk),
            "bool",
            target=1.0,
            passed=bool(m_mem == m_chk),
        ),
    ]
    for r in rows:
        r["machine"] = machine()
    ctx.write_csv(rows)
    _plot(rows, ctx.file("png"), big, small)
    _print(rows)
    return rows


def da_from(image, chunk):
    import dask.array as da

    return da.from_array(image, chunks=chunk)


def _plot(rows, path, big, small):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = [r for r in rows if r["unit"] == "voxel/s"]
    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.barh([r["name"] for r in rates], [r["value"] for r in rates])
    ax.set_xscale("log")
    ax.set_xlabel("voxels per second (2 shared, loaded cores)")
    ax.set_title(f"chunked vs in-memory ({big}^3 to zarr; {small}^3 side by side)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _print(rows):
    for r in rows:
        extra = "" if "passed" not in r else f"  target {r['target']}  passed={r['passed']}"
        print(f"{r['name']:<36} {r['value']:>14.4g} {r['unit']:<8}{extra}")


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
