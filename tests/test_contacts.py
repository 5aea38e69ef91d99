"""Contact lists (voxsinter.core.contacts) against an O(n^2) brute-force oracle."""

import itertools

import numpy as np
import pytest

from voxsinter.core.contacts import close_pairs, find_contacts
from voxsinter.core.geometry import pair_geometry


def brute(centers, radii, skin=0.0):
    """Every pair i < j with |x_j - x_i| < R_i + R_j + skin, by a double loop."""
    out = []
    for i, j in itertools.combinations(range(len(radii)), 2):
        v = centers[j] - centers[i]
        d = float(np.sqrt(v @ v))
        if d < radii[i] + radii[j] + skin:
            out.append((i, j, d, v))
    return out


def random_spheres(rng, n, cv):
    r = 0.05 * np.exp(cv * rng.standard_normal(n))
    c = rng.random((n, 3))
    return c, r


@pytest.mark.parametrize(
    ("n", "cv", "skin"), [(50, 0.0, 0.0), (300, 0.3, 0.0), (300, 1.0, 0.0), (200, 0.3, 0.02)]
)
def test_against_brute_force(n, cv, skin):
    rng = np.random.default_rng(n + int(10 * cv))
    c, r = random_spheres(rng, n, cv)
    con = find_contacts(c, r, skin=skin)
    ref = brute(c, r, skin)
    assert [(a, b) for a, b, _, _ in ref] == list(zip(con.i.tolist(), con.j.tolist()))
    assert len(con) == len(ref) > 0
    dist = np.array([d for _, _, d, _ in ref])
    np.testing.assert_allclose(con.dist, dist, rtol=1e-14)
    vec = np.array([v for _, _, _, v in ref])
    np.testing.assert_allclose(con.normal, vec / dist[:, None], rtol=1e-12, atol=1e-15)
    g = pair_geometry(r[con.i], r[con.j], dist)
    np.testing.assert_allclose(con.geometry.contact_radius, g.contact_radius)
    assert con.skin == skin and con.n == n
    # real overlaps only without skin
    if skin == 0:
        assert np.all(con.geometry.overlapping | con.geometry.contained)


def test_coordination_and_adjacency():
    rng = np.random.default_rng(7)
    c, r = random_spheres(rng, 200, 0.3)
    con = find_contacts(c, r)
    coord = np.zeros(200, dtype=int)
    nbrs = {k: set() for k in range(200)}
    for a, b, _, _ in brute(c, r):
        coord[a] += 1
        coord[b] += 1
        nbrs[a].add(b)
        nbrs[b].add(a)
    np.testing.assert_array_equal(con.coordination(), coord)
    indptr, nbr, pair = con.adjacency()
    assert indptr.shape == (201,) and indptr[-1] == 2 * len(con)
    for k in range(200):
        got = nbr[indptr[k] : indptr[k + 1]]
        assert set(got.tolist()) == nbrs[k]
        assert np.all(np.diff(got) > 0)  # sorted, no duplicates
        rows = pair[indptr[k] : indptr[k + 1]]
        # each row names the pair (k, neighbour)
        assert np.all(np.minimum(con.i[rows], con.j[rows]) == np.minimum(k, got))
        assert np.all(np.maximum(con.i[rows], con.j[rows]) == np.maximum(k, got))


def test_tangent_excluded_and_skin():
    c = np.array([[0.0, 0, 0], [2.0, 0, 0], [4.5, 0, 0]])
    r = np.ones(3)
    assert len(find_contacts(c, r)) == 0
    con = find_contacts(c, r, skin=0.6)
    assert con.i.tolist() == [0, 1] and con.j.tolist() == [1, 2]
    assert not np.any(con.overlapping)


def test_contained_and_coincident():
    c = np.array([[0.0, 0, 0], [0.1, 0, 0], [0.0, 0, 0], [5, 5, 5]])
    r = np.array([1.0, 0.3, 1.0, 0.2])
    con = find_contacts(c, r)
    assert list(zip(con.i.tolist(), con.j.tolist())) == [(0, 1), (0, 2), (1, 2)]
    k = 1  # (0, 2): coincident centres, zero normal, contained
    assert con.dist[k] == 0.0 and np.all(con.normal[k] == 0.0)
    assert bool(con.geometry.contained[k])
    assert bool(con.geometry.contained[0]) and bool(con.geometry.contained[2])
    assert np.all(np.isfinite(con.normal))


