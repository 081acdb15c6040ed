"""The solid's UFL forms, compiled once, and the constants and fields they read.

One residual serves both Bathe substeps (Eq. 3.15), every step and the static solve:
``rho (A0 u + a_k) . w + C(B0 u + v_k) + P(u) : grad w - rho g . w`` with consistent
mass (Eq. 3.13) and Rayleigh damping ``C = alpha M + beta K`` (Eq. 3.14) on the rate of
Green strain; ``inertia_on`` switches the inertia and the mass damping off (statics,
the consistent a(0), the eigenproblem).
"""

from __future__ import annotations

from dataclasses import dataclass

import dolfinx
import dolfinx.fem.petsc
import numpy as np
import ufl

from fsi.solid import materials


@dataclass(frozen=True)
class SolidForms:
    """The compiled forms with their coefficients: ``uk`` the unknown displacement of
    the solve, ``v_known``/``a_known`` and ``A0``/``B0`` the substep's known fields and
    constants (velocity B0 u + v_known, acceleration A0 u + a_known), ``gyro`` the local
    term -alpha Omega of the rigid fit's Jacobian (:mod:`fsi.solid.rigid_fit`)."""

    uk: dolfinx.fem.Function
    a_known: dolfinx.fem.Function
    v_known: dolfinx.fem.Function
    A0: dolfinx.fem.Constant
    B0: dolfinx.fem.Constant
    inertia_on: dolfinx.fem.Constant
    alpha: dolfinx.fem.Constant
    beta: dolfinx.fem.Constant
    gyro: dolfinx.fem.Constant
    g: dolfinx.fem.Constant
    R: dolfinx.fem.Form  # residual
    J: dolfinx.fem.Form  # its Jacobian + the fit's local term gyro M J
    K: dolfinx.fem.Form  # the material's tangent stiffness alone
    M: dolfinx.fem.Form  # consistent mass
    strain: dolfinx.fem.Form  # int E : E
    energy: dolfinx.fem.Form  # stored energy (per unit depth)

    def velocity(self, u: np.ndarray) -> np.ndarray:
        """The substep's velocity B0 u + v_known at the displacement dofs u."""
        return self.B0.value * u + self.v_known.x.array


def compile_forms(mesh: dolfinx.mesh.Mesh, V: dolfinx.fem.FunctionSpace,
                  law: materials.HyperelasticLaw, density: float,
                  damping: tuple[float, float], g0: tuple[float, float] | np.ndarray
                  ) -> SolidForms:
    """The forms on V for the law, density, Rayleigh ``damping`` (alpha, beta) and body
    force g0 [m/s^2] (its constant is updated later)."""
    uk = dolfinx.fem.Function(V)  # unknown of the substep
    a_known, v_known = dolfinx.fem.Function(V), dolfinx.fem.Function(V)
    A0 = dolfinx.fem.Constant(mesh, 0.0)
    B0 = dolfinx.fem.Constant(mesh, 0.0)
    inertia_on = dolfinx.fem.Constant(mesh, 1.0)
    alpha_value, beta_value = damping
    alpha = dolfinx.fem.Constant(mesh, float(alpha_value))
    beta = dolfinx.fem.Constant(mesh, float(beta_value))
    # the rigid-fit damping's local Jacobian term -alpha Omega M J
    gyro = dolfinx.fem.Constant(mesh, 0.0)
    g = dolfinx.fem.Constant(mesh, np.array(g0, dtype=float))
    rho = density
    w = ufl.TestFunction(V)
    u = uk
    I2 = ufl.Identity(2)
    F = I2 + ufl.grad(u)
    E = 0.5 * (F.T * F - I2)
    S_el = materials.second_piola(law, F)
    W = law.strain_energy(F.T * F)

    # 3 x 3 Gauss points per quadratic quad (degree 5), the standard full
    # integration for 9-node elements (UFL's estimate for SVK would be far higher)
    dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": 5})
    vel = B0 * u + v_known
    acc = A0 * u + a_known
    Edot = ufl.sym(F.T * ufl.grad(vel))
    dE = ufl.sym(F.T * ufl.grad(w))
    R = (
        inertia_on * rho * ufl.inner(acc, w) * dx
        + alpha * inertia_on * rho * ufl.inner(vel, w) * dx
        + ufl.inner(S_el, dE) * dx
        + beta * ufl.inner(materials.small_strain_stress(law, Edot), dE) * dx
        - rho * ufl.inner(g, w) * dx
    )
    R_form = dolfinx.fem.form(R)
    du = ufl.TrialFunction(V)
    # + the one local part of the rigid fit's derivative, the turned mass term
    # gyro M J (gyro = -alpha Omega); the rest of the fit's Jacobian is rank 3
    J_form = dolfinx.fem.form(
        ufl.derivative(R, u, du)
        + gyro * inertia_on * rho * ufl.inner(ufl.as_vector((-du[1], du[0])), w) * dx)
    # tangent stiffness of the material alone (no inertia, damping or substep
    # constants), for extending a boundary move into the body
    K_form = dolfinx.fem.form(
        ufl.derivative(ufl.inner(S_el, dE) * dx, u, ufl.TrialFunction(V)))
    M_form = dolfinx.fem.form(rho * ufl.inner(ufl.TrialFunction(V), w) * dx)
    strain_form = dolfinx.fem.form(ufl.inner(E, E) * dx)
    energy_form = dolfinx.fem.form(W * dx)
    return SolidForms(uk, a_known, v_known, A0, B0, inertia_on, alpha, beta, gyro, g,
                      R_form, J_form, K_form, M_form, strain_form, energy_form)
