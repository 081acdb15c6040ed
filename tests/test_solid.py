"""Solid verification: Turek-Hron CSM1 (static) and CSM3 (dynamic), Bathe order in time.

Turek & Hron (2006) on their own geometry (tests/turek_hron.py): the 0.35 m x 0.02 m beam
behind the cylinder, clamped on the cylinder's arc; rho = 1000, nu = 0.4, mu_s = 0.5e6 Pa
(E = 1.4e6 Pa, plane strain), gravity 2 m/s^2. Point A is the middle of the free end.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

from mpi4py import MPI

import dolfinx
import numpy as np
import pytest
import ufl

from fsi.solid.materials import make_law
from fsi.solid.solid import PrescribedMotion, Solid

import turek_hron as th

CSM1 = np.array([-7.187e-3, -66.10e-3])
CSM3_MEAN = np.array([-14.305e-3, -63.607e-3])
CSM3_AMP = np.array([14.305e-3, 65.160e-3])
CSM3_FREQ = 1.0995
# the frequency's bound: the converged offset is -0.47 % (docs/verification.md: not dt,
# mesh or window; within the +-0.55 % that one period read on a 5 ms grid resolves)
CSM3_FREQ_TOL = 0.006
# CSM3's measures are taken over the full periods of uy inside this window [s], the same
# physical interval at every resolution
CSM3_WINDOW = (5.0, 10.0)


def beam(nx: int, ny: int,
         body_force: tuple[float, float] | Callable[[float], np.ndarray] = (0.0, -2.0)
         ) -> tuple[Solid, int]:
    """The Turek-Hron beam on nx x ny Q2 elements, and point A's node."""
    s = Solid(th.beam_mesh(nx, ny), make_law("svk", 1.4e6, 0.4), 1000.0, clamp=th.on_clamp,
              body_force=body_force, length_scale=0.35, prefix="test_beam_")
    xyz = s.V.tabulate_dof_coordinates()[:, :2]
    iA = int(np.argmin(np.linalg.norm(xyz - th.POINT_A, axis=1)))
    assert np.linalg.norm(xyz[iA] - th.POINT_A) < 1e-12  # A is a node
    return s, iA


def csm1(nx: int, ny: int) -> np.ndarray:
    """CSM1's displacement of A (static equilibrium under gravity)."""
    s, iA = beam(nx, ny)
    s.solve_static()
    out = s.u.x.array.reshape(-1, 2)[iA].copy()
    s.destroy()
    return out


def test_reference_geometry():
    """The mesh is the reference's domain: its area converges to the exact one at the
    rate of the curved Q2 boundary (h^4), the clamp is the arc's 2 ny + 1 nodes."""
    errors = []
    for nx, ny in [(10, 1), (20, 2), (40, 4)]:
        mesh = th.beam_mesh(nx, ny)
        dx = ufl.dx(domain=mesh, metadata={"quadrature_degree": 8})
        area = dolfinx.fem.assemble_scalar(dolfinx.fem.form(1.0 * dx))
        errors.append(abs(area / th.area() - 1))
        V = dolfinx.fem.functionspace(mesh, ("Lagrange", 2, (2,)))
        assert len(dolfinx.fem.locate_dofs_geometrical(V, th.on_clamp)) == 2 * ny + 1
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("area errors", errors, "rates", rates)
    assert errors[-1] < 1e-7 and np.all(rates > 3.8)


CSM1_RESOLUTIONS = [(20, 2), (40, 4), (80, 8), (160, 16)]
CSM1_TOL = [0.015, 0.005, 0.002, 0.0005]  # relative error bound at each resolution


def test_csm1_converges_to_the_reference():
    """CSM1 at four resolutions: each within its bound, the finest within 0.05 %, the
    errors of one sign (no crossing of the reference) and falling at least as h^1.5."""
    errs = []
    for (nx, ny), tol in zip(CSM1_RESOLUTIONS, CSM1_TOL, strict=True):
        uA = csm1(nx, ny)
        err = uA / CSM1 - 1
        print(f"CSM1 {nx}x{ny}: uA = {uA}, relative error {err}")
        assert np.all(np.abs(err) < tol)
        errs.append(err)
    errs = np.array(errs)
    assert np.all(errs < 0)  # the discrete beam is stiffer: approaches from below
    order = np.log2(errs[:-1] / errs[1:])
    print("CSM1 observed order (ux, uy) per refinement", order)
    assert np.all(order > 1.5)


@pytest.mark.validate
def test_csm1_limit():
    """320 x 32 and the Richardson limit from 160 x 16 and 320 x 32 (observed order 2)
    within 0.01 % of the reference (whose last digit is 0.007 % of ux and of uy)."""
    fine, finer = csm1(160, 16), csm1(320, 32)
    limit = (4 * finer - fine) / 3
    print("CSM1 320x32 error", finer / CSM1 - 1, "Richardson limit", limit,
          "error", limit / CSM1 - 1)
    assert np.all(np.abs(finer / CSM1 - 1) < 1e-4)
    assert np.all(np.abs(limit / CSM1 - 1) < 1e-4)


