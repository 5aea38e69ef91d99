"""Benchmark: the anatomy of the LPR direct solve (why 100,000 particles miss 15 s per step).

    python -m benchmarks.bench_lpr_factor [--quick | --tiny] [--out DIR]

For green compacts of n = 1,000 to 100,000 particles (``vs.pack``; quick mode: 1,000 and
10,000) it builds the LPR system K of one step (the defaults of ``lpr_velocities``: mu_n 0.1,
mu_t 0.01, v0 "size") and factors it with MKL PARDISO, with the iparm settings of the solver
(:class:`voxsinter.sintering._lpr_assembly.Factor`), one phase at a time:

* analysis (phase 11: METIS ordering and symbolic factorisation), timed;
* numeric factorisation (phase 22), timed twice: the second reuses the analysis, which is
  what a solver that kept the ordering between steps of a fixed contact list would pay;
* one solve (phase 33);
* PARDISO's own report of the factor: its non-zeros (iparm 18) and the floating-point
  operations of the numeric factorisation (iparm 19).

The machine's dense rate (float64 matrix product of two 4,000 x 4,000 matrices on every core,
numpy's BLAS) bounds what any supernodal factorisation can reach: flops / rate is a floor for
the factorisation time whatever the solver library. The exponents of flops and of nnz(L) in n
are fitted over the sizes run.

Writes lpr_factor.csv and lpr_factor.png. ``--tiny``: 300 and 1,000 particles.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np

from ._common import Run, print_rows, script_main, set_thread_defaults
from .bench_lpr import lpr_system

TARGET_100K = 15.0  # s per step (issue 6)


_DENSE_RATE = """
import time, numpy as np
size, repeats = {size}, 3
rng = np.random.default_rng(0)
a, b = rng.random((size, size)), rng.random((size, size))
a @ b
best = float("inf")
for _ in range(repeats):
    t0 = time.perf_counter()
    a @ b
    best = min(best, time.perf_counter() - t0)
