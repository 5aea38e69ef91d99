"""Local Particle Rearrangement (LPR): viscous contact mechanics of a sintering compact.

docs/model.md §6. Every particle i has a linear velocity v_i and an angular velocity w_i. At
every contact the force is linear in the relative velocity of the contact centre; the velocities
minimise the dissipation

    Phi = 1/2 sum_contacts A_ij [mu_n (dv.e_ij + V0_ij)^2 + mu_t |dv_t|^2],
    dv = v_j - v_i - (d_ji w_j + d_ij w_i) x e_ij,

a sparse symmetric positive semi-definite system K u = b of size 6n, assembled from one 12 x 12
block per contact (:mod:`voxsinter.sintering._lpr_assembly`). With ``contact_law="neck"`` every
contact also resists rolling and twisting, 1/2 dw^T C dw per contact with dw = w_j - w_i,
C = c_t e e^T + c_r (I - e e^T), c_t = mu_t A a^2 / 2, c_r = mu_n A a^2 / 4 (the point law
integrated over the contact disc, docs/model.md §6). K u = b is solved by a direct sparse
factorisation (MKL PARDISO when the optional pypardiso is installed, else SuperLU) or, for the
neck law, by CG preconditioned with smoothed-aggregation AMG
(:mod:`voxsinter.sintering._lpr_solve_amg`) or block-Jacobi CG. The compact is then moved
explicitly, x_i += v_i dt.

Choices made here (docs/model.md leaves them open)
---------------------------------------------
* Default ``v0="size"``: V0_ij = rate (R_i + R_j) / 2. The model has no length scale, so the
  approach speed should scale with the particles: "size" gives small and large pairs the same
  relative (strain-like) approach rate, as "strain" (V0 = rate CDIST) does, but it does not slow
  down as centres approach; and "strain" is special: it is exactly a uniform contraction, i.e.
  no rearrangement at all (see :func:`lpr_velocities`), which would make LPR trivial.
* Which pairs are contacts: pairs with a proper contact disc (|R_i - R_j| < CDIST < R_i + R_j).
  With ``contact_weight="area"`` the weight is A_ij = pi a_ij^2 (tangent pairs weigh 0 and are
  switched off); with ``contact_weight="none"`` every proper contact weighs 1. A ball wholly
  inside another has no contact disc and no contact.
* Boundary conditions: the particle nearest the RVE centre is held at v = w = 0; every other
  connected cluster (connected by contacts of positive weight) is held at its own particle
  nearest the RVE centre; isolated particles do not move. This removes every rigid-body mode.
* Remaining zero modes are mechanisms of rolling and spinning (a particle with a single contact
  may spin about its normal and roll around its partner; a straight chain spins about its axis).
  Every such mode has a non-zero angular velocity (with the anchors, w = 0 everywhere forces
  v = 0), so a tiny rotational drag 1/2 sum c_i |w_i|^2 added to Phi makes the system positive
  definite: c_i = ``spin_drag`` * min(mu_n, mu_t) * median(A) * R_i^2, ``spin_drag`` = 1e-8 by
  default (relative to the softest contact scale; the angular unknowns are solved as R_i w_i,
  which balances the units of v and w). The drag is part of the solved system: undriven
  mechanisms stay at rest, forces balance exactly, and the moment balance of particle i reads
  sum_j d_ij e_ij x F_ij = c_i w_i, a drag moment of about ``spin_drag`` times the contact
  moment scale. Contact forces are unique; along the mechanisms the solution is resolved only to
  about eps / spin_drag (direct) or tol / spin_drag (iterative solvers).

The run stops when V_V^S in the RVE reaches ``until_vv``, after ``max_steps`` steps, when nothing
moves any more, or when the outer surface of the compact comes within one mean particle radius
of the RVE, where the RVE would begin to take in the looser surface layer. The outer surface on
each of the six sides is the 1% quantile of the spheres' extents on that side (x_i - R_i on the
low sides, x_i + R_i on the high ones): a few isolated particles left behind, or protruding ones,
do not hold it out as the bounding box would. In the agglomerated 5,000-sphere run of
benchmarks/bench_lpr_paths.py the V_V^S of the RVE [0.2, 1.2]^3 peaked at this margin and then
fell from 0.909 to 0.82 while a window 0.2 further in went on densifying. A
:class:`LPRBoundaryWarning` is issued first, halfway from the green margin to the stop. The check
is active only when the green compact's surface is more than one mean radius from the RVE.
"""

from __future__ import annotations

import math
import os
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components

from voxsinter.core import checkpoint as ckpt
from voxsinter.core import defaults
from voxsinter.core.compact import Compact
from voxsinter.core.contacts import find_contacts
from voxsinter.core.errors import LPRBoundaryWarning, LPRSolveError, LPRSolverWarning
from voxsinter.core.geometry import own_volumes, pair_geometry
from voxsinter.core.measures import Measures
from voxsinter.core.validation import as_float, as_int, as_rng, choice
from voxsinter.measure.spheres.sampling import sphere_measures
from voxsinter.sintering import checkpoint as _ck
from voxsinter.sintering._lpr_assembly import (
    SolveInfo,
    SolverCache,
    assemble,
    contact_forces,
    direct_backend,
    embed_held,
    neck_coefficients,
    relative_velocity,
    rigid_modes,
    solve,
)
from voxsinter.sintering._lpr_solve_amg import amg_hierarchy
from voxsinter.sintering.checkpoint import CHECKPOINT_FORMAT, CHECKPOINT_VERSION

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "LPRBoundaryWarning",
    "LPRRun",
    "LPRSolveError",
    "LPRState",
    "LPRVelocities",
    "lpr_velocities",
    "sinter_lpr",
]

# "auto" solver: always direct for the point-contact law (its iterative solves do not converge);
# for the neck law AMG-CG from this many free particles (benchmarks/bench_lpr_neck.py, one thread
# each: AMG-CG 0.55 / 1.12 / 1.44 s a step against PARDISO 0.42 / 1.29 / 3.82 s at 1,876 / 4,759
# / 9,590 particles; PARDISO's factorisation uses both cores of a quiet machine, AMG-CG one)
_NECK_AMG_MIN = 10_000
# the AMG-CG solve of the neck law: translation tolerance (relative to the largest speed) and
# the residual tolerance when none is given. 1e-5 of the largest speed moves a particle by at
# most 1e-5 max_move R per step more than the direct solve would; measured against PARDISO
# (docs/model.md §6): 1.3e-6 at 9,590 particles in 11 iterations, where 1e-7 took 26
_VTOL = 1e-5
_ITER_TOL = 1e-8
_SOLVERS = ("auto", "direct", "pardiso", "superlu", "cg", "amg")
_CONTACT_LAWS = ("point", "neck")
_V0_NAMES = ("constant", "size", "strain")
_SPHERE_METHODS = ("exact", "qmc", "mc")


