"""Exact topology of sphere compacts (voxsinter.measure.spheres.topology) against oracles.

Oracles, none of which uses the alpha complex:

* closed forms for lattices (simple cubic, body-centred cubic);
* the Euler characteristic of the union by inclusion-exclusion over the Cech nerve
  (chi = sum over subsets with a common point of (-1)^(|S|+1); by Helly's theorem a subset of
  balls meets iff every four of them do, and <= 4 balls meet iff the min over x of their largest
  power |x - c|^2 - R^2 is <= 0, found among the orthocentres of their sub-subsets);
* b0 from the overlap graph; closed pores and their volumes by flood fill of a fine voxel grid.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

import voxsinter as vs

SQ2 = math.sqrt(2.0)
SQ3 = math.sqrt(3.0)


# --------------------------------------------------------------------------------------------
# oracles
# --------------------------------------------------------------------------------------------
def _minimax_power(c: np.ndarray, r: np.ndarray) -> float:
    """min over x of max_i (|x - c_i|^2 - r_i^2), for <= 4 balls (KKT over the active sets)."""
    k = len(r)
    best = None
    for m in range(1, k + 1):
        for act in itertools.combinations(range(k), m):
            ca, ra = c[list(act)], r[list(act)]
            if m == 1:
                z = ca[0]
                lam = np.ones(1)
            else:
                e = ca[1:] - ca[0]
                # z = c0 + e^T mu with equal powers: 2 e (z - c0) = |e|^2 - (r_i^2 - r_0^2)
                g = 2.0 * e @ e.T
                rhs = np.sum(e * e, axis=1) - (ra[1:] ** 2 - ra[0] ** 2)
                try:
                    mu = np.linalg.solve(g, rhs)
                except np.linalg.LinAlgError:
                    continue
                z = ca[0] + mu @ e
                lam = np.concatenate([[1.0 - mu.sum()], mu])
            if np.any(lam < -1e-12):
                continue
            rho = float(np.sum((z - ca[0]) ** 2) - ra[0] ** 2)
            others = [j for j in range(k) if j not in act]
            if all(np.sum((z - c[j]) ** 2) - r[j] ** 2 <= rho + 1e-12 for j in others):
                best = rho if best is None else min(best, rho)
    assert best is not None
    return best


def cech_euler(c: np.ndarray, r: np.ndarray) -> int:
    """Euler characteristic of the union of closed balls by inclusion-exclusion (Cech nerve)."""
    n = len(r)
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    adj = d <= r[:, None] + r[None]
    cache: dict[tuple, bool] = {}

    def meet(s: tuple) -> bool:
        if len(s) <= 2:
            return True
        if s not in cache:
            cache[s] = _minimax_power(c[list(s)], r[list(s)]) <= 1e-12
        return cache[s]

    chi = 0

    def grow(s: tuple, cand: list[int]) -> None:
        nonlocal chi
        chi += (-1) ** (len(s) + 1)
        for pos, v in enumerate(cand):
            if not all(adj[v, u] for u in s):
                continue
            t = (*s, v)
            # Helly: t has a common point iff all its 4-subsets (and smaller) do; those without
            # v were checked on the way to s
            ok = all(
                meet((*sub, v))
                for m in (2, 3)
                if m <= len(s)
                for sub in itertools.combinations(s, m)
            )
            if ok:
                grow(t, cand[pos + 1 :])

    for i in range(n):
        grow((i,), list(range(i + 1, n)))
    return chi


def overlap_components(c: np.ndarray, r: np.ndarray) -> int:
    d = np.linalg.norm(c[:, None] - c[None], axis=2)
    i, j = np.nonzero(np.triu(d <= r[:, None] + r[None], 1))
    g = coo_matrix((np.ones(len(i)), (i, j)), shape=(len(r), len(r)))
    return connected_components(g, directed=False)[0]


def voxel_cavities(c: np.ndarray, r: np.ndarray, h: float):
    """Void components (26-connected) of a voxel grid that do not touch the grid's border:
    (volumes, centroids)."""
    lo = (c - r[:, None]).min(0) - 3 * h
    hi = (c + r[:, None]).max(0) + 3 * h
    n = np.ceil((hi - lo) / h).astype(int)
    ax = [lo[k] + (np.arange(n[k]) + 0.5) * h for k in range(3)]
    solid = np.zeros(n, bool)
    for ci, ri in zip(c, r):
        sl = tuple(
            slice(np.searchsorted(ax[k], ci[k] - ri), np.searchsorted(ax[k], ci[k] + ri))
            for k in range(3)
        )
        x, y, z = np.meshgrid(*(ax[k][sl[k]] - ci[k] for k in range(3)), indexing="ij")
        solid[sl] |= x * x + y * y + z * z <= ri * ri
    lab, nv = ndimage.label(~solid, np.ones((3, 3, 3)))
    faces = [lab[0], lab[-1], lab[:, 0], lab[:, -1], lab[:, :, 0], lab[:, :, -1]]
    border = np.unique(np.concatenate([f.ravel() for f in faces]))
    cav = np.setdiff1d(np.arange(1, nv + 1), border)
    vols = ndimage.sum_labels(np.ones(lab.shape), lab, cav) * h**3
    cen = np.array(ndimage.center_of_mass(np.ones(lab.shape), lab, cav)).reshape(-1, 3)
    return vols, lo + (cen + 0.5) * h


def lattice(points: np.ndarray, radius: float) -> vs.Compact:
    lo = points.min(0) - radius - 1e-9
    hi = points.max(0) + radius + 1e-9
    return vs.Compact(points, np.full(len(points), radius), box=(lo, hi), rve=(lo, hi))


def sc_points(n: int) -> np.ndarray:
    return np.array(list(itertools.product(range(n + 1), repeat=3)), float)


def bcc_points(n: int) -> np.ndarray:
    corners = sc_points(n)
    centres = np.array(list(itertools.product(range(n), repeat=3)), float) + 0.5
    return np.concatenate([corners, centres])


# --------------------------------------------------------------------------------------------
# lattices with closed-form transitions
# --------------------------------------------------------------------------------------------
N_CELLS = 3


@pytest.mark.parametrize("radius", [0.5, 0.6, SQ2 / 2 - 1e-3])
def test_simple_cubic_channels(radius):
    # R/a in [1/2, sqrt(2)/2): the cubic grid graph thickened; b1 = E - V + 1; void spans
    n = N_CELLS
    t = vs.sphere_topology(
        lattice(sc_points(n), radius), window=((0.2,) * 3, (n - 0.2,) * 3), homology=True
    )
    v = (n + 1) ** 3
    e = 3 * n * (n + 1) ** 2
    assert (t.b0, t.b1, t.b2) == (1, e - v + 1, 0)
    assert t.euler == 1 - (e - v + 1)
    assert t.spans == (True, True, True)
    assert t.closed_porosity == 0.0


@pytest.mark.parametrize("radius", [SQ2 / 2 + 1e-3, 0.78, SQ3 / 2 - 1e-3])
def test_simple_cubic_closed_pores(radius):
    # sqrt(2)/2 < R/a < sqrt(3)/2: one closed pore per cell, all the porosity inside is closed
    n = N_CELLS
    t = vs.sphere_topology(lattice(sc_points(n), radius), window=((0.0,) * 3, (n,) * 3))
    assert (t.b0, t.b1, t.b2) == (1, 0, n**3)
    assert t.euler == 1 + n**3
    assert t.spans == (False, False, False)
    ref = vs.simple_cubic_measures(min(radius, 0.7071)).vv  # only for the scale of the porosity
    assert ref > 0
    # closed porosity = whole porosity of the window (exact), within 4 standard errors
    assert abs(t.closed_porosity - t.porosity) <= 4 * t.closed_porosity_err + 1e-12
    # every pore has the same volume: the cell's void
    cell_void = t.porosity  # window = the n^3 cells, the void is all in the pores
    assert np.all(np.abs(t.pore_volumes - cell_void) <= 4 * t.pore_volume_errors + 1e-12)


@pytest.mark.parametrize("precision", ["fast", "safe"])
@pytest.mark.parametrize(("radius", "spans"), [(SQ2 / 2 - 1e-6, True), (SQ2 / 2 + 1e-6, False)])
def test_spanning_at_the_channel_closure(radius, spans, precision):
    # the channels along the axes close at R/a = sqrt(2)/2 exactly: a millionth of the spacing
    # either side decides, with the floating-point alpha values as with gudhi's safe ones
    n = N_CELLS
    c = lattice(sc_points(n), radius)
    got = vs.void_spanning(c, window=((0.2,) * 3, (n - 0.2,) * 3), precision=precision)
    assert got == (spans,) * 3


def test_simple_cubic_above_closure():
    t = vs.sphere_topology(lattice(sc_points(2), SQ3 / 2 + 1e-3), window=((0,) * 3, (2,) * 3))
    assert (t.b0, t.b1, t.b2, t.euler) == (1, 0, 0, 1)
    assert t.closed_porosity == 0.0 and abs(t.porosity) < 1e-12
    assert t.spans == (False, False, False)


def test_simple_cubic_apart_and_tangent():
    pts = sc_points(2)
    t = vs.sphere_topology(lattice(pts, 0.49), spanning=False)
    assert (t.b0, t.b1, t.b2) == (len(pts), 0, 0)
    # tangent spheres touch (closed balls): a grid of edges, every square a tunnel
    t = vs.sphere_topology(lattice(pts, 0.5), spanning=False)
    v, e = 27, 3 * 2 * 9
    assert (t.b0, t.b1, t.b2) == (1, e - v + 1, 0)


def test_bcc_tetrahedral_holes():
    # BCC, cube side 1: the Delaunay tetrahedra are congruent, circumradius sqrt(5)/4 (the
    # tetrahedral sites), their faces' circumradius 3 sqrt(2)/8. In between, every tetrahedral
    # site inside the lattice is a closed pore: 4 per internal cube face.
    n = 2
    pts = bcc_points(n)
    inner_faces = 3 * n * n * (n - 1)
    t = vs.sphere_topology(lattice(pts, 0.545), spanning=False, homology=True)
    assert (t.b0, t.b1, t.b2) == (1, 0, 4 * inner_faces)
    t = vs.sphere_topology(lattice(pts, 3 * SQ2 / 8 - 2e-3), spanning=False)
    assert t.b2 == 0 and t.b1 > 0
    t = vs.sphere_topology(lattice(pts, math.sqrt(5) / 4 + 1e-3), spanning=False)
    assert (t.b0, t.b1, t.b2) == (1, 0, 0)


# --------------------------------------------------------------------------------------------
# special configurations
# --------------------------------------------------------------------------------------------
def _topo(centres, radii, **kw):
    # homology=True: the Betti numbers from the counts are also checked against gudhi's
    # persistent homology of the complex (RuntimeError if they differ)
    c = np.asarray(centres, float)
    r = np.asarray(radii, float)
    return vs.sphere_topology(_compact(c, r), spanning=False, homology=True, **kw)


def _compact(c, r):
    lo = (c - r[:, None]).min(0) - 1e-6
    hi = (c + r[:, None]).max(0) + 1e-6
    side = (hi - lo).max()
    return vs.Compact(c, r, box=(lo, lo + side), rve=(lo, lo + side))


def test_two_tangent_spheres_and_a_ring():
    t = _topo([[0, 0, 0], [2, 0, 0]], [1.0, 1.0])
    assert (t.b0, t.b1, t.b2) == (1, 0, 0)
    t = _topo([[0, 0, 0], [2.001, 0, 0]], [1.0, 1.0])
    assert (t.b0, t.b1, t.b2) == (2, 0, 0)
    # four tangent spheres on a square: a ring
    t = _topo([[0, 0, 0], [2, 0, 0], [2, 2, 0], [0, 2, 0]], [1.0] * 4)
    assert (t.b0, t.b1, t.b2) == (1, 1, 0)


def test_sphere_inside_another():
    t = _topo([[0, 0, 0], [0.2, 0.1, 0.0]], [1.0, 0.3])
    assert (t.b0, t.b1, t.b2, t.euler) == (1, 0, 0, 1)
    t = _topo([[0, 0, 0], [0, 0, 0]], [1.0, 1.0])  # coincident
    assert (t.b0, t.b1, t.b2, t.euler) == (1, 0, 0, 1)


@pytest.mark.parametrize("precision", ["fast", "exact"])
def test_spheres_through_one_point(precision):
    # six unit spheres centred on the octahedron's vertices +-e_k all pass through the origin:
    # the cavity at the centre closes exactly at R = 1 (six cospherical centres: a degenerate
    # Delaunay triangulation)
    oct_ = np.concatenate([np.eye(3), -np.eye(3)])
    t = _topo(oct_, [1.0] * 6, precision=precision)
    assert (t.b0, t.b1, t.b2) == (1, 0, 0)
    t = _topo(oct_, [0.99] * 6, precision=precision)
    assert (t.b0, t.b1, t.b2) == (1, 0, 1)
    # four spheres of radius 3 centred on a tetrahedron inscribed in the sphere of radius 3
    # about the origin (which it contains) all pass through the origin
    tet = np.array([[3, 0, 0], [0, 3, 0], [0, 0, 3], [-1, -2, -2]], float)
    t = _topo(tet, [3.0] * 4, precision=precision)
    assert (t.b0, t.b1, t.b2) == (1, 0, 0)
    t = _topo(tet, [2.99] * 4, precision=precision)
    assert (t.b0, t.b1, t.b2) == (1, 0, 1)


# --------------------------------------------------------------------------------------------
# random configurations against the Cech nerve and the voxel flood fill
# --------------------------------------------------------------------------------------------
def _random(seed, n=40):
    rng = np.random.default_rng(seed)
    return rng.random((n, 3)), rng.uniform(0.12, 0.2, n)


@pytest.mark.parametrize("seed", range(6))
def test_random_betti_against_cech_nerve(seed):
    c, r = _random(seed)
    t = _topo(c, r)
    assert t.b0 == overlap_components(c, r)
    assert t.euler == cech_euler(c, r)


@pytest.mark.parametrize("seed", [1, 4])
def test_random_pores_against_voxels(seed):
    c, r = _random(seed, 50)
    t = _topo(c, r, n_points=2**18)
    h = 1.0 / 160
    vols, cen = voxel_cavities(c, r, h)
    # pores large enough for the grid (>= 100 voxels) match one to one, with volumes within
    # the voxel error (one voxel layer over the pore's surface ~ 6 V^(2/3) h / 2) + 4 sigma
    big_v = vols >= 100 * h**3
    big_t = t.pore_volumes >= 100 * h**3
    assert big_v.sum() == big_t.sum()
    for v, x in zip(vols[big_v], cen[big_v]):
        k = int(np.argmin(np.linalg.norm(t.pore_centroids - x, axis=1)))
        tol = 3.0 * v ** (2 / 3) * h + 4 * t.pore_volume_errors[k]
        assert abs(t.pore_volumes[k] - v) <= tol
    # and every closed pore of the exact count is accounted for (b2 >= those the grid sees)
    assert t.b2 >= big_v.sum()


def test_invariance_under_rigid_motion():
    c, r = _random(1, 50)
    t0 = _topo(c, r)
    rng = np.random.default_rng(7)
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    c2 = c @ q.T + np.array([5.3, -2.1, 0.7])
    t1 = _topo(c2, r)
    assert (t0.b0, t0.b1, t0.b2, t0.euler) == (t1.b0, t1.b1, t1.b2, t1.euler)
    assert t0.b2 > 0
    s0 = np.sort(t0.pore_volumes)
    s1 = np.sort(t1.pore_volumes)
    err = np.hypot(np.sort(t0.pore_volume_errors), np.sort(t1.pore_volume_errors))
    assert np.all(np.abs(s0 - s1) <= 5 * err.max() + 1e-15)


def test_bad_input():
    c = vs.simple_cubic(0.6)
    with pytest.raises(TypeError, match="compact"):
        vs.sphere_topology("x")
    with pytest.raises(ValueError, match="precision"):
        vs.sphere_topology(c, precision="bad")
    with pytest.raises(ValueError, match="n_points"):
        vs.sphere_topology(c, n_points=0)
    with pytest.raises(TypeError, match="spanning"):
        vs.sphere_topology(c, spanning=1)


def _voxel_spans(c, r, win, h):
    n = np.ceil((win[1] - win[0]) / h).astype(int)
    ax = [win[0][k] + (np.arange(n[k]) + 0.5) * (win[1][k] - win[0][k]) / n[k] for k in range(3)]
    solid = np.zeros(n, bool)
    for ci, ri in zip(c, r):
        sl = tuple(
            slice(np.searchsorted(ax[k], ci[k] - ri), np.searchsorted(ax[k], ci[k] + ri))
            for k in range(3)
        )
        x, y, z = np.meshgrid(*(ax[k][sl[k]] - ci[k] for k in range(3)), indexing="ij")
        solid[sl] |= x * x + y * y + z * z <= ri * ri
    out = []
    for conn in (None, np.ones((3, 3, 3))):
        lab, _ = ndimage.label(~solid, conn)
        spans = []
        for a in range(3):
            f0 = np.unique(np.take(lab, 0, axis=a))
            f1 = np.unique(np.take(lab, -1, axis=a))
            spans.append(bool(len(np.intersect1d(f0[f0 > 0], f1[f1 > 0]))))
        out.append(tuple(spans))
    return out


@pytest.mark.parametrize(
    ("seed", "scale"),
    [
        (7, 0.19),
        pytest.param(2, 0.14, marks=pytest.mark.slow),
        pytest.param(5, 0.17, marks=pytest.mark.slow),
    ],
)
def test_spanning_against_voxel_flood_fill(seed, scale):
    # 300 random spheres about the unit window, porosity 0.21, 0.07 and 0.025: the exact answer
    # equals the voxel flood fill (both void connectivities agreeing) at R/h ~ 30
    rng = np.random.default_rng(seed)
    c = rng.random((300, 3)) * 1.4 - 0.2
    r = rng.uniform(0.7, 1.3, 300) * scale
    comp = vs.Compact(c, r, box=((-0.6,) * 3, (1.8,) * 3), rve=((0,) * 3, (1,) * 3))
    v6, v26 = _voxel_spans(c, r, comp.rve, 1 / 200)
    assert v6 == v26
    assert vs.void_spanning(comp) == v6


def test_pore_closure_bad_input():
    c = lattice(sc_points(1), 0.55)
    with pytest.raises(ValueError, match="vv_max"):
        vs.pore_closure(c, vv_max=0.1)
    with pytest.raises(TypeError, match="compact"):
        vs.pore_closure(None)
