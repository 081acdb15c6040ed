"""Rayleigh damping (Eq. 3.14) of a free solid is objective: the mass part acts on the
velocity relative to the M-weighted rigid fit, the stiffness part on the Green-strain
rate. A free svk ellipse (no fluid) spinning and translating keeps its momenta, while a
deformation mode decays at the Rayleigh rate; the Newton matrix with the fit's rank-3
Woodbury correction is the residual's exact derivative."""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import numpy as np
import pytest

import geometries
from fsi.particles.deformable import DeformableParticle
from fsi.solid import bathe
from fsi.solid.materials import make_law
from fsi.solid.newton import SubstepProblem
from fsi.solid.rigid_fit import FitDamping
from fsi.solid.solid import LowRankLoad, PrescribedMotion, Solid, SubstepLoads

SHAPE = geometries.make("ellipse", 0.009, 3.0)


def free_ellipse(zeta: float, prefix: str) -> DeformableParticle:
    """A soft (E = 100 Pa, nu = 0.3) 9 mm x 3 mm svk ellipse, density 1300, no fluid:
    lowest elastic frequencies 66.5 and 118 rad/s."""
    return DeformableParticle(SHAPE, make_law("svk", 100.0, 0.3), 1300.0, 0.0008,
                              np.zeros(2), 0.3, damping_ratio=zeta, prefix=prefix)


def momenta(p: DeformableParticle) -> tuple[np.ndarray, float]:
    """Linear momentum int rho v and angular momentum about the centroid
    int rho (x - c) x v of the discrete field (consistent mass), per unit depth."""
    s = p.solver
    tmp, out = s.M.createVecs()
    tmp.array[:] = s.v.x.array
    s.M.mult(tmp, out)
    Mv = out.array.reshape(-1, 2).copy()
    tmp.destroy()
    out.destroy()
    d = p.positions() - p.center
    return Mv.sum(axis=0), float(np.sum(d[:, 0] * Mv[:, 1] - d[:, 1] * Mv[:, 0]))


def spin(zeta: float, dt: float, end: float = 2.0) -> tuple[float, float]:
    """Relative changes of linear and angular momentum of the free ellipse set turning
    at 2 rad/s and translating at (1, -2) mm/s, after ``end`` seconds."""
    p = free_ellipse(zeta, "test_spin_")
    try:
        p.set_rigid_velocity(np.array([1e-3, -2e-3, 2.0]))
        P0, L0 = momenta(p)
        for _ in range(int(round(end / dt))):
            p.step(dt)
        P1, L1 = momenta(p)
    finally:
        p.close()
    return float(np.abs(P1 - P0).max() / np.abs(P0).max()), L1 / L0 - 1.0


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_rigid_motion_is_not_damped():
    """zeta = 0.1 (alpha = 8.5 1/s): with the mass part on the absolute velocity the
    momenta decayed as exp(-alpha t), to 4e-8 of their start in 2 s. Relative to the
    rigid fit the damping has no net force or torque: linear momentum is kept to
    round-off (Bathe conserves it exactly), angular momentum to the integrator's
    accuracy (second order in dt, as without damping)."""
    dP1, dL1 = spin(0.1, 0.01)
    dP2, dL2 = spin(0.1, 0.005)
    dP0, dL0 = spin(0.0, 0.005)
    print(f"zeta 0.1: dP {dP1:.2e} {dP2:.2e}, dL {dL1:.3e} (dt 0.01) {dL2:.3e} (dt 0.005); "
          f"zeta 0: dP {dP0:.2e}, dL {dL0:.3e} (dt 0.005)")
    assert max(dP1, dP2) < 1e-9
    assert abs(dL1) < 1e-4 and abs(dL2) < 3e-5
    assert abs(dL1) > 3.0 * abs(dL2)  # the integrator's drift, O(dt^2)
    assert abs(dL2) < 3.0 * abs(dL0) + 1e-9  # as without damping