print(2.0 * size**3 / best / 1e9)
"""


def dense_rate(size=4000) -> float:
    """Float64 GFLOP/s of a dense matrix product (2 size^3 flops, best of 3) on every core.

    Run in a fresh interpreter: the BLAS thread count is fixed when numpy is first imported,
    and other benchmark scripts of the suite pin it to one thread.
    """
    env = dict(
        os.environ, OPENBLAS_NUM_THREADS=str(os.cpu_count()), OMP_NUM_THREADS=str(os.cpu_count())
    )
    out = subprocess.run(
        [sys.executable, "-c", _DENSE_RATE.format(size=size)],
        env=env, capture_output=True, text=True, check=True, timeout=600,
    )  # fmt: skip
    return float(out.stdout.strip())


def system_for(n):
    """(K, b, particles) of one LPR step on a packing of about n particles."""
    import voxsinter as vs

    c = vs.pack(n, rng=0)
    K, b = lpr_system(c)
    return K, b, c.n


def anatomy(K, b) -> dict:
    """Seconds of the PARDISO phases and its report of the factor, on K (upper triangle)."""
    import pypardiso
    import scipy.sparse as sp

    A = sp.triu(K.tocsr(), format="csr")
    A.sort_indices()
    rhs = np.asfortranarray(b.reshape(-1, 1))
    out = {}

    def solver(vbsr):
        s = pypardiso.PyPardisoSolver(mtype=2)
        for k, v in ((1, 1), (2, 2), (10, 8), (11, 0), (13, 0), (21, 1), (37, vbsr)):
            s.set_iparm(k, v)
        s.set_iparm(18, -1)  # report nnz(L)
        s.set_iparm(19, -1)  # report the factorisation's MFLOP
        return s

    def release(s):
        s.set_phase(-1)
        s._call_pardiso(A, rhs)

    # the counts: with the 6 x 6 variable-block kernels (iparm 37) PARDISO reports them in
    # blocks, so they come from a scalar analysis of the same matrix
    s = solver(0)
    s.set_phase(11)
    s._call_pardiso(A, rhs)
    out["mflop"], out["nnz_L"] = float(s.get_iparm(19)), float(s.get_iparm(18))
    release(s)
    s = solver(-80)  # as Factor
    for phase, key in ((11, "analysis_s"), (22, "factor_s"), (22, "refactor_s"), (33, "solve_s")):
        s.set_phase(phase)
        t0 = time.perf_counter()
        x = s._call_pardiso(A, rhs)
        out[key] = time.perf_counter() - t0
    out["peak_memory_gb"] = max(s.get_iparm(15), s.get_iparm(16) + s.get_iparm(17)) / 1024**2
    release(s)
    out["residual"] = float(np.linalg.norm(K @ x.ravel() - b) / np.linalg.norm(b))
    out["n_unknowns"] = A.shape[0]
    out["nnz_K"] = K.nnz
    return out


def fit_exponent(n, y) -> float:
    return float(np.polyfit(np.log(n), np.log(y), 1)[0])


def run(ctx: Run) -> list[dict]:
    import importlib.util

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    set_thread_defaults(MKL_NUM_THREADS=os.cpu_count())  # PARDISO on every core
    quick, tiny = ctx.quick, ctx.tiny
    rows: list[dict] = []
    if importlib.util.find_spec("pypardiso") is None:
        rows.append(dict(name="pypardiso not installed: nothing measured", value=0, unit=""))
        ctx.write_csv(rows)
        print_rows(rows)
        return rows
    sizes = (
        (300, 1000)
        if tiny
        else ((1000, 10_000) if quick else (1000, 3000, 10_000, 30_000, 100_000))
    )
    rate = dense_rate(1500 if tiny else 4000)
    rows.append(dict(name="dense float64 matrix product, all cores", value=rate, unit="GFLOP/s"))
    got = []
    for n_req in sizes:
        K, b, n = system_for(n_req)
        a = anatomy(K, b)
        got.append((n, a))
        flop = a["mflop"] * 1e6
        p = f"{n} particles"
        rows += [
            dict(name=f"{p}: analysis (ordering + symbolic)", value=a["analysis_s"], unit="s"),
            dict(name=f"{p}: numeric factorisation", value=a["factor_s"], unit="s"),
            dict(name=f"{p}: numeric factorisation, analysis reused", value=a["refactor_s"],
                 unit="s"),
            dict(name=f"{p}: solve (phase 33)", value=a["solve_s"], unit="s"),
            dict(name=f"{p}: factorisation flops (PARDISO iparm 19)", value=flop, unit="flop"),
            dict(name=f"{p}: factor rate", value=flop / a["factor_s"] / 1e9, unit="GFLOP/s"),
            dict(name=f"{p}: factorisation floor at the dense rate", value=flop / rate / 1e9,
                 unit="s"),
            dict(name=f"{p}: nnz(L) per unknown", value=a["nnz_L"] / a["n_unknowns"], unit=""),
            dict(name=f"{p}: PARDISO peak memory", value=a["peak_memory_gb"], unit="GB"),
            dict(name=f"{p}: nnz(K) per unknown", value=a["nnz_K"] / a["n_unknowns"], unit=""),
            dict(name=f"{p}: relative residual, no refinement", value=a["residual"], unit=""),
        ]  # fmt: skip
        del K, b
    ns = np.array([n for n, _ in got], dtype=float)
    flops = np.array([a["mflop"] * 1e6 for _, a in got])
    nnzl = np.array([a["nnz_L"] for _, a in got])
    rows += [
        dict(name="exponent of factorisation flops in n", value=fit_exponent(ns, flops), unit=""),
        dict(name="exponent of nnz(L) in n", value=fit_exponent(ns, nnzl), unit=""),
    ]
    if not quick:
        n, a = got[-1]
        floor = a["mflop"] * 1e6 / rate / 1e9
        rows.append(
            dict(
                name=f"{n} particles: factorisation floor at the dense rate (any supernodal code)",
                value=floor,
                unit="s",
                target=f"< {TARGET_100K:g} s per step",
                passed=bool(floor < TARGET_100K),
            )
        )
    ctx.write_csv(rows)

    fig, ax = plt.subplots(1, 2, figsize=(10, 4))
    for key, lab in (("analysis_s", "analysis"), ("factor_s", "numeric factorisation"),
                     ("solve_s", "solve")):  # fmt: skip
        ax[0].loglog(ns, [a[key] for _, a in got], "o-", label=lab)
    ax[0].loglog(ns, flops / rate / 1e9, "k--", label="flops / dense rate (floor)")
    ax[0].axhline(TARGET_100K, color="r", lw=0.8, ls=":", label="15 s target at 100,000")
    ax[0].set_xlabel("particles")
    ax[0].set_ylabel("seconds")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    ax[1].loglog(ns, flops, "o-", label="factorisation flops")
    ax[1].loglog(ns, nnzl, "s-", label="nnz(L)")
    ax[1].set_xlabel("particles")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.suptitle(f"LPR system, MKL PARDISO on this machine (dense rate {rate:.0f} GFLOP/s)")
    fig.tight_layout()
    fig.savefig(ctx.file("png"), dpi=120)
    plt.close(fig)
    print_rows(rows)
    return rows


def main(argv=None) -> int:
    return script_main(run, __doc__, __file__, argv)


if __name__ == "__main__":
    sys.exit(main())
