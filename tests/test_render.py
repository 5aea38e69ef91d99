"""voxelize against a slow, independent pure-NumPy oracle (every voxel, every label)."""

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.core.compact import Compact
from voxsinter.measure.image.render import voxel_spacing


def oracle(centers, radii, window, shape, *, labels=False):
    """Brute force: every voxel centre against every sphere (no bounding boxes, no numba)."""
    window = np.asarray(window, float)
    nz, ny, nx = shape
    lo, hi = window
    hx, hy, hz = (hi[0] - lo[0]) / nx, (hi[1] - lo[1]) / ny, (hi[2] - lo[2]) / nz
    px = lo[0] + (np.arange(nx) + 0.5) * hx
    py = lo[1] + (np.arange(ny) + 0.5) * hy
    pz = lo[2] + (np.arange(nz) + 0.5) * hz
    best = np.full(shape, np.inf)
    owner = np.zeros(shape, np.int32)
    for s, (c, r) in enumerate(zip(centers, radii)):
        ddx = (px - c[0])[None, None, :]
        dy = (py - c[1])[None, :, None]
        dz = (pz - c[2])[:, None, None]
        d2 = ddx * ddx + dy * dy + dz * dz  # same summation order as the kernel
        inside = d2 < r * r
        pw = d2 - r * r
        better = inside & (pw < best)  # strict: ties stay with the lower index
        owner[better] = s + 1
        best[better] = pw[better]
    return owner if labels else owner > 0


def random_compact(rng, n=60, rmin=0.04, rmax=0.22):
    centers = rng.uniform(0.0, 1.2, size=(n, 3))
    radii = rng.uniform(rmin, rmax, size=n)
    return Compact(centers, radii)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("shape", [(17, 17, 17), (12, 19, 23), (30, 8, 15)])
def test_matches_oracle(seed, shape):
    rng = np.random.default_rng(seed)
    c = random_compact(rng)
    solid = vs.voxelize(c, shape)
    lab = vs.voxelize(c, shape, labels=True)
    assert solid.dtype == np.bool_ and lab.dtype == np.int32 and solid.shape == shape
    np.testing.assert_array_equal(solid, oracle(c.centers, c.radii, c.rve, shape))
    np.testing.assert_array_equal(lab, oracle(c.centers, c.radii, c.rve, shape, labels=True))
    np.testing.assert_array_equal(lab > 0, solid)


def test_window_not_rve_and_labels_are_compact_indices():
    rng = np.random.default_rng(7)
    c = random_compact(rng, n=80)
    window = ((0.05, 0.3, 0.2), (0.65, 1.15, 0.7))
    shape = (14, 21, 16)
    lab = vs.voxelize(c, shape, window=window, labels=True)
    want = oracle(c.centers, c.radii, window, shape, labels=True)
    np.testing.assert_array_equal(lab, want)
    # some spheres do not meet the window, so visited-subset positions != compact indices
    assert not c.meets(window).all()
    assert lab.max() > np.count_nonzero(c.meets(window))


def test_ties_go_to_lower_index():
    # two identical spheres: every solid voxel is a tie of power distance
    c = Compact([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5]], [0.3, 0.3], box=1.0)
    lab = vs.voxelize(c, 10, labels=True)
    assert set(np.unique(lab)) == {0, 1}


def test_grain_boundary_on_radical_plane():
    # unequal spheres: the radical plane x = d sits at d = (R1^2 - R2^2 + D^2) / (2 D) from x1
    x1, x2, r1, r2 = 0.35, 0.65, 0.25, 0.21
    c = Compact([[x1, 0.5, 0.5], [x2, 0.5, 0.5]], [r1, r2], box=1.0)
    n = 40
    lab = vs.voxelize(c, n, labels=True)
    d = (r1**2 - r2**2 + (x2 - x1) ** 2) / (2 * (x2 - x1))
    xs = (np.arange(n) + 0.5) / n
    both = (lab == 1) | (lab == 2)
    cols1 = np.flatnonzero((lab == 1).any(axis=(0, 1)))
    cols2 = np.flatnonzero((lab == 2).any(axis=(0, 1)))
    assert both.any()
    assert xs[cols1].max() < x1 + d < xs[cols2].min()