def peaks(q: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and values of the maxima of a sampled signal (parabola through three)."""
    i = np.nonzero((q[1:-1] > q[:-2]) & (q[1:-1] >= q[2:]))[0] + 1
    a, b, c = q[i - 1], q[i], q[i + 1]
    s = 0.5 * (a - c) / (a - 2 * b + c)
    return (i + s) * dt, b - 0.25 * (a - c) * s


@pytest.mark.parametrize("kind", [
    # long: make test stays under 10 minutes
    pytest.param("mass", marks=pytest.mark.validate), "rayleigh",
    pytest.param("none", marks=pytest.mark.validate)])
def test_deformation_mode_decays_at_the_rayleigh_rate(kind: str):
    """The lowest elastic mode (omega_1 = 66.5 rad/s), started at 1e-4 of the length,
    40 steps a period, 10 periods. "mass": alpha = 2 zeta omega_1, beta = 0 (zeta =
    0.02): the amplitude decays at alpha / 2 (measured -0.24 %; -0.07 % at 80 steps a
    period: Bathe's O(dt^2)); "rayleigh": damping_ratio 0.02 (alpha and beta): log
    decrement 2 pi zeta / sqrt(1 - zeta^2) at omega_1; "none": Bathe's own decay,
    zeta 1.4e-5. An elastic mode is M-orthogonal to the rigid modes, so the rigid fit
    takes nothing out of its damping."""
    zeta = 0.02
    p = free_ellipse(zeta if kind == "rayleigh" else 0.0, f"test_decay_{kind}_")
    s = p.solver
    try:
        w1, phi = s.natural_modes(SHAPE.length)[0]
        if kind == "mass":
            s.set_damping(2.0 * zeta * w1, 0.0)
        alpha, beta = float(s.alpha.value), float(s.beta.value)
        amp = 1e-4 * SHAPE.length / np.abs(phi).max()
        s.u.x.array[:] = amp * phi
        Mphi = s.modes.mult(phi)
        dt = 2.0 * np.pi / w1 / 40
        q = [1.0]
        for _ in range(400):
            p.step(dt)
            q.append(float(Mphi @ s.u.x.array) / amp)  # the mode's amplitude
    finally:
        p.close()
    tk, qk = peaks(np.array(q), dt)
    rate = -np.polyfit(tk, np.log(qk), 1)[0]
    delta = rate * np.mean(np.diff(tk))  # logarithmic decrement per period
    measured = delta / np.sqrt(4.0 * np.pi**2 + delta**2)
    print(f"{kind}: alpha {alpha:.5g}, beta {beta:.4g}: {len(qk)} peaks, decay rate "
          f"{rate:.6g} 1/s (alpha/2 {alpha / 2:.6g}), log decrement {delta:.5g}, zeta "
          f"{measured:.6g}")
    assert len(qk) >= 9
    if kind == "none":
        assert measured < 1e-4
        return
    assert abs(measured / zeta - 1.0) < 5e-3
    if kind == "mass":
        assert abs(rate / (alpha / 2.0) - 1.0) < 5e-3


def substep(s: Solid, u0: np.ndarray, v0: np.ndarray, dt: float,
            loads: SubstepLoads | None = None,
            prescribed: PrescribedMotion | None = None) -> SubstepProblem:
    """The solid set up for Bathe's first substep from (u0, v0, a = 0), as _bathe does;
    its problem, the one the Newton callbacks now see."""
    s.u.x.array[:], s.v.x.array[:] = u0, v0
    s.a.x.array[:] = 0.0
    s.inertia_on.value = np.asarray(1.0)
    s._set_substep(bathe.first_substep(dt, u0, v0, np.zeros_like(u0)), 0.5 * dt)
    problem = s._problem(0, loads, prescribed, s._bcs(prescribed))
    s.newton.use(problem)
    return problem


@pytest.mark.parametrize("case", ["free", "fluid_load", "prescribed"])
def test_newton_matrix_is_the_exact_derivative(case: str):
    """At a deformed, turned, spinning and deforming state with a large alpha (alpha
    Omega dt^2 / 16 = 0.016: the fit's geometric terms, relative to the inertia, that a
    frozen fit would leave out): the Newton matrix (the form's Jacobian with its
    Woodbury correction) inverts the central-difference derivative of the residual to
    1e-9 (measured), also with an implicit low-rank load beside it (rank 3 + 3, 3e-8)
    and with prescribed nodes (their rows identity, no correction there); with the
    fit frozen it is off by 2e-3."""
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_SELF, [[0.0, 0.0], [1.0, 0.5]], [4, 2],
                                         dolfinx.mesh.CellType.quadrilateral)
    s = Solid(mesh, make_law("svk", 1000.0, 0.3), 10.0, prefix=f"test_fd_{case}_")
    try:
        s.set_damping(5.0, 1e-3)
        X = s.X.reshape(-1, 2)
        rng = np.random.default_rng(3)
        th = 0.4  # turned by 0.4 rad, deformed, spinning at 5 rad/s, deforming
        R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        u0 = (X @ R.T - X + 0.02 * rng.standard_normal(X.shape)).ravel()
        x = X + u0.reshape(-1, 2)
        v0 = (5.0 * np.column_stack([-x[:, 1], x[:, 0]])
              + 0.1 * rng.standard_normal(X.shape)).ravel()
        dt = 0.1
        loads = prescribed = None
        if case == "fluid_load":
            F = rng.standard_normal((u0.size, 3))
            Q = rng.standard_normal((3, u0.size))
            zero = np.zeros_like(u0)
            loads = SubstepLoads(zero, zero, LowRankLoad(F, Q, (v0, v0)))
        nodes = np.array([0, 1, 2])
        if case == "prescribed":
            target = x[nodes] - X[nodes] + 0.01
            prescribed = PrescribedMotion(nodes, target, target)
        problem = substep(s, u0, v0, dt, loads, prescribed)
        assert problem.fit is not None
        u = u0 + 0.5 * dt * v0 + 0.01 * rng.standard_normal(u0.size)
        if prescribed is not None:
            u.reshape(-1, 2)[nodes] = prescribed.u_half
        xv, b, y = s.J.createVecRight(), s.J.createVecLeft(), s.J.createVecLeft()

        def residual(uu: np.ndarray) -> np.ndarray:
            xv.array[:] = uu
            s.newton._residual(s.snes, xv, b)
            return b.array.copy()

        d = rng.standard_normal(u0.size)
        if prescribed is not None:
            d.reshape(-1, 2)[nodes] = 0.0
        h = 1e-6
        Jd = (residual(u + h * d) - residual(u - h * d)) / (2 * h)
        def newton_error(geometric: bool) -> float:
            """|(J - U V^T)^-1 J_fd d - d| / |d| with the Newton matrix at u, or with a
            frozen fit (its geometric terms, gyro M J and their part of V^T, left out)."""
            residual(u)
            s.newton._jacobian(s.snes, xv, s.J, s.J)
            assert s.newton.fit_lr[0] is not None and float(s.gyro.value) != 0.0
            if not geometric:
                fit = s.rigid_fit(u)
                U = s.newton.fit_lr[0][0]
                s.newton.fit_lr[0] = (U, float(s.B0.value) * fit.MPhi.T / fit.G[:, None])
                s.gyro.value = np.asarray(0.0)
                s.J.zeroEntries()
                dolfinx.fem.petsc.assemble_matrix(s.J, s.J_form, bcs=problem.bcs)
                s.J.assemble()
            ksp = s.snes.getKSP()
            ksp.setOperators(s.J)
            ksp.setUp()
            b.array[:] = Jd
            ksp.solve(b, y)
            return float(np.abs(y.array - d).max() / np.abs(d).max())

        exact, frozen = newton_error(True), newton_error(False)
        print(f"{case}: |(J - U V^T)^-1 J_fd d - d| / |d| = {exact:.2e}; with a frozen "
              f"fit {frozen:.2e}")
        assert exact < 1e-6
        assert frozen > 1e-4  # the geometric terms matter here: the check can tell
        for obj in (xv, b, y):
            obj.destroy()
    finally:
        s.destroy()


def test_fit_force_has_no_net_force_or_torque():
    """The mass damping alpha M (I - P) v: zero for a rigid velocity field at the current
    configuration, and for any field its net force and torque about the centroid vanish
    (Phi^T M (I - P) = 0): it is internal."""
    p = free_ellipse(0.1, "test_fit_force_")
    s = p.solver
    try:
        rng = np.random.default_rng(1)
        u = 1e-4 * rng.standard_normal(s.X.size)
        alpha = float(s.alpha.value)
        fit = s.rigid_fit(u)
        rigid = fit.Phi @ np.array([1e-3, -2e-3, 2.0])
        total = alpha * s.modes.mult(rigid) + FitDamping(s.modes, alpha).force(u, rigid)
        scale = alpha * np.abs(s.modes.mult(rigid)).max()
        v = rigid + 1e-3 * rng.standard_normal(s.X.size)
        f = alpha * s.modes.mult(v) + FitDamping(s.modes, alpha).force(u, v)
        net = fit.Phi.T @ f / (np.abs(f).max() * np.abs(fit.Phi).max(axis=0))
        print("rigid v: |damping| / scale", np.abs(total).max() / scale,
              "; any v: net force, torque / scale", net)
        assert np.abs(total).max() < 1e-12 * scale
        assert np.abs(net).max() < 1e-12
    finally:
        p.close()


def test_clamped_solid_damps_the_absolute_velocity():
    """A clamped solid (the Turek-Hron beam) has no rigid modes: no fit is taken out,
    its mass damping is alpha M v as before (the residual's change with alpha, off the
    clamped rows)."""
    X0 = 0.2 + np.sqrt(0.05**2 - 0.01**2)
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_SELF, [[X0, 0.19], [0.6, 0.21]], [10, 1],
                                         dolfinx.mesh.CellType.quadrilateral)
    s = Solid(mesh, make_law("svk", 1.4e6, 0.4), 1000.0, clamp=lambda x: np.isclose(x[0], X0),
              prefix="test_clamped_damping_")
    try:
        dt = 0.01
        # a translation (the fit would take it all), zero at the clamp
        v0 = np.tile([0.0, 0.1], s.X.size // 2) * np.repeat(s.X[0::2] > X0 + 1e-9, 2)
        u = 0.5 * dt * v0
        xv, b = s.J.createVecRight(), s.J.createVecLeft()
        res = []
        for alpha in (0.0, 2.0):
            s.set_damping(alpha, 0.0)
            substep(s, np.zeros_like(v0), v0, dt)
            xv.array[:] = u
            s.newton._residual(s.snes, xv, b)
            res.append(b.array.copy())
        assert not s.free and s.fit_damping() is None
        free = np.repeat(s.X[0::2] > X0 + 1e-9, 2)
        expected = 2.0 * s.modes.mult(s.B0.value * u + s.v_known.x.array)
        err = np.abs((res[1] - res[0] - expected)[free]).max() / np.abs(expected).max()
        print("clamped: residual change vs alpha M v", err)
        assert err < 1e-12
        for obj in (xv, b):
            obj.destroy()
    finally:
        s.destroy()