# The compact's outer surface on each side: this quantile of the spheres' extents on that side.
_SURFACE_QUANTILE = 0.01

#: A free sintering velocity given as a function: V0(R_i, R_j, CDIST) -> (m,) array, one per
#: contact.
V0Function = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, slots=True)
class LPRVelocities:
    """One LPR equilibrium solve.

    Attributes
    ----------
    velocities : (n, 6) ndarray
        (v_x, v_y, v_z, w_x, w_y, w_z) of every particle (zeros for held particles).
    held : (n,) ndarray of bool
        Particles held at rest (the fixed particle, one anchor per floating cluster, isolated).
    fixed : int
        The particle nearest the RVE centre.
    i, j : (m,) ndarray of int64
        Active contacts (positive weight), i < j.
    forces : (m, 3) ndarray
        Contact forces F_ij on i from j, F_ij = A [mu_n (dv_n + V0 e) + mu_t dv_t].
    normal : (m, 3) ndarray
        e_ij of the active contacts.
    d_ij, d_ji, weight, v0 : (m,) ndarray
        Lever arms, weights A_ij and free sintering velocities of the active contacts.
    drag : float
        Drag coefficient on R_i w_i (the drag moment on particle i is -drag R_i^2 w_i).
    dissipation : float
        Phi at the solution (>= 0).
    force_scale : float
        max over contacts of A_ij mu_n V0_ij (the scale of the contact forces).
    info : SolveInfo
        Solver diagnostics (solver, relative residual, iterations, seconds, n_unknowns).
    assembly_seconds : float
        Time spent on geometry, clustering and assembly.
    """

    velocities: np.ndarray
    held: np.ndarray
    fixed: int
    i: np.ndarray
    j: np.ndarray
    forces: np.ndarray
    normal: np.ndarray
    d_ij: np.ndarray
    d_ji: np.ndarray
    weight: np.ndarray
    v0: np.ndarray
    drag: float
    dissipation: float
    force_scale: float
    info: SolveInfo
    assembly_seconds: float


@dataclass(frozen=True, slots=True)
class LPRState:
    """One recorded state of an LPR run.

    Attributes
    ----------
    compact : Compact
        Particles at this state (``info["lpr_step"]`` is the step number).
    step : int
        Number of steps taken to reach it (0: the green compact).
    time : float
        Model time (units of 1 / rate).
    dt : float
        The step that led here (0 for step 0).
    vv : float
        V_V^S in the (fixed) RVE window.
    measures : Measures
        The sphere measures behind ``vv`` (``measures.method`` says how they were computed).
    shrinkage : float
        Linear shrinkage 1 - L / L_0, L the RMS distance of the particle centres from the fixed
        particle (exactly 1 - s for a uniform contraction by s about it).
    scale : float
        nan: LPR has no common radius factor (the attribute is there so that the states of
        every sintering model read alike).
    solve : SolveInfo or None
        Diagnostics of the velocity solve that moved the compact here (None for step 0).
    n_contacts : int
        Active contacts of that solve.
    contacts_seconds, assembly_seconds : float
        Time spent refreshing the contact list and assembling K for that step.
    rebuilt : bool
        Whether the Verlet contact list was rebuilt for that step.
    """

    compact: Compact
    step: int
    time: float
    dt: float
    vv: float
    measures: Measures
    shrinkage: float
    solve: SolveInfo | None = None
    n_contacts: int = 0
    contacts_seconds: float = 0.0
    assembly_seconds: float = 0.0
    rebuilt: bool = False

    @property
    def scale(self) -> float:
        """nan: LPR has no common radius factor (as the isotropic model's ``scale``)."""
        return math.nan


# ----------------------------------------------------------------------------------------------
# one solve
# ----------------------------------------------------------------------------------------------


def _v0_values(v0, rate, ri, rj, dist):
    if callable(v0):
        out = np.asarray(v0(ri, rj, dist), dtype=np.float64)
        out = np.broadcast_to(out, ri.shape).astype(np.float64)
        if not np.all(np.isfinite(out)) or np.any(out < 0):
            raise ValueError("v0 callable must return finite values >= 0, one per contact")
        return out
    if v0 == "constant":
        return np.full(ri.shape, rate)
    if v0 == "size":
        return rate * 0.5 * (ri + rj)
    return rate * dist  # "strain"


def _check_v0(v0):
    if callable(v0):
        return v0
    if isinstance(v0, str):
        return choice(v0, "v0", _V0_NAMES)
    raise TypeError(f"v0 must be one of {_V0_NAMES} or a callable f(R_i, R_j, CDIST); got {v0!r}")


def _pair_state(centers, radii, i, j):
    vec = centers[j] - centers[i]
    dist = np.sqrt(np.einsum("mk,mk->m", vec, vec))
    safe = np.where(dist > 0, dist, 1.0)
    normal = np.where(dist[:, None] > 0, vec / safe[:, None], 0.0)
    geom = pair_geometry(radii[i], radii[j], dist)
    return dist, normal, geom


@dataclass(frozen=True, slots=True)
class _System:
    """The contacts, boundary conditions and sparse system of one LPR solve."""

    i: np.ndarray
    j: np.ndarray
    normal: np.ndarray
    d_ij: np.ndarray
    d_ji: np.ndarray
    w: np.ndarray
    v0: np.ndarray
    neck: tuple | None
    held: np.ndarray
    fixed: int
    free: np.ndarray
    drag: float
    K: Any  # scipy.sparse matrix of the velocity system
    b: np.ndarray
    pairs_key: int