def test_supersample_is_mean_of_fine_grid():
    rng = np.random.default_rng(3)
    c = random_compact(rng, n=30)
    shape, k = (6, 7, 5), 3
    frac = vs.voxelize(c, shape, supersample=k)
    fine = oracle(c.centers, c.radii, c.rve, tuple(s * k for s in shape))
    want = fine.reshape(shape[0], k, shape[1], k, shape[2], k).mean(axis=(1, 3, 5))
    assert frac.dtype == np.float32
    np.testing.assert_allclose(frac, want, rtol=0, atol=1e-6)
    assert 0 < frac.mean() < 1


def test_empty_and_far_spheres():
    c = Compact(np.empty((0, 3)), np.empty(0))
    assert not vs.voxelize(c, 5).any()
    far = Compact([[0.02, 0.02, 0.02]], [0.01])  # outside the default RVE [0.1, 1.1]^3
    assert vs.voxelize(far, 6, labels=True).max() == 0


def test_translation_by_whole_voxels():
    rng = np.random.default_rng(11)
    c = random_compact(rng, n=40)
    w = np.array([[0.1, 0.1, 0.1], [0.9, 0.9, 0.9]])
    a = vs.voxelize(c, 16, window=w)
    shift = np.array([0.05, 0.0, 0.1])  # = (1, 0, 2) voxels of 0.05
    b = vs.voxelize(c, 16, window=w + shift)
    np.testing.assert_array_equal(a[2:, :, 1:], b[:-2, :, :-1])


def test_voxel_spacing_order():
    np.testing.assert_allclose(voxel_spacing(((0, 0, 0), (1, 2, 3)), (3, 4, 5)), [1.0, 0.5, 0.2])


def test_voxel_spacing_is_the_rendering_grid():
    """The spacing (z, y, x) is the grid voxelize samples: window size / shape, exactly."""
    win = ((0.1, 0.2, 0.3), (0.8, 1.1, 0.9))
    sp = voxel_spacing(win, (7, 9, 11))
    assert sp.tolist() == [(0.9 - 0.3) / 7, (1.1 - 0.2) / 9, (0.8 - 0.1) / 11]
    assert voxel_spacing(win, 6).tolist() == [(0.9 - 0.3) / 6, (1.1 - 0.2) / 6, (0.8 - 0.1) / 6]
    with pytest.raises(ValueError, match="window"):
        voxel_spacing(((0, 0, 0), (0, 1, 1)), 4)
    with pytest.raises(ValueError, match="shape"):
        voxel_spacing(win, (4, 4))
    with pytest.raises(TypeError, match="shape"):
        voxel_spacing(win, True)


def test_bad_input():
    c = Compact([[0.6, 0.6, 0.6]], [0.1])
    with pytest.raises(ValueError, match="shape"):
        vs.voxelize(c, 0)
    with pytest.raises(ValueError, match="shape"):
        vs.voxelize(c, (4, 4))
    with pytest.raises(TypeError, match="shape"):
        vs.voxelize(c, 4.5)
    with pytest.raises(TypeError, match="compact"):
        vs.voxelize(np.zeros((3, 3)), 4)
    with pytest.raises(ValueError, match="labels=False"):
        vs.voxelize(c, 4, labels=True, supersample=2)
    with pytest.raises(ValueError, match="window"):
        vs.voxelize(c, 4, window=((0, 0, 0), (0, 1, 1)))
    with pytest.raises(ValueError, match=r"shape asks for .* TiB"):
        vs.voxelize(c, 100_000)
    with pytest.raises(TypeError, match="labels"):
        vs.voxelize(c, 4, labels=1)
    with pytest.raises(ValueError, match="supersample"):
        vs.voxelize(c, 4, supersample=0)


def test_progress_gives_same_image(capsys):
    rng = np.random.default_rng(5)
    c = random_compact(rng, n=50)
    for kw in ({}, {"labels": True}, {"supersample": 2}):
        a = vs.voxelize(c, (37, 20, 22), **kw)
        b = vs.voxelize(c, (37, 20, 22), progress=True, **kw)
        np.testing.assert_array_equal(a, b)
