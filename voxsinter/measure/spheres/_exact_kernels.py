"""numba kernels of exact sphere geometry: a ball cut by a convex polyhedron, exactly.

Everything here works on the unit sphere centred at the origin; a cutting plane k is the
half-space ``n_k . x <= t_k`` (``n_k`` a unit vector, ``t_k = h_k / R`` with ``|t_k| < 1``).
The public wrapper scales areas by R^2 and volumes by R^3.

Three closed-form pieces (see the Notes of :func:`voxsinter.measure.spheres.exact.exact_measures`):

* the area of the sphere inside the polyhedron, as the boundary integral of the 1-form
  ``(1 - cos theta) dphi`` (pole ``p``) over the boundary arcs, plus ``4 pi`` when the
  antipode ``-p`` lies inside (Stokes' theorem; no topology - components, holes - needed);
* the area of each face (the disc ``plane_k`` cut by the ball, clipped by the other planes): a
  convex polygon clipped by half-planes (Sutherland-Hodgman) intersected with the disc, summed
  edge by edge as signed disc-triangle areas;
* the volume by the divergence theorem, ``V = (A_sphere + sum_k t_k A_k) / 3``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi

# Planes whose unit normals differ by less than 1e-13 are treated as parallel (exact duplicates
# from lattices or a contact disc lying in a window face differ by a few ulps): of two with the
# same outward side only the tighter is kept. Planes crossing at a small angle theta above that
# are kept; their common line inside the ball is then only known to ~eps / theta (an
# ill-conditioned input, not a kernel error: volumes and areas stay accurate, the split of a
# grain boundary between two nearly coincident contacts does not).
PARALLEL_TOL2 = 1e-26

# Candidate poles for the boundary integral: a golden-spiral set of directions; the pole whose
# antipode is farthest from every cutting circle is used.
_N_POLES = 64


def _pole_set(n: int) -> np.ndarray:
    k = np.arange(n) + 0.5
    z = 1.0 - 2.0 * k / n
    phi = k * math.pi * (3.0 - math.sqrt(5.0))
    rho = np.sqrt(1.0 - z * z)
    # an irrational tilt so that no pole lies on a coordinate plane (window faces)
    p = np.stack([rho * np.cos(phi + 0.1234), rho * np.sin(phi + 0.1234), z], axis=1)
    return p / np.linalg.norm(p, axis=1)[:, None]


POLES = _pole_set(_N_POLES)


@njit(cache=True)
def _frame(n):
    """Unit vectors e1, e2 with (e1, e2, n) right-handed."""
    ax = abs(n[0])
    ay = abs(n[1])
    az = abs(n[2])
    # cross with the axis least aligned with n
    if ax <= ay and ax <= az:
        a0, a1, a2 = 1.0, 0.0, 0.0
    elif ay <= az:
        a0, a1, a2 = 0.0, 1.0, 0.0
    else:
        a0, a1, a2 = 0.0, 0.0, 1.0
    # e1 = normalise(a x n)
    e10 = a1 * n[2] - a2 * n[1]
    e11 = a2 * n[0] - a0 * n[2]
    e12 = a0 * n[1] - a1 * n[0]
    s = math.sqrt(e10 * e10 + e11 * e11 + e12 * e12)
    e10 /= s
    e11 /= s
    e12 /= s
    # e2 = n x e1
    e20 = n[1] * e12 - n[2] * e11
    e21 = n[2] * e10 - n[0] * e12
    e22 = n[0] * e11 - n[1] * e10
    return e10, e11, e12, e20, e21, e22


@njit(cache=True)
def _psi(x, sa, sb):
    """Continuous, increasing angle with tan(psi/2) = (sa/sb) tan(x/2) (psi(2 pi k) = 2 pi k)."""
    k = math.floor((x + math.pi) / TWO_PI)
    xr = x - k * TWO_PI  # in [-pi, pi)
    return 2.0 * math.atan2(sa * math.sin(0.5 * xr), sb * math.cos(0.5 * xr)) + k * TWO_PI


@njit(cache=True)
def _sector(ux, uy, vx, vy, r2):
    return 0.5 * r2 * math.atan2(ux * vy - uy * vx, ux * vx + uy * vy)


@njit(cache=True)
def _tri_disc(ax, ay, bx, by, r2):
    """Signed area of disc(0, sqrt(r2)) intersected with the triangle (0, a, b)."""
    dx = bx - ax
    dy = by - ay
    qa = dx * dx + dy * dy
    if qa == 0.0:
        return 0.0
    qb = ax * dx + ay * dy
    qc = ax * ax + ay * ay - r2
    disc = qb * qb - qa * qc
    if disc <= 0.0:
        return _sector(ax, ay, bx, by, r2)
    sq = math.sqrt(disc)
    s1 = (-qb - sq) / qa
    s2 = (-qb + sq) / qa
    s1 = min(max(s1, 0.0), 1.0)
    s2 = min(max(s2, 0.0), 1.0)
    p1x = ax + s1 * dx
    p1y = ay + s1 * dy
    p2x = ax + s2 * dx
    p2y = ay + s2 * dy
    return (
        _sector(ax, ay, p1x, p1y, r2)
        + 0.5 * (p1x * p2y - p1y * p2x)
        + _sector(p2x, p2y, bx, by, r2)
    )


@njit(cache=True)
def _clip(px, py, npts, a, b, g, qx, qy):
    """Clip polygon (px, py)[:npts] by a*x + b*y <= g into (qx, qy); return the new count."""
    m = 0
    if npts == 0:
        return 0
    sx = px[npts - 1]
    sy = py[npts - 1]
    ds = a * sx + b * sy - g
    for q in range(npts):
        ex = px[q]
        ey = py[q]
        de = a * ex + b * ey - g
        if de <= 0.0:
            if ds > 0.0:
                f = ds / (ds - de)
                qx[m] = sx + f * (ex - sx)
                qy[m] = sy + f * (ey - sy)
                m += 1
            qx[m] = ex
            qy[m] = ey
            m += 1
        elif ds <= 0.0:
            f = ds / (ds - de)
            qx[m] = sx + f * (ex - sx)
            qy[m] = sy + f * (ey - sy)
            m += 1
        sx = ex
        sy = ey
        ds = de
    return m


@njit(cache=True)
def cut_ball(nrm, t, npl, poles, face_area, work):
    """Unit ball cut by the planes ``nrm[k] . x <= t[k]``, k < npl (|t| < 1, deduplicated).

    Returns (sphere area inside, volume inside); ``face_area[k]`` receives each face's area.
    ``work`` is scratch of shape (>= 4 * (npl + 4) + 4 * npl, ...) (see the callers).
    """
    if npl == 0:
        return 4.0 * math.pi, 4.0 * math.pi / 3.0
    # ---- pole: antipode farthest from every circle (|p . n_k + t_k| largest)
    best = -1.0
    bp = 0
    for q in range(poles.shape[0]):
        mn = 1e300
        for k in range(npl):
            c = poles[q, 0] * nrm[k, 0] + poles[q, 1] * nrm[k, 1] + poles[q, 2] * nrm[k, 2]
            v = abs(c + t[k])
            if v < mn:
                mn = v
        if mn > best:
            best = mn
            bp = q
    p0 = poles[bp, 0]
    p1 = poles[bp, 1]
    p2 = poles[bp, 2]
    south_in = True
    for k in range(npl):
        if -(p0 * nrm[k, 0] + p1 * nrm[k, 1] + p2 * nrm[k, 2]) > t[k]:
            south_in = False
            break

    fs = work[0]  # forbidden starts
    fe = work[1]  # forbidden ends
    px = work[2]
    py = work[3]
    qx = work[4]
    qy = work[5]
    omega = 0.0  # boundary integral
    vol3 = 0.0  # sum_k t_k A_k
    for k in range(npl):
        nk = nrm[k]
        tk = t[k]
        rho2 = 1.0 - tk * tk
        if rho2 < 0.0:
            rho2 = 0.0
        rho = math.sqrt(rho2)
        e10, e11, e12, e20, e21, e22 = _frame(nk)
        # ---- face polygon: a square about the disc, clipped by every other plane
        npts = 4
        px[0] = -2.0
        py[0] = -2.0
        px[1] = 2.0
        py[1] = -2.0
        px[2] = 2.0
        py[2] = 2.0
        px[3] = -2.0
        py[3] = 2.0
        # ---- forbidden arcs of circle k
        nf = 0
        whole_out = False
        for m in range(npl):
            if m == k:
                continue
            nm = nrm[m]
            al = nm[0] * e10 + nm[1] * e11 + nm[2] * e12
            be = nm[0] * e20 + nm[1] * e21 + nm[2] * e22
            g = t[m] - tk * (nm[0] * nk[0] + nm[1] * nk[1] + nm[2] * nk[2])
            if npts > 0:
                npts = _clip(px, py, npts, al, be, g, qx, qy)
                for q in range(npts):
                    px[q] = qx[q]
                    py[q] = qy[q]
            if whole_out:
                continue
            rq = rho * math.sqrt(al * al + be * be)
            if rq <= 0.0:
                if g < 0.0:
                    whole_out = True
                continue
            gam = g / rq
            if gam >= 1.0:
                continue
            if gam <= -1.0:
                whole_out = True
                continue
            dl = math.acos(gam)
            phm = math.atan2(be, al)
            st = phm - dl
            st = st - TWO_PI * math.floor(st / TWO_PI)
            en = st + 2.0 * dl
            if en > TWO_PI:
                fs[nf] = st
                fe[nf] = TWO_PI
                nf += 1
                fs[nf] = 0.0
                fe[nf] = en - TWO_PI
                nf += 1
            else:
                fs[nf] = st
                fe[nf] = en
                nf += 1
        # ---- face area
        ak = 0.0
        if npts >= 3:
            for q in range(npts):
                q2 = q + 1 if q + 1 < npts else 0
                ak += _tri_disc(px[q], py[q], px[q2], py[q2], rho2)
            if ak < 0.0:
                ak = 0.0
        face_area[k] = ak
        vol3 += tk * ak
        if whole_out or rho == 0.0:
            continue
        # ---- allowed arcs = complement of the union of forbidden arcs
        # insertion sort by start
        for a in range(1, nf):
            vs = fs[a]
            ve = fe[a]
            b = a - 1
            while b >= 0 and fs[b] > vs:
                fs[b + 1] = fs[b]
                fe[b + 1] = fe[b]
                b -= 1
            fs[b + 1] = vs
            fe[b + 1] = ve
        # arc integrand: f(s) = -t + (c + t) / (A + B cos(s - s0)); the region lies to the right
        # of increasing s, so each allowed interval [s1, s2] adds -(integral of f).
        c = p0 * nk[0] + p1 * nk[1] + p2 * nk[2]
        pa = p0 * e10 + p1 * e11 + p2 * e12
        pb = p0 * e20 + p1 * e21 + p2 * e22
        s0 = math.atan2(pb, pa)
        bb = rho * math.sqrt(pa * pa + pb * pb)
        aa = 1.0 + tk * c
        amb = aa - bb
        apb = aa + bb
        sa = math.sqrt(amb if amb > 0.0 else 0.0)
        sb = math.sqrt(apb if apb > 0.0 else 0.0)
        sg = 1.0 if c + tk > 0.0 else -1.0
        cur = 0.0
        for a in range(nf + 1):
            if a < nf:
                nxt = fs[a]
            else:
                nxt = TWO_PI
            if nxt > cur:
                omega -= -tk * (nxt - cur) + sg * (_psi(nxt - s0, sa, sb) - _psi(cur - s0, sa, sb))
            if a < nf and fe[a] > cur:
                cur = fe[a]
    area = omega + (4.0 * math.pi if south_in else 0.0)
    if area < 0.0:
        area = 0.0
    vol = (area + vol3) / 3.0
    if vol < 0.0:
        vol = 0.0
    return area, vol


@njit(cache=True)
def exact_parts(centers, radii, visit, indptr, nb_normal, nb_h, window, poles):
    """Per-particle exact pieces.

    Parameters
    ----------
    centers (n, 3), radii (n,), visit (n,) bool: particles to evaluate (not contained in
    another, meeting the window); indptr (n+1,), nb_normal (e, 3), nb_h (e,): the cutting
    radical planes of particle k are rows indptr[k]:indptr[k+1] (outward normal, signed distance
    from the centre); window (2, 3).

    Returns
    -------
    vol (n,), area (n,) (sphere area inside), face (e,) (area of each radical face piece).
    """
    n = centers.shape[0]
    vol = np.zeros(n)
    area = np.zeros(n)
    face = np.zeros(nb_h.shape[0])
    maxdeg = 0
    for k in range(n):
        d = indptr[k + 1] - indptr[k]
        if d > maxdeg:
            maxdeg = d
    cap = maxdeg + 6
    nrm = np.empty((cap, 3))
    tt = np.empty(cap)
    src = np.empty(cap, dtype=np.int64)  # entry row (>= 0) or -1 for a window face
    fa = np.empty(cap)
    work = np.empty((6, 2 * cap + 2 * cap + 8))
    for k in range(n):
        if not visit[k]:
            continue
        r = radii[k]
        npl = 0
        empty = False
        # window faces
        for ax in range(3):
            for side in range(2):
                if side == 0:
                    h = centers[k, ax] - window[0, ax]
                else:
                    h = window[1, ax] - centers[k, ax]
                tv = h / r
                if tv >= 1.0:
                    continue
                if tv <= -1.0:
                    empty = True
                    break
                for q in range(3):
                    nrm[npl, q] = 0.0
                nrm[npl, ax] = -1.0 if side == 0 else 1.0
                tt[npl] = tv
                src[npl] = -1
                npl += 1
            if empty:
                break
        if empty:
            continue
        for e in range(indptr[k], indptr[k + 1]):
            tv = nb_h[e] / r
            if tv >= 1.0:
                continue
            if tv <= -1.0:
                empty = True
                break
            nrm[npl, 0] = nb_normal[e, 0]
            nrm[npl, 1] = nb_normal[e, 1]
            nrm[npl, 2] = nb_normal[e, 2]
            tt[npl] = tv
            src[npl] = e
            npl += 1
        if empty:
            continue
        # deduplicate: of parallel planes (normals within PARALLEL_TOL) with the same outward
        # side keep the tighter (the first on a tie: window faces come first); opposite
        # parallel planes with t_a + t_b <= 1e-14 leave nothing (a sphere squeezed to a plane).
        keep = 0
        for a in range(npl):
            drop = False
            for b in range(keep):
                dx = nrm[a, 0] - nrm[b, 0]
                dy = nrm[a, 1] - nrm[b, 1]
                dz = nrm[a, 2] - nrm[b, 2]
                if dx * dx + dy * dy + dz * dz < PARALLEL_TOL2:
                    if tt[a] < tt[b]:
                        # a is tighter: it replaces b
                        nrm[b, 0] = nrm[a, 0]
                        nrm[b, 1] = nrm[a, 1]
                        nrm[b, 2] = nrm[a, 2]
                        tt[b] = tt[a]
                        src[b] = src[a]
                    drop = True
                    break
                sx = nrm[a, 0] + nrm[b, 0]
                sy = nrm[a, 1] + nrm[b, 1]
                sz = nrm[a, 2] + nrm[b, 2]
                if sx * sx + sy * sy + sz * sz < PARALLEL_TOL2 and tt[a] + tt[b] <= 1e-14:
                    empty = True
                    break
            if empty:
                break
            if not drop:
                nrm[keep, 0] = nrm[a, 0]
                nrm[keep, 1] = nrm[a, 1]
                nrm[keep, 2] = nrm[a, 2]
                tt[keep] = tt[a]
                src[keep] = src[a]
                keep += 1
        if empty:
            continue
        a_s, v_s = cut_ball(nrm, tt, keep, poles, fa, work)
        area[k] = a_s * r * r
        vol[k] = v_s * r * r * r
        for a in range(keep):
            if src[a] >= 0:
                face[src[a]] = fa[a] * r * r
    return vol, area, face
