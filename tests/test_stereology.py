"""Image stereology against closed forms: balls, lamellae, discs, the simple cubic cell and the
exact sphere geometry of a random green compact.

Expected values of line counts in a finite image: a test line of lattice step v is a chain of
pairs (p, p + v) with both voxels inside the image (no transition across the edge), so the lines
of one direction have a total length npairs_v |v| and a density of |v| / V_c lines per unit area
normal to them (V_c the voxel volume). A surface of area A with unit normal n is crossed
A |n . u_v| |v| / V_c times, hence E P_L(v) = A |n . u_v| / (npairs_v V_c), and the estimator
2 sum_v w_v P_L(v) has the closed-form expectation used below. For a sphere |n . u| averages to
1/2 over its surface for every direction.
"""

import itertools
import math
import warnings

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.core.compact import Compact
from voxsinter.core.defaults import DIRECTIONS
from voxsinter.core.errors import UnderResolvedWarning
from voxsinter.core.reference import simple_cubic, simple_cubic_measures
from voxsinter.measure.image._lines import primitive_steps
from voxsinter.measure.image.render import voxel_spacing
from voxsinter.measure.image.stereology import (
    LATTICE_WEIGHTS_13,
    direction_weights,
    lattice_directions,
)


def measure(image, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnderResolvedWarning)
        return vs.image_measures(image, **kw)


def npairs(shape, steps):
    return np.prod(np.asarray(shape)[None, :] - np.abs(steps), axis=1).astype(float)


# ---- weights ---------------------------------------------------------------------------------
def test_13_weights_against_monte_carlo():
    a, f, b = LATTICE_WEIGHTS_13["axis"], LATTICE_WEIGHTS_13["face"], LATTICE_WEIGHTS_13["body"]
    assert 3 * a + 6 * f + 4 * b == pytest.approx(1.0, abs=1e-9)
    # independent: the fraction of uniform directions nearest (in angle) to each lattice axis
    rng = np.random.default_rng(5)
    x = rng.normal(size=(400_000, 3))
    x /= np.linalg.norm(x, axis=1)[:, None]
    v = np.array([p for p in itertools.product((-1, 0, 1), repeat=3) if any(p)], float)
    u = v / np.linalg.norm(v, axis=1)[:, None]
    near = np.argmax(x @ u.T, axis=1)
    frac = np.bincount(near, minlength=26) / len(x)
    kind = np.count_nonzero(v, axis=1)  # 1 axis, 2 face, 3 body
    for k, w in ((1, a), (2, f), (3, b)):
        got = frac[kind == k].mean() * 2  # a direction is the +-pair
        se = math.sqrt(w / 2 * (1 - w / 2) / len(x)) * 2
        assert abs(got - w) < 5 * se
    w13 = direction_weights(lattice_directions(13), np.ones(3))
    np.testing.assert_allclose(w13[:3], a, atol=1e-9)
    np.testing.assert_allclose(w13[3:9], f, atol=1e-9)
    np.testing.assert_allclose(w13[9:], b, atol=1e-9)


def test_anisotropic_weights_against_monte_carlo():
    sp = np.array([3.0, 1.0, 1.0])  # long voxels along z
    steps = lattice_directions(13)
    w = direction_weights(steps, sp)
    assert w.sum() == pytest.approx(1.0, abs=1e-12)
    # z-moving steps tilt towards the z pole: the z axis gets a small cell, x and y large ones
    assert w[0] < LATTICE_WEIGHTS_13["axis"] < w[1] == pytest.approx(w[2])
    rng = np.random.default_rng(9)
    x = rng.normal(size=(300_000, 3))
    x /= np.linalg.norm(x, axis=1)[:, None]
    u = steps * sp
    u /= np.linalg.norm(u, axis=1)[:, None]
    near = np.argmax(np.abs(x @ u.T), axis=1)
    frac = np.bincount(near, minlength=len(steps)) / len(x)
    se = np.sqrt(w * (1 - w) / len(x))
    assert np.all(np.abs(frac - w) < 5 * se)
    w2 = direction_weights(lattice_directions(4, ndim=2), np.ones(3))
    np.testing.assert_allclose(w2, 0.25)


