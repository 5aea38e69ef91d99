"""Exact topology of a sphere compact: Betti numbers, Euler characteristic, closed pores.

docs/model.md §13 ("Pores that close"). The union U of the balls B_i (radius R_i) has the
homotopy type of the weighted alpha complex K of the centres with weights R_i^2 at alpha = 0,
the nerve of the balls cut by their power cells (nerve theorem). gudhi builds the regular
(weighted Delaunay) triangulation D with exact predicates and gives each simplex the alpha at
which it enters; K is the simplices with alpha <= 0 (so tangent balls are connected: closed
balls). Betti numbers of K are the Betti numbers of U: b0 solid components, b1 independent
tunnels, b2 cavities (closed pores, by Alexander duality the bounded components of the void
R^3 minus U). The void components are the components of the tetrahedra of D not in K, adjacent
through triangles not in K, with the outside of the hull as one more node: every simplex of K
lies inside U (its balls share a point, and the simplex is covered by them), so the void lies in
these tetrahedra and the component holding the outside node is the open void.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import chain

import numpy as np
from numpy.typing import ArrayLike
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from voxsinter.core.compact import Compact
from voxsinter.core.validation import as_int, as_rng, as_window, choice

__all__ = ["SphereTopology", "sphere_topology", "void_spanning"]

_PRECISIONS = ("fast", "safe", "exact")
# wall balls of the spanning test: radius = _WALL_SCALE x the window's largest side
_WALL_SCALE = 1.0e4


@dataclass(frozen=True, slots=True)
class SphereTopology:
    """Exact topology of the union of a compact's spheres, and its pores.

    Attributes
    ----------
    n_spheres : int
        Spheres in the compact (all of them are used, not only those in the window).
    b0, b1, b2 : int
        Betti numbers of the union of the balls: solid components, independent tunnels, and
        cavities (closed pores: void components enclosed by solid, the compact taken as a body
        standing in open space, so void reaching its outer surface is open).
    euler : int
        Euler characteristic b0 - b1 + b2, from the simplex counts of the alpha complex.
    simplices : tuple of 4 int
        Vertices, edges, triangles and tetrahedra of the alpha complex at alpha = 0.
    window : (2, 3) ndarray
        The window of the per-volume and porosity figures (default the RVE).
    euler_density : float
        Euler characteristic per unit window volume: every simplex of the alpha complex counts
        (-1)^dim if the mean of its vertices' centres lies in the window (an associated-point
        rule, unbiased for a stationary compact).
    closed_pore_density : float
        Closed pores per unit window volume (a pore counts if its void centroid is in the
        window).
    b1_density : float
        Tunnels per unit window volume, b0_V + b2_V - chi_V, with solid components counted by
        the mean of their sphere centres.
    porosity : float
        Exact porosity 1 - V_V^S of the window.
    closed_porosity, closed_porosity_err : float
        Volume of closed pores inside the window / window volume, and its standard error
        (Monte Carlo points in the pores' tetrahedra).
    open_porosity : float
        ``porosity - closed_porosity`` (same standard error).
    pore_volumes, pore_volume_errors : (b2,) ndarray
        Whole volume of every closed pore (not clipped to the window) and its standard error.
    pore_centroids : (b2, 3) ndarray
        Centroid of every closed pore's void.
    spans : tuple of 3 bool or None
        Whether the void inside the window connects the two opposite faces of the window along
        x, y, z (:func:`void_spanning`); None if not computed.
    n_points : int
        Monte Carlo points used for the pore volumes.
    """

    n_spheres: int
    b0: int
    b1: int
    b2: int
    euler: int
    simplices: tuple[int, int, int, int]
    window: np.ndarray
    euler_density: float
    closed_pore_density: float
    b1_density: float
    porosity: float
    closed_porosity: float
    closed_porosity_err: float
    open_porosity: float
    pore_volumes: np.ndarray
    pore_volume_errors: np.ndarray
    pore_centroids: np.ndarray
    spans: tuple[bool, bool, bool] | None
    n_points: int

    def as_row(self) -> dict[str, float]:
        """The scalar results as one flat dict (for a results table)."""
        row = {
            "b0": float(self.b0),
            "b1": float(self.b1),
            "b2": float(self.b2),
            "euler": float(self.euler),
            "euler_density": self.euler_density,
            "closed_pore_density": self.closed_pore_density,
            "porosity": self.porosity,
            "open_porosity": self.open_porosity,
            "closed_porosity": self.closed_porosity,
            "closed_porosity_err": self.closed_porosity_err,
        }
        if self.spans is not None:
            for ax, s in zip("xyz", self.spans):
                row[f"spans_{ax}"] = float(s)
        return row


def _by_dimension(sims: list) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """gudhi's (vertices, filtration) pairs as a vertex array and a filtration array per
    dimension 0..3 (a comprehension per dimension: a loop with appends took twice as long)."""
    verts, filt = [], []
    for d in range(4):
        sel = [p for p in sims if len(p[0]) == d + 1]
        flat = np.fromiter(chain.from_iterable(p[0] for p in sel), dtype=np.int64)
        verts.append(flat.reshape(-1, d + 1))
        filt.append(np.fromiter((p[1] for p in sel), dtype=np.float64, count=len(sel)))
    return verts, filt


class _Complex:
    """The weighted alpha complex of balls: Betti numbers, simplices, void components."""

    def __init__(self, centers: np.ndarray, radii: np.ndarray, precision: str, homology=False):
        import gudhi

        n = len(radii)
        self.n = n
        ac = gudhi.AlphaComplex(points=centers, weights=radii * radii, precision=precision)
        st = ac.create_simplex_tree()
        # one pass through gudhi's iterator (its cost per simplex is the floor), then numpy
        verts, filt = _by_dimension(list(st.get_simplices()))
        self.k_simplices = [v[f <= 0.0] for v, f in zip(verts, filt)]
        self.tets, self.tet_f = verts[3], filt[3]
        self.tris, self.tri_f = verts[2], filt[2]
        if homology:  # gudhi's persistent homology of K, a second route to the Betti numbers
            st.prune_above_filtration(0.0)
            st.compute_persistence(persistence_dim_max=True)
            b = [*st.betti_numbers(), 0, 0, 0]
            self.homology = (int(b[0]), int(b[1]), int(b[2]))
        else:
            self.homology = None  # type: ignore[assignment]
        self.counts = tuple(len(v) for v in self.k_simplices)
        self.euler = self.counts[0] - self.counts[1] + self.counts[2] - self.counts[3]
        self._voids()

    def _voids(self) -> None:
        """Label the void components: tetrahedra not in K joined through triangles not in K."""
        n = self.n
        tets = self.tets
        nt = len(tets)
        base = np.int64(n + 1)

        def key(a, b, c):
            return (a * base + b) * base + c

        # faces of each tetrahedron (vertex lists are sorted, so are the triples)
        fk = np.concatenate(
            [
                key(tets[:, 1], tets[:, 2], tets[:, 3]),
                key(tets[:, 0], tets[:, 2], tets[:, 3]),
                key(tets[:, 0], tets[:, 1], tets[:, 3]),
                key(tets[:, 0], tets[:, 1], tets[:, 2]),
            ]
        )
        owner = np.tile(np.arange(nt, dtype=np.int64), 4)
        tk = key(self.tris[:, 0], self.tris[:, 1], self.tris[:, 2])
        torder = np.argsort(tk)
        pos = np.searchsorted(tk[torder], fk)
        face_open = self.tri_f[torder[np.minimum(pos, len(tk) - 1)]] > 0.0
        order = np.argsort(fk, kind="stable")
        fk_s, own_s, open_s = fk[order], owner[order], face_open[order]
        same = fk_s[1:] == fk_s[:-1]
        pair = np.flatnonzero(same)
        # an open shared face joins its two tetrahedra (both are then outside K)
        keep = open_s[pair]
        ei = own_s[pair[keep]]
        ej = own_s[pair[keep] + 1]
        # faces seen once are on the hull; open hull faces join the outside node nt
        single = np.ones(len(fk_s), dtype=bool)
        single[pair] = False
        single[pair + 1] = False
        hull = np.flatnonzero(single & open_s)
        ei = np.concatenate([ei, own_s[hull]])
        ej = np.concatenate([ej, np.full(len(hull), nt, dtype=np.int64)])
        g = coo_matrix((np.ones(len(ei)), (ei, ej)), shape=(nt + 1, nt + 1))
        _, lab = connected_components(g, directed=False)
        void = np.flatnonzero(self.tet_f > 0.0)
        outside = lab[nt]
        cav = void[lab[void] != outside]
        _, pore = np.unique(lab[cav], return_inverse=True)
        self.pore_tets = cav  # tetrahedra of closed pores
        self.pore_of = pore.astype(np.int64)  # their pore index
        self.n_pores = int(pore.max() + 1) if len(pore) else 0
        # every tetrahedron's component, -1 for those in K, -2 for the open void
        comp = np.full(nt, -1, dtype=np.int64)
        comp[void] = -2
        comp[cav] = self.pore_of
        self.comp = comp


def _tet_volumes(xyz: np.ndarray) -> np.ndarray:
    a = xyz[:, 1] - xyz[:, 0]
    b = xyz[:, 2] - xyz[:, 0]
    c = xyz[:, 3] - xyz[:, 0]
    return np.abs(np.einsum("ij,ij->i", a, np.cross(b, c))) / 6.0


def _pore_volumes(cx, centers, radii, window, n_points, rng):
    """Monte Carlo volumes of the closed pores (stratified over their tetrahedra)."""
    from voxsinter.measure.spheres._sampling_kernels import build_grid
    from voxsinter.measure.spheres._topology_kernels import void_in_tetrahedra

    npore = cx.n_pores
    if npore == 0:
        return np.zeros(0), np.zeros(0), np.zeros((0, 3)), 0.0, 0.0, 0
    xyz = centers[cx.tets[cx.pore_tets]]
    vol = _tet_volumes(xyz)
    total = float(vol.sum())
    counts = np.maximum(8, np.ceil(vol / total * n_points)).astype(np.int64)
    u = rng.random((int(counts.sum()), 3))
    lo = centers.min(axis=0) - radii.max()
    hi = centers.max(axis=0) + radii.max()
    cell = max(2.0 * float(radii.max()), float((hi - lo).max()) / 256.0)
    shape, start, items = build_grid(centers, radii, lo, hi, cell)
    hits, hits_w, xsum = void_in_tetrahedra(
        np.ascontiguousarray(xyz),
        counts,
        u,
        lo,
        hi,
        cell,
        shape,
        start,
        items,
        centers,
        radii,
        np.ascontiguousarray(window),
    )
    p = hits / counts
    pw = hits_w / counts
    # binomial variance per tetrahedron, with (hits + 1/2) / (k + 1) so that a tetrahedron seen
    # all void or all solid still carries an error
    q = (hits + 0.5) / (counts + 1.0)
    qw = (hits_w + 0.5) / (counts + 1.0)
    var = vol**2 * q * (1.0 - q) / counts
    var_w = vol**2 * qw * (1.0 - qw) / counts
    pv = np.bincount(cx.pore_of, weights=vol * p, minlength=npore)
    pe = np.sqrt(np.bincount(cx.pore_of, weights=var, minlength=npore))
    # centroid of each pore's void from the sampled void points (weighted by tetrahedron volume)
    wgt = np.where(hits > 0, vol / counts, 0.0)
    cen = np.empty((npore, 3))
    wsum = np.bincount(cx.pore_of, weights=wgt * hits, minlength=npore)
    for k in range(3):
        cen[:, k] = np.bincount(cx.pore_of, weights=wgt * xsum[:, k], minlength=npore)
    empty = wsum <= 0.0
    # a pore none of whose points fell in the void: centroid of its tetrahedra
    tc = xyz.mean(axis=1)
    for k in range(3):
        fallback = np.bincount(cx.pore_of, weights=vol * tc[:, k], minlength=npore)
        fallback /= np.bincount(cx.pore_of, weights=vol, minlength=npore)
        cen[:, k] = np.where(empty, fallback, cen[:, k] / np.where(empty, 1.0, wsum))
    closed_w = float(np.sum(vol * pw))
    closed_w_err = float(math.sqrt(np.sum(var_w)))
    return pv, pe, cen, closed_w, closed_w_err, int(counts.sum())


def _in_window(points: np.ndarray, window: np.ndarray) -> np.ndarray:
    return np.all((points >= window[0]) & (points < window[1]), axis=1)


def sphere_topology(
    compact: Compact,
    /,
    *,
    window: float | ArrayLike | None = None,
    spanning: bool = True,
    homology: bool = False,
    n_points: int = 2**18,
    precision: str = "fast",
    rng: int | np.random.Generator | None = None,
) -> SphereTopology:
    """Exact Betti numbers and Euler characteristic of a compact's solid, and its closed pores.

    Parameters
    ----------
    compact : Compact
        The spheres (all of them, as one body in open space).
    window : (2, 3) array_like or float, optional
        Window of the per-volume figures and porosities; default ``compact.rve``.
    spanning : bool
        Also test whether the void spans the window along each axis (:func:`void_spanning`; a
        second alpha complex of the spheres meeting the window and six wall balls).
    homology : bool
        Also compute the persistent homology of the alpha complex (gudhi) and check that its
        Betti numbers equal the counts (a second, slower route; RuntimeError if they differ).
    n_points : int
        Monte Carlo points (about) for the closed pores' volumes; every tetrahedron of a closed
        pore gets at least 8.
    precision : {"fast", "safe", "exact"}
        gudhi's ``AlphaComplex`` precision. The triangulation's predicates are exact in all
        three; "fast" computes the alpha values in floating point (ties at alpha = 0, i.e.
        exactly tangent balls in general position, may then fall either way).
    rng : int, Generator or None
        Seed of the Monte Carlo points.

    Returns
    -------
    SphereTopology

    Notes
    -----
    b0, b1, b2 and the Euler characteristic are exact integers: chi from the simplex counts of
    the alpha complex, b0 from its edges, b2 the bounded void components (Alexander duality),
    b1 = b0 + b2 - chi the rank of H_1, the independent tunnels (handles); ``homology=True``
    checks them against gudhi's homology of the complex. The closed pores' volumes are
    Monte Carlo estimates with standard errors. The porosity is exact
    (:func:`voxsinter.exact_measures`).

    Examples
    --------
    >>> import voxsinter as vs
    >>> c = vs.simple_cubic(0.8)  # 8 spheres, R / a = 0.8: one closed pore per cell
    >>> t = vs.sphere_topology(c, spanning=False)
    >>> t.b0, t.b2 >= 1, t.closed_porosity > 0
    (1, True, True)
    """
    from voxsinter.measure.spheres.exact import exact_measures

    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a voxsinter.Compact, got {type(compact).__name__}")
    window = compact.rve if window is None else as_window(window, "window")
    n_points = as_int(n_points, "n_points", min_value=1)
    precision = choice(precision, "precision", _PRECISIONS)
    gen = as_rng(rng)
    for name, flag in (("spanning", spanning), ("homology", homology)):
        if not isinstance(flag, bool):
            raise TypeError(f"{name} must be a bool, got {type(flag).__name__}")
    if compact.n == 0:
        raise ValueError("compact must have at least one sphere")
    centers = np.ascontiguousarray(compact.centers, dtype=np.float64)
    radii = np.ascontiguousarray(compact.radii, dtype=np.float64)
    cx = _Complex(centers, radii, precision, homology)
    wv = float(np.prod(window[1] - window[0]))
    chi_w = 0
    for d, simp in enumerate(cx.k_simplices):
        if len(simp):
            chi_w += (-1) ** d * int(
                np.count_nonzero(_in_window(centers[simp].mean(axis=1), window))
            )
    # solid components by the mean of their sphere centres
    edges = cx.k_simplices[1]
    g = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(cx.n, cx.n))
    _, lab = connected_components(g, directed=False)
    present = np.zeros(cx.n, dtype=bool)
    present[cx.k_simplices[0][:, 0]] = True
    # b0: components of the 1-skeleton of K; b2: bounded void components (Alexander duality);
    # b1 from the Euler characteristic
    b0 = len(np.unique(lab[present]))
    b2 = cx.n_pores
    b1 = b0 + b2 - cx.euler
    if cx.homology is not None and cx.homology != (b0, b1, b2):  # pragma: no cover
        raise RuntimeError(
            f"homology of the alpha complex {cx.homology} differs from the counts {(b0, b1, b2)}"
            "; retry with precision='exact'"
        )
    lab_p = lab[present]
    _, inv = np.unique(lab_p, return_inverse=True)
    cmean = np.stack(
        [np.bincount(inv, weights=centers[present, k]) / np.bincount(inv) for k in range(3)], 1
    )
    b0_w = int(np.count_nonzero(_in_window(cmean, window)))
    pv, pe, cen, closed_w, closed_err, used = _pore_volumes(
        cx, centers, radii, window, n_points, gen
    )
    b2_w = int(np.count_nonzero(_in_window(cen, window))) if len(cen) else 0
    porosity = 1.0 - float(exact_measures(compact, window=window).vv)
    closed = closed_w / wv
    spans = void_spanning(compact, window=window) if spanning else None
    return SphereTopology(
        n_spheres=compact.n,
        b0=b0,
        b1=b1,
        b2=b2,
        euler=cx.euler,
        simplices=cx.counts,  # type: ignore[arg-type]
        window=window,
        euler_density=chi_w / wv,
        closed_pore_density=b2_w / wv,
        b1_density=(b0_w + b2_w - chi_w) / wv,
        porosity=porosity,
        closed_porosity=closed,
        closed_porosity_err=closed_err / wv,
        open_porosity=porosity - closed,
        pore_volumes=pv,
        pore_volume_errors=pe,
        pore_centroids=cen,
        spans=spans,
        n_points=used,
    )


def void_spanning(
    compact: Compact, /, *, window: float | ArrayLike | None = None, precision: str = "fast"
) -> tuple[bool, bool, bool]:
    """Whether the void inside a window connects its opposite faces, along x, y and z.

    Parameters
    ----------
    compact : Compact
    window : (2, 3) array_like or float, optional
        Default ``compact.rve``.
    precision : {"fast", "safe", "exact"}
        gudhi's ``AlphaComplex`` precision. "fast" (the default) computes the alpha values in
        floating point: with the wall balls' squared radii ~1e8 times the window's, a sphere
        may be misjudged as touching a wall when its gap is under about 1e-7 of the window's
        side, a hundred times less than the walls' own departure from the faces (below);
        "safe" is three times slower (5.5 s against 2.0 s at 13,857 spheres) and gave the same
        answers at V_V^S 0.90, 0.965, 0.97 and 0.975 on the default compact.

    Returns
    -------
    tuple of 3 bool

    Notes
    -----
    The outside of the window is made solid by six wall balls of radius 1e4 times the window's
    largest side, each reaching its face from outside and into the window by at most 2.6e-5
    times the window's diagonal at the face centre (their sagitta), so every void component
    inside the window becomes a closed pore of the spheres meeting the window plus the walls.
    A pore touches a wall if one of its tetrahedra has the wall as a vertex; the void spans
    along an axis if one pore touches both walls across it.

    Examples
    --------
    >>> import voxsinter as vs
    >>> void_spanning(vs.simple_cubic(0.6))  # R / a = 0.6 < sqrt(2) / 2: channels along axes
    (True, True, True)
    >>> void_spanning(vs.simple_cubic(0.75))  # the channels are closed
    (False, False, False)
    """
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a voxsinter.Compact, got {type(compact).__name__}")
    window = compact.rve if window is None else as_window(window, "window")
    precision = choice(precision, "precision", _PRECISIONS)
    c = compact.centers
    r = compact.radii
    nearest = np.clip(c, window[0], window[1])
    meet = np.sum((nearest - c) ** 2, axis=1) < r * r
    cs, rs = c[meet], r[meet]
    size = window[1] - window[0]
    big = _WALL_SCALE * float(size.max())
    # each wall reaches into the window by at most its sagitta over the window's half-diagonal,
    # so that it covers its whole face and the window's edges and corners are sealed
    hd = 0.5 * float(np.linalg.norm(size))
    sag = 1.01 * hd * hd / (big + math.sqrt(big * big - hd * hd))
    mid = window.mean(axis=0)
    walls = []
    for ax in range(3):
        for side, face in ((-1.0, window[0, ax]), (1.0, window[1, ax])):
            w = mid.copy()
            w[ax] = face + side * (big - sag)
            walls.append(w)
    centers = np.ascontiguousarray(np.concatenate([cs, np.array(walls)]), dtype=np.float64)
    radii = np.ascontiguousarray(np.concatenate([rs, np.full(6, big)]), dtype=np.float64)
    cx = _Complex(centers, radii, precision)
    m = len(cs)
    pores = cx.pore_tets
    if len(pores) == 0:
        return (False, False, False)
    tv = cx.tets[pores]
    touch = np.zeros((cx.n_pores, 6), dtype=bool)
    for k in range(6):
        has = np.any(tv == m + k, axis=1)
        touch[cx.pore_of[has], k] = True
    x, y, z = (bool(np.any(touch[:, 2 * ax] & touch[:, 2 * ax + 1])) for ax in range(3))
    return (x, y, z)