@functools.cache
def csm3_history(nx: int, ny: int, dt: float, end: float = CSM3_WINDOW[1]) -> tuple[
        np.ndarray, np.ndarray]:
    """CSM3: the beam released from rest under gravity; times and A's displacement."""
    s, iA = beam(nx, ny)
    n = int(round(end / dt))
    uA = np.zeros((n + 1, 2))
    for k in range(n):
        s.step(dt)
        uA[k + 1] = s.u.x.array.reshape(-1, 2)[iA]
    s.destroy()
    return np.arange(n + 1) * dt, uA


@dataclass(frozen=True)
class Oscillation:
    """Windowed CSM3 measures of A's displacement (ux, uy) [m], frequency [Hz]."""

    mean: np.ndarray
    amplitude: np.ndarray
    frequency: float
    periods: int

    def values(self) -> np.ndarray:
        """mean ux, mean uy, amplitude ux, amplitude uy, frequency."""
        return np.concatenate([self.mean, self.amplitude, [self.frequency]])

    def errors(self) -> np.ndarray:
        """Relative errors of values() against the reference."""
        ref = np.concatenate([CSM3_MEAN, CSM3_AMP, [CSM3_FREQ]])
        return self.values() / ref - 1


def windowed(t: np.ndarray, uA: np.ndarray, window: tuple[float, float] = CSM3_WINDOW
             ) -> Oscillation:
    """The full periods of uy inside ``window``, between up-crossings of uy minus its
    window average: per period the max and min of ux and uy, mean = the periods' average
    of (max + min) / 2, amplitude of (max - min) / 2; frequency = periods / (last
    crossing - first crossing), the crossings interpolated linearly."""
    inside = (t >= window[0] - 1e-9) & (t <= window[1] + 1e-9)
    t, u = t[inside], uA[inside]
    y = u[:, 1] - u[:, 1].mean()
    up = np.nonzero((y[:-1] <= 0) & (y[1:] > 0))[0]
    tc = t[up] - y[up] * (t[up + 1] - t[up]) / (y[up + 1] - y[up])
    hi = np.array([u[a:b + 2].max(axis=0) for a, b in zip(up[:-1], up[1:], strict=True)])
    lo = np.array([u[a:b + 2].min(axis=0) for a, b in zip(up[:-1], up[1:], strict=True)])
    return Oscillation(0.5 * (hi + lo).mean(axis=0), 0.5 * (hi - lo).mean(axis=0),
                       float((len(tc) - 1) / (tc[-1] - tc[0])), len(up) - 1)


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_csm3_coarse():
    """20 x 2, dt = 0.005 s: the windowed mean and amplitude within 3 % of the
    reference, the frequency within 0.6 % (measured -0.10 %), over the five full periods
    in [5, 10] s."""
    osc = windowed(*csm3_history(20, 2, 0.005))
    print("CSM3 20x2 dt 0.005:", osc, "errors", osc.errors())
    assert osc.periods == 5
    assert np.all(np.abs(osc.errors()) < 0.03)
    assert abs(osc.errors()[4]) < CSM3_FREQ_TOL


@pytest.mark.validate
def test_csm3_converges_in_dt():
    """20 x 2, dt = 0.005, 0.0025, 0.00125 s: the last halving changes every measure by
    < 0.2 %, the means' changes fall at least fivefold, the frequency's stay < 0.02 %."""
    vals = np.array([windowed(*csm3_history(20, 2, dt)).values()
                     for dt in (0.005, 0.0025, 0.00125)])
    change = np.abs(np.diff(vals, axis=0)) / np.abs(vals[-1])
    print("CSM3 20x2 values per dt", vals, "relative changes per halving", change)
    assert np.all(change[-1] < 0.002)
    assert np.all(change[-1, :2] < 0.2 * change[0, :2])
    assert np.all(change[:, 4] < 2e-4)


@pytest.mark.validate
def test_csm3_converges_in_h():
    """dt = 0.0025 s, 20 x 2, 40 x 4, 80 x 8: every measure's change falls at least
    twofold per refinement; the finest within 3 % of the reference, its frequency within
    0.6 % (measured -0.44 %)."""
    oscs = [windowed(*csm3_history(nx, ny, 0.0025)) for nx, ny in [(20, 2), (40, 4), (80, 8)]]
    vals = np.array([o.values() for o in oscs])
    d = np.abs(np.diff(vals, axis=0))
    print("CSM3 dt 0.0025 values per mesh", vals, "errors", [o.errors() for o in oscs],
          "changes", d)
    assert all(o.periods == 5 for o in oscs)
    assert np.all(d[1] < 0.5 * d[0])
    assert np.all(np.abs(oscs[-1].errors()) < 0.03)
    assert abs(oscs[-1].errors()[4]) < CSM3_FREQ_TOL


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
    from fsi.particles.deformable import DeformableParticle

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
