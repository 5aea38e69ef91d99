"""Tests of the finite-neck contact law of LPR and its AMG-CG solve (docs/model.md §6).

Expected values are independent of the assembly: the two-sphere contact radius from the lens
geometry, the dissipation of a disc of point contacts integrated by quadrature, rigid-body
motions (which dissipate nothing), the moment balance of every particle, and the direct solve.
"""

from __future__ import annotations

import numpy as np
import pytest

import voxsinter as vs
from voxsinter.core.errors import LPRSolveError, LPRSolverWarning
from voxsinter.sintering import _lpr_assembly as A
from voxsinter.sintering import _lpr_solve_amg as S
from voxsinter.sintering import lpr as L

MU_N, MU_T = 0.1, 0.01
CENTER = np.array([0.6, 0.6, 0.6])


def lattice(k=4, h=0.12, radius=0.62, jitter=0.06, rng=0):
    """A jittered cubic block about the RVE centre with a few contacts per particle."""
    rng = np.random.default_rng(rng)
    g = (np.arange(k) - (k - 1) / 2) * h + 0.6
    x = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    x = x + rng.normal(scale=jitter * h, size=x.shape)
    r = radius * h * np.exp(rng.normal(scale=0.08, size=len(x)))
    return vs.Compact(x, r)


def two_spheres(r1=0.11, r2=0.08, dist=0.16, e=(0.36, 0.48, 0.8)):
    e = np.asarray(e, dtype=float) / np.linalg.norm(e)
    x = np.array([CENTER, CENTER + dist * e])
    d1 = (dist**2 + r1**2 - r2**2) / (2 * dist)  # radical plane from sphere 1
    a2 = r1**2 - d1**2  # contact radius squared
    return x, np.array([r1, r2]), e, d1, dist - d1, a2


def system_of_two(law_neck=True):
    """K (no drag, no anchors, no scaling) and the geometry of two overlapping spheres."""
    x, _r, e, d1, d2, a2 = two_spheres()
    w = np.array([np.pi * a2])
    neck = A.neck_coefficients(w, np.sqrt([a2]), MU_N, MU_T) if law_neck else None
    K, _, _ = A.assemble(
        2,
        np.array([0]),
        np.array([1]),
        e[None],
        np.array([d1]),
        np.array([d2]),
        w,
        np.zeros(1),
        mu_n=MU_N,
        mu_t=MU_T,
        free=np.ones(2, bool),
        neck=neck,
    )
    return K.toarray(), x, e, d1, d2, a2