# ---- a ball ----------------------------------------------------------------------------------
def ball_image(n, r, c=None):
    c = n / 2 if c is None else c
    z, y, x = np.mgrid[:n, :n, :n] + 0.5
    return (x - c) ** 2 + (y - c) ** 2 + (z - c) ** 2 < r * r


def test_ball_radius_32_within_one_percent_13_directions():
    n, r = 70, 32.0
    im = ball_image(n, r)
    steps = lattice_directions(13)
    w = direction_weights(steps, np.ones(3))
    expected = 4 * math.pi * r * r * np.sum(w / npairs(im.shape, steps))
    m = measure(im, directions=13)
    assert m.method == "voxels-13"
    assert abs(m.sv_sv / expected - 1) < 0.01
    assert m.vv == pytest.approx(4 / 3 * math.pi * r**3 / n**3, rel=0.005)
    assert math.isnan(m.sv_ss) and math.isnan(m.sv_ss_err)
    assert 0 < m.sv_sv_err < 0.05 * m.sv_sv


def test_ball_iur_and_3_axes():
    n, r = 70, 32.0
    im = ball_image(n, r)
    for directions, steps in ((3, lattice_directions(3)), ("iur", primitive_steps(2, 3))):
        w = direction_weights(steps, np.ones(3))
        expected = 4 * math.pi * r * r * np.sum(w / npairs(im.shape, steps))
        m = measure(im, directions=directions, rng=0)
        assert abs(m.sv_sv / expected - 1) < 0.015, directions
        if directions == "iur":
            assert abs(m.sv_sv - expected) < 4 * m.sv_sv_err + 0.005 * expected


def test_anisotropic_voxels_ball():
    c = Compact([[0.5, 0.5, 0.5]], [0.3], box=1.0)
    shape = (90, 60, 75)
    sp = voxel_spacing(c.rve, shape)
    im = vs.voxelize(c, shape)
    steps = lattice_directions(13)
    w = direction_weights(steps, sp)
    vc = float(np.prod(sp))
    expected = 4 * math.pi * 0.09 * np.sum(w / (npairs(shape, steps) * vc))
    m = measure(im, spacing=sp, directions=13)
    assert abs(m.sv_sv / expected - 1) < 0.015
    assert m.vv == pytest.approx(4 / 3 * math.pi * 0.027, rel=0.01)
    # ignoring the spacing would be plainly wrong
    assert abs(measure(im, directions=13).sv_sv * 60 / expected - 1) > 0.05


# ---- lamellae (flat interfaces) at many orientations ------------------------------------------
def lamellae(n, normal, period, offset):
    z, y, x = np.mgrid[:n, :n, :n] + 0.5
    s = normal[2] * x + normal[1] * y + normal[0] * z  # normal given in (z, y, x)
    return (np.floor((s + offset) / (period / 2)) % 2).astype(bool)


def quadrature(steps, normal):
    u = steps / np.linalg.norm(steps, axis=1)[:, None]
    w = direction_weights(steps, np.ones(3))
    return 2 * np.sum(w * np.abs(u @ normal))  # E[estimate] / S_V for this orientation


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_axis_aligned_lamellae_exact(axis):
    # 65 voxels: 64 pairs per line hold exactly 8 half-periods of 8 voxels
    n, period = 65, 16
    normal = np.eye(3)[axis]
    im = lamellae(n, normal, period, 0.0)
    sv = 2.0 / period
    for d in (3, 13):
        m = measure(im, directions=d)
        want = quadrature(lattice_directions(d), normal) * sv
        assert m.sv_sv == pytest.approx(want, rel=1e-12)
    # the 3-axis Crofton estimate of an axis-aligned interface is 2/3 of S_V (its only error is
    # the quadrature over directions; each P_L is exact)
    assert measure(im, directions=3).sv_sv == pytest.approx(2 / 3 * sv, rel=1e-12)


