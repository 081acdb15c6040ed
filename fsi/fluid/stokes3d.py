"""Quasi-static Stokes flow in a box around rigid particles, P2-P1 Taylor-Hood on
tetrahedra, MUMPS (paper §3.1, Eqs. 3.4-3.9, in three dimensions).

The bilinear form is compiled once and bound to each mesh. On each mesh the matrix
``K`` is assembled without boundary conditions, a copy has its Dirichlet rows and
columns eliminated and is factorised (LU; ``benchmarks/solver_3d.py`` compares the
choices), and any Dirichlet data g is one back-substitution, ``K_bc x = -K g``
(x = g on the Dirichlet dofs). All the box's faces carry the undisturbed flow (the
walls at y = +-h move with it, the other faces are the window's ends, as in 2D);
the pressure is fixed at one corner to the undisturbed pressure there.

``method="iterative"`` solves instead with MINRES, preconditioned by the block
diagonal diag(K_uu, M_p / mu) (the velocity block and the pressure mass matrix over
the viscosity, spectrally equivalent to the Schur complement): GAMG on the first, with
the six rigid modes as its near null space, Jacobi on the second. No factorisation,
one Krylov solve per right-hand side. ``method="auto"`` takes the direct solver on a
mesh below ``iterative_from`` unknowns and the iterative one from there: the LU is
faster up to the sizes measured on this 24 GB machine (4.9 x at 53k dofs, 1.4 x at
231k), its factor 8 GB at 231k and growing as N^1.5 (docs/three-d.md, "The Stokes
solver by size").

The force and torque the fluid exerts on a particle are the consistent reactions,
minus the momentum residual K x at its surface dofs, summed (and their moments about
its centre). With F(V) = F0 + A V (6 per particle: velocity and angular velocity) F0
is one solve with the particles held still, and A's columns one solve per unit rigid
mode, all on one factorisation (:meth:`Stokes3D.resistance`).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Protocol

from mpi4py import MPI

import basix
import basix.ufl
import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl
from petsc4py import PETSc

from fsi.fluid.stokes import sym_grad
from fsi.mesh.box import OUTER, PARTICLE
from fsi.runtime.linalg import SolverError, mumps_lu, solve_columns
from fsi.runtime.petsc_options import OptionsScope, OptionValue, merged
from fsi.runtime.timings import Timings


class Flow3D(Protocol):
    """An undisturbed flow: velocity and pressure at points x (3, n)."""

    @property
    def viscosity(self) -> float: ...

    def velocity(self, x: np.ndarray) -> np.ndarray: ...

    def pressure(self, x: np.ndarray) -> np.ndarray: ...


class Stokes3D:
    """Stokes flow in the box around rigid particles; one factorisation per mesh."""

    def __init__(self, comm: MPI.Intracomm, flow: Flow3D, timings: Timings | None = None,
                 prefix: str = "fsi_stokes3d_",
                 petsc_options: Mapping[str, OptionValue] | None = None,
                 method: str = "direct", iterative_from: int = 300_000) -> None:
        """PETSc options for the solver go under ``prefix``; ``method``: "direct" (MUMPS
        LU), "iterative" (MINRES, block-diagonal GAMG and Jacobi) or "auto" (direct
        below ``iterative_from`` unknowns, iterative from there, chosen on each mesh)."""
        if method not in ("auto", "direct", "iterative"):
            raise ValueError(f"method {method!r}: 'auto', 'direct' or 'iterative'")
        self.method = method
        self.iterative_from = iterative_from
        self.comm = comm
        self.flow = flow
        self.timings = timings if timings is not None else Timings()
        self.prefix = prefix
        self._user_options = petsc_options
        self._options: OptionsScope | None = None
        self.active = ""  # the method of the current mesh
        if method != "auto":
            self._use(method)
        coord = basix.ufl.element("Lagrange", "tetrahedron", 2,
                                  basix.LagrangeVariant.equispaced, shape=(3,))
        self.domain = ufl.Mesh(coord)
        P2 = basix.ufl.element("Lagrange", "tetrahedron", 2, shape=(3,))
        P1 = basix.ufl.element("Lagrange", "tetrahedron", 1)
        self.element = basix.ufl.mixed_element([P2, P1])
        W = ufl.FunctionSpace(self.domain, self.element)
        u, p = ufl.TrialFunctions(W)
        v, q = ufl.TestFunctions(W)
        self.mu = ufl.Constant(self.domain)

        a = (2 * self.mu * ufl.inner(sym_grad(u), sym_grad(v)) * ufl.dx
             - p * ufl.div(v) * ufl.dx - q * ufl.div(u) * ufl.dx)
        self.compiled = dolfinx.fem.compile_form(comm, a)
        # the preconditioner of the iterative solver: diag(K_uu, M_p / mu)
        a_pc = (2 * self.mu * ufl.inner(sym_grad(u), sym_grad(v)) * ufl.dx
                + p * q / self.mu * ufl.dx)
        self.compiled_pc = (dolfinx.fem.compile_form(comm, a_pc) if method != "direct"
                            else None)
        self.P: PETSc.Mat | None = None
        self._petsc_objects: list[PETSc.Object] = []  # the iterative solver's
        self.iterations: list[int] = []  # Krylov iterations of each solve of resistance()
        self.K: PETSc.Mat | None = None
        self.K_bc: PETSc.Mat | None = None
        self.ksp: PETSc.KSP | None = None

    @staticmethod
    def default_petsc_options() -> dict[str, OptionValue]:
        """MUMPS LU with its automatic ordering."""
        return {"ksp_type": "preonly", "pc_type": "lu", "pc_factor_mat_solver_type": "mumps"}

    @staticmethod
    def iterative_petsc_options() -> dict[str, OptionValue]:
        """MINRES to a relative residual of 1e-10, block-diagonal fieldsplit: GAMG (one
        V-cycle) on the velocity, Jacobi on the pressure mass matrix."""
        return {"ksp_type": "minres", "ksp_rtol": 1e-10, "ksp_atol": 0.0,
                "ksp_max_it": 2000, "pc_type": "fieldsplit",
                "pc_fieldsplit_type": "additive",
                "fieldsplit_u_ksp_type": "preonly", "fieldsplit_u_pc_type": "gamg",
                "fieldsplit_u_pc_gamg_threshold": 0.02,
                "fieldsplit_u_mg_levels_ksp_type": "chebyshev",
                "fieldsplit_u_mg_levels_pc_type": "jacobi",
                "fieldsplit_p_ksp_type": "preonly", "fieldsplit_p_pc_type": "jacobi"}

    def _use(self, method: str) -> None:
        """Put ``method``'s options (its defaults and the user's) under the prefix."""
        if method == self.active:
            return
        if self._options is not None:
            self._options.close()
        defaults = (self.default_petsc_options() if method == "direct"
                    else self.iterative_petsc_options())
        self._options = OptionsScope(self.prefix, merged(defaults, self._user_options))
        self.active = method

    def close(self) -> None:
        self.destroy()
        if self._options is not None:
            self._options.close()
            self._options = None
        self.active = ""

    def set_mesh(self, mesh: dolfinx.mesh.Mesh, facets: dolfinx.mesh.MeshTags,
                 centers: np.ndarray) -> None:
        """Bind the form to ``mesh``, assemble, eliminate the Dirichlet dofs (the box's
        faces, every particle surface, one pressure dof) and factorise. ``centers``
        (N, 3): the particles' centres, the points their torques are taken about."""
        t0 = time.perf_counter()
        self.destroy()
        self.mesh = mesh
        self.centers = np.asarray(centers, dtype=float).reshape(-1, 3)
        W = dolfinx.fem.functionspace(mesh, self.element)
        self.W = W
        mu = dolfinx.fem.Constant(mesh, dolfinx.default_scalar_type(self.flow.viscosity))
        form = dolfinx.fem.create_form(self.compiled, [W, W], mesh, {}, {}, {self.mu: mu})
        K = dolfinx.fem.petsc.assemble_matrix(form)
        K.assemble()
        self.K = K
        t1 = time.perf_counter()
        imap = W.dofmap.index_map
        self.n_owned = imap.size_local
        mesh.topology.create_connectivity(2, 3)
        fdim = 2
        # per velocity component: the W dofs (local) on the box and on each particle,
        # with their coordinates
        self.outer: list[tuple[np.ndarray, np.ndarray]] = []
        self.surface: list[list[tuple[np.ndarray, np.ndarray]]] = [
            [] for _ in range(len(self.centers))]
        for c in range(3):
            sub = W.sub(0).sub(c)
            Vc, _ = sub.collapse()
            xc = Vc.tabulate_dof_coordinates()
            pairs = dolfinx.fem.locate_dofs_topological((sub, Vc), fdim, facets.find(OUTER))
            self.outer.append((pairs[0], xc[pairs[1]]))
            for k in range(len(self.centers)):
                pk = dolfinx.fem.locate_dofs_topological(
                    (sub, Vc), fdim, facets.find(PARTICLE + k))
                self.surface[k].append((pk[0], xc[pk[1]]))
        Q, _ = W.sub(1).collapse()
        gx = mesh.geometry.x
        corner = np.array([mesh.comm.allreduce(float(gx[:, d].min()) if len(gx) else np.inf,
                                               MPI.MIN) for d in range(3)])
        tol = 1e-9 * float(np.abs(corner).max())
        pin = dolfinx.fem.locate_dofs_geometrical(
            (W.sub(1), Q), lambda x: np.linalg.norm(x - corner[:, None], axis=0) < tol)
        self.pin = pin[0]
        self.p_pin = float(self.flow.pressure(corner[:, None])[0])
        bc = np.unique(np.concatenate(
            [d for d, _ in self.outer] + [d for s in self.surface for d, _ in s]
            + [self.pin]).astype(np.int32))
        self.bc_owned = bc[bc < self.n_owned]
        rows = imap.local_to_global(self.bc_owned).astype(PETSc.IntType)
        K_bc = K.duplicate(copy=True)
        K_bc.zeroRowsColumns(rows, 1.0)
        self.K_bc = K_bc
        t2 = time.perf_counter()
        if self.method == "auto":
            self._use("iterative" if self.dofs >= self.iterative_from else "direct")
        if self.active == "direct":
            try:
                self.ksp = mumps_lu(self.comm, K_bc, self.prefix, "Stokes 3D")
            except SolverError as err:
                raise SolverError(
                    f"{err}, {self.dofs} dofs (MUMPS's factor needs 2 GB at 93k dofs, 8 GB "
                    "at 231k; solver.stokes3d = \"iterative\", or a smaller "
                    "solver.iterative_from with \"auto\", needs no factorisation)"
                ) from None
        else:
            self.ksp = self._iterative(W, mu, rows)
        t3 = time.perf_counter()
        self.x = dolfinx.fem.Function(W)
        self.g = dolfinx.fem.Function(W)
        self.b = K.createVecLeft()
        self.r = K.createVecLeft()
        self.timings.add("assembly", (t1 - t0) + (t2 - t1))
        self.timings.add("factorization", t3 - t2)

    def _iterative(self, W: dolfinx.fem.FunctionSpace, mu: dolfinx.fem.Constant,
                   rows: np.ndarray) -> PETSc.KSP:
        """MINRES on K_bc preconditioned by diag(K_uu, M_p / mu) with the same rows
        eliminated; the fields' index sets carry the velocity's rigid modes to GAMG.
        Set up here (GAMG's hierarchy is built once a mesh)."""
        assert self.compiled_pc is not None and self.K_bc is not None
        form = dolfinx.fem.create_form(self.compiled_pc, [W, W], self.mesh, {}, {},
                                       {self.mu: mu})
        P = dolfinx.fem.petsc.assemble_matrix(form)
        P.assemble()
        P.zeroRowsColumns(rows, 1.0)
        self.P = P
        imap = W.dofmap.index_map
        spaces = [W.sub(i).collapse() for i in range(2)]
        V = spaces[0][0]
        sets, orders = [], []
        for i, (_, dofs) in enumerate(spaces):
            own = np.asarray(dofs, dtype=np.int32)
            own = own[own < self.n_owned]
            # the owned velocity dofs are the collapsed space's owned ones
            assert i == 1 or len(own) == 3 * V.dofmap.index_map.size_local
            order = np.argsort(own)
            orders.append(order)
            sets.append(PETSc.IS().createGeneral(
                imap.local_to_global(own[order]).astype(PETSc.IntType),
                comm=self.comm))  # type: ignore[arg-type]  # an mpi4py comm
        # the velocity's rigid modes, in the order of its index set
        x = V.tabulate_dof_coordinates()[: V.dofmap.index_map.size_local]
        n_v = 3 * len(x)
        modes = []
        for m in range(6):
            vec = np.zeros((len(x), 3))
            if m < 3:
                vec[:, m] = 1.0
            else:
                e = np.zeros(3)
                e[m - 3] = 1.0
                vec[:] = np.cross(e, x)
            pv = PETSc.Vec().createMPI((n_v, PETSc.DECIDE),
                                       comm=self.comm)  # type: ignore[arg-type]
            pv.array[:] = vec.reshape(-1)[orders[0]]
            modes.append(pv)
        # orthonormal, as PETSc's null spaces must be (Gram-Schmidt)
        for i, v in enumerate(modes):
            for u in modes[:i]:
                v.axpy(-v.dot(u), u)
            norm = v.norm()
            assert isinstance(norm, float)
            v.scale(1.0 / norm)
        nsp = PETSc.NullSpace().create(vectors=modes, comm=self.comm)
        ksp = PETSc.KSP().create(self.comm)  # type: ignore[arg-type]  # an mpi4py comm
        ksp.setOperators(self.K_bc, P)
        ksp.setOptionsPrefix(self.prefix)
        pc = ksp.getPC()
        pc.setType("fieldsplit")
        u_is, p_is = sets
        u_is.compose("nearnullspace", nsp)
        pc.setFieldSplitIS(("u", u_is), ("p", p_is))
        ksp.setFromOptions()
        ksp.setUp()
        self._petsc_objects = [u_is, p_is, nsp, *modes]
        return ksp

    @property
    def dofs(self) -> int:
        """Global number of unknowns (velocity and pressure)."""
        imap = self.W.dofmap.index_map
        return int(imap.size_global * self.W.dofmap.index_map_bs)

    def _rhs(self, walls: bool, modes: dict[int, np.ndarray], out: np.ndarray) -> None:
        """-K g into ``out`` (owned entries), g on the Dirichlet dofs: the undisturbed
        flow on the box (``walls``) and particle k moving with the rigid mode
        modes[k] = (V, omega) (others held still)."""
        g = self.g.x.array
        g[:] = 0.0
        if walls:
            for c, (d, xy) in enumerate(self.outer):
                g[d] = self.flow.velocity(xy.T)[c]
            g[self.pin] = self.p_pin
        for k, mode in modes.items():
            for c, (d, xy) in enumerate(self.surface[k]):
                u = mode[:3] + np.cross(mode[3:], xy - self.centers[k])
                g[d] = u[:, c]
        assert self.K is not None
        self.K.mult(self.g.x.petsc_vec, self.b)
        arr = self.b.array
        arr *= -1.0
        arr[self.bc_owned] = g[self.bc_owned]
        out[:] = arr

    def _wrenches(self, xarr: np.ndarray) -> np.ndarray:
        """Force and torque (6N, columns) the fluid exerts on each particle in each
        solution column: minus the momentum residual at its surface dofs."""
        assert self.K is not None
        n = len(self.centers)
        out = np.zeros((6 * n, xarr.shape[1]))
        xv = self.x.x.petsc_vec
        for j in range(xarr.shape[1]):
            xv.array[:] = xarr[:, j]
            self.K.mult(xv, self.r)
            res = self.r.array_r
            for k in range(n):
                F = np.zeros(3)
                T = np.zeros(3)
                for c, (d, xy) in enumerate(self.surface[k]):
                    own = d < self.n_owned
                    f = -res[d[own]]
                    F[c] += f.sum()
                    e = np.zeros(3)
                    e[c] = 1.0
                    T += np.cross(xy[own] - self.centers[k], e).T @ f
                out[6 * k:6 * k + 3, j] = F
                out[6 * k + 3:6 * k + 6, j] = T
        return np.asarray(self.comm.allreduce(out, MPI.SUM))

    def resistance(self) -> tuple[np.ndarray, np.ndarray]:
        """(F0, A): the wrench (6N,) on the particles held still in the undisturbed
        flow, and the resistance (6N, 6N), F(V) = F0 + A V, from 1 + 6N solves on one
        factorisation. ``self.x`` ends up holding the last solution."""
        assert self.ksp is not None and self.K is not None
        n = len(self.centers)
        problems: list[tuple[bool, dict[int, np.ndarray]]] = [(True, {})]
        for k in range(n):
            for m in range(6):
                e = np.zeros(6)
                e[m] = 1.0
                problems.append((False, {k: e}))
        self.iterations = []
        xarr = solve_columns(self.comm, self.ksp, self.b, len(problems),
                             lambda j, col: self._rhs(*problems[j], col),
                             "Stokes 3D solve", self.timings, self.iterations)
        t0 = time.perf_counter()
        W = self._wrenches(xarr)
        self.timings.add("transfer", time.perf_counter() - t0)
        return W[:, 0], W[:, 1:]

    def solve(self, velocities: np.ndarray) -> np.ndarray:
        """The flow with the undisturbed flow on the box and each particle moving at
        its (V, omega) (N, 6) into ``self.x``; the wrenches (6N,) on the particles."""
        assert self.ksp is not None
        vel = np.asarray(velocities, dtype=float).reshape(-1, 6)
        xarr = solve_columns(self.comm, self.ksp, self.b, 1,
                             lambda j, col: self._rhs(True, dict(enumerate(vel)), col),
                             "Stokes 3D solve", self.timings)
        W = self._wrenches(xarr)
        self.x.x.petsc_vec.array[:] = xarr[:, 0]
        self.x.x.scatter_forward()
        return W[:, 0]

    def velocity_pressure(self) -> tuple[dolfinx.fem.Function, dolfinx.fem.Function]:
        """Velocity and pressure of the current solution (collapsed copies)."""
        return self.x.sub(0).collapse(), self.x.sub(1).collapse()

    def destroy(self) -> None:
        for name in ("ksp", "K", "K_bc", "P", "b", "r"):
            obj = getattr(self, name, None)
            if obj is not None:
                obj.destroy()
            setattr(self, name, None)
        for obj in getattr(self, "_petsc_objects", []):
            obj.destroy()
        self._petsc_objects = []