class _Problem:
    """Fixed parameters of an LPR solve."""

    __slots__ = (
        "center",
        "contact_law",
        "contact_weight",
        "mu_n",
        "mu_t",
        "rate",
        "solver",
        "spin_drag",
        "tol",
        "tol_given",
        "v0",
    )

    def __init__(
        self,
        *,
        mu_n,
        mu_t,
        v0,
        rate,
        contact_weight,
        solver,
        tol,
        spin_drag,
        center,
        contact_law="point",
    ):
        self.mu_n = as_float(mu_n, "mu_n", min_value=0.0, min_inclusive=False)
        self.mu_t = as_float(mu_t, "mu_t", min_value=0.0, min_inclusive=False)
        self.v0 = _check_v0(v0)
        self.rate = as_float(rate, "rate", min_value=0.0)
        self.contact_weight = choice(contact_weight, "contact_weight", ("area", "none"))
        self.contact_law = choice(contact_law, "contact_law", _CONTACT_LAWS)
        self.solver = _check_solver(solver, self.contact_law)
        self.tol_given = tol is not None
        if tol is None:
            tol = max(1e-10, 5e-14 * self.mu_t / self.mu_n)
        self.tol = as_float(tol, "tol", min_value=0.0, max_value=1e-2, min_inclusive=False)
        self.spin_drag = as_float(
            spin_drag, "spin_drag", min_value=0.0, max_value=1.0, min_inclusive=False
        )
        self.center = center

    def describe(self) -> dict:
        """The parameters as JSON-able values (what a checkpoint must match)."""
        if callable(self.v0):
            raise ValueError("an LPR run with a callable v0 cannot be checkpointed")
        return {
            "mu_n": self.mu_n,
            "mu_t": self.mu_t,
            "v0": self.v0,
            "rate": self.rate,
            "contact_weight": self.contact_weight,
            "contact_law": self.contact_law,
            "solver": self.solver,
            "tol": self.tol,
            "spin_drag": self.spin_drag,
            "center": [float(v) for v in self.center],
        }

    def system(self, centers, radii, i, j) -> _System:
        """The contacts, boundary conditions and the assembled K, b of one solve."""
        n = len(radii)
        dist, normal, geom = _pair_state(centers, radii, i, j)
        if self.contact_weight == "area":
            w = np.where(geom.overlapping, geom.contact_area, 0.0)
        else:
            w = geom.overlapping.astype(np.float64)
        act = w > 0
        pairs_key = hash((i.tobytes(), j.tobytes()))
        i, j, dist, normal, w = i[act], j[act], dist[act], normal[act], w[act]
        d_ij, d_ji = geom.d_ij[act], geom.d_ji[act]
        neck = None
        if self.contact_law == "neck":
            neck = neck_coefficients(w, geom.contact_radius[act], self.mu_n, self.mu_t)
        v0 = _v0_values(self.v0, self.rate, radii[i], radii[j], dist)
        # boundary conditions: one anchor per connected cluster, isolated particles held
        r2 = np.sum((centers - self.center) ** 2, axis=1)
        fixed = int(np.argmin(r2)) if n else -1
        held = np.ones(n, dtype=bool)
        if len(i):
            g = coo_matrix((np.ones(len(i)), (i, j)), shape=(n, n))
            _, lab = connected_components(g, directed=False)
            deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
            held = deg == 0
            order = np.lexsort((r2, lab))  # by cluster, then distance to the RVE centre
            first = np.ones(n, dtype=bool)
            first[1:] = lab[order][1:] != lab[order][:-1]
            held[order[first]] = True
        free = ~held
        # rotational drag (proximal regulariser), in the scaled unknowns w' = R w
        if len(i):
            cdrag = self.spin_drag * min(self.mu_n, self.mu_t) * float(np.median(w))
        else:
            cdrag = 0.0
        K, b, _ = assemble(
            n,
            i,
            j,
            normal,
            d_ij,
            d_ji,
            w,
            v0,
            mu_n=self.mu_n,
            mu_t=self.mu_t,
            free=free,
            drag=cdrag,
            length=radii,
            neck=neck,
        )
        return _System(
            i, j, normal, d_ij, d_ji, w, v0, neck, held, fixed, free, cdrag, K, b, pairs_key
        )

    def key(self, sy: _System):
        """What identifies the unknowns and the listed contacts of a system (AMG reuse)."""
        return (hash(sy.free.tobytes()), sy.pairs_key)

    def build_hierarchy(self, centers, radii, i, j, cache: SolverCache) -> None:
        """Build the AMG hierarchy of the system at (centers, radii), with listed pairs (i, j),
        into ``cache`` exactly as a solve would (a resumed run rebuilds the one its checkpoint
        was written with)."""
        sy = self.system(centers, radii, i, j)
        Kn, _ = embed_held(sy.K, sy.b, sy.free)
        cache.clear()
        cache.ml = amg_hierarchy(Kn, rigid_modes(centers, radii))
        cache.key = (Kn.shape[0], (len(radii),))
        cache.source = (centers.copy(), radii.copy(), np.array(i), np.array(j))

    def velocities(self, centers, radii, i, j, *, x0=None, cache=None) -> LPRVelocities:
        t0 = time.perf_counter()
        n = len(radii)
        i0, j0 = i, j  # the listed pairs (a kept AMG hierarchy is rebuilt from them on resume)
        sy = self.system(centers, radii, i, j)
        i, j, normal, d_ij, d_ji, w, v0 = sy.i, sy.j, sy.normal, sy.d_ij, sy.d_ji, sy.w, sy.v0
        neck, held, fixed, free, cdrag, K, b = (
            sy.neck,
            sy.held,
            sy.fixed,
            sy.free,
            sy.drag,
            sy.K,
            sy.b,
        )
        nf = int(free.sum())
        solver = self.solver
        if solver == "auto":
            solver = _auto_solver(self.contact_law, nf)
        xs = None
        if x0 is not None and nf:
            xs = np.array(x0, dtype=np.float64)
            xs[:, 3:] *= radii[:, None]
        t1 = time.perf_counter()
        kw = dict(x0=None if xs is None else xs[free].reshape(-1), centers=centers[free],
                  length=radii[free])  # fmt: skip
        tol = self.tol if (self.tol_given or solver != "amg") else _ITER_TOL
        try:
            if solver == "amg" and nf:
                # over all particles (held ones fixed by identity rows): the unknowns keep
                # their number as particles join or leave the network, and so the hierarchy
                Kn, bn = embed_held(K, b, free)
                xn, info = solve(Kn, bn, solver="amg", tol=tol, cache=cache, key=(n,),
                                 vtol=_VTOL, x0=None if xs is None else xs.reshape(-1),
                                 centers=centers, length=radii, moving=free)  # fmt: skip
                x = xn.reshape(n, 6)[free].reshape(-1)
            else:
                x, info = solve(K, b, solver=solver, tol=tol, cache=cache, key=self.key(sy), **kw)
        except LPRSolveError as exc:
            if solver != "amg" or self.contact_law != "neck":
                raise
            warnings.warn(
                f"LPR: the iterative solve failed ({exc}); this step is solved directly",
                LPRSolverWarning,
                stacklevel=4,
            )
            x, info = solve(K, b, solver="direct", tol=self.tol, **kw)
        if cache is not None and cache.built:
            cache.source = (centers.copy(), radii.copy(), np.array(i0), np.array(j0))
        u = np.zeros((n, 6))
        u[free] = x.reshape(nf, 6)
        u[:, 3:] /= radii[:, None]
        drag = cdrag
        forces = contact_forces(u, i, j, normal, d_ij, d_ji, w, v0, mu_n=self.mu_n, mu_t=self.mu_t)
        phi = _dissipation(u, i, j, normal, d_ij, d_ji, w, v0, self.mu_n, self.mu_t, neck)
        fscale = float(np.max(w * self.mu_n * v0)) if len(i) else 0.0
        return LPRVelocities(
            velocities=u,
            held=held,
            fixed=fixed,
            i=i,
            j=j,
            forces=forces,
            normal=normal,
            d_ij=d_ij,
            d_ji=d_ji,
            weight=w,
            v0=v0,
            drag=drag,
            dissipation=phi,
            force_scale=fscale,
            info=info,
            assembly_seconds=t1 - t0,
        )