def test_lamellae_random_orientations():
    rng = np.random.default_rng(2024)
    n, period = 48, 12.0
    sv = 2.0 / period
    err = {3: [], 13: [], "iur": []}
    for _ in range(24):
        normal = rng.normal(size=3)
        normal /= np.linalg.norm(normal)
        im = lamellae(n, normal, period, rng.uniform(0, period))
        for d in (3, 13):
            m = measure(im, directions=d)
            # the discrete count follows the quadrature closed form ...
            assert abs(m.sv_sv - quadrature(lattice_directions(d), normal) * sv) < 0.03 * sv
            err[d].append(m.sv_sv / sv - 1)  # ... whose orientation bias is what we report
        m = measure(im, directions="iur", rng=rng, n_lines=4000)
        err["iur"].append(m.sv_sv / sv - 1)
    e3, e13, eiur = (np.array(err[k]) for k in (3, 13, "iur"))
    # closed-form bounds of the quadratures: 3 axes in [2/3, 2/sqrt(3)] of S_V
    assert np.all(e3 > -1 / 3 - 0.03) and np.all(e3 < 2 / math.sqrt(3) - 1 + 0.03)
    assert np.max(np.abs(e13)) < 0.08
    assert np.mean(np.abs(e13)) < np.mean(np.abs(e3))
    # iur: unbiased on average over orientations and lines
    assert abs(np.mean(eiur)) < 3 * np.std(eiur, ddof=1) / math.sqrt(len(eiur)) + 0.005
    assert abs(np.mean(e13)) < 0.02


def test_iur_is_deterministic_given_rng():
    im = ball_image(24, 9.0)
    a = measure(im, directions="iur", rng=3, n_lines=500)
    b = measure(im, directions="iur", rng=3, n_lines=500)
    assert a == b
    assert measure(im, directions="iur", rng=4, n_lines=500) != a


# ---- two balls meeting in a disc ----------------------------------------------------------------
def test_two_balls_disc_converges():
    r, half = 0.3, 0.2
    normal_xyz = np.array([1.0, 2.0, 2.0]) / 3.0
    mid = np.array([0.5, 0.5, 0.5])
    c = Compact([mid - half * normal_xyz, mid + half * normal_xyz], [r, r], box=1.0)
    area = math.pi * (r * r - half * half)
    steps = lattice_directions(13)
    w = direction_weights(steps, np.ones(3))
    u = steps / np.linalg.norm(steps, axis=1)[:, None]
    normal_zyx = normal_xyz[::-1]
    errors = []
    for n in (32, 64, 128):
        lab = vs.voxelize(c, n, labels=True)
        m = measure(lab, spacing=1.0 / n, directions=13)
        per_area = 2 * np.sum(w * np.abs(u @ normal_zyx) / (npairs(lab.shape, steps) / n**3))
        errors.append(m.sv_ss / per_area / area - 1)  # estimated disc area vs the closed form
    assert abs(errors[-1]) < 0.03
    assert abs(errors[-1]) < abs(errors[0])


# ---- voxels against sphere geometry -------------------------------------------------------------
def test_simple_cubic_against_closed_form():
    radius = 0.55
    exact = simple_cubic_measures(radius)
    c = simple_cubic(radius)
    rows = {}
    for n in (64, 128, 256):
        lab = vs.voxelize(c, n, labels=True)
        for d in (13, "iur"):
            m = measure(lab, spacing=1.0 / n, directions=d, rng=1)
            rows[n, d] = (
                m.vv - exact.vv,
                m.sv_sv / exact.sv_sv - 1,
                m.sv_ss / exact.sv_ss - 1,
            )
    for d in (13, "iur"):
        dv = [abs(rows[n, d][0]) for n in (64, 128, 256)]
        ds = [abs(rows[n, d][1]) for n in (64, 128, 256)]
        assert dv[2] < dv[0] and dv[2] < 0.003
        assert ds[2] < 0.02
    # S_V^SS of axis-aligned discs carries the 13-direction quadrature factor (closed form)
    factor = quadrature(lattice_directions(13), np.array([0.0, 0.0, 1.0]))
    assert rows[256, 13][2] == pytest.approx(factor - 1, abs=0.02)


