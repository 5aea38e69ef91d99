"""Benchmark of the contact search: ``find_contacts`` against a search with one cutoff for all.

    python -m benchmarks.bench_contacts [--quick | --tiny] [--out DIR]

``find_contacts`` lists candidate pairs with one cutoff per pair of radius classes (the largest
tenth of the radii apart, voxsinter.core.contacts). The baseline is the search it replaced, kept
here only to be timed: ``close_pairs`` with the single cutoff 2 max(R) + skin, then the same
filter and sort. On ``vs.pack(n, rng=0)`` (log-normal radii, CV 0.24; n = 10^4 and 10^5, quick
10^4, tiny 2,000), with skin 0 (the sphere measures, the renderer) and a quarter of the median
radius (the LPR Verlet list): the candidate pairs per contact, the median CPU time of 5 searches
each (process time, little moved by other processes), and whether both list the same contacts
bit for bit. Writes contacts.csv.
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np

from ._common import Run, context, headless, parser


def one_cutoff(centers, radii, skin):
    """The baseline: every pair closer than 2 max(R) + skin, filtered and sorted."""
    from voxsinter.core.contacts import close_pairs

    pairs = close_pairs(centers, 2.0 * radii.max() + skin)
    i, j = pairs[:, 0], pairs[:, 1]
    vec = centers[j] - centers[i]
    dist = np.sqrt(np.einsum("ij,ij->i", vec, vec))
    keep = dist < radii[i] + radii[j] + skin
    i, j, dist = i[keep], j[keep], dist[keep]
    order = np.lexsort((j, i))
    return i[order], j[order], dist[order], len(pairs)


def _cpu(fn, repeats=5):
    times = []
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        times.append(time.process_time() - t0)
    return statistics.median(times)


def run(ctx: Run) -> list[dict]:
    import voxsinter as vs
    from voxsinter.core.contacts import _candidate_pairs, find_contacts

    sizes = (2_000,) if ctx.tiny else (10_000,) if ctx.quick else (10_000, 100_000)
    rows = []
    for n in sizes:
        c = vs.pack(n, rng=0)
        x, r = c.centers, c.radii
        for label, skin in (("skin0", 0.0), ("verlet", 0.25 * float(np.median(r)))):
            new = find_contacts(x, r, skin=skin)
            i, j, dist, n_old = one_cutoff(x, r, skin)
            same = bool(
                np.array_equal(new.i, i) and np.array_equal(new.j, j)
                and np.array_equal(new.dist, dist)
            )  # fmt: skip
            n_new = len(_candidate_pairs(x, r, skin))
            t_new = _cpu(lambda: find_contacts(x, r, skin=skin))  # noqa: B023 (called at once)
            t_old = _cpu(lambda: one_cutoff(x, r, skin))  # noqa: B023
            tag = f"{label}_n{c.n}"
            rows += [
                dict(name=f"find_contacts_{tag}", value=t_new, unit="s (cpu)", n=c.n,
                     contacts=len(new), candidates_per_contact=n_new / max(len(new), 1)),
                dict(name=f"one_cutoff_{tag}", value=t_old, unit="s (cpu)", n=c.n,
                     contacts=len(i), candidates_per_contact=n_old / max(len(i), 1)),
                dict(name=f"speedup_{tag}", value=t_old / t_new, unit="x", n=c.n),
                dict(name=f"same_contacts_{tag}", value=same, unit="", n=c.n, target=True,
                     passed=same),
            ]  # fmt: skip
            print(
                f"n {c.n} {label}: {len(new)} contacts; classes {n_new / len(new):.1f} "
                f"candidates per contact, {t_new:.3f} s; one cutoff {n_old / len(i):.1f}, "
                f"{t_old:.3f} s ({t_old / t_new:.1f}x); same contacts: {same}",
                flush=True,
            )
    print("wrote", ctx.write_csv(rows))
    return rows


def main(argv=None) -> int:
    ap = parser(__doc__, __file__)
    args = ap.parse_args(argv)
    headless()
    run(context(args, __file__))
    return 0


if __name__ == "__main__":
    sys.exit(main())
