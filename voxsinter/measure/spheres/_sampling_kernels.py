"""numba kernels of the sampled sphere measures (private; no input checks here).

Every kernel takes a block of points of the unit cube, ``u`` (m, 3), maps them onto its domain
(window, sphere surfaces, contact discs) and returns how many of the mapped points are kept, so
the same kernel serves pseudo-random (mc) and scrambled Sobol (qmc) points.
"""

from __future__ import annotations

import numpy as np
from numba import njit

_TWO_PI = 2.0 * np.pi


@njit(cache=True)
def build_grid(centers, radii, lo, hi, cell):
    """Cell grid over the window [lo, hi]: every sphere is listed in each cell its bounding box
    (clipped to the window) overlaps, so a point query reads one cell only.

    Returns (shape (3,) int64, start (ncell+1,) int64, items (total,) int64).
    """
    shape = np.empty(3, np.int64)
    for a in range(3):
        shape[a] = max(1, int(np.ceil((hi[a] - lo[a]) / cell)))
    ncell = shape[0] * shape[1] * shape[2]
    n = len(radii)
    b0 = np.empty((n, 3), np.int64)
    b1 = np.empty((n, 3), np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        for a in range(3):
            c0 = int(np.floor((centers[i, a] - radii[i] - lo[a]) / cell))
            c1 = int(np.floor((centers[i, a] + radii[i] - lo[a]) / cell))
            b0[i, a] = min(max(c0, 0), shape[a] - 1)
            b1[i, a] = min(max(c1, 0), shape[a] - 1)
        for ix in range(b0[i, 0], b1[i, 0] + 1):
            for iy in range(b0[i, 1], b1[i, 1] + 1):
                for iz in range(b0[i, 2], b1[i, 2] + 1):
                    count[(ix * shape[1] + iy) * shape[2] + iz + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for i in range(n):
        for ix in range(b0[i, 0], b1[i, 0] + 1):
            for iy in range(b0[i, 1], b1[i, 1] + 1):
                for iz in range(b0[i, 2], b1[i, 2] + 1):
                    k = (ix * shape[1] + iy) * shape[2] + iz
                    items[fill[k]] = i
                    fill[k] += 1
    return shape, start, items


@njit(cache=True)
def count_volume(u, lo, size, cell, shape, start, items, centers, radii):
    """Number of points lo + u * size that lie inside at least one sphere."""
    kept = 0
    for m in range(u.shape[0]):
        px = lo[0] + u[m, 0] * size[0]
        py = lo[1] + u[m, 1] * size[1]
        pz = lo[2] + u[m, 2] * size[2]
        ix = min(int((px - lo[0]) / cell), shape[0] - 1)
        iy = min(int((py - lo[1]) / cell), shape[1] - 1)
        iz = min(int((pz - lo[2]) / cell), shape[2] - 1)
        k = (ix * shape[1] + iy) * shape[2] + iz
        for q in range(start[k], start[k + 1]):
            i = items[q]
            dx = px - centers[i, 0]
            dy = py - centers[i, 1]
            dz = pz - centers[i, 2]
            if dx * dx + dy * dy + dz * dz < radii[i] * radii[i]:
                kept += 1
                break
    return kept


@njit(cache=True)
def build_guide(cdf):
    """Guide table for :func:`_pick`: guide[g] = first k with cdf[k] > g / G * total, G = len."""
    n = len(cdf)
    guide = np.empty(n, np.int64)
    k = 0
    for g in range(n):
        x = g / n * cdf[-1]
        while k < n - 1 and cdf[k] <= x:
            k += 1
        guide[g] = k
    return guide


@njit(cache=True)
def _pick(cdf, guide, w):
    """Index k with cdf[k-1] <= w * cdf[-1] < cdf[k] (cdf: cumulative weights, last = total):
    the inverse CDF, as np.searchsorted(cdf, w * total, "right") but O(1) on average by
    starting from the guide table."""
    n = len(cdf)
    x = w * cdf[-1]
    k = guide[min(int(w * n), n - 1)]
    while k < n - 1 and cdf[k] <= x:
        k += 1
    return k


@njit(cache=True)
def _inside(px, py, pz, lo, hi):
    return lo[0] <= px <= hi[0] and lo[1] <= py <= hi[1] and lo[2] <= pz <= hi[2]


@njit(cache=True)
def count_surface(u, cdf, guide, which, centers, radii, indptr, nbr, lo, hi):
    """Surface points kept: inside the window and claimed by no neighbour.

    ``u[:, 0]`` picks sphere ``which[k]`` with probability proportional to its area (``cdf``,
    ``guide`` from :func:`build_guide`),
    ``u[:, 1:]`` place the point uniformly on it (z = 1 - 2 u1, phi = 2 pi u2). A neighbour j
    claims a point p of sphere i when pow_j(p) < pow_i(p) (p inside j). Identical spheres must
    have been merged by the caller (they would tie).
    """
    kept = 0
    for m in range(u.shape[0]):
        i = which[_pick(cdf, guide, u[m, 0])]
        z = 1.0 - 2.0 * u[m, 1]
        rho = np.sqrt(max(0.0, 1.0 - z * z))
        phi = _TWO_PI * u[m, 2]
        r = radii[i]
        px = centers[i, 0] + r * rho * np.cos(phi)
        py = centers[i, 1] + r * rho * np.sin(phi)
        pz = centers[i, 2] + r * z
        if not _inside(px, py, pz, lo, hi):
            continue
        dx = px - centers[i, 0]
        dy = py - centers[i, 1]
        dz = pz - centers[i, 2]
        pow_i = dx * dx + dy * dy + dz * dz - r * r
        ok = True
        for q in range(indptr[i], indptr[i + 1]):
            j = nbr[q]
            dx = px - centers[j, 0]
            dy = py - centers[j, 1]
            dz = pz - centers[j, 2]
            pow_j = dx * dx + dy * dy + dz * dz - radii[j] * radii[j]
            if pow_j < pow_i:
                ok = False
                break
        if ok:
            kept += 1
    return kept


@njit(cache=True)
def count_discs(
    u, cdf, guide, pi_, pj, disc_c, disc_a, t1, t2, centers, radii, indptr, nbr, lo, hi
):
    """Contact-disc points kept: inside the window and claimed by no third sphere.

    ``u[:, 0]`` picks disc k (pair ``pi_[k], pj[k]``) with probability proportional to its area,
    ``u[:, 1:]`` place the point uniformly on it (r = a sqrt(u1), theta = 2 pi u2) in the basis
    (t1[k], t2[k]) of the radical plane about the disc centre ``disc_c[k]``. A third sphere k
    claims the point when pow_k(p) < pow_i(p) (identical spheres merged by the caller).
    """
    kept = 0
    for m in range(u.shape[0]):
        d = _pick(cdf, guide, u[m, 0])
        i = pi_[d]
        j = pj[d]
        rr = disc_a[d] * np.sqrt(u[m, 1])
        th = _TWO_PI * u[m, 2]
        c = np.cos(th) * rr
        s = np.sin(th) * rr
        px = disc_c[d, 0] + c * t1[d, 0] + s * t2[d, 0]
        py = disc_c[d, 1] + c * t1[d, 1] + s * t2[d, 1]
        pz = disc_c[d, 2] + c * t1[d, 2] + s * t2[d, 2]
        if not _inside(px, py, pz, lo, hi):
            continue
        dx = px - centers[i, 0]
        dy = py - centers[i, 1]
        dz = pz - centers[i, 2]
        pow_i = dx * dx + dy * dy + dz * dz - radii[i] * radii[i]
        ok = True
        for q in range(indptr[i], indptr[i + 1]):
            k = nbr[q]
            if k == j:
                continue
            dx = px - centers[k, 0]
            dy = py - centers[k, 1]
            dz = pz - centers[k, 2]
            pow_k = dx * dx + dy * dy + dz * dz - radii[k] * radii[k]
            if pow_k < pow_i:
                ok = False
                break
        if ok:
            kept += 1
    return kept


@njit(cache=True)
def build_columns(centers, radii, lo, hi, cell):
    """2-D cell grid over the window's (x, y) face: every sphere is listed in each column its
    (x, y) bounding square (clipped to the window) overlaps.

    Returns (shape (2,) int64, start (ncell+1,) int64, items (total,) int64).
    """
    shape = np.empty(2, np.int64)
    for a in range(2):
        shape[a] = max(1, int(np.ceil((hi[a] - lo[a]) / cell)))
    ncell = shape[0] * shape[1]
    n = len(radii)
    b0 = np.empty((n, 2), np.int64)
    b1 = np.empty((n, 2), np.int64)
    count = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        for a in range(2):
            c0 = int(np.floor((centers[i, a] - radii[i] - lo[a]) / cell))
            c1 = int(np.floor((centers[i, a] + radii[i] - lo[a]) / cell))
            b0[i, a] = min(max(c0, 0), shape[a] - 1)
            b1[i, a] = min(max(c1, 0), shape[a] - 1)
        for ix in range(b0[i, 0], b1[i, 0] + 1):
            for iy in range(b0[i, 1], b1[i, 1] + 1):
                count[ix * shape[1] + iy + 1] += 1
    start = np.cumsum(count)
    fill = start[:-1].copy()
    items = np.empty(start[-1], np.int64)
    for i in range(n):
        for ix in range(b0[i, 0], b1[i, 0] + 1):
            for iy in range(b0[i, 1], b1[i, 1] + 1):
                k = ix * shape[1] + iy
                items[fill[k]] = i
                fill[k] += 1
    return shape, start, items


@njit(cache=True)
def chord_fractions(u, lo, hi, cell, shape, start, items, centers, radii, out):
    """For every point (x, y) = lo + u[:, :2] * size, the exact fraction of the window's z range
    covered by the union of the spheres (written to ``out``, (m,) float64).

    The sphere i meets the vertical line in [z_i - h, z_i + h], h = sqrt(R_i^2 - rho^2); the
    intervals are clipped to the window, sorted and merged.
    """
    nmax = 1
    for k in range(len(start) - 1):
        nmax = max(nmax, start[k + 1] - start[k])
    a = np.empty(nmax)
    b = np.empty(nmax)
    sx = hi[0] - lo[0]
    sy = hi[1] - lo[1]
    z0 = lo[2]
    z1 = hi[2]
    for m in range(u.shape[0]):
        px = lo[0] + u[m, 0] * sx
        py = lo[1] + u[m, 1] * sy
        ix = min(int((px - lo[0]) / cell), shape[0] - 1)
        iy = min(int((py - lo[1]) / cell), shape[1] - 1)
        k = ix * shape[1] + iy
        cnt = 0
        for q in range(start[k], start[k + 1]):
            i = items[q]
            dx = px - centers[i, 0]
            dy = py - centers[i, 1]
            h2 = radii[i] * radii[i] - dx * dx - dy * dy
            if h2 <= 0.0:
                continue
            h = np.sqrt(h2)
            s0 = max(centers[i, 2] - h, z0)
            s1 = min(centers[i, 2] + h, z1)
            if s1 <= s0:
                continue
            # insertion sort by start
            p = cnt
            while p > 0 and a[p - 1] > s0:
                a[p] = a[p - 1]
                b[p] = b[p - 1]
                p -= 1
            a[p] = s0
            b[p] = s1
            cnt += 1
        covered = 0.0
        if cnt > 0:
            cur0 = a[0]
            cur1 = b[0]
            for p in range(1, cnt):
                if a[p] > cur1:
                    covered += cur1 - cur0
                    cur0 = a[p]
                    cur1 = b[p]
                elif b[p] > cur1:
                    cur1 = b[p]
            covered += cur1 - cur0
        out[m] = covered / (z1 - z0)
