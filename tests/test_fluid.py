"""Fluid verification: manufactured solution rates, exact undisturbed flows, reactions."""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import numpy as np
import pytest
import ufl

import geometries
from fsi.fluid.stokes import StokesSolver
from fsi.geometry.kinematics import total_force_torque
from fsi.mesh.remesh import MeshSizes, Remesher
from fsi.physics import flows

from conftest import BOUNDED_COUETTE, load_case

MU = 1.7


def exact_u(x):
    pi = np.pi
    return np.vstack([pi * np.sin(pi * x[0]) ** 2 * np.sin(2 * pi * x[1]),
                      -pi * np.sin(2 * pi * x[0]) * np.sin(pi * x[1]) ** 2])


def ufl_exact(mesh):
    x = ufl.SpatialCoordinate(mesh)
    pi = ufl.pi
    u = ufl.as_vector([pi * ufl.sin(pi * x[0]) ** 2 * ufl.sin(2 * pi * x[1]),
                       -pi * ufl.sin(2 * pi * x[0]) * ufl.sin(pi * x[1]) ** 2])
    p = ufl.cos(pi * x[0]) * ufl.cos(pi * x[1])
    return u, p


def body_force(x):
    """f = -div(2 mu eps(u)) + grad p for the exact fields (div u = 0: -mu lap u)."""
    pi = np.pi
    s, c = np.sin, np.cos
    X, Y = x[0], x[1]
    # u1 = pi sin^2(pi X) sin(2 pi Y); lap u1 = pi^3 [2 cos(2 pi X) - 4 sin^2(pi X)] sin(2 pi Y)
    lap1 = pi**3 * (2 * c(2 * pi * X) - 4 * s(pi * X) ** 2) * s(2 * pi * Y)
    lap2 = -(pi**3) * (2 * c(2 * pi * Y) - 4 * s(pi * Y) ** 2) * s(2 * pi * X)
    px = -pi * s(pi * X) * c(pi * Y)
    py = -pi * c(pi * X) * s(pi * Y)
    return np.vstack([-MU * lap1 + px, -MU * lap2 + py])


class Manufactured:
    """A 'flow' whose boundary data is the manufactured velocity (all Dirichlet)."""

    closed = True
    periodic = False
    pressure_gradient = 0.0
    h = 0.5
    viscosity = MU

    def velocity(self, x):
        return exact_u(x)


def errors(size: float) -> tuple[float, float, float, float]:
    comm = MPI.COMM_WORLD
    with Remesher(comm, MeshSizes(size, size, 0.0)) as rm:
        data = rm.build(-0.5, 0.5, 0.5, [])
    st = StokesSolver(comm, Manufactured(), body_force=body_force)
    st.set_mesh(data, [], (-0.5, 0.5))
    st.solve([])
    u, p = st.velocity_pressure()
    ue, pe = ufl_exact(data)

    dx = ufl.dx(domain=data)

    def integral(expr):
        return comm.allreduce(dolfinx.fem.assemble_scalar(dolfinx.fem.form(expr * dx)),
                              MPI.SUM)

    eu = np.sqrt(integral(ufl.inner(u - ue, u - ue)))
    eh1 = np.sqrt(integral(ufl.inner(ufl.grad(u - ue), ufl.grad(u - ue))))
    # pressure is defined up to a constant (all-Dirichlet): compare mean-free parts
    area = integral(1.0)
    shift = (integral(p) - integral(pe)) / area
    ep = np.sqrt(integral((p - pe - shift) ** 2))
    st.close()
    return size, eu, eh1, ep


def test_manufactured_solution_rates():
    res = np.array([errors(h) for h in (0.2, 0.1, 0.05, 0.025)])
    rates = np.log(res[:-1, 1:] / res[1:, 1:]) / np.log(res[:-1, :1] / res[1:, :1])
    print("h, |u|L2, |u|H1, |p|L2:\n", res, "\nrates:\n", rates)
    last = rates[-1]
    assert last[0] == pytest.approx(3.0, abs=0.25)
    assert last[1] == pytest.approx(2.0, abs=0.2)
    assert last[2] >= 1.8