def test_near_contact_gap_bias_is_first_order():
    # two equal spheres with 0.5% overlap (one contact each): the voxel image closes the gap
    # where it is thinner than about a voxel, so S_V^SV falls short by ~ c h / R per contact;
    # the isolated ball (test_ball_*) has no such bias. Closed form of the true area: two
    # spheres minus the two caps of height R - D/2 beyond the radical plane.
    rng = np.random.default_rng(0)
    steps = lattice_directions(13)
    w = direction_weights(steps, np.ones(3))
    deficit = []
    for rv in (5.0, 10.0, 20.0):
        n = int(4 * rv + 12)
        h = 1.0 / n
        r = rv * h
        dist = 2 * r - 0.005 * r
        area = 2 * (4 * math.pi * r * r - 2 * math.pi * r * (r - dist / 2))
        expected = area * np.sum(w / (npairs((n, n, n), steps) * h**3))
        errs = []
        for _ in range(4):
            e = rng.normal(size=3)
            e /= np.linalg.norm(e)
            mid = 0.5 + rng.uniform(-0.5, 0.5, 3) * h
            c = Compact([mid - dist / 2 * e, mid + dist / 2 * e], [r, r], box=1.0)
            errs.append(measure(vs.voxelize(c, n), spacing=h, directions=13).sv_sv / expected - 1)
        deficit.append(float(np.mean(errs)))
    assert all(d < 0 for d in deficit)
    assert 0.3 < deficit[1] / deficit[0] < 0.7 and 0.3 < deficit[2] / deficit[1] < 0.7


@pytest.fixture(scope="module")
def green_rows():
    """A random green compact (2516 spheres in the box, R median 0.041 = 10.6 voxels at 256)
    voxelized at 64, 128, 256 and measured with 13 directions and "iur", against the exact
    sphere geometry (voxsinter.measure.spheres.exact via sphere_measures(method="exact"))."""
    green = vs.pack(3000, rng=1)
    exact = vs.sphere_measures(green, method="exact")
    rows = {}
    for n in (64, 128, 256):
        lab = vs.voxelize(green, n, labels=True)
        for d in (13, "iur"):
            m = measure(lab, spacing=1.0 / n, directions=d, rng=2)
            rows[n, d] = (m.vv - exact.vv, m.sv_sv / exact.sv_sv - 1, m.sv_ss / exact.sv_ss - 1)
    return exact, rows


def test_random_green_rve_converges(green_rows):
    exact, rows = green_rows
    assert exact.sv_ss > 0
    for d in (13, "iur"):
        dv = [abs(rows[n, d][0]) for n in (64, 128, 256)]
        ds = [rows[n, d][1] for n in (64, 128, 256)]
        assert dv[2] < dv[0] and dv[2] < 0.003
        # S_V^SV is biased low (gaps thinner than a voxel between near-touching spheres are
        # closed, their two surfaces lost) and the bias falls about linearly with the voxel size
        assert ds[0] < ds[1] < ds[2] < 0
        assert ds[2] / ds[1] < 0.65 and ds[1] / ds[0] < 0.65
        # S_V^SS at small necks (mean overlap 0.5%): voxels of near-touching spheres meet with
        # no void between them and count as grain boundary; biased high by many times the true
        # value, falling with resolution
        ss = [rows[n, d][2] for n in (64, 128, 256)]
        assert ss[0] > ss[1] > ss[2] > 1.0


@pytest.mark.xfail(
    strict=True,
    reason="measured: S_V^SV of a green compact at 256^3 (R = 10.6 voxels) is 6% (13 directions) "
    "and 10% ('iur') low, not within 2%: near-contact gaps below one voxel close up",
)
def test_random_green_rve_sv_sv_within_2_percent_at_256(green_rows):
    _, rows = green_rows
    assert min(abs(rows[256, 13][1]), abs(rows[256, "iur"][1])) < 0.02


