"""Tests of exact sphere geometry (measure.spheres.exact) against closed forms, an independent
quadrature oracle and MC.

The oracle (``_oracle_*`` below) shares no code with the kernels: it builds each particle's
cutting planes from the radical-plane formula itself and integrates with scipy's adaptive
quadrature over exact 1-D angular measures (Archimedes' dz dphi parametrisation of the sphere,
spherical shells for the volume, polar rings for contact discs).
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

import voxsinter as vs
from voxsinter.core.geometry import cap_area, cap_volume, pair_geometry
from voxsinter.core.reference import SC_MAX_RADIUS, simple_cubic, simple_cubic_measures
from voxsinter.measure.spheres.exact import exact_measures, exact_parts

PI = math.pi
BIG = ((-10.0, -10.0, -10.0), (10.0, 10.0, 10.0))


def ball(r):
    return 4.0 / 3.0 * PI * r**3


def one(center, r, window):
    """Exact pieces (volume, free area, boundary area) of one sphere in a window."""
    w = np.asarray(window, dtype=float)
    box = np.array(
        [np.minimum(w[0], np.asarray(center) - r), np.maximum(w[1], np.asarray(center) + r)]
    )
    c = vs.Compact([center], [r], box=box, rve=w)
    v, a, b = exact_parts(c)
    return float(v[0]), float(a[0]), float(b[0])


def rel(a, b):
    return abs(a - b) / max(abs(b), 1e-300)


# ------------------------------------------------------------------------------------------
# independent oracle
# ------------------------------------------------------------------------------------------
def _allowed_measure(a, b, c):
    """Measure of {phi in [0, 2 pi): a_k cos phi + b_k sin phi <= c_k for all k}."""
    forb = []
    for ak, bk, ck in zip(a, b, c):
        q = math.hypot(ak, bk)
        if q == 0.0:
            if ck < 0.0:
                return 0.0
            continue
        g = ck / q
        if g >= 1.0:
            continue
        if g <= -1.0:
            return 0.0
        d = math.acos(g)
        mid = math.atan2(bk, ak) % (2 * PI)
        lo, hi = mid - d, mid + d
        for sh in (-2 * PI, 0.0, 2 * PI):
            lo2, hi2 = max(lo + sh, 0.0), min(hi + sh, 2 * PI)
            if hi2 > lo2:
                forb.append((lo2, hi2))
    forb.sort()
    covered, cur = 0.0, 0.0
    for lo, hi in forb:
        lo = max(lo, cur)
        if hi > lo:
            covered += hi - lo
            cur = hi
    return 2 * PI - covered


def _planes(centers, radii, window, i):
    """Half-spaces n . (x - x_i) <= h of particle i (None if it owns nothing)."""
    ci, ri = centers[i], radii[i]
    out = []
    for j in range(len(radii)):
        if j == i:
            continue
        v = centers[j] - ci
        d = float(np.linalg.norm(v))
        rj = radii[j]
        if d >= ri + rj:
            continue
        if d <= abs(ri - rj):
            if rj > ri or (rj == ri and j < i):
                return None  # i lies inside j
            continue  # j inside i: no cut
        out.append((v / d, (ri * ri - rj * rj + d * d) / (2 * d)))
    w = np.asarray(window, dtype=float)
    for ax in range(3):
        e = np.zeros(3)
        e[ax] = 1.0
        out.append((-e, ci[ax] - w[0, ax]))
        out.append((e, w[1, ax] - ci[ax]))
    return out


def _quad(f, lo, hi, points=()):
    pts = sorted(p for p in set(points) if lo < p < hi)
    edges = [lo, *pts, hi]
    total = 0.0
    for a, b in itertools.pairwise(edges):
        if b - a > 1e-14 * (hi - lo):
            total += integrate.quad(f, a, b, epsabs=1e-15, epsrel=1e-11, limit=200)[0]
    return total


def _circle_circle(n1, h1, n2, h2, r):
    """Points common to the sphere |x| = r and the planes n1.x = h1, n2.x = h2."""
    u = np.cross(n1, n2)
    uu = u @ u
    if uu < 1e-24:
        return []
    # point on the line closest to the origin
    p0 = (h1 * np.cross(n2, u) + h2 * np.cross(u, n1)) / uu
    s2 = (r * r - p0 @ p0) / uu
    if s2 < 0:
        return []
    s = math.sqrt(s2)
    return [p0 + s * u, p0 - s * u]


def _frame(n):
    t = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, t)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1)


def _sphere_area(planes, r):
    """Area of the sphere |x| = r inside the planes, as r * integral over z of the phi-measure."""

    def measure(z):
        rho = math.sqrt(max(r * r - z * z, 0.0))
        a = [rho * n[0] for n, _ in planes]
        b = [rho * n[1] for n, _ in planes]
        c = [h - n[2] * z for n, h in planes]
        return _allowed_measure(a, b, c)

    pts = []
    live = [(n, h) for n, h in planes if abs(h) < r]
    for n, h in live:  # highest and lowest points of each circle
        w = math.sqrt(r * r - h * h) * math.sqrt(max(1.0 - n[2] ** 2, 0.0))
        pts += [h * n[2] - w, h * n[2] + w]
    for (n1, h1), (n2, h2) in itertools.combinations(live, 2):
        pts += [float(x[2]) for x in _circle_circle(n1, h1, n2, h2, r)]
    return r * _quad(measure, -r, r, pts)


def _face_area(planes, k, r):
    """Area of the disc plane_k (ball radius r) inside the other planes, in polar rings."""
    n, h = planes[k]
    others = [p for m, p in enumerate(planes) if m != k]
    a_disc = math.sqrt(max(r * r - h * h, 0.0))
    e1, e2 = _frame(n)
    lines = [(m @ e1, m @ e2, hm - h * (m @ n)) for m, hm in others]

    def ring(rho):
        return rho * _allowed_measure(
            [rho * a for a, _, _ in lines], [rho * b for _, b, _ in lines], [c for _, _, c in lines]
        )

    pts = []
    for a, b, c in lines:
        q = math.hypot(a, b)
        if q > 0:
            pts.append(abs(c) / q)  # distance from the disc centre to the line
    for (a1, b1, c1), (a2, b2, c2) in itertools.combinations(lines, 2):
        det = a1 * b2 - a2 * b1
        if abs(det) > 1e-14:
            x, y = (c1 * b2 - c2 * b1) / det, (a1 * c2 - a2 * c1) / det
            pts.append(math.hypot(x, y))
    return _quad(ring, 0.0, a_disc, pts)


def oracle_parts(centers, radii, window):
    """(volume, free area, boundary area) by quadrature, summed over all spheres.

    Areas by 1-D adaptive quadrature of exact angular measures; the volume from those areas by
    the divergence theorem, V = (R A_sphere + sum_k h_k A_k) / 3.
    """
    centers = np.asarray(centers, dtype=float)
    radii = np.asarray(radii, dtype=float)
    vol = area = bnd = 0.0
    for i in range(len(radii)):
        planes = _planes(centers, radii, window, i)
        if planes is None:
            continue
        ri = radii[i]
        if any(h <= -ri for _, h in planes):
            continue
        a_s = _sphere_area(planes, ri)
        area += a_s
        v3 = ri * a_s
        for k, (_, h) in enumerate(planes):
            if abs(h) >= ri:
                continue
            a_k = _face_area(planes, k, ri)
            v3 += h * a_k
            if k < len(planes) - 6:  # a contact disc (window faces are the last six)
                bnd += 0.5 * a_k
        vol += v3 / 3.0
    return vol, area, bnd


@pytest.mark.parametrize("r", [0.45, 0.6, 0.7])
def test_oracle_itself_on_simple_cubic(r):
    # the oracle is validated on the closed form before it judges the kernels
    c = simple_cubic(r)
    ref = simple_cubic_measures(r)
    ov, oa, ob = oracle_parts(c.centers, c.radii, c.rve)
    assert rel(ov, ref.vv) < 1e-10 and rel(oa, ref.sv_sv) < 1e-10
    assert abs(ob - ref.sv_ss) < 1e-10 * max(ref.sv_ss, 1.0)


# ------------------------------------------------------------------------------------------
# one sphere cut by the window
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("h", [-0.29, -0.2, -0.05, 0.0, 0.013, 0.1, 0.25, 0.299])
@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("side", [0, 1])
def test_single_plane_cap(h, axis, side):
    r = 0.3
    w = np.array(BIG)
    c = np.array([0.1, -0.2, 0.3])
    # face at signed distance h from the centre (the part beyond it is cut off)
    w[side, axis] = c[axis] + (h if side == 1 else -h)
    v, a, b = one(c, r, w)
    cut = r - h  # height of the removed cap
    assert rel(v, ball(r) - float(cap_volume(r, cut))) < 1e-12
    assert rel(a, 4 * PI * r * r - float(cap_area(r, cut))) < 1e-12
    assert b == 0.0


@pytest.mark.parametrize("n_planes", [1, 2, 3])
def test_planes_through_centre(n_planes):
    r = 0.7
    c = np.array([0.2, 0.4, -0.1])
    w = np.array(BIG)
    for ax in range(n_planes):
        w[0, ax] = c[ax]  # keep x_ax >= c_ax
    v, a, _ = one(c, r, w)
    frac = 0.5**n_planes  # half, quarter (edge), octant (corner)
    assert rel(v, frac * ball(r)) < 1e-12
    assert rel(a, frac * 4 * PI * r * r) < 1e-12


@pytest.mark.parametrize("off", [-0.5, -0.1, 0.0, 0.3, 0.65])
def test_edge_and_corner_near_centre(off):
    # planes through the centre halve by symmetry whatever the off-centre third plane does
    r = 0.7
    c = np.zeros(3)
    cut = r - off
    cap_v = ball(r) - float(cap_volume(r, cut))
    cap_a = 4 * PI * r * r - float(cap_area(r, cut))
    w = np.array(BIG)
    w[1, 2] = off  # z <= off
    w[0, 0] = 0.0  # x >= 0
    v, a, _ = one(c, r, w)
    assert rel(v, cap_v / 2) < 1e-12 and rel(a, cap_a / 2) < 1e-12
    w[1, 1] = 0.0  # y <= 0 too: a corner
    v, a, _ = one(c, r, w)
    assert rel(v, cap_v / 4) < 1e-12 and rel(a, cap_a / 4) < 1e-12


def test_off_centre_edge_additivity_and_oracle():
    # {x <= a, y <= b} and {x <= a, y >= b} tile the cap x <= a; each is also checked against
    # the quadrature oracle
    r, a_, b_ = 0.5, 0.21, -0.17
    c = np.zeros(3)
    w1 = np.array(BIG)
    w1[1, 0], w1[1, 1] = a_, b_
    w2 = np.array(BIG)
    w2[1, 0], w2[0, 1] = a_, b_
    v1, s1, _ = one(c, r, w1)
    v2, s2, _ = one(c, r, w2)
    cut = r - a_
    assert rel(v1 + v2, ball(r) - float(cap_volume(r, cut))) < 1e-12
    assert rel(s1 + s2, 4 * PI * r * r - float(cap_area(r, cut))) < 1e-12
    ov, oa, _ = oracle_parts([c], [r], w1)
    assert rel(v1, ov) < 1e-10 and rel(s1, oa) < 1e-10


def test_slab_and_whole_and_outside():
    r = 0.4
    c = np.zeros(3)
    w = np.array(BIG)
    w[0, 2], w[1, 2] = -0.1, 0.25
    v, a, _ = one(c, r, w)
    ev = ball(r) - float(cap_volume(r, r - 0.1)) - float(cap_volume(r, r - 0.25))
    ea = 4 * PI * r * r - float(cap_area(r, r - 0.1)) - float(cap_area(r, r - 0.25))
    assert rel(v, ev) < 1e-12 and rel(a, ea) < 1e-12
    v, a, _ = one(c, r, BIG)
    assert rel(v, ball(r)) < 1e-15 and rel(a, 4 * PI * r * r) < 1e-15
    # a ball beyond a window corner: each face plane cuts it, their intersection misses it
    m = exact_measures(vs.Compact([[1.2, 1.2, 0.5]], [0.25], box=((0, 0, 0), (2, 2, 2)), rve=1.0))
    assert m.vv == 0.0 and m.sv_sv == 0.0 and m.sv_ss == 0.0


# ------------------------------------------------------------------------------------------
# two spheres
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("r1", "r2", "d"),
    [
        (1.0, 1.0, 1.0),
        (1.0, 0.5, 1.2),
        (0.5, 1.0, 1.2),
        (1.0, 0.3, 0.75),
        (1.0, 0.9, 1.899),
        (1.0, 1.0, 2.0),
        (1.0, 0.4, 0.5),
        (1.0, 0.4, 0.6),
        (0.7, 1.3, 0.65),
        (0.4, 1.0, 0.3),
        (0.8, 0.8, 0.0),
    ],
)
def test_two_spheres(r1, r2, d):
    u = np.array([0.3, -0.5, 0.81])
    u /= np.linalg.norm(u)
    x1 = np.array([0.1, 0.2, 0.3])
    c = vs.Compact([x1, x1 + d * u], [r1, r2], box=BIG, rve=BIG)
    v, a, b = exact_parts(c)
    g = pair_geometry(r1, r2, d)
    ev = ball(r1) + ball(r2) - float(g.lens_volume)
    if g.contained:
        ev = ball(max(r1, r2))
        ea = 4 * PI * max(r1, r2) ** 2
    else:
        ea = 4 * PI * (r1**2 + r2**2) - float(g.cap_area_i + g.cap_area_j)
    assert rel(v.sum(), ev) < 1e-12
    assert rel(a.sum(), ea) < 1e-12
    assert abs(b.sum() - float(g.contact_area)) <= 1e-12 * max(1.0, float(g.contact_area))
    # each side owns its ball minus its cap
    if g.overlapping:
        assert rel(v[0], ball(r1) - float(g.cap_volume_i)) < 1e-12
        assert rel(v[1], ball(r2) - float(g.cap_volume_j)) < 1e-12


def test_two_spheres_window_cuts_disc():
    # the contact disc of two unit spheres 1 apart (radius sqrt(3)/2, in x = 0.5) cut by the
    # window face y <= 0: half the disc, half of everything
    c = vs.Compact([[0, 0, 0], [1, 0, 0]], [1.0, 1.0], box=BIG, rve=((-5, -5, -5), (5, 0, 5)))
    m = exact_parts(c)
    g = pair_geometry(1.0, 1.0, 1.0)
    assert rel(m[2].sum(), float(g.contact_area) / 2) < 1e-12
    assert rel(m[0].sum(), (2 * ball(1.0) - float(g.lens_volume)) / 2) < 1e-12


# ------------------------------------------------------------------------------------------
# three mutually overlapping spheres: oracle
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "window", [BIG, ((-0.3, -0.2, -0.25), (1.0, 0.9, 0.15))], ids=["free", "cut"]
)
def test_three_spheres_vs_oracle(window):
    centers = np.array([[0.0, 0.0, 0.0], [0.7, 0.1, 0.05], [0.3, 0.55, -0.1]])
    radii = np.array([0.5, 0.42, 0.38])
    # mutually overlapping, and the three caps of sphere 0 meet (a triple line inside)
    for i, j in itertools.combinations(range(3), 2):
        assert np.linalg.norm(centers[i] - centers[j]) < radii[i] + radii[j]
    c = vs.Compact(centers, radii, box=BIG, rve=window)
    v, a, b = exact_parts(c)
    ov, oa, ob = oracle_parts(centers, radii, window)
    assert rel(v.sum(), ov) < 1e-10
    assert rel(a.sum(), oa) < 1e-10
    assert rel(b.sum(), ob) < 1e-10


# ------------------------------------------------------------------------------------------
# cubic cells
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("r", [0.2, 0.45, 0.5, 0.5 + 1e-9, 0.55, 0.62, 0.7, SC_MAX_RADIUS])
def test_simple_cubic_closed_form(r):
    m = exact_measures(simple_cubic(r))
    ref = simple_cubic_measures(r)
    assert rel(m.vv, ref.vv) < 1e-12
    assert rel(m.sv_sv, ref.sv_sv) < 1e-12
    assert abs(m.sv_ss - ref.sv_ss) <= 1e-12 * max(ref.sv_ss, 1.0)
    assert m.method == "exact" and m.vv_err == m.sv_sv_err == m.sv_ss_err == 0.0


@pytest.mark.parametrize("r", [0.75, 0.83])
def test_simple_cubic_beyond_closed_form(r):
    c = simple_cubic(r)
    m = exact_measures(c)
    # the corner spheres are equivalent: the oracle on one octant times 8
    ov, oa, ob = oracle_parts(c.centers, c.radii, c.rve)
    assert rel(m.vv, ov) < 1e-10 and rel(m.sv_sv, oa) < 1e-10 and rel(m.sv_ss, ob) < 1e-10
    # the closed form (disjoint caps) over-counts the removed solid once caps intersect
    assert m.vv > 4 / 3 * PI * r**3 - 6 * PI * (r - 0.5) ** 2 * (3 * r - (r - 0.5)) / 3


def _bcc(r):
    corners = np.array(list(itertools.product((0.0, 1.0), repeat=3)))
    centers = np.vstack([corners, [[0.5, 0.5, 0.5]]])
    return vs.Compact(centers, np.full(9, r), box=((-1, -1, -1), (2, 2, 2)), rve=1.0)


@pytest.mark.parametrize("r", [0.3, 0.44, 0.47, 0.5])
def test_body_centred_cubic_closed_form(r):
    # 2 spheres per cell, each with 8 disjoint caps (sqrt(3)/4 < R <= 1/2) at the radical
    # planes sqrt(3)/4 from the centre along the body diagonals; 8 discs per cell
    d = math.sqrt(3.0) / 4.0
    h = max(r - d, 0.0)
    vv = 2 * (ball(r) - 8 * float(cap_volume(r, h)))
    sv_sv = 2 * (4 * PI * r * r - 8 * float(cap_area(r, h)))
    sv_ss = 8 * PI * (r * r - d * d) if r > d else 0.0
    m = exact_measures(_bcc(r))
    assert rel(m.vv, vv) < 1e-12
    assert rel(m.sv_sv, sv_sv) < 1e-12
    assert abs(m.sv_ss - sv_ss) <= 1e-12 * max(sv_ss, 1.0)


def test_body_centred_cubic_beyond_vs_oracle():
    c = _bcc(0.58)  # second neighbours overlap too: caps intersect
    m = exact_measures(c)
    ov, oa, ob = oracle_parts(c.centers, c.radii, c.rve)
    assert rel(m.vv, ov) < 1e-10 and rel(m.sv_sv, oa) < 1e-10 and rel(m.sv_ss, ob) < 1e-10


# ------------------------------------------------------------------------------------------
# degenerate configurations
# ------------------------------------------------------------------------------------------
def test_tangent_and_contained_and_coincident():
    # tangent pair: no contact area, two whole balls
    c = vs.Compact([[0, 0, 0], [1, 0, 0]], [0.5, 0.5], box=BIG, rve=BIG)
    m = exact_parts(c)
    assert rel(m[0].sum(), 2 * ball(0.5)) < 1e-14 and m[2].sum() == 0.0
    # a sphere inside another, which also touches a third: the inner one owns nothing
    c = vs.Compact([[0, 0, 0], [0.1, 0, 0], [1.2, 0, 0]], [0.6, 0.3, 0.7], box=BIG, rve=BIG)
    v, a, b = exact_parts(c)
    assert v[1] == 0.0 and a[1] == 0.0 and b[1] == 0.0
    g = pair_geometry(0.6, 0.7, 1.2)
    assert rel(v.sum(), ball(0.6) + ball(0.7) - float(g.lens_volume)) < 1e-12
    # identical spheres: one owns everything
    c = vs.Compact([[0, 0, 0], [0, 0, 0]], [0.5, 0.5], box=BIG, rve=BIG)
    v, a, b = exact_parts(c)
    assert rel(v.sum(), ball(0.5)) < 1e-14 and rel(a.sum(), PI) < 1e-14 and b.sum() == 0.0
    # a contact disc lying in a window face and a radical plane through a window edge
    c = vs.Compact([[0, 0, 0], [1, 0, 0]], [0.8, 0.8], box=BIG, rve=((0.5, 0, -5), (5, 5, 5)))
    v, a, b = exact_parts(c)
    g = pair_geometry(0.8, 0.8, 1.0)
    assert rel(v.sum(), (ball(0.8) - float(g.cap_volume_j)) / 2) < 1e-12
    assert b.sum() == 0.0  # a boundary lying in a window face is not counted (documented)
    # coincident radical planes: neighbours on one ray with equal plane distance
    # (d = (1 - r^2 + D^2) / (2 D) = 0.6 for D = 1 with r^2 = 0.8, and D = 1.5 with r^2 = 1.45)
    c = vs.Compact(
        [[0, 0, 0], [1, 0, 0], [1.5, 0, 0]],
        [1.0, math.sqrt(0.8), math.sqrt(1.45)],
        box=BIG,
        rve=BIG,
    )
    v, a, b = exact_parts(c)
    assert rel(v[0], ball(1.0) - float(cap_volume(1.0, 0.4))) < 1e-12
    assert rel(a[0], 4 * PI - float(cap_area(1.0, 0.4))) < 1e-12
    ov, oa, ob = oracle_parts(c.centers, c.radii, BIG)
    assert rel(v.sum(), ov) < 1e-10 and rel(a.sum(), oa) < 1e-10 and rel(b.sum(), ob) < 1e-10


# ------------------------------------------------------------------------------------------
# random compacts: Monte Carlo agreement, small-case oracle, invariances
# ------------------------------------------------------------------------------------------
def _random_compact(n, seed, scale=1.0, box=1.0):
    rng = np.random.default_rng(seed)
    centers = rng.uniform(0.0, box, (n, 3))
    radii = scale * rng.lognormal(math.log(0.11), 0.24, n)
    rve = ((0.15, 0.15, 0.15), (box - 0.15, box - 0.15, box - 0.15))
    return vs.Compact(centers, radii, box=box, rve=rve)


def _sinter_to(c, vv):
    lo, hi = 1.0, 3.0
    for _ in range(50):
        s = 0.5 * (lo + hi)
        if exact_measures(c.replace(radii=c.radii * s)).vv < vv:
            lo = s
        else:
            hi = s
    return c.replace(radii=c.radii * hi)


@pytest.mark.parametrize("sintered", [False, True], ids=["green", "vv095"])
def test_random_compact_vs_monte_carlo(sintered):
    c = _random_compact(150, 3)
    if sintered:
        c = _sinter_to(c, 0.95)
        assert abs(exact_measures(c).vv - 0.95) < 1e-10
    e = exact_measures(c)
    mc = vs.sphere_measures(c, method="mc", n_points=400_000, rng=7)
    for f in ("vv", "sv_sv", "sv_ss"):
        err = getattr(mc, f + "_err")
        assert err > 0
        assert abs(getattr(e, f) - getattr(mc, f)) < 4.5 * err, (f, getattr(e, f), getattr(mc, f))


def test_small_random_compact_vs_oracle():
    c = _random_compact(12, 11, scale=1.9, box=0.6)
    c = c.replace(rve=((0.1, 0.12, 0.08), (0.5, 0.45, 0.52)))
    v, a, b = exact_parts(c)
    ov, oa, ob = oracle_parts(c.centers, c.radii, c.rve)
    assert rel(v.sum(), ov) < 1e-10 and rel(a.sum(), oa) < 1e-10 and rel(b.sum(), ob) < 1e-10


_BASE = _random_compact(60, 5, scale=1.6)


def _measures(centers, radii, window):
    box = ((-3, -3, -3), (4, 4, 4))
    return exact_measures(vs.Compact(centers, radii, box=box, rve=window))


def _close(m1, m2):
    for f in ("vv", "sv_sv", "sv_ss"):
        a, b = getattr(m1, f), getattr(m2, f)
        assert abs(a - b) <= 1e-12 * max(abs(b), 1e-3), (f, a, b)


@settings(max_examples=25, deadline=None)
@given(
    shift=st.tuples(*[st.floats(-0.9, 0.9, allow_nan=False)] * 3),
    rot=st.integers(0, 23),
    seed=st.integers(0, 2**31),
)
def test_invariances(shift, rot, seed):
    c, r, w = _BASE.centers, _BASE.radii, _BASE.rve
    ref = _measures(c, r, w)
    # permutation
    p = np.random.default_rng(seed).permutation(len(r))
    _close(_measures(c[p], r[p], w), ref)
    # translation of spheres and window together
    t = np.asarray(shift)
    _close(_measures(c + t, r, w + t), ref)
    # one of the 24 proper 90-degree rotations about the window centre
    mats = [
        m
        for perm in itertools.permutations(range(3))
        for sg in itertools.product((1, -1), repeat=3)
        if np.linalg.det(m := np.eye(3)[list(perm)] * np.array(sg)) > 0
    ]
    q = mats[rot]
    mid = w.mean(axis=0)
    c2 = (c - mid) @ q.T + mid
    corners = (w - mid) @ q.T + mid
    w2 = np.array([corners.min(axis=0), corners.max(axis=0)])
    _close(_measures(c2, r, w2), ref)


def test_bad_input():
    with pytest.raises(TypeError, match="compact"):
        exact_measures(np.zeros((3, 3)))
    with pytest.raises(ValueError, match="window"):
        exact_measures(simple_cubic(0.3), window=((0, 0, 0), (1, -1, 1)))
    m = exact_measures(vs.Compact(np.zeros((0, 3)), np.zeros(0), box=1.0))
    assert m.vv == 0.0 and m.sv_sv == 0.0 and m.sv_ss == 0.0


def _dense_small(seed, n):
    c = _random_compact(n, seed, scale=1.0, box=0.6)
    c = c.replace(box=((-2, -2, -2), (3, 3, 3)), rve=((0.1, 0.12, 0.08), (0.5, 0.45, 0.52)))
    return _sinter_to(c, 0.95)


def test_dense_small_compact_vs_oracle():
    d = _dense_small(6, 10)
    v, a, b = exact_parts(d)
    assert abs(v.sum() / np.prod(d.rve[1] - d.rve[0]) - 0.95) < 1e-9
    ov, oa, ob = oracle_parts(d.centers, d.radii, d.rve)
    assert rel(v.sum(), ov) < 1e-10 and rel(a.sum(), oa) < 1e-10 and rel(b.sum(), ob) < 1e-10


@pytest.mark.slow
@pytest.mark.parametrize("seed", [4, 5])
def test_dense_compact_vs_oracle_slow(seed):
    d = _dense_small(seed, 25)
    v, a, b = exact_parts(d)
    ov, oa, ob = oracle_parts(d.centers, d.radii, d.rve)
    assert rel(v.sum(), ov) < 1e-10 and rel(a.sum(), oa) < 1e-10 and rel(b.sum(), ob) < 1e-10


@pytest.mark.parametrize("state", ["green", "dense"])
def test_arbitrary_rotation_whole_compact(state):
    # with a window holding every sphere, any rotation leaves the measures unchanged; this
    # moves every cutting circle relative to the kernels' fixed set of poles
    from scipy.spatial.transform import Rotation

    c = _random_compact(150, 3)
    if state == "dense":
        c = _sinter_to(c, 0.95)
    box = ((-5, -5, -5), (6, 6, 6))
    ref = exact_measures(c.replace(box=box, rve=box))
    for k in range(3):
        q = Rotation.random(random_state=k).as_matrix()
        m = exact_measures(vs.Compact(c.centers @ q.T, c.radii, box=box, rve=box))
        _close(m, ref)


def test_volume_derivative_is_free_surface():
    # with radii s R_i, dV/ds = sum_i R_i A_i: the union grows only through its free surface
    # (links the volume pieces to the sphere-area pieces; central difference, error ~ h^2)
    c = _random_compact(150, 3)
    s, h = 1.3, 1e-5
    vp = exact_parts(c.replace(radii=c.radii * (s + h)))[0].sum()
    vm = exact_parts(c.replace(radii=c.radii * (s - h)))[0].sum()
    _, a, _ = exact_parts(c.replace(radii=c.radii * s))
    expect = float(np.sum(c.radii * a))
    assert rel((vp - vm) / (2 * h), expect) < 1e-7


def test_both_sides_of_each_contact_agree():
    from voxsinter.measure.spheres._exact_kernels import POLES
    from voxsinter.measure.spheres._exact_kernels import exact_parts as kernel
    from voxsinter.measure.spheres.exact import _prepare

    c = _sinter_to(_random_compact(150, 3), 0.95)
    _, cs, rs, visit, indptr, nrm, h, src, other = _prepare(c, c.rve)
    _, _, face = kernel(cs, rs, visit, indptr, nrm, h, c.rve, POLES)
    both = visit[src] & visit[other]
    key = {(s_, o_): f for s_, o_, f in zip(src, other, face)}
    diffs = [abs(f - key[(o_, s_)]) for s_, o_, f, ok in zip(src, other, face, both) if ok]
    assert len(diffs) > 100 and max(diffs) < 1e-13
    assert np.count_nonzero(face[both]) > 50


def test_sphere_measures_hands_over():
    c = _random_compact(60, 2, scale=1.5)
    assert vs.sphere_measures(c, method="exact") == exact_measures(c)


@pytest.mark.parametrize(
    ("angle", "tol_ss"), [(0.0, 1e-12), (1e-9, 1e-7), (1e-6, 1e-9), (1e-3, 1e-11)]
)
def test_nearly_coincident_radical_planes(angle, tol_ss):
    # neighbours 1 and 2 on (nearly) one ray with the same radical-plane distance 0.6 from
    # sphere 0: the three radical planes (nearly) coincide and sphere 1 is squeezed to (almost)
    # nothing; the plane crossing line is known to ~eps / angle only (ill-conditioned S_V^SS)
    u = np.array([math.cos(angle), math.sin(angle), 0.0])
    c = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], 1.5 * u])
    r = np.array([1.0, math.sqrt(0.8), math.sqrt(1.45)])
    comp = vs.Compact(c, r, box=BIG, rve=((-5, -0.3, -5), (5, 5, 5)))
    v, a, b = exact_parts(comp)
    ov, oa, ob = oracle_parts(c, r, comp.rve)
    assert rel(v.sum(), ov) < 1e-9 and rel(a.sum(), oa) < 1e-9
    assert rel(b.sum(), ob) < tol_ss
    if angle == 0.0:  # one interface, the disc of sphere 0 in x = 0.6 cut by y >= -0.3
        assert v[1] == 0.0
