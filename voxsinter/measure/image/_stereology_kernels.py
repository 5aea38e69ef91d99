"""numba kernels of image stereology (private; their callers validate the input).

Called by ``_counts`` (the in-memory counts) and ``chunked`` (block counts); the public wrappers
in ``stereology`` and ``chunked`` check every argument first.

Images arrive as 3-D integer arrays (a bool solid viewed as uint8); 0 is void, anything else solid.
A transition between neighbouring sample points a, b along a test line is
solid/void when (a == 0) != (b == 0), and solid/solid (a grain boundary) when a, b are both
nonzero and differ.
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange


@njit(cache=True, parallel=True)
def count_direction(img, dz, dy, dx):
    """Transitions between voxel p and p + (dz, dy, dx), both inside the image.

    Returns three (nz, ny) int64 arrays: solid/void transitions, solid/solid transitions and the
    number of pairs, for the pairs whose first voxel lies in row (k, j).
    """
    nz, ny, nx = img.shape
    sv = np.zeros((nz, ny), np.int64)
    ss = np.zeros((nz, ny), np.int64)
    npair = np.zeros((nz, ny), np.int64)
    k0 = max(0, -dz)
    k1 = min(nz, nz - dz)
    j0 = max(0, -dy)
    j1 = min(ny, ny - dy)
    i0 = max(0, -dx)
    i1 = min(nx, nx - dx)
    if k1 <= k0 or j1 <= j0 or i1 <= i0:
        return sv, ss, npair
    for k in prange(k0, k1):
        for j in range(j0, j1):
            nsv = 0
            nss = 0
            for i in range(i0, i1):
                a = img[k, j, i]
                b = img[k + dz, j + dy, i + dx]
                za = a == 0
                zb = b == 0
                nsv += za != zb
                nss += (not za) and (not zb) and a != b
            sv[k, j] = nsv
            ss[k, j] = nss
            npair[k, j] = i1 - i0
    return sv, ss, npair


@njit(cache=True, parallel=True)
def count_lines(img, starts, steps):
    """Walk lattice lines from ``starts`` (m, 3) with integer ``steps`` (m, 3) (z, y, x) until
    they leave the image. Returns (m, 3) int64: solid/void transitions, solid/solid transitions,
    number of steps (pairs) of each line."""
    nz, ny, nx = img.shape
    m = starts.shape[0]
    out = np.zeros((m, 3), np.int64)
    for q in prange(m):
        k = starts[q, 0]
        j = starts[q, 1]
        i = starts[q, 2]
        dz = steps[q, 0]
        dy = steps[q, 1]
        dx = steps[q, 2]
        a = img[k, j, i]
        nsv = 0
        nss = 0
        npr = 0
        while True:
            k2 = k + dz
            j2 = j + dy
            i2 = i + dx
            if k2 < 0 or k2 >= nz or j2 < 0 or j2 >= ny or i2 < 0 or i2 >= nx:
                break
            b = img[k2, j2, i2]
            npr += 1
            if (a == 0) != (b == 0):
                nsv += 1
            elif a != 0 and a != b:
                nss += 1
            a = b
            k = k2
            j = j2
            i = i2
        out[q, 0] = nsv
        out[q, 1] = nss
        out[q, 2] = npr
    return out


@njit(cache=True, parallel=True)
def solid_per_plane(img):
    """Number of nonzero voxels in each z-plane."""
    nz, ny, nx = img.shape
    out = np.zeros(nz, np.int64)
    for k in prange(nz):
        c = 0
        for j in range(ny):
            for i in range(nx):
                if img[k, j, i] != 0:
                    c += 1
        out[k] = c
    return out


@njit(cache=True, parallel=True)
def count_direction_block(ext, o0, o1, o2, n0, n1, n2, dz, dy, dx):
    """:func:`count_direction` for one block of a larger image, given with its halo.

    ``ext`` is the block widened by one voxel on every side where the image goes on (clipped at
    the image's faces); the block itself is ext[o0:o0+n0, o1:o1+n1, o2:o2+n2]. Counts the pairs
    (p, p + (dz, dy, dx)) whose first voxel p lies in the block and whose second lies in ``ext``
    (with |steps| <= 1 that is: inside the image), so every pair of the image is counted by
    exactly one block. Returns three (n0, n1) int64 arrays (rows of the block), as
    :func:`count_direction`.
    """
    nze, nye, nxe = ext.shape
    sv = np.zeros((n0, n1), np.int64)
    ss = np.zeros((n0, n1), np.int64)
    npair = np.zeros((n0, n1), np.int64)
    ia = max(o2, -dx)
    ib = min(o2 + n2, nxe - dx)
    if ib <= ia:
        return sv, ss, npair
    for kk in prange(n0):
        k = o0 + kk
        k2 = k + dz
        if k2 < 0 or k2 >= nze:
            continue
        for jj in range(n1):
            j = o1 + jj
            j2 = j + dy
            if j2 < 0 or j2 >= nye:
                continue
            nsv = 0
            nss = 0
            for i in range(ia, ib):
                a = ext[k, j, i]
                b = ext[k2, j2, i + dx]
                za = a == 0
                zb = b == 0
                nsv += za != zb
                nss += (not za) and (not zb) and a != b
            sv[kk, jj] = nsv
            ss[kk, jj] = nss
            npair[kk, jj] = ib - ia
    return sv, ss, npair