@pytest.mark.parametrize("n", [0, 1])
def test_tiny_inputs(n):
    con = find_contacts(np.zeros((n, 3)), np.ones(n))
    assert len(con) == 0 and con.n == n
    indptr, nbr, pair = con.adjacency()
    assert indptr.tolist() == [0] * (n + 1) and nbr.size == 0 and pair.size == 0
    assert con.coordination().tolist() == [0] * n


def test_bad_input():
    with pytest.raises(ValueError, match="centers"):
        find_contacts(np.zeros((3, 2)), np.ones(3))
    with pytest.raises(ValueError, match="radii"):
        find_contacts(np.zeros((3, 3)), np.ones(2))
    with pytest.raises(ValueError, match="radii"):
        find_contacts(np.zeros((2, 3)), [1.0, -1.0])
    with pytest.raises(ValueError, match="skin"):
        find_contacts(np.zeros((2, 3)), [1.0, 1.0], skin=-1.0)
    with pytest.raises(ValueError, match="centers"):
        find_contacts([[0, 0, np.nan], [0, 0, 0]], [1.0, 1.0])
    with pytest.raises(ValueError, match="cutoff"):
        close_pairs(np.zeros((2, 3)), -1.0)


def test_close_pairs_against_brute_force_and_repeatable():
    rng = np.random.default_rng(8)
    x = rng.random((300, 3))
    pairs = close_pairs(x, 0.1)
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    want = {(a, b) for a, b in itertools.combinations(range(300), 2) if d[a, b] <= 0.1}
    assert pairs.dtype == np.int64 and np.all(pairs[:, 0] < pairs[:, 1])
    assert {tuple(p) for p in pairs.tolist()} == want and len(pairs) == len(want)
    np.testing.assert_array_equal(close_pairs(x, 0.1), pairs)  # the same order every time
    assert close_pairs(x[:1], 0.1).shape == (0, 2) and close_pairs(x, 0.0).shape == (0, 2)


def test_touching_subset_equals_a_fresh_search():
    rng = np.random.default_rng(9)
    x, r = rng.random((400, 3)), rng.uniform(0.02, 0.05, 400)
    grow = 1.3
    padded = find_contacts(x, r, skin=2 * (grow - 1) * r.max())
    for s in (1.0, 1.15, grow):
        sub, fresh = padded.touching(r * s), find_contacts(x, r * s)
        assert sub.skin == 0.0 and sub.n == fresh.n
        for name in ("i", "j", "dist", "normal"):
            np.testing.assert_array_equal(getattr(sub, name), getattr(fresh, name))
        np.testing.assert_array_equal(sub.geometry.cap_volume_i, fresh.geometry.cap_volume_i)
    with pytest.raises(ValueError, match="radii"):
        padded.touching(r[:-1])


@pytest.mark.parametrize(("cv", "skin"), [(0.24, 0.0), (0.6, 0.004), (1.5, 0.0)])
def test_radius_classes_find_every_pair(cv, skin):
    # find_contacts searches the largest tenth of the radii with its own cutoff; the oracle is
    # the all-pairs distance matrix, over enough spheres that both classes hold many
    rng = np.random.default_rng(int(10 * cv))
    n = 2500
    x = rng.random((n, 3))
    r = 0.012 * np.exp(cv * rng.standard_normal(n))
    assert r.max() > 1.25 * np.quantile(r, 0.9)  # the split is taken
    d = np.linalg.norm(x[:, None] - x[None], axis=2)
    a, b = np.nonzero(np.triu(d < r[:, None] + r[None] + skin, k=1))
    con = find_contacts(x, r, skin=skin)
    assert len(con) == len(a) > 100
    np.testing.assert_array_equal(con.i, a)  # np.nonzero lists them sorted by (i, j)
    np.testing.assert_array_equal(con.j, b)
    np.testing.assert_allclose(con.dist, d[a, b], rtol=1e-14)