def _dissipation(u, i, j, normal, d_ij, d_ji, w, v0, mu_n, mu_t, neck=None):
    if len(i) == 0:
        return 0.0
    dv = relative_velocity(u, i, j, normal, d_ij, d_ji)
    dvn = np.einsum("mk,mk->m", dv, normal)
    dvt = dv - dvn[:, None] * normal
    phi = 0.5 * np.sum(w * (mu_n * (dvn + v0) ** 2 + mu_t * np.einsum("mk,mk->m", dvt, dvt)))
    if neck is not None:
        phi += neck_dissipation(u, i, j, normal, *neck)
    return float(phi)


def neck_dissipation(u, i, j, normal, c_t, c_r) -> float:
    """1/2 sum_contacts dw^T C dw of the finite-neck law, dw = w_j - w_i (docs/model.md §6)."""
    dw = u[j, 3:] - u[i, 3:]
    par = np.einsum("mk,mk->m", dw, normal)
    perp2 = np.einsum("mk,mk->m", dw, dw) - par**2
    return float(0.5 * np.sum(c_t * par**2 + c_r * perp2))


def _check_solver(solver, law):
    solver = choice(solver, "solver", _SOLVERS)
    if solver == "pardiso":
        direct_backend("pardiso")  # a clear error now, not at the first step
    if law == "point" and solver in ("cg", "amg"):
        raise ValueError(
            f"solver={solver!r} is refused for contact_law='point': with forces at the contact "
            "points only, touching spheres roll and twist on each other almost freely (only the "
            "tiny spin drag holds these mechanisms), so K is nearly singular along them and "
            "CG does not bring the translations to the accuracy of a direct solve (it stalls "
            "or takes thousands of iterations, benchmarks/bench_stress.py); use solver='direct' "
            "(or 'auto'), or contact_law='neck', whose rolling and twisting moments make the "
            "iterative solve converge"
        )
    return solver


def _auto_solver(law, n_free):
    """ "auto": direct for the point-contact law; AMG-CG for the neck law above a size."""
    if law == "neck" and n_free >= _NECK_AMG_MIN:
        return "amg"
    return "direct"


def _problem_for(compact, **settings) -> _Problem:
    """The LPR problem of a compact (its rigid modes are fixed about the RVE centre)."""
    if not isinstance(compact, Compact):
        raise TypeError(f"compact must be a voxsinter Compact, got {type(compact).__name__}")
    return _Problem(**settings, center=compact.rve.mean(axis=0))


def lpr_velocities(
    compact: Compact,
    *,
    mu_n: float = defaults.LPR_MU_N,
    mu_t: float = defaults.LPR_MU_T,
    v0: str | V0Function = defaults.LPR_V0,
    rate: float = 1.0,
    contact_law: str = "point",
    contact_weight: str = "area",
    solver: str = defaults.LPR_SOLVER,
    tol: float | None = None,
    spin_drag: float = 1e-8,
) -> LPRVelocities:
    """Solve the LPR equilibrium velocities of a compact once (no time stepping).

    Parameters
    ----------
    compact : Compact
        Particles; contacts are the pairs with a proper contact disc.
    mu_n, mu_t : float
        Normal and tangential contact viscosities (> 0).
    v0 : {"size", "constant", "strain"} or callable
        Free sintering velocity V0_ij: rate (R_i + R_j)/2 ("size", default), rate ("constant"),
        rate CDIST ("strain"), or ``v0(R_i, R_j, CDIST) -> (m,) array`` (finite, >= 0).
    rate : float
        Scale of V0 (sets the unit of time).
    contact_law : {"point", "neck"}
        "point" (default): forces at the contact points only, the reference model. "neck":
        finite necks that also resist rolling and twisting, a moment -C (w_i - w_j) on i with
        C = c_t e e^T + c_r (I - e e^T), c_t = mu_t A a^2 / 2, c_r = mu_n A a^2 / 4
        (mu_t pi a^4 / 2 and mu_n pi a^4 / 4 with area weights; docs/model.md §6).
    contact_weight : {"area", "none"}
        Weight contacts by their area A_ij = pi a_ij^2, or by 1.
    solver : {"auto", "direct", "pardiso", "superlu", "cg", "amg"}
        "direct": the fastest direct solver installed, MKL PARDISO (optional package pypardiso,
        ``pip install 'voxsinter[fast]'``) or else scipy's SuperLU; "pardiso" / "superlu" to
        choose. "cg": block-Jacobi CG; "amg": CG preconditioned by smoothed-aggregation AMG.
        "auto": direct for ``contact_law="point"``; for "neck" direct below 10,000 free
        particles and AMG from there. "cg" and "amg" are refused for the point-contact law
        (ValueError saying why: its near-mechanisms leave K nearly singular). The neck law's
        "amg" solve stops when the residual meets ``tol`` (1e-8 unless given) and the estimated
        error of the translations (their change over the last five iterations) is at most 1e-5
        of the largest speed; if it does not get there within 200 iterations (after one rebuild
        of the hierarchy) the step is solved directly, with an
        :class:`~voxsinter.LPRSolverWarning`.
    tol : float, optional
        Required relative residual ||K u - b|| / ||b||. Default 1e-10, loosened to
        5e-14 mu_t / mu_n above mu_t / mu_n = 2,000: float64 cannot do better, the residual a
        direct solve reaches grows like eps times that ratio (measured 1.8e-10 at 1e5 and
        1.8e-9 at 1e6 on a 1,000-sphere packing, benchmarks/bench_stress.py).
    spin_drag : float
        Relative rotational drag that fixes the mechanisms (module docstring).

    Returns
    -------
    LPRVelocities

    Raises
    ------
    LPRSolveError
        (a RuntimeError) the solve failed: residual above ``tol`` or non-finite velocities.

    Notes
    -----
    K u = b minimises Phi = 1/2 sum A [mu_n (dv.e + V0)^2 + mu_t |dv_t|^2],
    so every particle is in equilibrium: sum_j F_ij = 0 and sum_j d_ij e_ij x F_ij = c_i w_i
    (the tiny rotational drag, module docstring).
    With ``v0="strain"`` the uniform contraction v_i = -rate (x_i - x_f) about the fixed
    particle f, w = 0, gives dv = -rate CDIST e_ij = -V0 e_ij at every contact: every force and
    Phi vanish, so (Phi >= 0, K definite) it is the unique solution.

    Examples
    --------
    >>> import voxsinter as vs
    >>> c = vs.Compact([[0.6, 0.6, 0.6], [0.8, 0.6, 0.6]], [0.11, 0.11])
    >>> sol = lpr_velocities(c, v0="constant", rate=0.5)
    >>> sol.fixed, round(float(sol.velocities[1, 0]), 12)  # approaches the fixed one at V0
    (0, -0.5)
    """
    prob = _problem_for(
        compact,
        mu_n=mu_n,
        mu_t=mu_t,
        v0=v0,
        rate=rate,
        contact_law=contact_law,
        contact_weight=contact_weight,
        solver=solver,
        tol=tol,
        spin_drag=spin_drag,
    )
    c = find_contacts(compact.centers, compact.radii)
    return prob.velocities(compact.centers, compact.radii, c.i, c.j)


