"""Solid verification: Turek-Hron CSM1 (static) and CSM3 (dynamic), Bathe order in time.

Turek & Hron (2006): beam 0.35 m x 0.02 m clamped at the cylinder, rho = 1000,
nu = 0.4, mu_s = 0.5e6 Pa (E = 1.4e6 Pa), gravity 2 m/s^2. Point A is the middle of
the free end. The clamp is the straight line x = 0.2 + sqrt(0.05^2 - 0.01^2).
"""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import numpy as np
import pytest

from fsi.materials import make_law
from fsi.solid import PrescribedMotion, Solid

X0 = 0.2 + np.sqrt(0.05**2 - 0.01**2)
CSM1 = np.array([-7.187e-3, -66.10e-3])
CSM3_MEAN = np.array([-14.305e-3, -63.607e-3])
CSM3_AMP = np.array([14.305e-3, 65.160e-3])
CSM3_FREQ = 1.0995


def beam(nx: int, ny: int, body_force=(0.0, -2.0)) -> tuple[Solid, int]:
    mesh = dolfinx.mesh.create_rectangle(
        MPI.COMM_SELF, [[X0, 0.19], [0.6, 0.21]], [nx, ny], dolfinx.mesh.CellType.quadrilateral)
    s = Solid(mesh, make_law("svk", 1.4e6, 0.4), 1000.0, clamp=lambda x: np.isclose(x[0], X0),
              body_force=body_force, length_scale=0.35, prefix="test_beam_")
    xyz = s.V.tabulate_dof_coordinates()
    return s, int(np.argmin(np.linalg.norm(xyz[:, :2] - [0.6, 0.2], axis=1)))


def csm1(nx: int, ny: int) -> np.ndarray:
    s, iA = beam(nx, ny)
    s.solve_static()
    out = s.u.x.array.reshape(-1, 2)[iA].copy()
    s.destroy()
    return out


def csm3(nx: int, ny: int, dt: float, end: float) -> tuple[np.ndarray, np.ndarray, float]:
    s, iA = beam(nx, ny)
    n = int(round(end / dt))
    t = np.arange(n + 1) * dt
    uA = np.zeros((n + 1, 2))
    for k in range(n):
        s.step(dt)
        uA[k + 1] = s.u.x.array.reshape(-1, 2)[iA]
    s.destroy()
    mean = 0.5 * (uA.max(axis=0) + uA.min(axis=0))
    amp = 0.5 * (uA.max(axis=0) - uA.min(axis=0))
    y = uA[:, 1] - mean[1]
    up = np.nonzero((y[1:] > 0) & (y[:-1] <= 0))[0]
    tc = t[up] - y[up] * dt / (y[up + 1] - y[up])
    freq = (len(tc) - 1) / (tc[-1] - tc[0])
    return mean, amp, freq


@pytest.mark.parametrize("nx,ny,tol", [(20, 2, 0.011), (40, 4, 0.01)])
def test_csm1(nx, ny, tol):
    uA = csm1(nx, ny)
    err = np.abs(uA / CSM1 - 1)
    print(f"CSM1 {nx}x{ny}: uA = {uA}, relative error {err}")
    assert np.all(err < tol)


def test_csm3_coarse():
    """20 x 2 quadratic quads, dt = 0.01 s, 5 s: mean, amplitude, frequency within 3 %."""
    mean, amp, freq = csm3(20, 2, 0.01, 5.0)
    errs = np.concatenate([mean / CSM3_MEAN - 1, amp / CSM3_AMP - 1, [freq / CSM3_FREQ - 1]])
    print("CSM3 coarse mean", mean, "amp", amp, "freq", freq, "errors", errs)
    assert np.all(np.abs(errs) < 0.03)


@pytest.mark.validate
def test_csm1_fine():
    err = np.abs(csm1(80, 8) / CSM1 - 1)
    print("CSM1 80x8 error", err)
    assert np.all(err < 0.01)


@pytest.mark.validate
def test_csm3_fine():
    mean, amp, freq = csm3(40, 4, 0.005, 10.0)
    errs = np.concatenate([mean / CSM3_MEAN - 1, amp / CSM3_AMP - 1, [freq / CSM3_FREQ - 1]])
    print("CSM3 40x4 dt 0.005 errors", errs)
    assert np.all(np.abs(errs) < 0.03)