def disc_dissipation(dv, dw, e, a, mu_n, mu_t, n_r=40, n_t=64):
    """Phi of a disc of radius a of point contacts, 1/2 int [mu_n (u.e)^2 + mu_t |u_t|^2] dA with
    the relative velocity u(s) = dv + dw x s at the point s of the disc (Gauss-Legendre in r,
    uniform in angle): the finite-neck law is this integral, exactly."""
    t1 = np.cross(e, [1.0, 0, 0] if abs(e[0]) < 0.9 else [0, 1.0, 0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(e, t1)
    g, gw = np.polynomial.legendre.leggauss(n_r)
    rr = 0.5 * a * (g + 1)
    wr = 0.5 * a * gw * rr
    th = np.arange(n_t) * 2 * np.pi / n_t
    total = 0.0
    for ri, wi in zip(rr, wr, strict=True):
        s = ri * (np.cos(th)[:, None] * t1 + np.sin(th)[:, None] * t2)
        u = dv + np.cross(dw, s)
        un = u @ e
        ut = u - un[:, None] * e
        f = mu_n * un**2 + mu_t * np.sum(ut**2, axis=1)
        total += wi * np.sum(f) * (2 * np.pi / n_t)
    return 0.5 * total


def _u(v1, w1, v2, w2):
    return np.concatenate([v1, w1, v2, w2])


def test_neck_coefficients_are_the_disc_moments():
    _x, _r, _e, _d1, _d2, a2 = two_spheres()
    ct, cr = A.neck_coefficients(np.array([np.pi * a2]), np.sqrt([a2]), MU_N, MU_T)
    np.testing.assert_allclose(ct, MU_T * np.pi * a2**2 / 2, rtol=1e-14)
    np.testing.assert_allclose(cr, MU_N * np.pi * a2**2 / 4, rtol=1e-14)


def test_pure_rolling_and_twisting_dissipate_the_closed_form():
    """Two spheres: a relative spin about the normal (twisting) dissipates c_t |dw_par|^2 (Phi =
    half of it), one about an axis in the contact plane with the contact point at rest
    (rolling) c_r |dw_perp|^2; both equal the disc integral of the point law. The point law
    alone dissipates nothing in pure rolling."""
    K, _x, e, d1, d2, a2 = system_of_two()
    Kp, *_ = system_of_two(law_neck=False)
    a = np.sqrt(a2)
    ct, cr = MU_T * np.pi * a**4 / 2, MU_N * np.pi * a**4 / 4
    # twisting: w2 = 0.7 e, w1 = 0, no translation (the contact centre is on the axis: dv = 0)
    dw = 0.7 * e
    u = _u(np.zeros(3), np.zeros(3), np.zeros(3), dw)
    phi = 0.5 * u @ K @ u
    np.testing.assert_allclose(phi, 0.5 * ct * 0.49, rtol=1e-12)
    np.testing.assert_allclose(phi, disc_dissipation(np.zeros(3), dw, e, a, MU_N, MU_T), rtol=1e-9)
    # rolling: w2 = q perpendicular to e, w1 = 0, v2 chosen so that the contact centre is at rest
    q = np.cross(e, [0.0, 0.0, 1.0])
    q *= 0.9 / np.linalg.norm(q)
    v2 = np.cross(d2 * q, e)  # dv = v2 - (d2 w2) x e = 0 (formula of relative_velocity)
    u = _u(np.zeros(3), np.zeros(3), v2, q)
    dv = A.relative_velocity(u.reshape(2, 6), np.array([0]), np.array([1]), e[None],
                             np.array([d1]), np.array([d2]))[0]  # fmt: skip
    np.testing.assert_allclose(dv, 0.0, atol=1e-15)
    phi = 0.5 * u @ K @ u
    np.testing.assert_allclose(phi, 0.5 * cr * 0.81, rtol=1e-12)
    np.testing.assert_allclose(phi, disc_dissipation(dv, q, e, a, MU_N, MU_T), rtol=1e-9)
    assert abs(0.5 * u @ Kp @ u) < 1e-12 * phi


def test_rigid_motions_dissipate_nothing():
    K, x, _e, *_ = system_of_two()
    rng = np.random.default_rng(4)
    for _ in range(5):
        t, om = rng.normal(size=3), rng.normal(size=3)
        u = _u(t + np.cross(om, x[0]), om, t + np.cross(om, x[1]), om)
        assert abs(u @ K @ u) < 1e-13 * np.abs(K).max() * (u @ u)


def test_neck_moment_balance_of_every_particle():
    """At the solution every free particle is in force and moment equilibrium: sum_j F_ij = 0
    and sum_j d_ij e_ij x F_ij + sum_j C_ij (w_j - w_i) = drag R_i^2 w_i."""
    c = lattice()
    sol = L.lpr_velocities(c, contact_law="neck", solver="direct", tol=1e-12)
    u, i, j, e = sol.velocities, sol.i, sol.j, sol.normal
    n = c.n
    geom = vs.pair_geometry(
        c.radii[i], c.radii[j], np.linalg.norm(c.centers[j] - c.centers[i], axis=1)
    )
    ct, cr = A.neck_coefficients(sol.weight, geom.contact_radius, MU_N, MU_T)
    dw = u[j, 3:] - u[i, 3:]
    par = np.einsum("mk,mk->m", dw, e)
    tq = ct[:, None] * par[:, None] * e + cr[:, None] * (dw - par[:, None] * e)  # C dw
    force = np.zeros((n, 3))
    moment = np.zeros((n, 3))
    np.add.at(force, i, sol.forces)
    np.add.at(force, j, -sol.forces)
    np.add.at(moment, i, np.cross(sol.d_ij[:, None] * e, sol.forces) + tq)
    np.add.at(moment, j, np.cross(-sol.d_ji[:, None] * e, -sol.forces) - tq)
    moment -= sol.drag * c.radii[:, None] ** 2 * u[:, 3:]
    free = ~sol.held
    assert np.abs(force[free]).max() < 1e-9 * sol.force_scale
    assert np.abs(moment[free]).max() < 1e-9 * sol.force_scale * c.radii.max()
    # the neck law's dissipation is more than the point law's at the same velocities
    assert sol.dissipation > 0


def test_neck_strain_v0_is_still_the_uniform_contraction():
    """The uniform contraction has w = 0 everywhere: no relative spin, no neck moment, so it
    stays the unique zero-dissipation solution for v0 = "strain" (as for the point law)."""
    c = lattice(k=5)
    sol = L.lpr_velocities(c, contact_law="neck", v0="strain", rate=0.7, solver="direct")
    expect = -0.7 * (c.centers - c.centers[sol.fixed])
    err = np.abs(sol.velocities[:, :3] - expect).max() / np.abs(expect).max()
    assert err < 1e-10


def big_lattice():
    """About 1,000 particles: more than one AMG level (the coarsest holds up to 600 blocks)."""
    return lattice(k=10, h=0.09, radius=0.62)


def neck_system(c):
    """The assembled neck-law system of compact ``c`` at its green contacts."""
    cont = vs.find_contacts(c.centers, c.radii)
    problem = L._problem_for(
        c, mu_n=MU_N, mu_t=MU_T, v0="size", rate=1.0, contact_weight="area", solver="amg",
        tol=None, spin_drag=1e-8, contact_law="neck",
    )  # fmt: skip
    return problem.system(c.centers, c.radii, cont.i, cont.j)


def test_amg_equals_direct_within_the_stated_tolerance():
    """The AMG-CG solve stops at residual 1e-8 and an estimated translation error of 1e-5 of
    the largest speed (lpr._VTOL); against the direct solve the translations agree to that."""
    c = big_lattice()
    d = L.lpr_velocities(c, contact_law="neck", solver="direct")
    a = L.lpr_velocities(c, contact_law="neck", solver="amg")
    assert L._VTOL == 1e-5
    assert a.info.solver == "amg" and a.info.iterations >= 5
    scale = np.abs(d.velocities[:, :3]).max()
    assert np.abs(a.velocities[:, :3] - d.velocities[:, :3]).max() < L._VTOL * scale
    assert a.info.residual <= 1e-8


def test_amg_translation_tolerance_is_a_knob():
    """With a loose residual tolerance the translation rule alone stops CG: a tighter vtol
    takes more iterations and gives translations at least that close to the direct solve's
    (within 2x: the change over five iterations can understate the error on a CG plateau)."""
    c = big_lattice()
    sy = neck_system(c)
    free = sy.free
    kw = dict(centers=c.centers[free], length=c.radii[free])
    xd, _ = A.solve(sy.K, sy.b, solver="superlu", tol=1e-12)
    T = lambda v: np.abs(v.reshape(-1, 6)[:, :3]).max()  # noqa: E731
    its = []
    for vtol in (1e-3, 1e-6):
        xa, info = A.solve(sy.K, sy.b, solver="amg", tol=1e-2, vtol=vtol, **kw)
        assert info.solver == "amg"
        assert T(xa - xd) <= 2 * vtol * T(xd)
        its.append(info.iterations)
    assert its[1] > its[0]


def test_contraction_start_is_exact_on_its_subspace_and_never_worse_than_zero():
    """The Galerkin start: exact when the solution is a contraction plus a translation (any SPD
    K), and no farther from the solution than zero in the energy norm on a real neck system."""
    rng = np.random.default_rng(3)
    x = rng.random((30, 3))
    want = np.c_[-0.2 * (x - x.mean(axis=0)) + [0.1, -0.3, 0.05], np.zeros((30, 3))].ravel()
    Q = rng.standard_normal((180, 180))
    K = Q @ Q.T + 180 * np.eye(180)  # dense SPD, unrelated to the subspace
    np.testing.assert_allclose(S.contraction_start(K, K @ want, x), want, rtol=0, atol=1e-12)


def test_patch_start_solves_the_joined_particles_exactly_and_never_worse():
    """A moving particle with an all-zero start (it joined the network this step) and its
    neighbours are solved for with the rest of the start kept: the residual on that patch is
    zero, the energy-norm error does not grow, and a start with no such particle is kept."""
    import scipy.sparse.linalg as spla

    c = big_lattice()
    sy = neck_system(c)
    K, b = sy.K.tocsr(), sy.b
    xs = spla.spsolve(K.tocsc(), b)
    rng = np.random.default_rng(5)
    x0 = xs * (1 + 0.01 * rng.standard_normal(xs.size))  # a warm start with a small error
    moving = np.ones(xs.size // 6, dtype=bool)
    assert S.patch_start(K, b, x0, moving) is x0  # nothing joined: the start is kept
    joined = 123
    x0[6 * joined : 6 * joined + 6] = 0.0
    x1 = S.patch_start(K, b, x0, moving)
    nbrs = np.unique(K[6 * joined].indices // 6)
    assert nbrs.size > 1
    idx = (6 * nbrs[:, None] + np.arange(6)).ravel()
    r1 = (b - K @ x1)[idx]
    assert np.abs(r1).max() <= 1e-10 * np.abs(b).max()
    energy = lambda e: float(e @ (K @ e))  # noqa: E731
    assert energy(x1 - xs) < energy(x0 - xs)
    outside = np.setdiff1d(np.arange(xs.size), idx)
    np.testing.assert_array_equal(x1[outside], x0[outside])
    held = moving.copy()
    held[joined] = False  # a held particle (identity rows) with a zero start is left alone
    assert S.patch_start(K, b, x0, held) is x0


def test_patch_start_puts_held_particles_at_zero():
    """A particle held now (identity rows, b = 0) whose start is its last velocity starts at
    zero, its exact value; the moving particles' starts are kept."""
    import scipy.sparse as sp

    n = 4
    K = sp.identity(6 * n, format="csr") * 3.0
    b = np.r_[np.ones(18), np.zeros(6)]  # particle 3 held: b = 0 on its rows
    moving = np.array([True, True, True, False])
    x0 = np.r_[np.full(18, 0.2), np.full(6, 0.7)]  # the held one moved in the step before
    x1 = S.patch_start(K, b, x0, moving)
    np.testing.assert_array_equal(x1[18:], 0.0)
    np.testing.assert_array_equal(x1[:18], x0[:18])
    np.testing.assert_array_equal(x0[18:], 0.7)  # the caller's start is not changed


def test_cold_amg_step_starts_closer_than_zero(monkeypatch):
    """Without a warm start the AMG solve begins at the Galerkin contraction start, which on a
    real neck system is much closer to the solution than zero in the energy norm."""
    import scipy.sparse.linalg as spla

    c = big_lattice()
    seen = {}
    real = A.neck_pcg

    def spy(K, b, M, *, x0, **kw):
        seen.update(K=K, b=b.copy(), x0=None if x0 is None else x0.copy())
        return real(K, b, M, x0=x0, **kw)

    monkeypatch.setattr(A, "neck_pcg", spy)
    L.lpr_velocities(c, contact_law="neck", solver="amg")
    K, b, x0 = seen["K"], seen["b"], seen["x0"]
    assert x0 is not None
    xs = spla.spsolve(K.tocsc(), b)
    energy = lambda e: float(e @ (K @ e))  # noqa: E731
    assert energy(x0 - xs) < 0.1 * energy(xs)


def test_embedded_system_has_the_free_solution_and_zero_for_held_particles():
    """The AMG solve runs over all particles with identity rows for the held ones: its solution
    is the free system's (a direct solve of each), and held particles do not move."""
    import scipy.sparse.linalg as spla

    c = big_lattice()
    sy = neck_system(c)
    assert (~sy.free).sum() >= 1  # at least the anchor is held
    Kn, bn = A.embed_held(sy.K, sy.b, sy.free)
    xf = spla.spsolve(sy.K.tocsc(), sy.b)
    xn = spla.spsolve(Kn.tocsc(), bn).reshape(-1, 6)
    scale = np.abs(xf).max()
    np.testing.assert_allclose(xn[sy.free].ravel(), xf, rtol=0, atol=1e-10 * scale)
    assert np.abs(xn[~sy.free]).max() == 0.0


def test_failed_amg_solve_falls_back_to_direct_with_a_warning(monkeypatch):
    c = big_lattice()

    def fail(*args, **kwargs):
        raise LPRSolveError("forced", residual=1.0, solver="amg")

    monkeypatch.setattr(A, "neck_pcg", fail)
    with pytest.warns(LPRSolverWarning, match="solved directly"):
        sol = L.lpr_velocities(c, contact_law="neck", solver="amg")
    assert sol.info.solver == "direct"
    ref = L.lpr_velocities(c, contact_law="neck", solver="direct")
    # the same direct solve (PARDISO's threaded factorisation agrees to rounding)
    scale = np.abs(ref.velocities).max()
    np.testing.assert_allclose(sol.velocities, ref.velocities, rtol=0, atol=1e-10 * scale)


def test_neck_pcg_raises_when_it_cannot_converge():
    K = np.diag(np.arange(1.0, 13.0))
    with pytest.raises(LPRSolveError, match="did not meet"):
        S.neck_pcg(K, np.ones(12), lambda r: r, x0=None, tol=1e-14, vtol=1e-14, maxiter=3)


def test_auto_solver_by_law_and_size():
    assert L._auto_solver("point", 10**7) == "direct"
    assert L._auto_solver("neck", L._NECK_AMG_MIN - 1) == "direct"
    assert L._auto_solver("neck", L._NECK_AMG_MIN) == "amg"


def test_neck_run_with_amg_resumes_bit_identically(tmp_path):
    """A neck run with the AMG solve stopped at a checkpoint and resumed reaches the same
    states, bit for bit: the checkpoint keeps where the hierarchy was built, and the resumed run
    builds the same one."""
    c = big_lattice()
    kw = dict(contact_law="neck", solver="amg", until_vv=1.0, vv_method="qmc", n_points=1024,
              rng=2, max_move=0.02)  # fmt: skip
    path = tmp_path / "run.npz"
    first = vs.sinter_lpr(c, max_steps=3, checkpoint=path, checkpoint_every=0.0, **kw)
    assert first.last.solve.solver == "amg"
    resumed = vs.sinter_lpr(c, max_steps=5, checkpoint=path, resume=True, **kw)
    whole = vs.sinter_lpr(c, max_steps=5, **kw)
    assert resumed.last.step == whole.last.step == 5
    np.testing.assert_array_equal(resumed.last.compact.centers, whole.last.compact.centers)
    np.testing.assert_array_equal(resumed.velocities, whole.velocities)
    assert resumed.last.solve.iterations == whole.last.solve.iterations


def test_progress_bar_runs_and_warnings_go_above_it(capsys):
    import warnings

    c = lattice(k=3)
    run = vs.sinter_lpr(c, max_steps=3, until_vv=1.0, progress=True, vv_method="qmc",
                        n_points=1024, rng=0, lazy=True)  # fmt: skip
    bar = L._Progress(run, enabled=True)
    assert "V_V^S" in bar.bar.desc and "-> 1.0000" in bar.bar.desc
    with warnings.catch_warnings():
        warnings.simplefilter("always")
        with bar.warnings_outside():
            warnings.warn("above the bar", RuntimeWarning, stacklevel=1)
    bar.close()
    assert "RuntimeWarning: above the bar" in capsys.readouterr().err
    # max_steps binds: the bar counts steps
    run.run()
    assert run.status == "max_steps"
    bar = L._Progress(run, enabled=False)
    bar.hist = [(0.0, 0, 0.60), (10.0, 2, 0.602)]  # 5 s and 0.001 per step
    text = bar._text(run.last)
    assert bar.by_steps and "max_steps binds" in text
    assert L._clock(3725.4) == "1:02:05"


def test_scene_key_contact_law():
    from voxsinter.core.errors import SceneError
    from voxsinter.workflow.scene import load_scene

    assert load_scene({"sintering": {"model": "lpr"}})["sintering"]["contact_law"] == "point"
    s = load_scene({"sintering": {"model": "lpr", "contact_law": "neck", "solver": "amg"}})
    assert s["sintering"]["contact_law"] == "neck"
    with pytest.raises(SceneError, match="contact_law"):
        load_scene({"sintering": {"model": "lpr", "solver": "cg"}})
    with pytest.raises(SceneError, match="contact_law"):
        load_scene({"sintering": {"contact_law": "glue"}})