# ----------------------------------------------------------------------------------------------
# measures of the RVE
# ----------------------------------------------------------------------------------------------


def _measure(compact: Compact, vv_method: str, n_points: int, rng) -> Measures:
    if vv_method == "exact":
        return sphere_measures(compact, method="exact")
    return sphere_measures(compact, method=vv_method, n_points=n_points, rng=rng)


# ----------------------------------------------------------------------------------------------
# volume-conserving radii
# ----------------------------------------------------------------------------------------------


def _conserve_radii(radii, i, j, dist, target, *, iters=50, rtol=1e-12):
    """Radii whose own volumes equal ``target`` (Jacobi-Newton sweeps, others held fixed)."""
    r = radii.copy()
    n = len(r)
    for _ in range(iters):
        geom = pair_geometry(r[i], r[j], dist)
        ov = geom.overlapping
        vol = own_volumes(r, i[ov], j[ov], dist[ov])
        err = target - vol
        if np.max(np.abs(err) / target) < rtol:
            break
        # dV/dR_i = 4 pi R^2 - sum [pi h^2 + pi a^2 (1 - R_i / D)] (d d_ij / d R_i = R_i / D)
        a2 = geom.contact_radius**2
        dsafe = np.where(dist > 0, dist, 1.0)
        gi = np.pi * geom.cap_height_i**2 + np.pi * a2 * (1 - r[i] / dsafe)
        gj = np.pi * geom.cap_height_j**2 + np.pi * a2 * (1 - r[j] / dsafe)
        der = 4.0 * np.pi * r**2
        der -= np.bincount(i[ov], weights=gi[ov], minlength=n)
        der -= np.bincount(j[ov], weights=gj[ov], minlength=n)
        der = np.maximum(der, 0.1 * np.pi * r**2)
        step = np.clip(err / der, -0.1 * r, 0.1 * r)
        r = r + step
    return r


# ----------------------------------------------------------------------------------------------
# the run
# ----------------------------------------------------------------------------------------------


@dataclass
class _Settings:
    until_vv: float
    max_steps: int
    dt: float | None
    max_move: float
    skin: float
    conserve_volume: bool
    vv_method: str
    n_points: int
    record_every: int
    progress: bool
    extra: dict = field(default_factory=dict)


