"""The iterative solve of the finite-neck LPR system (docs/model.md §6): AMG-preconditioned CG.

Private helper of :mod:`voxsinter.sintering._lpr_assembly`. With the neck moments every contact
resists rolling and twisting, K has no near-mechanisms left (only the anchored rigid-body modes
of each cluster) and CG preconditioned by one V-cycle of smoothed aggregation converges in tens
of iterations. The pieces:

* **Near-null space.** pyamg's smoothed aggregation on 6 x 6 blocks with the six rigid-body
  modes of the particles as the candidate vectors B: the three translations and the three
  rotations, v_k = omega x (x_k - x_c), w_k = omega (per particle 6 dofs, the angular ones in
  the scaled unknowns R_k w_k).
* **Warm start** from the previous step's velocities. The first step has none: it starts from
  the best uniform contraction plus translation (:func:`contraction_start`), which is what
  sintering mostly is (measured at 10,000 particles, green compact: relative residual 3.6e-4 at
  the start, 34 iterations against 52 from zero). A particle that joins the network in this
  step has no previous velocity; its start is made by a local solve (:func:`patch_start`).
* **Reuse.** The hierarchy is kept (:class:`~voxsinter.sintering._lpr_assembly.SolverCache`)
  while the unknowns stay the same (the LPR run solves over all particles), no solve takes more
  than twice the iterations of its first warm one plus 5, and the excess iterations summed
  since the build stay within twice those; otherwise it is rebuilt for the next solve. A kept
  hierarchy takes the current K as its finest operator (:func:`refresh_hierarchy`).
* **Stopping rule on the translations.** CG stops when the relative residual is at most ``tol``
  *and* the estimated error of the translational velocities is at most ``vtol`` times the
  largest speed: the error is estimated as the change of the translations over the last five
  iterations, |x_k - x_(k-5)|_inf. The residual alone is not enough: the residual of a system
  whose smallest modes are stiff only through the rolling moments says little about the
  translations. Measured against PARDISO on neck systems of 9,590 and 98,351 particles (the
  warm-started solve of a step near green), the true translation error stays below the
  estimate wherever the estimate is at or above 1e-5 of the largest speed; below that, CG
  passes through plateaus in which the change over five iterations can understate the error
  by up to 2 times. (The earlier estimate, |dx_k| rho / (1 - rho) from the last update, missed
  by 3-8 times on those plateaus.)
* **Giving up early.** Every 10 iterations from the 20th, the pace of the last 10 (the
  contraction of the residual) predicts the iterations still needed; if they would take the
  solve past ``maxiter`` it stops at once. A solve that does not meet both rules within
  ``maxiter`` iterations raises
  :class:`~voxsinter.core.errors.LPRSolveError`; the caller retries with a new hierarchy and then
  falls back to the direct solver with a warning.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from voxsinter.core.errors import LPRSolveError

__all__ = ["amg_hierarchy", "contraction_start", "neck_pcg", "patch_start", "refresh_hierarchy"]

# the translation error is estimated from the change of the translations over this many
# iterations (module docstring)
_WINDOW = 5
# One forward block Gauss-Seidel sweep before the coarse correction and one backward after it:
# the V-cycle stays symmetric (the post-smoother is the adjoint of the pre-smoother), so CG may
# use it, at half the sweeps of pyamg's default symmetric sweeps on both sides. Measured at
# 98,351 particles on the warm-started system of a step near green: 0.71 s against 1.00 s per
# V-cycle, 13 iterations against 12 to the translation tolerance 1e-5.
_PRE = ("block_gauss_seidel", {"sweep": "forward"})
_POST = ("block_gauss_seidel", {"sweep": "backward"})


def amg_hierarchy(K: sp.bsr_matrix, B: np.ndarray):
    """A pyamg smoothed-aggregation hierarchy of K with near-null space B (6 columns).

    Two departures from pyamg's defaults, both measured on the warm-started neck system of a
    step near green at 98,351 particles (load about 3): the prolongators are smoothed by
    Jacobi with the inverse 6 x 6 block diagonal (``weighting="block"``) instead of the scalar
    diagonal, and B is used as given (``improve_candidates=None``: pyamg's default smooths it by
    4 sweeps first, but B is already the rigid-body modes). The set-up took 12.9 s against
    27.5 s, and CG met tol 1e-8 in 23 iterations where the default hierarchy stalled at a
    residual of 1.5e-8 (26 iterations to 3e-8); on two later steps 12 and 8 iterations against
    13 and 8, and with the hierarchy kept from the first, 12 and 10 against 12 and 15.

    pyamg estimates spectral radii from a start drawn from numpy's global random state; it is
    seeded here (and restored afterwards), so that the same K always gives the same hierarchy.
    """
    import pyamg

    state = np.random.get_state()  # noqa: NPY002 (pyamg draws from the legacy global state)
    np.random.seed(20251219)  # noqa: NPY002
    try:
        return pyamg.smoothed_aggregation_solver(
            K,
            B=B,
            symmetry="hermitian",
            coarse_solver="splu",
            max_coarse=600,
            strength=("symmetric", {"theta": 0.0}),
            smooth=("jacobi", {"omega": 4.0 / 3.0, "weighting": "block"}),
            improve_candidates=None,
            presmoother=_PRE,
            postsmoother=_POST,
        )
    finally:
        np.random.set_state(state)  # noqa: NPY002


def contraction_start(
    K: sp.spmatrix, b: np.ndarray, centers: np.ndarray, moving: np.ndarray | None = None
) -> np.ndarray:
    """The Galerkin start on a uniform contraction and the three translations.

    The subspace U holds, per particle, v_k = x_k - x_c (x_c the centroid of the moving
    particles) and the three unit translations, no spin, and nothing on particles that are not
    ``moving`` (default: all move); the start is U c with (U^T K U) c = U^T b, the point of the
    subspace closest to the solution in the energy norm, so never farther from it than zero is.
    A subspace that K does not resolve (a singular 4 x 4 system) gives the zero start.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> x = np.array([[0.0, 0, 0], [1, 0, 0], [0, 2, 0]])
    >>> v = -0.1 * (x - x.mean(axis=0)) + [0.3, 0, 0]  # a contraction and a translation
    >>> want = np.c_[v, np.zeros((3, 3))].ravel()
    >>> K = sp.diags(np.linspace(1.0, 2.0, 18)).tocsr()
    >>> bool(np.allclose(contraction_start(K, K @ want, x), want))
    True
    """
    f = len(centers)
    on = np.ones(f, dtype=bool) if moving is None else np.asarray(moving, dtype=bool)
    modes = np.zeros((f, 6, 4))
    if on.any():
        modes[on, :3, 0] = centers[on] - centers[on].mean(axis=0)
    for a in range(3):
        modes[on, a, 1 + a] = 1.0
    U = modes.reshape(6 * f, 4)
    KU = np.column_stack([K @ U[:, k] for k in range(4)])
    G = U.T @ KU
    try:
        c = np.linalg.solve(G, U.T @ b)
    except np.linalg.LinAlgError:
        return np.zeros(6 * f)
    x = U @ c
    return x if np.all(np.isfinite(x)) else np.zeros(6 * f)


def patch_start(K: sp.csr_matrix, b: np.ndarray, x: np.ndarray, moving: np.ndarray) -> np.ndarray:
    """The warm start with the particles that have none solved for locally.

    A particle that joins the network (``moving`` now, held in the step before) starts at zero
    velocity, and its true velocity is often the largest of the step: measured at 98,351
    particles (max_move 0.01, the first 9 steps from green), each of the three steps in which one
    particle joined started at a relative residual of 2e-3 to 2e-2, all of it on that particle
    and its neighbours, against 2.4e-6 to 2.8e-6 on the other steps, and took 34-46 iterations
    against 9-18. Here the joined particles and their neighbours in K (the patch P) take
    x_P + K_PP^-1 (b - K x)_P, with the rest of the start kept: a block Gauss-Seidel step on P,
    so the residual on P becomes zero and the energy-norm error never grows. On that 98,351
    system the start's residual fell to 2.4e-6 (4 particles in P). Held particles (identity
    rows, b = 0, no coupling) start at zero, their exact velocity.

    Parameters
    ----------
    K : (6 n, 6 n) sparse SPD matrix (CSR)
    b : (6 n,) ndarray
    x : (6 n,) ndarray
        The warm start; a moving particle whose six entries are all zero has none.
    moving : (n,) bool ndarray

    Returns
    -------
    (6 n,) ndarray: ``x`` itself when no moving particle lacks a start and no held one has one,
    else a corrected copy (held particles at zero).
    """
    moving = np.asarray(moving, dtype=bool)
    xb = x.reshape(-1, 6)
    started = np.any(xb != 0.0, axis=1)
    if np.any(started & ~moving):
        # a particle held now (it left the network, or anchors its cluster) starts at its last
        # velocity; its rows are the identity with b = 0, so zero is its exact value
        x = np.where(np.repeat(moving, 6), x, 0.0)
    joined = np.flatnonzero(moving & ~started)
    if joined.size == 0:
        return x
    rows = (6 * joined[:, None] + np.arange(6)).ravel()
    sub = K[rows]
    patch = np.union1d(joined, sub.indices // 6)
    idx = (6 * patch[:, None] + np.arange(6)).ravel()
    K_rows = K[idx]
    r = b[idx] - K_rows @ x
    try:
        dx = spla.splu(K_rows[:, idx].tocsc()).solve(r)
    except RuntimeError:  # singular patch (cannot happen for an SPD K): keep the start
        return x
    if not np.all(np.isfinite(dx)):
        return x
    out = np.array(x, dtype=np.float64)
    out[idx] += dx
    return out


def refresh_hierarchy(ml, K: sp.bsr_matrix) -> None:
    """Put the current K into a hierarchy built for an earlier one, as its finest operator.

    The aggregates, prolongators and coarse operators (the expensive part of the set-up) stay;
    the finest level's operator and the smoothers are K's. Measured at 10,000 particles over
    three steps of max_move 0.01 (benchmarks/bench_lpr_neck.py's compact): 20-27 iterations,
    as many as with every Galerkin operator R A P made again (17-25, at 2.3 s a refresh), where
    the stale hierarchy needed 21-37 and let the translation error estimate miss by 10x.
    """
    from pyamg.relaxation.smoothing import change_smoothers

    ml.levels[0].A = K
    change_smoothers(ml, _PRE, _POST)


def neck_pcg(
    K: sp.spmatrix,
    b: np.ndarray,
    M,
    *,
    x0: np.ndarray | None,
    tol: float,
    vtol: float,
    maxiter: int,
) -> tuple[np.ndarray, int, float]:
    """Preconditioned CG with the residual and translation stopping rule (module docstring).

    Parameters
    ----------
    K : (6 f, 6 f) sparse SPD matrix
    b : (6 f,) ndarray
    M : callable or LinearOperator
        The preconditioner, r -> M r.
    x0 : (6 f,) ndarray or None
        Start.
    tol : float
        Relative residual required.
    vtol : float
        Estimated translation error required, relative to the largest translational speed.
    maxiter : int
        Most iterations.

    Returns
    -------
    x : ndarray
    iterations : int
    residual : float
        The true relative residual ||b - K x|| / ||b|| at the end.

    Raises
    ------
    LPRSolveError
        Not converged within ``maxiter`` iterations, breakdown or non-finite values.

    Examples
    --------
    >>> import numpy as np, scipy.sparse as sp
    >>> K = sp.diags(np.arange(1.0, 13.0)).tocsr()
    >>> x, its, res = neck_pcg(K, np.ones(12), lambda r: r, x0=None, tol=1e-12, vtol=1e-12,
    ...                        maxiter=50)
    >>> bool(np.allclose(x, 1 / np.arange(1.0, 13.0))), bool(res < 1e-12)
    (True, True)
    """
    Mv = M.matvec if hasattr(M, "matvec") else M
    bnorm = float(np.linalg.norm(b))
    x = np.zeros_like(b) if x0 is None else np.array(x0, dtype=np.float64)
    if bnorm == 0.0:
        return np.zeros_like(b), 0, 0.0
    r = b - K @ x
    z = np.asarray(Mv(r)).ravel()
    p = z.copy()
    rz = float(r @ z)
    steps: deque[np.ndarray] = deque(maxlen=_WINDOW)  # the last updates of the translations
    rhist: list[float] = [float(np.linalg.norm(r)) / bnorm]
    slow = None
    its = 0
    with np.errstate(all="ignore"):
        for its in range(1, maxiter + 1):
            q = K @ p
            pq = float(p @ q)
            if not (np.isfinite(pq) and pq > 0.0):
                break
            alpha = rz / pq
            dx = alpha * p
            x += dx
            r -= alpha * q
            res = float(np.linalg.norm(r)) / bnorm
            if not np.isfinite(res):
                break
            steps.append(dx.reshape(-1, 6)[:, :3].copy())
            rhist.append(res)
            if its >= 20 and its % 10 == 0 and res > tol:
                # the pace of the last 10 iterations: give up at once if it cannot reach tol
                rho = (res / rhist[-11]) ** 0.1 if rhist[-11] > 0 else 1.0
                need = math.log(tol / res) / math.log(rho) if rho < 1.0 else math.inf
                if its + need > maxiter:
                    slow = need
                    break
            if res <= tol and len(steps) == _WINDOW:
                est = float(np.max(np.abs(sum(steps))))
                speed = float(np.max(np.abs(x.reshape(-1, 6)[:, :3])))
                if est <= vtol * speed:
                    true = float(np.linalg.norm(b - K @ x)) / bnorm
                    if true <= tol:
                        return x, its, true
                    r = b - K @ x  # drifted recursive residual: restart from the true one
                    z = np.asarray(Mv(r)).ravel()
                    p = z.copy()
                    rz = float(r @ z)
                    steps.clear()
                    continue
            z = np.asarray(Mv(r)).ravel()
            rz_new = float(r @ z)
            p = z + (rz_new / rz) * p
            rz = rz_new
    true = float(np.linalg.norm(b - K @ x)) / bnorm
    why = f"within {its} iteration(s)"
    if slow is not None:
        why = (
            f"within {maxiter} iterations: after {its} its pace needs about "
            f"{min(slow, 1e9):.3g} more"
        )
    raise LPRSolveError(
        f"LPR AMG-CG solve of the neck model did not meet tol={tol:g} (residual {true:.3g}) "
        f"and the translation tolerance vtol={vtol:g} {why}",
        residual=true,
        solver="amg",
    )
