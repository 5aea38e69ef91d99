"""Sparse assembly and linear solvers for Local Particle Rearrangement (docs/model.md §6).

Private helpers of :mod:`voxsinter.sintering.lpr`. Everything is vectorised over contacts: one
12 x 12 block per contact, stored as its four 6 x 6 particle blocks (ii, ij, ji = ij^T, jj) and
written straight into a block-sparse (BSR, 6 x 6 blocks) matrix, without a Python loop per
contact; and the solvers (:func:`solve`: PARDISO or SuperLU factorisations, block-Jacobi CG,
AMG-preconditioned CG).

Unknowns per particle k: u_k = (v_k, w_k) (linear and angular velocity). For a contact (i, j)
with unit normal e = e_ij, radical-plane distances d_ij, d_ji, area weight A and the skew matrix
E = [e]_x (E y = e x y), the relative velocity of j with respect to i at the contact centre is

    dv = v_j - v_i - (d_ji w_j + d_ij w_i) x e = B u,   B = [-I, d_ij E, I, d_ji E]   (3 x 12),

and the contact dissipation is 1/2 A [mu_n (dv.e + V0)^2 + mu_t |dv_t|^2]
= 1/2 u^T K_c u - b_c^T u + const with

    K_c = A B^T M B,   M = mu_n e e^T + mu_t (I - e e^T),   b_c = -A mu_n V0 B^T e.

With E e = 0, E^T = -E and E^2 = e e^T - I (P = I - e e^T) the 6 x 6 blocks are

    K_ii = A [[M, -mu_t d_ij E], [mu_t d_ij E, mu_t d_ij^2 P]]
    K_jj = A [[M,  mu_t d_ji E], [-mu_t d_ji E, mu_t d_ji^2 P]]
    K_ij = A [[-M, -mu_t d_ji E], [-mu_t d_ij E, mu_t d_ij d_ji P]],   K_ji = K_ij^T

and b_c puts +A mu_n V0 e on v_i and -A mu_n V0 e on v_j (no moment: B^T e has no rotation part).

The finite-neck contact law (``contact_law="neck"``, docs/model.md §6) adds a rotational dashpot
on the relative angular velocity dw = w_j - w_i, 1/2 dw^T C dw with
C = c_t e e^T + c_r (I - e e^T): +C on the (w_i, w_i) and (w_j, w_j) parts of K_ii and K_jj and
-C on the (w_i, w_j) part of K_ij, in the same blocks (one pass over the contacts).
"""

from __future__ import annotations

import importlib.util
import os
import time
from dataclasses import dataclass
from typing import Any, cast

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from voxsinter.core.errors import LPRSolveError
from voxsinter.sintering._lpr_kernels import contact_blocks_kernel
from voxsinter.sintering._lpr_solve_amg import (
    amg_hierarchy,
    contraction_start,
    neck_pcg,
    patch_start,
    refresh_hierarchy,
)

__all__ = [
    "Factor",
    "LPRSolveError",
    "SolveInfo",
    "SolverCache",
    "assemble",
    "contact_forces",
    "embed_held",
    "rigid_modes",
    "solve",
]


@dataclass(frozen=True, slots=True)
class SolveInfo:
    """Diagnostics of one linear solve.

    Attributes
    ----------
    solver : str
        "direct", "cg" or "amg" (the one actually used).
    residual : float
        Relative residual ||K x - b|| / ||b|| (0 if b = 0).
    iterations : int
        CG iterations (direct: back-solves with the factor, refinement included).
    seconds : float
        Wall time of the solve, preconditioner set-up included.
    setup_seconds : float
        Part of ``seconds`` spent factorising / building the preconditioner (0 when reused).
    n_unknowns : int
        Size of the reduced system (6 per free particle).
    backend : str
        What solved it: "pardiso" or "superlu" (direct), "cg" or "amg".
    """

    solver: str
    residual: float
    iterations: int
    seconds: float
    setup_seconds: float
    n_unknowns: int
    backend: str = ""