class LPRRun:
    """A Local Particle Rearrangement run: an iterable, resumable sequence of :class:`LPRState`.

    Made by :func:`sinter_lpr`. Iterating yields the recorded states and, while the run has not
    stopped, steps on until it does; :meth:`resume` continues a stopped run with new limits.

    Attributes
    ----------
    states : list of LPRState
        Recorded states (every ``record_every``-th step, plus the first and the last).
    last : LPRState
        The latest good state.
    status : str
        "running", "until_vv", "max_steps", "stalled" (nothing moves), "boundary" (the compact's
        outer surface came within one mean radius of the RVE) or "error" (a solve failed; see
        ``error``).
    error : Exception or None
        The :class:`LPRSolveError` that stopped the run, if any.
    velocities : (n, 6) ndarray or None
        Velocities of the last solve (the warm start of the next one).
    vv_method : str
        How the measures of every state are computed ("exact", "qmc" or "mc").
    """

    def __init__(
        self,
        compact: Compact,
        problem: _Problem,
        settings: _Settings,
        rng: np.random.Generator,
        *,
        checkpoint: str | os.PathLike | None = None,
        checkpoint_every: float = defaults.CHECKPOINT_SECONDS,
    ) -> None:
        self._prob = problem
        self._set = settings
        self._rng = rng
        self.status = "running"
        self.error: LPRSolveError | None = None
        self.velocities: np.ndarray | None = None
        self.vv_method = settings.vv_method
        self._cache = SolverCache()
        self._pairs: tuple[np.ndarray, np.ndarray] | None = None
        # centres / radii at the last contact rebuild
        self._ref: tuple[np.ndarray, np.ndarray] | None = None
        self._time = 0.0
        self._step = 0
        self._warned = False
        n = compact.n
        self._n = n
        self._green_digest = _ck.digest(compact)
        c = find_contacts(compact.centers, compact.radii)
        # own volumes cut by LPR's contacts (pairs with a contact disc) only
        ov = c.overlapping
        self._target = own_volumes(compact.radii, c.i[ov], c.j[ov], c.dist[ov])
        r2 = np.sum((compact.centers - problem.center) ** 2, axis=1)
        self._fixed = int(np.argmin(r2)) if n else -1
        self._L0 = self._rms(compact.centers)
        self._margin0 = self._margin(compact)
        # stop one mean radius from the RVE: the surface layer is looser
        self._stop_margin = float(np.mean(compact.radii)) if n else 0.0
        self._check_boundary = self._margin0 > self._stop_margin
        self._current = self._record_state(compact, 0.0, None, 0, 0.0, 0.0, False)
        self.states = [self._current]
        self.history = [_history_row(self._current)]
        self._set_checkpoint(checkpoint, checkpoint_every)

    def _set_checkpoint(self, path, every):
        self._checkpoint = None if path is None else Path(path)
        self._clock = ckpt.SaveClock(every)
        if self._checkpoint is not None:
            self._prob.describe()  # a callable v0 is refused before the first step

    # -- helpers ---------------------------------------------------------------------------
    def _rms(self, centers):
        if self._n < 2:
            return 0.0
        return float(np.sqrt(np.mean(np.sum((centers - centers[self._fixed]) ** 2, axis=1))))

    @staticmethod
    def _margin(compact):
        """Distance from the RVE to the compact's outer surface (see the module notes)."""
        if compact.n == 0:
            return -np.inf
        x, r = compact.centers, compact.radii[:, None]
        lo = np.quantile(x - r, _SURFACE_QUANTILE, axis=0, method="lower")
        hi = np.quantile(x + r, 1.0 - _SURFACE_QUANTILE, axis=0, method="higher")
        return float(min(np.min(compact.rve[0] - lo), np.min(hi - compact.rve[1])))

    def _record_state(self, compact, dt, info, ncont, tc, ta, rebuilt):
        meas = _measure(compact, self.vv_method, self._set.n_points, self._rng)
        shrink = 1.0 - self._rms(compact.centers) / self._L0 if self._L0 > 0 else 0.0
        return LPRState(
            compact=compact,
            step=self._step,
            time=self._time,
            dt=dt,
            vv=float(meas.vv),
            measures=meas,
            shrinkage=float(shrink),
            solve=info,
            n_contacts=ncont,
            contacts_seconds=tc,
            assembly_seconds=ta,
            rebuilt=rebuilt,
        )

    @property
    def last(self) -> LPRState:
        return self._current

    def __len__(self) -> int:
        return len(self.states)

    def __repr__(self) -> str:
        s = self._current
        return (
            f"LPRRun(status={self.status!r}, step={s.step}, time={s.time:.4g}, "
            f"vv={s.vv:.4f}, states={len(self.states)})"
        )

    def _done(self) -> bool:
        if self.status != "running":
            return True
        if self._current.vv >= self._set.until_vv:
            self.status = "until_vv"
        elif self._step >= self._set.max_steps:
            self.status = "max_steps"
        return self.status != "running"

    # -- stepping --------------------------------------------------------------------------
    def step(self) -> LPRState:
        """Take one time step (even past the stop limits) and return the new state.

        Raises
        ------
        LPRSolveError
            The velocity solve failed; the run keeps its last good state, ``status`` becomes
            "error" and the exception carries ``.run`` (this run).
        """
        s = self._set
        comp = self._current.compact
        x, r = comp.centers, comp.radii
        t0 = time.perf_counter()
        rebuilt = False
        if self._pairs is None or self._needs_rebuild(x, r):
            c = find_contacts(x, r, skin=s.skin)
            self._pairs = (c.i, c.j)
            self._ref = (x.copy(), r.copy())
            rebuilt = True
        i, j = self._pairs
        tc = time.perf_counter() - t0
        try:
            sol = self._prob.velocities(x, r, i, j, x0=self.velocities, cache=self._cache)
        except LPRSolveError as exc:
            self.status = "error"
            self.error = exc
            exc.run = self
            raise
        u = sol.velocities
        speed = np.sqrt(np.sum(u[:, :3] ** 2, axis=1)) / r
        vmax = float(speed.max()) if len(speed) else 0.0
        if not vmax > 0:
            self.status = "stalled"
            if self.states[-1] is not self._current:
                self.states.append(self._current)
            return self._current
        dt = s.max_move / vmax
        if s.dt is not None:
            dt = min(dt, s.dt)
        xn = x + dt * u[:, :3]
        rn = r
        if s.conserve_volume:
            ci, cj = self._pairs
            dist = np.sqrt(np.sum((xn[cj] - xn[ci]) ** 2, axis=1))
            rn = _conserve_radii(r, ci, cj, dist, self._target)
        self.velocities = u
        self._time += dt
        self._step += 1
        info = dict(comp.info)
        info["lpr_step"] = self._step
        new = comp.replace(centers=xn, radii=rn, info=info)
        keep = self._step % s.record_every == 0
        state = self._record_state(new, dt, sol.info, len(sol.i), tc, sol.assembly_seconds, rebuilt)
        self._current = state
        if keep:
            self.states.append(state)
        if self._check_boundary:
            margin = self._margin(new)
            if margin < self._stop_margin:
                self.status = "boundary"
            elif margin < 0.5 * (self._margin0 + self._stop_margin) and not self._warned:
                self._warned = True
                warnings.warn(
                    f"LPR step {self._step}: the compact's outer surface is {margin:.3g} from "
                    f"the RVE (green: {self._margin0:.3g}); the run stops at one mean radius "
                    f"({self._stop_margin:.3g})",
                    LPRBoundaryWarning,
                    stacklevel=3,
                )
        if not keep and (self.status != "running" or self._done()):
            self.states.append(state)
        if self.states[-1] is state:
            self.history.append(_history_row(state))
        if self._checkpoint is not None:
            ending = self.status != "running" or self._limit_reached()
            if ending or self._clock.due():
                self.save_checkpoint(self._checkpoint)
        return state

    def _limit_reached(self) -> bool:
        return self._current.vv >= self._set.until_vv or self._step >= self._set.max_steps

    # -- checkpoints (voxsinter.sintering.checkpoint) ---------------------------------------
    def save_checkpoint(self, path: str | os.PathLike) -> Path:
        """Write everything needed to continue this run to an ``.npz`` file (atomically).

        :func:`sinter_lpr` with ``checkpoint=path, resume=True`` continues from it and reaches
        the same states, bit for bit, as a run that was never stopped.
        """
        path = _ck.save_run(self, path)
        self._clock.saved()
        return path

    @classmethod
    def _from_checkpoint(cls, path, green, problem, settings, rng, every):
        return _ck.load_run(cls, path, green, problem, settings, rng, every, state_cls=LPRState)

    def _needs_rebuild(self, x, r) -> bool:
        # only called once the contacts were built, which sets _ref with _pairs
        x0, r0 = cast("tuple[np.ndarray, np.ndarray]", self._ref)
        disp = np.sqrt(np.max(np.sum((x - x0) ** 2, axis=1))) if len(x) else 0.0
        grow = float(np.max(r - r0)) if len(r) else 0.0
        return 2.0 * (disp + max(grow, 0.0)) > self._set.skin

    def __iter__(self) -> Iterator[LPRState]:
        yield from list(self.states)
        if self._done():
            return
        bar = _Progress(self, enabled=self._set.progress)
        try:
            with bar.warnings_outside():
                while not self._done():
                    before = len(self.states)
                    st = self.step()
                    bar.update(st)
                    if len(self.states) > before:
                        yield self.states[-1]
        finally:
            bar.close()

    def run(self) -> LPRRun:
        """Step until a stop condition holds; returns the run."""
        for _ in self:
            pass
        return self

    def resume(self, *, until_vv: float | None = None, max_steps: int | None = None) -> LPRRun:
        """Continue a stopped run with new limits (``max_steps`` counts from step 0).

        A run stopped by an error restarts from its last good state (the failed step is retried,
        so change something first, e.g. ``run.set_solver("direct")``).
        """
        if until_vv is not None:
            self._set.until_vv = as_float(until_vv, "until_vv", min_value=0.0, max_value=1.0)
        if max_steps is not None:
            self._set.max_steps = as_int(max_steps, "max_steps", min_value=0)
        if self.status != "boundary":
            self.status = "running"
            self.error = None
        return self.run()

    def set_solver(self, solver: str, *, tol: float | None = None) -> None:
        """Change the solver (and tolerance) for the following steps."""
        self._prob.solver = _check_solver(solver, self._prob.contact_law)
        self._cache.clear()
        if tol is not None:
            self._prob.tol_given = True
            self._prob.tol = as_float(
                tol, "tol", min_value=0.0, max_value=1e-2, min_inclusive=False
            )