def test_under_resolution_warning():
    im = ball_image(20, 1.2)  # chords of about 1.6 voxels
    with pytest.warns(UnderResolvedWarning, match="voxels"):
        vs.image_measures(im, directions=3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        vs.image_measures(ball_image(40, 12.0), directions=3)


def test_under_resolution_warning_points_at_the_caller():
    with pytest.warns(UnderResolvedWarning) as caught:
        vs.image_measures(ball_image(20, 1.2), directions=3)
        vs.image_measures(ball_image(20, 1.2), directions="iur", rng=0, n_lines=100)
        vs.section_measures(ball_image(20, 1.2)[10])
    assert [w.filename for w in caught] == [__file__] * 3


def test_default_directions_are_the_13_of_the_scene_files():
    assert DIRECTIONS == 13
    lab = np.zeros((9, 10, 11), np.int32)
    lab[2:7, 1:8, 3:6] = 1
    lab[2:7, 1:8, 6:10] = 2
    m = vs.image_measures(lab)
    assert m.method == "voxels-13"
    assert m == vs.image_measures(lab, directions=13)


# ---- labels from any source, errors -------------------------------------------------------------
def test_label_image_from_elsewhere():
    lab = np.zeros((10, 10, 11), np.uint16)
    lab[:, :, :5] = 7
    lab[:, :, 5:10] = 9  # grain boundary at x = 5, free surface at x = 10
    m = vs.image_measures(lab, directions=3)
    assert m.sv_ss == pytest.approx(2 / 3 * 100 / (10 * 10 * 10), rel=1e-12)
    assert m.sv_sv == pytest.approx(m.sv_ss)
    assert m.vv == pytest.approx(100 / 110)


def test_bad_input():
    with pytest.raises(ValueError, match="directions"):
        vs.image_measures(np.zeros((4, 4, 4), bool), directions=7)
    with pytest.raises(TypeError, match="image"):
        vs.image_measures(np.zeros((4, 4, 4)))
    with pytest.raises(ValueError, match="3-D"):
        vs.image_measures(np.zeros((4, 4), bool))
    with pytest.raises(ValueError, match=">= 0"):
        vs.image_measures(-np.ones((4, 4, 4), np.int32))
    with pytest.raises(ValueError, match="spacing"):
        vs.image_measures(np.zeros((4, 4, 4), bool), spacing=(1, 0, 1))
    with pytest.raises(ValueError, match="directions"):
        vs.section_measures(np.zeros((4, 4), bool), directions=3)
    with pytest.raises(ValueError, match="section_measures"):
        vs.image_measures(np.ones((1, 5, 5), bool))


@pytest.mark.parametrize("seed", [0, 1])
def test_invariant_under_axis_permutations_and_flips(seed):
    # the 3 and 13 direction sets (isotropic spacing) map onto themselves under the symmetries
    # of the cube, so the estimates must not change (up to summation order)
    rng = np.random.default_rng(seed)
    lab = rng.integers(0, 4, size=(9, 11, 13)).astype(np.int32)
    for d in (3, 13):
        ref = measure(lab, directions=d)
        for im in (lab.transpose(2, 0, 1), lab.transpose(1, 2, 0), lab[::-1], lab[:, ::-1, ::-1]):
            m = measure(np.ascontiguousarray(im), directions=d)
            assert m.vv == ref.vv
            assert m.sv_sv == pytest.approx(ref.sv_sv, rel=1e-12)
            assert m.sv_ss == pytest.approx(ref.sv_ss, rel=1e-12)


# ---- sections ------------------------------------------------------------------------------------
def test_section_disc():
    n, r = 120, 50.0
    y, x = np.mgrid[:n, :n] + 0.5
    disc = (x - 60) ** 2 + (y - 60) ** 2 < r * r
    steps = lattice_directions(4, ndim=2)
    w = direction_weights(steps, np.ones(3))
    pairs = np.prod(np.array([n, n])[None, :] - np.abs(steps[:, 1:]), axis=1)
    expected = 2 * np.sum(w * 4 * r / pairs)  # 2 chords' ends per line through the disc
    m = vs.section_measures(disc, directions=4)
    assert m.method == "section-4"
    assert m.sv_sv == pytest.approx(expected, rel=0.01)
    assert m.vv == pytest.approx(math.pi * r * r / n**2, rel=0.005)
    # 2 P_L is (4 / pi) L_A for isotropic lines: the perimeter over the area
    assert m.sv_sv == pytest.approx(4 / math.pi * 2 * math.pi * r / n**2, rel=0.03)
