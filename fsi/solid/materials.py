"""Hyperelastic material laws as strain energies W(C) (paper §3.2, Eq. 3.9-3.11).

A law is a small frozen dataclass with ``strain_energy(C)``, the stored energy per
unit reference area of the right Cauchy-Green tensor ``C = F^T F``. The second
Piola-Kirchhoff stress is derived from it, ``S = 2 dW/dC`` (:func:`second_piola`,
by ``ufl.diff``), so the energy column of the time series and the stress the solid
feels cannot disagree. Adding a law is one more dataclass here and a name in
:func:`make_law`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol

import ufl


class HyperelasticLaw(Protocol):
    """What the solid needs of a material law."""

    # read-only: the laws are frozen dataclasses
    @property
    def youngs_modulus(self) -> float: ...

    @property
    def poisson_ratio(self) -> float: ...

    @property
    def plane(self) -> str: ...

    # True: the energy is defined only for J = det F > 0 (it has ln J); the solid then
    # makes inverted elements give NaN, so Newton fails and retries instead of
    # converging to a mirrored state (J from C alone cannot tell J < 0)
    @property
    def positive_jacobian_only(self) -> bool: ...

    @property
    def lame(self) -> tuple[float, float]: ...

    def strain_energy(self, C: ufl.core.expr.Expr) -> ufl.core.expr.Expr: ...


def lame(youngs_modulus: float, poisson_ratio: float, plane: str) -> tuple[float, float]:
    """Lame constants (lambda, mu) [Pa]; plane stress uses the reduced lambda."""
    E, nu = youngs_modulus, poisson_ratio
    if not -1.0 < nu < 0.5:
        raise ValueError(f"poisson_ratio = {nu!r}: must be in (-1, 0.5); the incompressible "
                         "limit 0.5 is not supported (it needs a mixed u-p solid)")
    mu = E / (2.0 * (1.0 + nu))
    lam = E * nu / ((1.0 + nu) * (1.0 - 2.0 * nu))
    if plane == "stress":
        lam = 2.0 * lam * mu / (lam + 2.0 * mu)
    return lam, mu


@dataclass(frozen=True, slots=True)
class _Isotropic:
    """The elastic constants every law here takes (SI)."""

    youngs_modulus: float
    poisson_ratio: float
    plane: str = "strain"  # strain | stress

    @property
    def lame(self) -> tuple[float, float]:
        return lame(self.youngs_modulus, self.poisson_ratio, self.plane)


@dataclass(frozen=True, slots=True)
class StVenantKirchhoff(_Isotropic):
    """The paper's law: W = lambda/2 tr(E)^2 + mu E:E with E = (C - I)/2 (Eq. 3.10)."""

    positive_jacobian_only: ClassVar[bool] = False

    def strain_energy(self, C: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
        lam, mu = self.lame
        E = 0.5 * (C - ufl.Identity(2))
        return 0.5 * lam * ufl.tr(E) ** 2 + mu * ufl.inner(E, E)


@dataclass(frozen=True, slots=True)
class NeoHookean(_Isotropic):
    """Compressible neo-Hookean, W = mu/2 (tr C - 2) - mu ln J + lambda/2 (ln J)^2,
    J = sqrt(det C): the same small-strain limit as SVK, stable in strong compression."""

    positive_jacobian_only: ClassVar[bool] = True

    def strain_energy(self, C: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
        lam, mu = self.lame
        lnJ = 0.5 * ufl.ln(ufl.det(C))
        return 0.5 * mu * (ufl.tr(C) - 2.0) - mu * lnJ + 0.5 * lam * lnJ**2


LAWS: tuple[str, ...] = ("svk", "neo_hookean")


def make_law(name: str, youngs_modulus: float, poisson_ratio: float,
             plane: str = "strain") -> HyperelasticLaw:
    """The law called ``name`` in a case file (``particles.law``)."""
    if name == "svk":
        return StVenantKirchhoff(youngs_modulus, poisson_ratio, plane)
    if name == "neo_hookean":
        return NeoHookean(youngs_modulus, poisson_ratio, plane)
    raise ValueError(f"unknown material law {name!r}; allowed: {', '.join(LAWS)}")


def second_piola(law: HyperelasticLaw, F: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """S = 2 dW/dC at C = F^T F (Eq. 3.9); NaN where J <= 0 if the law needs J > 0
    (the factor is exactly 1 with zero derivative elsewhere)."""
    C = ufl.variable(F.T * F)
    S = 2.0 * ufl.diff(law.strain_energy(C), C)
    if law.positive_jacobian_only:
        J = ufl.det(F)
        S = ufl.conditional(ufl.gt(J, 0.0), 1.0, ufl.sqrt(-1.0 - J * J)) * S
    return S


def small_strain_stress(law: HyperelasticLaw, E: ufl.core.expr.Expr) -> ufl.core.expr.Expr:
    """The law's linearisation at C = I, lambda tr(E) I + 2 mu E (the stiffness part of
    Rayleigh damping acts through it on the Green-strain rate, Eq. 3.14)."""
    lam, mu = law.lame
    return lam * ufl.tr(E) * ufl.Identity(2) + 2.0 * mu * E