class _Progress:
    """The progress bar of an LPR run: V_V^S against ``until_vv``, or steps against
    ``max_steps`` once the recent pace says that limit will stop the run first, with an ETA
    from the pace of the last 10 steps (densification slows down as it goes on, so an ETA from
    the average since the start would promise too early an end). Warnings raised while the bar
    is shown are printed above it (tqdm.write), not through it."""

    _WINDOW = 10

    def __init__(self, run: LPRRun, *, enabled: bool) -> None:
        self.enabled = enabled
        self.run = run
        self.bar = None
        self.by_steps = False
        self.vv0 = run.last.vv
        self.hist = [(time.perf_counter(), run.last.step, run.last.vv)]
        if enabled:
            from tqdm.auto import tqdm

            self.bar = tqdm(
                total=1.0,
                leave=False,
                bar_format="LPR {percentage:3.0f}%|{bar}| {desc}",
            )
            self.bar.set_description_str(self._text(run.last))

    def _text(self, st: LPRState) -> str:
        s = self.run._set
        (t0, k0, v0), (t1, k1, v1) = self.hist[0], self.hist[-1]
        per_step = (t1 - t0) / (k1 - k0) if k1 > k0 else math.nan
        dvv = (v1 - v0) / (k1 - k0) if k1 > k0 else math.nan
        steps_left = s.max_steps - st.step
        if dvv > 0:
            steps_left = min(steps_left, math.ceil((s.until_vv - st.vv) / dvv))
        self.by_steps = bool(dvv > 0) and st.step + (s.until_vv - st.vv) / dvv > s.max_steps
        eta = "?" if not math.isfinite(per_step) else _clock(max(steps_left, 0) * per_step)
        if self.by_steps:
            where = f"step {st.step}/{s.max_steps} (max_steps binds), V_V^S {st.vv:.4f}"
        else:
            where = f"V_V^S {st.vv:.4f} -> {s.until_vv:.4f}, step {st.step}"
        rate = "" if not math.isfinite(per_step) else f", {per_step:.3g} s/step"
        return f"{where}{rate}, ETA {eta}"

    def update(self, st: LPRState) -> None:
        self.hist.append((time.perf_counter(), st.step, st.vv))
        self.hist = self.hist[-(self._WINDOW + 1) :]
        if self.bar is None:
            return
        text = self._text(st)
        s = self.run._set
        if self.by_steps:
            frac = st.step / s.max_steps if s.max_steps else 1.0
        else:
            span = s.until_vv - self.vv0
            frac = (st.vv - self.vv0) / span if span > 0 else 1.0
        self.bar.n = min(max(frac, 0.0), 1.0)
        self.bar.set_description_str(text, refresh=True)

    def warnings_outside(self):
        """A context in which warnings are written above the bar (when it is shown)."""
        import contextlib

        if self.bar is None:
            return contextlib.nullcontext()
        bar = self.bar

        @contextlib.contextmanager
        def ctx():
            old = warnings.showwarning

            def show(message, category, filename, lineno, file=None, line=None):
                text = warnings.formatwarning(message, category, filename, lineno, line)
                bar.write(text.rstrip("\n"), file=bar.fp)

            warnings.showwarning = show
            try:
                yield
            finally:
                warnings.showwarning = old

        return ctx()

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _clock(seconds: float) -> str:
    """h:mm:ss."""
    sec = round(seconds)
    return f"{sec // 3600}:{sec % 3600 // 60:02d}:{sec % 60:02d}"


def _history_row(state: LPRState) -> dict:
    m = state.measures
    return {
        "step": state.step,
        "time": state.time,
        "vv": state.vv,
        "sss": float(m.sss) if np.isfinite(m.sv_ss) else None,
        "shrinkage": state.shrinkage,
    }