@pytest.mark.parametrize("kind", ["double_couette", "poiseuille"])
def test_undisturbed_flow_is_exact(kind):
    comm = MPI.COMM_WORLD
    fl = flows.make(kind, 17.0, 0.02, 0.0015, 0.006)
    with Remesher(comm, MeshSizes(1e-3, 3e-3, 0.01)) as rm:
        data = rm.build(-0.03, 0.03, 0.01, [])
    st = StokesSolver(comm, fl)
    st.set_mesh(data, [], (-0.03, 0.03))
    st.solve([])
    u, p = st.velocity_pressure()
    xu = u.function_space.tabulate_dof_coordinates()[:, :2].T
    xp = p.function_space.tabulate_dof_coordinates()[:, :2].T
    uex = fl.velocity(xu).T.ravel()
    pex = fl.pressure(xp, 0.03)
    scale_u = np.abs(uex).max()
    scale_p = max(np.abs(pex).max(), fl.viscosity * scale_u / 0.01)
    err_u = comm.allreduce(np.abs(u.x.array - uex).max(), MPI.MAX) / scale_u
    err_p = comm.allreduce(np.abs(p.x.array - pex).max(), MPI.MAX) / scale_p
    print(kind, err_u, err_p)
    assert err_u < 1e-12
    assert err_p < 1e-10


# facet tags for surface integrals (only this test uses them)
def particle_tag(k: int) -> int:
    """Facet tag of particle k's interface."""
    return 10 + k



def particle_facets(mesh: dolfinx.mesh.Mesh, loops: list[np.ndarray]) -> dolfinx.mesh.MeshTags:
    """Facet tags ``particle_tag(k)`` on each particle's interface (for surface integrals).

    Exterior facets off the channel walls belong to the particle with the nearest loop.
    """
    tdim = mesh.topology.dim
    mesh.topology.create_connectivity(tdim - 1, tdim)
    facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    mid = dolfinx.mesh.compute_midpoints(mesh, tdim - 1, facets)[:, :2]
    x = mesh.geometry.x
    lo, hi = x[:, :2].min(axis=0), x[:, :2].max(axis=0)
    tol = 1e-9 * float((hi - lo).max())
    wall = np.any((np.abs(mid - lo) < tol) | (np.abs(mid - hi) < tol), axis=1)
    facets, mid = facets[~wall], mid[~wall]
    dist = np.array([np.sqrt(((mid[:, None, :] - lp[None]) ** 2).sum(-1)).min(axis=1)
                     for lp in loops]).reshape(len(loops), len(facets))
    owner = np.argmin(dist, axis=0) if len(loops) else np.zeros(0, dtype=int)
    order = np.argsort(facets)
    vals = np.array([particle_tag(int(k)) for k in owner], dtype=np.int32)
    return dolfinx.mesh.meshtags(mesh, tdim - 1, facets[order].astype(np.int32), vals[order])



def surface_integral(st: StokesSolver, loop: np.ndarray, k: int, center: np.ndarray
                     ) -> np.ndarray:
    """Force and torque on particle k from int sigma n_p ds (n_p out of the particle)."""
    mesh = st.mesh
    u, p = st.velocity_pressure()
    n = -ufl.FacetNormal(mesh)
    sigma = 2 * st.flow.viscosity * ufl.sym(ufl.grad(u)) - p * ufl.Identity(2)
    tags = particle_facets(mesh, [loop])
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)(particle_tag(k))
    x = ufl.SpatialCoordinate(mesh)
    t = ufl.dot(sigma, n)
    d = x - ufl.as_vector(center)
    forms = [t[0] * ds, t[1] * ds, (d[0] * t[1] - d[1] * t[0]) * ds]
    return np.array([mesh.comm.allreduce(
        dolfinx.fem.assemble_scalar(dolfinx.fem.form(f)), MPI.SUM) for f in forms])