def test_bathe_second_order_in_time():
    """Beam under gravity ramped smoothly, g(t) = -2 sin^2(pi t / 0.8) m/s^2, from rest:
    tip displacement at t = 0.4 s; the error vs a dt/64 reference falls as dt^2."""
    def tip(dt: float) -> np.ndarray:
        s, iA = beam(10, 1, lambda t: np.array([0.0, -2.0 * np.sin(np.pi * t / 0.8) ** 2]))
        for _ in range(int(round(0.4 / dt))):
            s.step(dt)
        out = s.u.x.array.reshape(-1, 2)[iA].copy()
        s.destroy()
        return out

    ref = tip(0.4 / 1024)
    dts = [0.4 / 8, 0.4 / 16, 0.4 / 32]
    errs = [np.linalg.norm(tip(dt) - ref) for dt in dts]
    rates = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    print("Bathe errors", errs, "rates", rates)
    assert np.all(rates > 1.8)


def test_lowest_elastic_frequency_free_free_beam():
    """SLEPc frequencies used for Rayleigh damping: a free-floating 0.1 m x 0.01 m svk
    rectangle (nu = 0) has its first bending frequency near Euler-Bernoulli's free-free
    value 4.730^2 sqrt(E I / (rho A L^4)) (shear makes the plate a little softer)."""
    import geometries
    from fsi.deformable import DeformableParticle

    shape = geometries.make("rectangle", 0.1, 10.0)
    p = DeformableParticle(shape, make_law("svk", 1e6, 0.0), 1000.0, 0.0025, np.zeros(2), 0.0,
                    damping_ratio=0.02, prefix="test_free_beam_")
    w1, w2 = p.solver_frequencies()
    eb1 = 4.730**2 * np.sqrt(1e6 * 0.01**2 / 12 / (1000 * 0.1**4))
    eb2 = 7.853**2 * np.sqrt(1e6 * 0.01**2 / 12 / (1000 * 0.1**4))
    print("omega1", w1, "Euler-Bernoulli", eb1, "omega2", w2, eb2)
    assert 0.93 < w1 / eb1 < 1.01
    assert 0.85 < w2 / eb2 < 1.01
    alpha, beta = p.solver.alpha.value, p.solver.beta.value
    p.close()
    # Rayleigh: zeta(w) = alpha / (2 w) + beta w / 2 equals 0.02 at both frequencies
    for w in (w1, w2):
        assert abs(alpha / (2 * w) + beta * w / 2 - 0.02) < 1e-12


@pytest.mark.parametrize("law", ["svk", "neo_hookean"])
def test_homogeneous_deformation_stress_and_reactions(law: str):
    """A square with its boundary moved by the homogeneous deformation F0 (45 % stretch,
    25 % compression, shear) deforms homogeneously, and the reactions on the moved nodes
    do the work P(F0) : (F0 - I) x area, P from the law's closed form (plane strain):
    SVK S = lam tr(E) I + 2 mu E; neo-Hookean S = mu (I - C^-1) + lam ln(J) C^-1."""
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_SELF, [[0.0, 0.0], [1.0, 1.0]], [4, 4],
                                         dolfinx.mesh.CellType.quadrilateral)
    mat = make_law(law, 1000.0, 0.3)
    s = Solid(mesh, mat, 1e-9, prefix="test_square_")  # negligible inertia
    F0 = np.array([[1.45, 0.2], [0.1, 0.75]])
    X = s.V.tabulate_dof_coordinates()[:, :2]
    on = np.nonzero(np.isclose(X[:, 0], 0) | np.isclose(X[:, 0], 1)
                    | np.isclose(X[:, 1], 0) | np.isclose(X[:, 1], 1))[0]
    U = X @ (F0 - np.eye(2)).T
    res = s.step(1.0, prescribed=PrescribedMotion(on, 0.5 * U[on], U[on]))
    assert np.abs(s.u.x.array.reshape(-1, 2) - U).max() < 1e-10
    lam, mu = mat.lame
    C = F0.T @ F0
    if law == "svk":
        E = 0.5 * (C - np.eye(2))
        S = lam * np.trace(E) * np.eye(2) + 2 * mu * E
    else:
        Ci = np.linalg.inv(C)
        S = mu * (np.eye(2) - Ci) + lam * np.log(np.linalg.det(F0)) * Ci
    P = F0 @ S
    work = float(np.sum(res.reactions[1] * U[on]))
    expected = float(np.sum(P * (F0 - np.eye(2))))
    print(law, work, expected)
    assert abs(work / expected - 1) < 1e-8
    # the energy column is the same law's: W(C) in closed form over the unit square
    if law == "svk":
        W = 0.5 * lam * np.trace(E) ** 2 + mu * np.sum(E * E)
    else:
        J = np.linalg.det(F0)
        W = 0.5 * mu * (np.trace(C) - 2) - mu * np.log(J) + 0.5 * lam * np.log(J) ** 2
    assert abs(s.energies()[0] / W - 1) < 1e-10
    s.destroy()