def contact_blocks(
    normal: np.ndarray,
    d_ij: np.ndarray,
    d_ji: np.ndarray,
    weight: np.ndarray,
    mu_n: float,
    mu_t: float,
    neck: tuple[np.ndarray, np.ndarray] | None = None,
    scale_i: np.ndarray | None = None,
    scale_j: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 6 x 6 blocks K_ii, K_jj, K_ij of every contact, each (m, 6, 6) (module docstring).

    ``neck``: (c_t, c_r), each (m,), the twisting and rolling coefficients of the finite-neck
    law (None: the point-contact law). ``scale_i``, ``scale_j``: (m, 6) scales of the unknowns
    of i and j, applied as diag(s_i) K_ii diag(s_i), diag(s_j) K_jj diag(s_j) and
    diag(s_i) K_ij diag(s_j) (None: ones). Built in one pass by a numba kernel
    (:mod:`voxsinter.sintering._lpr_kernels`).
    """
    e = np.ascontiguousarray(normal, dtype=np.float64)
    m = len(e)
    ct, cr = (np.zeros(m), np.zeros(m)) if neck is None else neck
    if scale_i is None or scale_j is None:
        ones = np.ones((m, 6))
        scale_i = ones if scale_i is None else scale_i
        scale_j = ones if scale_j is None else scale_j
    return contact_blocks_kernel(
        e,
        np.ascontiguousarray(d_ij, dtype=np.float64),
        np.ascontiguousarray(d_ji, dtype=np.float64),
        np.ascontiguousarray(weight, dtype=np.float64),
        float(mu_n),
        float(mu_t),
        np.ascontiguousarray(ct, dtype=np.float64),
        np.ascontiguousarray(cr, dtype=np.float64),
        np.ascontiguousarray(scale_i, dtype=np.float64),
        np.ascontiguousarray(scale_j, dtype=np.float64),
    )


def neck_coefficients(
    weight: np.ndarray, contact_radius: np.ndarray, mu_n: float, mu_t: float
) -> tuple[np.ndarray, np.ndarray]:
    """(c_t, c_r) of the finite-neck law: mu_t A a^2 / 2 and mu_n A a^2 / 4.

    With the area weight A = pi a^2 these are the disc's polar and second moments of area
    times the viscosities, mu_t pi a^4 / 2 and mu_n pi a^4 / 4 (docs/model.md §6); with unit
    weights the same moments per unit area.
    """
    wa2 = np.asarray(weight, dtype=np.float64) * np.asarray(contact_radius, dtype=np.float64) ** 2
    return 0.5 * mu_t * wa2, 0.25 * mu_n * wa2


def assemble(
    n: int,
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    d_ij: np.ndarray,
    d_ji: np.ndarray,
    weight: np.ndarray,
    v0: np.ndarray,
    *,
    mu_n: float,
    mu_t: float,
    free: np.ndarray,
    drag: float = 0.0,
    length: np.ndarray | None = None,
    neck: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[sp.bsr_matrix, np.ndarray, np.ndarray]:
    """Reduced stiffness K (BSR, 6 x 6 blocks) and right-hand side b over the free particles.

    Parameters
    ----------
    n : int
        Number of particles.
    i, j : (m,) int
        Contact pairs (i != j, each unordered pair at most once).
    normal : (m, 3) float
        Unit vectors e_ij.
    d_ij, d_ji : (m,) float
        Radical-plane distances from x_i and x_j.
    weight : (m,) float
        Contact weights A_ij (contact areas, or 1 for unweighted contacts; 0 switches a pair off).
    v0 : (m,) float
        Free sintering velocities V0_ij.
    mu_n, mu_t : float
        Normal and tangential viscosities.
    free : (n,) bool
        Particles whose 6 velocities are unknowns; the others are held at v = w = 0 (their rows
        and columns are dropped, their contacts still load the free partners).
    drag : float or (n,) float
        Rotational drag c added to the angular-velocity diagonal (c |w|^2 / 2 in Phi).
    length : (n,) float, optional
        Unknown scaling: with it the angular unknowns are w'_k = length_k w_k (velocity units),
        i.e. K is replaced by S K S and b by S b, S = diag(1, 1, 1, 1/L, 1/L, 1/L) per particle
        (the drag given is then the one on w'). It balances the units of v and w, so that the
        conditioning of K does not carry a spurious factor 1 / R^2.
    neck : (c_t, c_r), optional
        Twisting and rolling coefficients of the finite-neck law, each (m,)
        (:func:`neck_coefficients`); None for the point-contact law.

    Returns
    -------
    K : (6 f, 6 f) scipy.sparse.bsr_matrix
        Symmetric positive semi-definite (definite when the drag and the anchors remove every
        zero mode); f = free.sum().
    b : (6 f,) ndarray
    index : (n,) int64
        Row block of each particle in K, -1 for held particles.
    """
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    free = np.asarray(free, dtype=bool)
    index = np.full(n, -1, dtype=np.int64)
    nf = int(free.sum())
    index[free] = np.arange(nf)
    w = np.asarray(weight, dtype=np.float64)
    live = w > 0
    live &= free[i] | free[j]
    i, j = i[live], j[live]
    e = np.asarray(normal, dtype=np.float64)[live]
    dij = np.asarray(d_ij, dtype=np.float64)[live]
    dji = np.asarray(d_ji, dtype=np.float64)[live]
    w = w[live]
    v0 = np.asarray(v0, dtype=np.float64)[live]
    if neck is not None:
        neck = (np.asarray(neck[0])[live], np.asarray(neck[1])[live])
    si = sj = None
    if length is not None:
        sc = np.ones((n, 6))
        sc[:, 3:] = 1.0 / np.asarray(length, dtype=np.float64)[:, None]
        si, sj = sc[i], sc[j]
    kii, kjj, kij = contact_blocks(e, dij, dji, w, mu_n, mu_t, neck, si, sj)
    ri, rj = index[i], index[j]
    # diagonal blocks: sum over contacts, all 36 entries at once as one sparse product
    # (72 bincounts took 0.15 s at 10,000 particles)
    fi, fj = ri >= 0, rj >= 0
    rows = np.concatenate([ri[fi], rj[fj]])
    gather = sp.csr_matrix(
        (np.ones(len(rows)), (rows, np.arange(len(rows)))), shape=(nf, len(rows))
    )
    diag = gather @ np.concatenate([kii[fi], kjj[fj]]).reshape(-1, 36)
    diag = np.ascontiguousarray(diag).reshape(nf, 6, 6)
    drag = np.broadcast_to(np.asarray(drag, dtype=np.float64), (n,))[free]
    idx = np.arange(3, 6)
    diag[:, idx, idx] += drag[:, None]
    both = fi & fj
    kij = kij[both]
    brow = np.concatenate([np.arange(nf), ri[both], rj[both]])
    bcol = np.concatenate([np.arange(nf), rj[both], ri[both]])
    data = np.concatenate([diag, kij, kij.transpose(0, 2, 1)])
    order = np.lexsort((bcol, brow))
    indptr = np.zeros(nf + 1, dtype=np.int64)
    np.cumsum(np.bincount(brow, minlength=nf), out=indptr[1:])
    K = sp.bsr_matrix((data[order], bcol[order], indptr), shape=(6 * nf, 6 * nf))
    # right-hand side
    f = (w * mu_n * v0)[:, None] * e  # (m, 3)
    b = np.zeros((nf, 6))
    b[:, :3] = gather @ np.concatenate([f[fi], -f[fj]])
    return K, b.reshape(-1), index


def relative_velocity(
    u: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    d_ij: np.ndarray,
    d_ji: np.ndarray,
) -> np.ndarray:
    """(m, 3) dv = v_j - v_i - (d_ji w_j + d_ij w_i) x e_ij for velocities u (n, 6)."""
    v, w = u[:, :3], u[:, 3:]
    rot = d_ji[:, None] * w[j] + d_ij[:, None] * w[i]
    return v[j] - v[i] - np.cross(rot, normal)


def contact_forces(
    u: np.ndarray,
    i: np.ndarray,
    j: np.ndarray,
    normal: np.ndarray,
    d_ij: np.ndarray,
    d_ji: np.ndarray,
    weight: np.ndarray,
    v0: np.ndarray,
    *,
    mu_n: float,
    mu_t: float,
) -> np.ndarray:
    """(m, 3) forces F_ij = A [mu_n (dv_n + V0 e) + mu_t dv_t] on i from j (F_ji = -F_ij)."""
    dv = relative_velocity(u, i, j, normal, d_ij, d_ji)
    dvn = np.einsum("mk,mk->m", dv, normal)
    dvt = dv - dvn[:, None] * normal
    return weight[:, None] * (mu_n * (dvn + v0)[:, None] * normal + mu_t * dvt)


def rigid_modes(centers: np.ndarray, length: np.ndarray | None = None) -> np.ndarray:
    """(6 f, 6) rigid-body modes (3 translations, 3 rotations about the centroid) of particles.

    With ``length`` the angular parts are scaled like the unknowns of :func:`assemble`.
    """
    f = len(centers)
    x = centers - centers.mean(axis=0) if f else centers
    B = np.zeros((f, 6, 6))
    for a in range(3):
        B[:, a, a] = 1.0
        om = np.zeros(3)
        om[a] = 1.0
        B[:, :3, 3 + a] = np.cross(om, x)
        B[:, 3 + a, 3 + a] = 1.0 if length is None else length
    return B.reshape(6 * f, 6)


def embed_held(
    K: sp.bsr_matrix, b: np.ndarray, free: np.ndarray
) -> tuple[sp.bsr_matrix, np.ndarray]:
    """The free system K x = b inside one over all n particles: (K_n, b_n).

    Held particles get an identity block, scaled to the median diagonal entry of K, and a zero
    right-hand side, so their velocities are zero and the free ones solve K x = b exactly. The
    number of unknowns then stays 6 n while particles join or leave the contact network, and an
    AMG hierarchy can be kept across such changes (at 98,351 particles near green a change of the
    free set or of the Verlet list had forced a new hierarchy in 3 of the first 5 steps at
    max_move 0.05).

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> K = sp.bsr_matrix(2.0 * np.eye(6), blocksize=(6, 6))
    >>> Kn, bn = embed_held(K, np.ones(6), np.array([False, True]))
    >>> Kn.shape, bool(np.allclose(sp.linalg.spsolve(Kn.tocsc(), bn)[6:], 0.5))
    ((12, 12), True)
    """
    free = np.asarray(free, dtype=bool)
    n = len(free)
    idx = np.flatnonzero(free)
    held = np.flatnonzero(~free)
    Kb = K if isinstance(K, sp.bsr_matrix) and K.blocksize == (6, 6) else K.tobsr((6, 6))
    diag = K.diagonal()
    scale = float(np.median(diag)) if diag.size else 1.0
    # the free rows keep their blocks in order (idx is increasing), each held row gets one: a
    # single scatter into place (a lexsort of all blocks took 1.2 s at 98,351 particles)
    count = np.ones(n, dtype=np.int64)
    count[idx] = np.diff(Kb.indptr)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(count, out=indptr[1:])
    dest = np.repeat(indptr[idx] - Kb.indptr[:-1], count[idx]) + np.arange(Kb.indptr[-1])
    data = np.empty((int(indptr[-1]), 6, 6))
    cols = np.empty(int(indptr[-1]), dtype=np.int64)
    data[dest] = Kb.data
    cols[dest] = idx[Kb.indices]
    data[indptr[held]] = scale * np.eye(6)
    cols[indptr[held]] = held
    Kn = sp.bsr_matrix((data, cols, indptr), shape=(6 * n, 6 * n))
    bn = np.zeros(6 * n)
    bn.reshape(n, 6)[idx] = b.reshape(-1, 6)
    return Kn, bn


def block_jacobi(K: sp.bsr_matrix) -> sp.bsr_matrix:
    """Block-diagonal inverse of the 6 x 6 diagonal blocks of K (BSR)."""
    nb = K.shape[0] // 6
    diag = np.zeros((nb, 6, 6))
    rows = np.repeat(np.arange(nb), np.diff(K.indptr))
    on = K.indices == rows
    diag[rows[on]] = K.data[on]
    # pinv-like safety: blocks are SPD once the drag is in; fall back to a tiny shift otherwise
    scale = np.maximum(np.abs(np.trace(diag, axis1=1, axis2=2)) / 6.0, np.finfo(float).tiny)
    try:
        inv = np.linalg.inv(diag)
    except np.linalg.LinAlgError:
        inv = np.linalg.inv(diag + 1e-14 * scale[:, None, None] * np.eye(6))
    return sp.bsr_matrix((inv, np.arange(nb), np.arange(nb + 1)), shape=K.shape)


def pardiso_available() -> bool:
    """Whether MKL PARDISO (optional package ``pypardiso``, extra ``voxsinter[fast]``) is here."""
    return importlib.util.find_spec("pypardiso") is not None


class Factor:
    """A direct factorisation of the symmetric positive definite K, with ``solve(r)``.

    ``backend="pardiso"``: MKL PARDISO through pypardiso, a supernodal Cholesky of the upper
    triangle with METIS ordering (measured 20-30x faster than SuperLU at 10,000 particles,
    benchmarks/bench_lpr.py). ``backend="superlu"``: scipy's SuperLU with the MMD ordering of
    A^T + A and symmetric mode (no extra dependency).
    """

    __slots__ = ("_A", "_lu", "_pardiso", "backend")

    def __init__(self, K: sp.spmatrix, backend: str) -> None:
        self.backend = backend
        self._pardiso = None
        self._lu = None
        if backend == "pardiso":
            import pypardiso

            A = sp.triu(K.tocsr(), format="csr")
            A.sort_indices()
            s = pypardiso.PyPardisoSolver(mtype=2)  # real symmetric positive definite
            # MKL defaults (METIS ordering, no scaling or matching for SPD) except iparm(37):
            # K is made of dense 6 x 6 blocks and the variable-block (VBSR) kernels factor it
            # 30% faster (0.65 s against 0.95 s at 10,000 particles)
            for k, v in ((1, 1), (2, 2), (10, 8), (11, 0), (13, 0), (21, 1), (37, -80)):
                s.set_iparm(k, v)
            # pypardiso looks for libmkl_rt (0.5 s of find_library and glob) at every
            # construction unless told where it is
            os.environ.setdefault("PYPARDISO_MKL_RT", s.libmkl._name)
            try:
                s.factorize(A)
            except pypardiso.pardiso_wrapper.PyPardisoError as exc:  # e.g. -4: zero pivot
                s.free_memory(everything=True)
                raise np.linalg.LinAlgError(f"PARDISO factorisation failed: {exc}") from exc
            self._pardiso, self._A = s, A
        elif backend == "superlu":
            self._lu = spla.splu(
                K.tocsc(),
                permc_spec="MMD_AT_PLUS_A",
                diag_pivot_thresh=0.0,
                options={"SymmetricMode": True},
            )
        else:
            raise ValueError(f"direct backend must be 'pardiso' or 'superlu'; got {backend!r}")

    def solve(self, r: np.ndarray) -> np.ndarray:
        if self._pardiso is not None:
            return self._pardiso.solve(self._A, np.asarray(r, dtype=np.float64))
        # factorised in __init__ unless pardiso is used (None only after free())
        return cast("spla.SuperLU", self._lu).solve(r)

    def free(self) -> None:
        """Release the factor (PARDISO keeps it in MKL's memory until told)."""
        if self._pardiso is not None:
            self._pardiso.free_memory(everything=True)
            self._pardiso = None
        self._lu = None

    def __del__(self):
        try:
            self.free()
        except Exception:  # interpreter shutdown: MKL may already be gone
            pass


class SolverCache:
    """What one solve leaves for the next: the AMG hierarchy, kept between time steps.

    It is reused as the preconditioner while the unknowns stay the same (``key``; the LPR run
    solves over all particles, :func:`embed_held`), no solve takes more than twice the
    iterations of its first plus 5, and the excess iterations summed since the build stay
    within twice those of the first solve (``excess``). ``source`` is what the caller needs to
    build the same hierarchy again (the LPR run keeps the centres, radii and listed pairs it was
    built from, so that a resumed run continues bit for bit). (A factor of an earlier step's K is
    no such help for the point-contact law: along its near-mechanisms, whose stiffness is close
    to the tiny rotational drag, the change of K between steps dominates, and CG preconditioned
    by the old factor needed 20-40 iterations to gain 3 decades at 10,000 particles, more than a
    new factor.)
    """

    __slots__ = ("built", "excess", "iters0", "key", "ml", "source")

    def __init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self.ml: Any = None
        self.key: tuple[Any, ...] | None = None
        self.iters0: int | None = None
        self.excess = 0
        self.source: tuple[np.ndarray, ...] | None = None
        self.built = False


def _cg(K, b, x0, M, atol, maxiter):
    count = [0]

    def cb(_xk):
        count[0] += 1

    x, _ = spla.cg(K, b, x0=x0, rtol=0.0, atol=atol, maxiter=maxiter, M=M, callback=cb)
    return x, count[0]


def _residual(K, x, b, bnorm):
    return float(np.linalg.norm(b - K @ x) / bnorm)


# "direct" takes PARDISO from this many unknowns: below it SuperLU is as fast (and exact to
# rounding along the mechanisms of small networks, where PARDISO's Cholesky leaves the
# kappa * eps ~ 1e-8 the drag allows), and PARDISO's first call costs ~1.5 s of loading MKL
_PARDISO_MIN_UNKNOWNS = 6 * 300


def direct_backend(solver: str, n_unknowns: int = _PARDISO_MIN_UNKNOWNS) -> str:
    """The factorisation behind a solver name: "pardiso" or "superlu".

    "direct" means PARDISO when pypardiso is installed and the system has at least 1,800
    unknowns (300 free particles), else SuperLU.
    """
    if solver == "direct":
        if pardiso_available() and n_unknowns >= _PARDISO_MIN_UNKNOWNS:
            return "pardiso"
        return "superlu"
    if solver == "pardiso" and not pardiso_available():
        raise ValueError(
            "solver='pardiso' needs the optional package pypardiso "
            "(pip install 'voxsinter[fast]'); use solver='direct' or 'superlu'"
        )
    return solver


def solve(
    K: sp.spmatrix,
    b: np.ndarray,
    *,
    solver: str = "direct",
    tol: float = 1e-10,
    x0: np.ndarray | None = None,
    centers: np.ndarray | None = None,
    cache: SolverCache | None = None,
    maxiter: int | None = None,
    length: np.ndarray | None = None,
    key: object = None,
    max_outer: int = 200,
    vtol: float = 1e-8,
    moving: np.ndarray | None = None,
) -> tuple[np.ndarray, SolveInfo]:
    """Solve the SPD system K x = b to a relative residual ``tol``.

    Parameters
    ----------
    K : (N, N) BSR matrix (6 x 6 blocks)
        Symmetric positive definite (the rotational drag is in).
    b : (N,) ndarray
    solver : {"direct", "pardiso", "superlu", "cg", "amg"}
        "direct": PARDISO if installed (from 300 free particles, :func:`direct_backend`), else
        SuperLU; "pardiso" or "superlu" to choose, each followed by iterative refinement.
        "cg": conjugate gradients with the block-Jacobi (6 x 6) preconditioner. "amg": CG
        preconditioned by one V-cycle of pyamg smoothed aggregation on 6 x 6 blocks, with the
        6 rigid-body modes of the particles as near-null space and ``coarse_solver="splu"``.
    tol : float
        Required relative residual ||K x - b|| / ||b||.
    x0 : (N,) ndarray, optional
        Start (warm start from the previous step). Without one, "amg" starts from the best
        uniform contraction plus translation (``contraction_start`` of the AMG module).
    centers : (N / 6, 3) ndarray
        Particle centres (rigid-body modes for AMG).
    cache : SolverCache, optional
        Keeps the AMG hierarchy for the next solve.
    length : (N / 6,) ndarray, optional
        The unknown scaling used in :func:`assemble` (for the rigid-body modes).
    key : hashable, optional
        Identifies the unknowns (which particles are free); a cached hierarchy is reused only
        under the same key.
    max_outer : int
        Most CG restarts of the block-Jacobi CG solver.
    vtol : float
        "amg": the estimated error of the translational velocities must also be at most
        ``vtol`` times the largest speed (:mod:`voxsinter.sintering._lpr_solve_amg`).
    moving : (N / 6,) bool ndarray, optional
        "amg": the particles that move (default all; the LPR run's held particles, fixed by
        identity rows, do not). Without ``x0`` the contraction start moves them; with ``x0``
        those whose start is all zero (they joined the network this step) are solved for
        locally first (``patch_start`` of the AMG module).

    Returns
    -------
    x : (N,) ndarray
    info : SolveInfo

    Raises
    ------
    LPRSolveError
        Residual above ``tol`` or a non-finite solution.
    """
    N = K.shape[0]
    t0 = time.perf_counter()
    bnorm = float(np.linalg.norm(b))
    backend = direct_backend(solver, N) if solver in ("direct", "pardiso", "superlu") else solver
    name = "direct" if backend in ("pardiso", "superlu") else solver
    if N == 0 or bnorm == 0.0:
        return np.zeros(N), SolveInfo(name, 0.0, 0, time.perf_counter() - t0, 0.0, N, backend)
    if maxiter is None:
        maxiter = max(1000, min(N, 20000))
    x = np.zeros(N) if x0 is None else np.array(x0, dtype=np.float64)
    cold = x0 is None or not np.all(np.isfinite(x))
    if cold:
        x = np.zeros(N)
    key = (N, key)
    setup = 0.0
    its = 0
    atol = 0.25 * tol * bnorm
    with np.errstate(all="ignore"):
        Kc = K.tocsr()
        if backend in ("pardiso", "superlu"):
            x, its, setup, backend = _solve_direct(Kc, b, backend, tol, bnorm)
        else:
            if backend == "cg":
                Minv = block_jacobi(K)
                setup = time.perf_counter() - t0
                for _ in range(max_outer):
                    r = b - Kc @ x
                    res = float(np.linalg.norm(r) / bnorm)
                    if not np.isfinite(res) or res <= tol:
                        break
                    y, k = _cg(Kc, r, None, Minv, atol, maxiter)
                    its += k
                    x = x + y
            elif backend == "amg":
                if cold and centers is not None:
                    x = contraction_start(Kc, b, np.asarray(centers, dtype=np.float64), moving)
                elif moving is not None:
                    x = patch_start(Kc, b, x, moving)
                x, its, setup = _solve_amg(
                    K, Kc, b, x, centers, length, cache, key, tol, vtol, min(maxiter, 200), cold
                )
            else:
                raise ValueError(
                    f"solver must be 'direct', 'pardiso', 'superlu', 'cg' or 'amg'; got {solver!r}"
                )
        res = _residual(Kc, x, b, bnorm)
    elapsed = time.perf_counter() - t0
    if not np.isfinite(res) or not np.all(np.isfinite(x)):
        raise LPRSolveError(f"LPR {name} solve returned non-finite velocities", solver=name)
    if res > tol:
        raise LPRSolveError(
            f"LPR {name} ({backend}) solve reached relative residual {res:.3g} > tol={tol:g} "
            f"after {its} iteration(s); try solver='direct', a larger tol or check the compact",
            residual=res,
            solver=name,
        )
    return x, SolveInfo(name, res, its, elapsed, setup, N, backend)


def _solve_direct(K, b, backend, tol, bnorm):
    """Factor, solve and refine (one or two steps reach the rounding level).

    Returns x, back-solves, the factorisation seconds and the backend used (SuperLU stands in
    when PARDISO refuses the matrix, which it does only if K is not numerically definite).
    """
    t0 = time.perf_counter()
    try:
        fac = Factor(K, backend)
    except np.linalg.LinAlgError:
        if backend != "pardiso":
            raise
        fac = Factor(K, backend := "superlu")
    setup = time.perf_counter() - t0
    x = fac.solve(b)
    # one refinement step always: without it a 4-step strain run left the uniform
    # contraction by 1e-11 (the error along near-mechanisms, not seen in the residual)
    x = x + fac.solve(b - K @ x)
    its = 2
    for _ in range(2):
        r = b - K @ x
        if float(np.linalg.norm(r)) <= 0.25e-3 * tol * bnorm:
            break
        x = x + fac.solve(r)
        its += 1
    fac.free()
    return x, its, setup, backend


def _solve_amg(K, Kc, b, x, centers, length, cache, key, tol, vtol, maxiter, cold=False):
    """AMG-CG with hierarchy reuse: (x, iterations, setup seconds); a failure with a reused
    hierarchy is retried once with a new one before it raises. A cold solve (no warm start)
    does not set the iterations the reuse rules compare with: the next, warm one does."""
    cache = SolverCache() if cache is None else cache
    setup = 0.0
    for attempt in range(2):
        reused = cache.ml is not None and cache.key == key
        cache.built = False
        if not reused:
            t0 = time.perf_counter()
            B = rigid_modes(np.asarray(centers, dtype=np.float64), length)
            cache.clear()
            cache.ml, cache.key, cache.built = amg_hierarchy(K, B), key, True
            setup += time.perf_counter() - t0
        else:
            t0 = time.perf_counter()
            refresh_hierarchy(cache.ml, K)
            setup += time.perf_counter() - t0
        M = cache.ml.aspreconditioner(cycle="V")
        try:
            x1, its, _ = neck_pcg(Kc, b, M, x0=x, tol=tol, vtol=vtol, maxiter=maxiter)
        except LPRSolveError:
            cache.ml = None
            if not reused or attempt:
                raise
            continue
        if cold:
            return x1, its, setup
        if cache.iters0 is None:
            cache.iters0 = max(its, 1)
        else:
            # a kept hierarchy costs iterations as the contacts change; a new one costs a
            # set-up, about 2 first solves' worth of iterations when this rule was set (1.3 s
            # against 11 x 0.11 s at 9,590 particles, 17 s against 13 x 0.7 s at 98,351; with
            # the block-smoothed prolongators about one, 8-13 s at 98,351, not re-tuned since):
            # rebuild once the excess iterations since the build reach that, or one solve takes
            # more than twice plus 5
            cache.excess += max(0, its - cache.iters0)
            if its > 2 * cache.iters0 + 5 or cache.excess > 2 * cache.iters0:
                cache.ml = None  # stale hierarchy: rebuild on the next solve
        return x1, its, setup
    raise AssertionError("unreachable")  # pragma: no cover