def test_reaction_matches_surface_integral():
    """Consistent nodal reaction vs int sigma.n on a fixed, tilted ellipse (Couette and
    Poiseuille): they agree on a fine mesh, and on a coarse mesh the reaction is the
    more accurate of the two (closer to the fine-mesh value)."""
    comm = MPI.COMM_WORLD
    shape = geometries.make("ellipse", 0.009, 3.0)
    c, s = np.cos(0.5), np.sin(0.5)
    R = np.array([[c, -s], [s, c]])
    for kind in ("double_couette", "poiseuille"):
        fl = flows.make(kind, 17.0, 0.02, 0.0015, 0.006)
        out = {}
        for size in (4e-4, 1e-4):
            n = int(np.ceil(shape.perimeter() / size))
            v, m = shape.sample(n + n % 2)
            loop = np.empty((2 * len(v), 2))
            loop[0::2], loop[1::2] = v @ R.T, m @ R.T
            with Remesher(comm, MeshSizes(size, 2e-3, 0.01)) as rm:
                data = rm.build(-0.03, 0.03, 0.01, [loop])
            st = StokesSolver(comm, fl)
            st.set_mesh(data, [loop], (-0.03, 0.03))
            f = st.solve([None])
            F, T = total_force_torque(f[0], loop, np.zeros(2))
            out[size] = (np.array([F[0], F[1], T]), surface_integral(st, loop, 0, np.zeros(2)))
            st.close()
        fine_r, fine_s = out[1e-4]
        coarse_r, coarse_s = out[4e-4]
        fs = max(np.abs(fine_r[:2]).max(), abs(fine_r[2]) / 0.0045)
        scale = np.array([fs, fs, fs * 0.0045])
        print(kind, fine_r, fine_s, coarse_r, coarse_s)
        assert np.all(np.abs(fine_r - fine_s) / scale < 2e-3)
        err_r = np.abs(coarse_r - fine_r) / scale
        err_s = np.abs(coarse_s - fine_r) / scale
        assert err_r.max() < 5e-3
        assert err_r.max() < err_s.max()


# the bounded-Couette ellipse as a rigid particle held still off the centre line
HELD = ["particles.0.model=rigid", "particles.0.center=[0.001, 0.003]",
        "particles.0.angle=30.0", "time.end=0.5"]


@pytest.mark.parametrize("kind", ["double_couette", "poiseuille"])
def test_forces_scale_with_viscosity_and_flow_speed(tmp_path, kind):
    """Stokes flow is linear in mu and in the boundary data: through the ordinary path
    (Simulation.prepare: mesh, factorisation, the walls' and inlet's data, Poiseuille's
    outlet pressure and its datum at the particle) the force and torque on a rigid
    ellipse held still off the centre line are 6 x at 2 mu and 3 x the flow speed, its
    resistance to the rigid modes 2 x, the nodal forces 6 x (the meshes are the same).
    Measured to <= 2e-13 relative (round-off; asserted 1e-10). Fails with a wall speed
    entering squared (the wrench 18 x), and with a Poiseuille pressure gradient without
    mu in the outlet pressure (in the nodal forces: a uniform pressure level leaves the
    net wrench alone, not a soft particle)."""
    from fsi.simulation.simulation import Simulation

    out = {}
    for mu, speed in ((17.0, 0.0015), (34.0, 0.0045)):
        d = tmp_path / f"{mu}"
        d.mkdir()
        flow = [f"flow.kind={kind}", f"flow.viscosity={mu}", f"flow.wall_speed={speed}",
                f"flow.max_speed={speed}"]
        sim = Simulation(load_case(d, BOUNDED_COUETTE, [*HELD, *flow]), MPI.COMM_WORLD)
        try:
            loads = sim.prepare()
            out[mu] = (loads.F0, loads.A, loads.forces[0])
        finally:
            sim.close()
    (F0, A, f), (F1, A1, f1) = out[17.0], out[34.0]
    print(kind, "wrench", F0, "ratio - 6", F1 / F0 - 6.0, "resistance ratio - 2",
          np.abs(A1 / A - 2.0).max(), "nodal", np.abs(f1 - 6.0 * f).max() / np.abs(f).max())
    assert min(abs(F0[0]), abs(F0[1]), abs(F0[2]) / 0.0045) > 1e-3 * np.abs(F0[:2]).max()
    assert np.abs(F1 - 6.0 * F0).max() < 1e-10 * np.abs(F0).max()
    assert abs(F1[2] / F0[2] - 6.0) < 6e-10
    assert np.abs(A1 - 2.0 * A).max() < 1e-10 * np.abs(A).max()
    assert np.abs(f1 - 6.0 * f).max() < 1e-10 * np.abs(f).max()