def sinter_lpr(
    compact: Compact,
    *,
    mu_n: float = defaults.LPR_MU_N,
    mu_t: float = defaults.LPR_MU_T,
    v0: str | V0Function = defaults.LPR_V0,
    rate: float = 1.0,
    contact_law: str = "point",
    contact_weight: str = "area",
    until_vv: float = defaults.LPR_UNTIL_VV,
    max_steps: int = defaults.LPR_MAX_STEPS,
    dt: float | None = None,
    max_move: float = defaults.LPR_MAX_MOVE,
    skin: float | None = None,
    conserve_volume: bool = False,
    solver: str = defaults.LPR_SOLVER,
    tol: float | None = None,
    spin_drag: float = 1e-8,
    vv_method: str = defaults.SPHERE_METHOD,
    n_points: int = 2**16,
    record_every: int = 1,
    lazy: bool = False,
    rng: np.random.Generator | int | None = None,
    progress: bool = False,
    checkpoint: str | os.PathLike | None = None,
    checkpoint_every: float = defaults.CHECKPOINT_SECONDS,
    resume: bool = False,
) -> LPRRun:
    """Sinter a compact by Local Particle Rearrangement (viscous contacts, explicit steps).

    Parameters
    ----------
    compact : Compact
        The green compact; the RVE window stays fixed while the particles move.
    mu_n, mu_t : float
        Normal and tangential viscosities (> 0).
    v0 : {"size", "constant", "strain"} or callable
        Free sintering velocity (see :func:`lpr_velocities`); default "size".
    rate : float
        Scale of V0; time is in units of 1 / rate.
    contact_law : {"point", "neck"}
        Contact law (see :func:`lpr_velocities`): the reference's point contacts (default) or
        finite necks with rolling and twisting moments.
    contact_weight : {"area", "none"}
        Contact weights: contact area or 1.
    until_vv : float
        Stop once V_V^S in the RVE reaches this value (default 0.95).
    max_steps : int
        Stop after this many steps (default 100,000).
    dt : float, optional
        Upper bound of the time step; by default only ``max_move`` sets it.
    max_move : float
        No particle moves more than this fraction of its radius in one step.
    skin : float, optional
        Verlet skin of the contact list (default a quarter of the median radius); the list is
        rebuilt once twice the largest displacement (plus radius growth) since the last build
        exceeds it, so pairs approaching from up to ``skin`` apart join as they touch.
    conserve_volume : bool
        After each move, grow every radius so that its own volume (ball minus caps beyond its
        radical planes of its contacts, :func:`voxsinter.core.geometry.own_volumes`) stays at its
        green value.
    solver : {"auto", "direct", "pardiso", "superlu", "cg", "amg"}
        Linear solver (see :func:`lpr_velocities`); CG and AMG start from the previous step's
        velocities, and AMG keeps its hierarchy while it still converges fast. (Reusing an old
        factor as the CG preconditioner does not pay here: along the near-mechanisms, stiff
        only through the tiny drag, K changes too much per step.)
    tol : float, optional
        Required relative residual of every solve (default: see :func:`lpr_velocities`).
    spin_drag : float
        Relative rotational drag fixing the mechanisms (module docstring).
    vv_method : {"exact", "qmc", "mc"}
        How V_V^S and the other measures of every state are computed by
        :func:`voxsinter.sphere_measures`: exact geometry (default, deterministic) or sampled
        with ``n_points`` points from ``rng`` ("qmc", "mc").
    n_points : int
        Points for the "qmc" / "mc" measures (they need >= 1000).
    record_every : int
        Keep every k-th state in ``run.states`` (the first and last are always kept).
    lazy : bool
        Return the run before stepping (iterate over it or call ``run.run()``).
    rng : Generator, int or None
        Randomness of the measures (the mechanics is deterministic).
    progress : bool
        Show a progress bar.
    checkpoint : path, optional
        Write the run's whole state to this ``.npz`` file (atomically) every
        ``checkpoint_every`` seconds of wall time and when the run stops.
    checkpoint_every : float
        Seconds between checkpoints (0: after every step; default 120).
    resume : bool
        Continue from ``checkpoint`` if that file exists (else start from green). The compact and
        every parameter but ``until_vv``, ``max_steps``, ``record_every``, ``progress``,
        ``solver`` and ``tol`` must be those of the run that wrote it (ValueError otherwise);
        with the same solver and tol the states reached are bit-identical to those of a run
        never stopped (another solver agrees to its tolerance). A resumed run's ``states``
        start at the checkpoint; ``run.history`` lists (step, time, vv, sss, shrinkage) of every
        recorded state since green.

    Returns
    -------
    LPRRun

    Raises
    ------
    LPRSolveError
        A velocity solve failed (residual above ``tol`` or non-finite velocities); the exception's
        ``.run`` is the run, whose ``last`` state is the last good one.

    Notes
    -----
    Each step: refresh the contact list if needed, re-evaluate the geometry of the listed pairs,
    solve K u = b (warm-started from the previous velocities), take
    dt = max_move / max_i(|v_i| / R_i) (capped by ``dt``) and move x_i += v_i dt.

    Examples
    --------
    >>> import numpy as np, voxsinter as vs
    >>> g = np.arange(3) * 0.18 + 0.42
    >>> x = np.stack(np.meshgrid(g, g, g, indexing="ij"), axis=-1).reshape(-1, 3)
    >>> run = vs.sinter_lpr(vs.Compact(x, np.full(27, 0.1)), until_vv=1.0, max_steps=3,
    ...                     vv_method="qmc", n_points=1024, rng=0)
    >>> run.status, len(run.states), run.last.step
    ('max_steps', 4, 3)
    >>> bool(run.last.shrinkage > 0)
    True
    """
    prob = _problem_for(
        compact,
        mu_n=mu_n,
        mu_t=mu_t,
        v0=v0,
        rate=rate,
        contact_law=contact_law,
        contact_weight=contact_weight,
        solver=solver,
        tol=tol,
        spin_drag=spin_drag,
    )
    if skin is None:
        skin = 0.25 * float(np.median(compact.radii)) if compact.n else 0.0
    settings = _Settings(
        until_vv=as_float(until_vv, "until_vv", min_value=0.0, max_value=1.0),
        max_steps=as_int(max_steps, "max_steps", min_value=0),
        dt=None if dt is None else as_float(dt, "dt", min_value=0.0, min_inclusive=False),
        max_move=as_float(max_move, "max_move", min_value=0.0, max_value=1.0, min_inclusive=False),
        skin=as_float(skin, "skin", min_value=0.0),
        conserve_volume=bool(conserve_volume),
        vv_method=choice(vv_method, "vv_method", _SPHERE_METHODS),
        n_points=as_int(n_points, "n_points", min_value=1),
        record_every=as_int(record_every, "record_every", min_value=1),
        progress=bool(progress),
    )
    if resume and checkpoint is None:
        raise ValueError("resume=True needs a checkpoint path")
    if resume and Path(cast("str | os.PathLike", checkpoint)).exists():
        run = LPRRun._from_checkpoint(
            checkpoint, compact, prob, settings, as_rng(rng), checkpoint_every
        )
    else:
        run = LPRRun(
            compact,
            prob,
            settings,
            as_rng(rng),
            checkpoint=checkpoint,
            checkpoint_every=checkpoint_every,
        )
    if not lazy:
        run.run()
    return run
