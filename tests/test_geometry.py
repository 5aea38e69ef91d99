"""Pair geometry (voxsinter.core.geometry) against hand-derived values, numerical integration of the
definitions, and property tests.

Definitions used by the oracles (independent of the closed forms): with x the coordinate along
e_ij from x_i, the cap of i is {p in ball i : pow_j(p) < pow_i(p)} (pow_k(p) = |p - x_k|^2 - R_k^2),
the lens is ball i intersected with ball j, and the contact radius is the largest radius of a
circle lying on both sphere surfaces (max over x of min(rho_i(x), rho_j(x)) on the lens).
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, optimize

from voxsinter.core.geometry import (
    cap_area,
    cap_volume,
    lens_volume,
    own_volumes,
    pair_geometry,
    sphere_volume,
)

PI = math.pi


def f(x):
    return float(np.asarray(x))


# ---------------------------------------------------------------- hand-derived values
def test_equal_spheres_half_overlap():
    # R = 1, D = 1: plane at 1/2, a^2 = 1 - 1/4, h = 1/2, cap V = pi h^2 (3R - h)/3 = 5 pi / 24
    g = pair_geometry(1.0, 1.0, 1.0)
    assert f(g.d_ij) == pytest.approx(0.5)
    assert f(g.d_ji) == pytest.approx(0.5)
    assert f(g.contact_radius) == pytest.approx(math.sqrt(3) / 2)
    assert f(g.contact_area) == pytest.approx(0.75 * PI)
    assert f(g.cap_height_i) == pytest.approx(0.5)
    assert f(g.cap_volume_i) == pytest.approx(5 * PI / 24)
    assert f(g.cap_area_i) == pytest.approx(PI)
    assert f(g.lens_volume) == pytest.approx(5 * PI / 12)
    assert bool(g.overlapping) and not bool(g.contained)


def test_3_4_5_triangle():
    # radii 3 and 4 at distance 5 meet at right angles: a = 3 * 4 / 5, d_ij = 9/5, d_ji = 16/5
    g = pair_geometry(3.0, 4.0, 5.0)
    assert f(g.d_ij) == pytest.approx(1.8)
    assert f(g.d_ji) == pytest.approx(3.2)
    assert f(g.contact_radius) == pytest.approx(2.4)
    assert f(g.cap_height_i) == pytest.approx(1.2)
    assert f(g.cap_height_j) == pytest.approx(0.8)
    assert f(g.cap_volume_i) == pytest.approx(PI * 1.44 * (9 - 1.2) / 3)
    assert f(g.cap_volume_j) == pytest.approx(PI * 0.64 * (12 - 0.8) / 3)


def test_plane_behind_small_centre():
    # R_i = 1, R_j = 2, D = 1.5: d_ij = (1 - 4 + 2.25)/3 = -1/4 (plane behind x_i), h_i = 5/4
    g = pair_geometry(1.0, 2.0, 1.5)
    assert f(g.d_ij) == pytest.approx(-0.25)
    assert f(g.d_ji) == pytest.approx(1.75)
    assert f(g.contact_radius) ** 2 == pytest.approx(1 - 1 / 16)
    assert f(g.cap_height_i) == pytest.approx(1.25)
    assert f(g.cap_height_j) == pytest.approx(0.25)
    assert f(g.cap_area_i) == pytest.approx(2 * PI * 1.25)


@pytest.mark.parametrize("dist", [2.0, 3.0, 100.0])
def test_apart_and_tangent(dist):
    g = pair_geometry(1.0, 1.0, dist)
    assert f(g.d_ij) == pytest.approx(dist / 2)
    for name in (
        "contact_radius",
        "contact_area",
        "cap_height_i",
        "cap_height_j",
        "cap_volume_i",
        "cap_volume_j",
        "cap_area_i",
        "cap_area_j",
        "lens_volume",
    ):
        assert f(getattr(g, name)) == 0.0, name
    assert not bool(g.overlapping) and not bool(g.contained)


@pytest.mark.parametrize(("ri", "rj", "dist"), [(2.0, 0.5, 1.0), (2.0, 1.0, 1.0), (0.5, 2.0, 0.3)])
def test_contained(ri, rj, dist):
    g = pair_geometry(ri, rj, dist)
    small = min(ri, rj)
    assert bool(g.contained) and not bool(g.overlapping)
    assert f(g.contact_radius) == 0.0
    assert f(g.lens_volume) == pytest.approx(4 / 3 * PI * small**3)
    # the whole small ball is the cap of the small one; the plane lies outside both balls
    hs = g.cap_height_j if rj < ri else g.cap_height_i
    hb = g.cap_height_i if rj < ri else g.cap_height_j
    assert f(hs) == pytest.approx(2 * small)
    assert f(hb) == 0.0
    d_big = f(g.d_ij) if ri > rj else f(g.d_ji)
    assert d_big >= max(ri, rj) - 1e-12
    # d_ij = (R_i^2 - R_j^2 + D^2) / (2 D) by hand
    assert f(g.d_ij) == pytest.approx((ri * ri - rj * rj + dist * dist) / (2 * dist))


def test_concentric():
    g = pair_geometry(1.0, 0.5, 0.0)
    assert f(g.d_ij) == 0.0 and f(g.d_ji) == 0.0
    assert f(g.lens_volume) == pytest.approx(4 / 3 * PI / 8)
    assert f(g.cap_height_j) == 1.0 and f(g.cap_height_i) == 0.0
    e = pair_geometry(1.0, 1.0, 0.0)  # equal: tie to i, j is the contained one
    assert f(e.lens_volume) == pytest.approx(4 / 3 * PI)
    assert f(e.cap_height_j) == 2.0 and f(e.cap_height_i) == 0.0
    assert f(e.contact_radius) == 0.0


def test_very_unequal_radii_no_cancellation():
    # a small sphere centred on a big one's surface: d_ji = R_j^2 / (2 D), a^2 = R_j^2 - d_ji^2
    for rj in (1e-3, 1e-6, 1e-9):
        g = pair_geometry(1.0, rj, 1.0)
        assert f(g.d_ji) == pytest.approx(rj * rj / 2, rel=1e-9)
        assert f(g.contact_radius) == pytest.approx(math.sqrt(rj * rj - rj**4 / 4), rel=1e-9)
        assert f(g.cap_height_j) == pytest.approx(rj - rj * rj / 2, rel=1e-9)
        assert f(g.cap_height_i) == pytest.approx(rj * rj / 2, rel=1e-9)


def test_tiny_overlap_no_cancellation():
    # equal spheres overlapping by delta: h = delta / 2, a^2 = h (2R - h)
    for delta in (1e-4, 1e-8, 1e-12):
        dist = 2.0 - delta
        h = (2.0 - dist) / 2  # the overlap actually represented (2 - dist is exact)
        g = pair_geometry(1.0, 1.0, dist)
        assert f(g.cap_height_i) == pytest.approx(h, rel=1e-6)
        assert f(g.contact_radius) == pytest.approx(math.sqrt(h * (2 - h)), rel=1e-6)


def test_near_concentric_stays_finite():
    for d in (1e-100, 1e-200, 5e-324):
        g = pair_geometry(1.0, 0.5, d)
        for name in PairFields:
            v = np.asarray(getattr(g, name), dtype=float)
            assert np.all(np.isfinite(v)), (d, name)
        assert bool(g.contained)
        assert f(g.lens_volume) == pytest.approx(4 / 3 * PI / 8)


PairFields = (
    "d_ij",
    "d_ji",
    "contact_radius",
    "contact_area",
    "cap_height_i",
    "cap_height_j",
    "cap_area_i",
    "cap_area_j",
    "cap_volume_i",
    "cap_volume_j",
    "lens_volume",
)


def test_vectorised_and_broadcast():
    ri = np.array([1.0, 1.0, 2.0, 3.0])
    g = pair_geometry(ri, 1.0, np.array([[1.0], [2.5]]))
    assert g.d_ij.shape == (2, 4)
    one = pair_geometry(3.0, 1.0, 2.5)
    assert g.contact_radius[1, 3] == pytest.approx(f(one.contact_radius))


@pytest.mark.parametrize(
    ("ri", "rj", "dist"),
    [(0.0, 1.0, 1.0), (1.0, -1.0, 1.0), (1.0, 1.0, -0.1), (1.0, np.nan, 1.0), (np.inf, 1.0, 1.0)],
)
def test_bad_input(ri, rj, dist):
    with pytest.raises(ValueError):
        pair_geometry(ri, rj, dist)


def test_helpers():
    assert f(sphere_volume(2.0)) == pytest.approx(32 / 3 * PI)
    assert f(cap_volume(1.0, 2.0)) == pytest.approx(4 / 3 * PI)  # full ball
    assert f(cap_volume(1.0, 1.0)) == pytest.approx(2 / 3 * PI)  # hemisphere
    assert f(cap_area(1.0, 1.0)) == pytest.approx(2 * PI)
    assert f(cap_area(1.0, 5.0)) == pytest.approx(4 * PI)  # clipped to 2R


# ---------------------------------------------------------------- numerical integration
def _pow(x, rho, c, r):
    """Power distance of the point (x, rho, 0) to the ball centred at (c, 0, 0)."""
    return (x - c) ** 2 + rho * rho - r * r


def _num_cap_volume(ri, rj, dist):
    """Volume of {p in ball i: pow_j < pow_i} by quadrature over the axial coordinate; the
    indicator is evaluated from the power distances at p = (x, rho, 0) (rho = half the section
    radius; the difference does not depend on rho)."""

    def section(x):
        rho2 = ri * ri - x * x
        if rho2 <= 0:
            return 0.0
        rho = 0.5 * math.sqrt(rho2)
        return PI * rho2 if _pow(x, rho, dist, rj) < _pow(x, rho, 0.0, ri) else 0.0

    val, _ = integrate.quad(
        section, -ri, ri, limit=500, epsabs=1e-13, epsrel=1e-11, points=_breaks(ri, rj, dist)
    )
    return val


def _breaks(ri, rj, dist):
    """Where ball j starts and ends along the axis (so quad sees narrow features)."""
    return [x for x in (dist - rj, dist, dist + rj) if -ri < x < ri] or None


def _num_cap_area(ri, rj, dist):
    """Area of sphere i inside ball j: integral of 2 pi R^2 sin(t) over the polar angle."""

    def ring(t):
        x, rho = ri * math.cos(t), ri * math.sin(t)
        return 2 * PI * ri * ri * math.sin(t) if _pow(x, rho, dist, rj) < 0 else 0.0

    brk = [math.acos(x / ri) for x in _breaks(ri, rj, dist) or []]
    val, _ = integrate.quad(
        ring, 0.0, PI, limit=500, epsabs=1e-13, epsrel=1e-11, points=sorted(brk) or None
    )
    return val


def _num_lens(ri, rj, dist):
    def section(x):
        a = ri * ri - x * x
        b = rj * rj - (x - dist) ** 2
        return PI * max(0.0, min(a, b))

    val, _ = integrate.quad(
        section, -ri, ri, limit=500, epsabs=1e-13, epsrel=1e-11, points=_breaks(ri, rj, dist)
    )
    return val


def _num_contact_radius(ri, rj, dist):
    """Radius of the circle on both spheres: the section radii rho_i(x), rho_j(x) agree there;
    found by root bracketing where both sections exist (none: no circle)."""
    lo, hi = max(-ri, dist - rj), min(ri, dist + rj)
    if hi <= lo:
        return 0.0

    def gap(x):
        return (ri * ri - x * x) - (rj * rj - (x - dist) ** 2)

    if not gap(lo) * gap(hi) < 0:
        return 0.0
    x = optimize.brentq(gap, lo, hi, xtol=1e-15, rtol=1e-15)
    return math.sqrt(max(0.0, ri * ri - x * x))


REGIMES = [
    ("apart", 1.0, 0.7, 2.5),
    ("tangent", 1.0, 0.7, 1.7),
    ("overlapping", 1.0, 0.7, 1.2),
    ("deep", 1.0, 0.9, 0.3),
    ("behind", 0.5, 1.5, 1.3),
    ("contained", 1.5, 0.4, 0.6),
    ("internally tangent", 1.5, 0.5, 1.0),
    ("concentric", 1.0, 0.6, 0.0),
    ("equal", 0.8, 0.8, 1.1),
    ("very unequal", 1.0, 0.02, 1.005),
]


@pytest.mark.parametrize(("name", "ri", "rj", "dist"), REGIMES, ids=[r[0] for r in REGIMES])
def test_against_numerical_integration(name, ri, rj, dist):
    g = pair_geometry(ri, rj, dist)
    scale_v = 4 / 3 * PI * max(ri, rj) ** 3
    scale_a = 4 * PI * max(ri, rj) ** 2
    assert f(g.cap_volume_i) == pytest.approx(_num_cap_volume(ri, rj, dist), abs=1e-9 * scale_v)
    assert f(g.cap_volume_j) == pytest.approx(_num_cap_volume(rj, ri, dist), abs=1e-9 * scale_v)
    assert f(g.lens_volume) == pytest.approx(_num_lens(ri, rj, dist), abs=1e-9 * scale_v)
    if name not in ("contained", "internally tangent", "concentric"):
        # for nested balls "cap area" is the small sphere's whole surface, owned by the big one
        assert f(g.cap_area_i) == pytest.approx(_num_cap_area(ri, rj, dist), abs=1e-9 * scale_a)
        assert f(g.cap_area_j) == pytest.approx(_num_cap_area(rj, ri, dist), abs=1e-9 * scale_a)
    else:
        small_i = ri < rj
        assert f(g.cap_area_i) == pytest.approx(4 * PI * ri * ri if small_i else 0.0)
        assert f(g.cap_area_j) == pytest.approx(0.0 if small_i else 4 * PI * rj * rj)
    assert f(g.contact_radius) == pytest.approx(
        _num_contact_radius(ri, rj, dist), abs=1e-5 * max(ri, rj)
    )


# ---------------------------------------------------------------- properties
radius = st.floats(1e-3, 1e3, allow_nan=False, allow_infinity=False)
factor = st.floats(0.0, 3.0, allow_nan=False, allow_infinity=False)


@settings(max_examples=300, deadline=None)
@given(ri=radius, rj=radius, k=factor)
def test_properties(ri, rj, k):
    dist = k * (ri + rj)
    g = pair_geometry(ri, rj, dist)
    h = pair_geometry(rj, ri, dist)
    vals = [np.asarray(getattr(g, n), dtype=float) for n in PairFields]
    assert all(np.all(np.isfinite(v)) for v in vals)
    # symmetry in i, j
    assert f(h.d_ij) == f(g.d_ji) and f(h.d_ji) == f(g.d_ij)
    assert f(h.contact_radius) == pytest.approx(f(g.contact_radius), rel=1e-12, abs=0)
    if not (dist == 0 and ri == rj):  # the equal concentric tie is deliberately asymmetric
        assert f(h.cap_volume_i) == pytest.approx(f(g.cap_volume_j), rel=1e-12, abs=0)
        assert f(h.cap_area_j) == pytest.approx(f(g.cap_area_i), rel=1e-12, abs=0)
    assert f(h.lens_volume) == pytest.approx(f(g.lens_volume), rel=1e-12, abs=0)
    # d_ij + d_ji = CDIST (to rounding relative to the terms)
    tol = 1e-12 * max(abs(f(g.d_ij)), abs(f(g.d_ji)), dist, 1e-300)
    if dist > 0:
        assert abs(f(g.d_ij) + f(g.d_ji) - dist) <= tol
    # non-negative, bounded
    for n in (
        "contact_radius",
        "contact_area",
        "cap_height_i",
        "cap_height_j",
        "cap_area_i",
        "cap_area_j",
        "cap_volume_i",
        "cap_volume_j",
        "lens_volume",
    ):
        assert f(getattr(g, n)) >= 0.0, n
    assert f(g.contact_radius) <= min(ri, rj) * (1 + 1e-12)
    assert f(g.cap_height_i) <= 2 * ri and f(g.cap_height_j) <= 2 * rj
    small = 4 / 3 * PI * min(ri, rj) ** 3
    assert f(g.lens_volume) <= small * (1 + 1e-12)
    # lens = cap_i + cap_j = the textbook lens formula
    assert f(g.lens_volume) == pytest.approx(
        f(lens_volume(ri, rj, dist)), rel=1e-9, abs=1e-12 * small
    )
    # the contact disc lies on both spheres: a^2 + d_ij^2 = R_i^2, a^2 + d_ji^2 = R_j^2
    if bool(g.overlapping):
        a2 = f(g.contact_radius) ** 2
        assert a2 + f(g.d_ij) ** 2 == pytest.approx(ri * ri, rel=1e-8, abs=1e-10 * ri * ri)
        assert a2 + f(g.d_ji) ** 2 == pytest.approx(rj * rj, rel=1e-8, abs=1e-10 * rj * rj)
    # regimes are exclusive
    assert not (bool(g.overlapping) and bool(g.contained))


# ---- own volumes ------------------------------------------------------------------------------
def test_own_volumes_two_spheres():
    r, d = 0.3, 0.5
    v = own_volumes([r, r], [0], [1], [d])
    h = r - d / 2
    expect = 4 / 3 * math.pi * r**3 - math.pi * h * h * (3 * r - h) / 3
    np.testing.assert_allclose(v, expect, rtol=1e-14)


def test_own_volumes_partition_the_union_of_two_unequal_balls():
    # no three balls: ball_i + ball_j - lens = own_i + own_j exactly
    ri, rj, d = 0.4, 0.25, 0.5
    v = own_volumes([ri, rj], [0], [1], [d])
    union = 4 / 3 * PI * (ri**3 + rj**3) - f(lens_volume(ri, rj, d))
    assert v.sum() == pytest.approx(union, rel=1e-14)
    assert v[0] < 4 / 3 * PI * ri**3 and v[1] < 4 / 3 * PI * rj**3


def test_own_volumes_apart_contained_and_given_geometry():
    radii = np.array([1.0, 0.2, 1.0, 0.5])
    # 0-1: 1 inside 0; 0-2: apart (a skin pair); 2-3: overlapping
    i, j, d = np.array([0, 0, 2]), np.array([1, 2, 3]), np.array([0.3, 2.5, 1.2])
    v = own_volumes(radii, i, j, d)
    g = pair_geometry(radii[i], radii[j], d)
    # the inner ball is one whole cap: it owns nothing (to rounding)
    assert abs(v[1]) <= 1e-14 * f(sphere_volume(0.2))
    assert v[0] == 4 / 3 * PI  # nothing cut: the apart pair and the inner ball take nothing
    assert v[2] == pytest.approx(4 / 3 * PI - f(g.cap_volume_i[2]), rel=1e-15)
    np.testing.assert_array_equal(own_volumes(radii, i, j, d, geometry=g), v)
    np.testing.assert_array_equal(own_volumes(radii, [], [], []), 4 / 3 * PI * radii**3)


def test_own_volumes_bad_input():
    with pytest.raises(ValueError, match="radii"):
        own_volumes(np.ones((2, 2)), [0], [1], [0.5])
    with pytest.raises(ValueError, match="i and j"):
        own_volumes([1.0, 1.0], [0, 1], [1], [0.5])
    with pytest.raises(ValueError, match="i and j"):
        own_volumes([1.0, 1.0], [0], [2], [0.5])
    with pytest.raises(ValueError, match="radii"):
        own_volumes([1.0, -1.0], [0], [1], [0.5])
