"""The strong splits' interface kinematics between frames: the solid's velocities at the
substep times against the fluid on this step's (t_n) mesh (:class:`Transfer`), and the
fluid load's change over the step from the change of configuration
(:class:`GeometricChange`)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from fsi.coupling.contracts import StronglyCoupled
from fsi.coupling.rigid_modes import RigidModes
from fsi.fluid.interface import loop_normals
from fsi.geometry.kinematics import perp, procrustes, rigid_fit, rotation


class GeometricChange:
    """The change of the fluid load over the step from the change of configuration,
    extrapolated from the last two meshes as for rigid particles (second order):
    background force and rigid-mode responses at the same material nodes."""

    def __init__(self, solids: Sequence[StronglyCoupled], now: RigidModes,
                 prev: RigidModes | None,
                 ratio: float = 1.0) -> None:
        self.solids, self.now, self.prev, self.ratio = solids, now, prev, ratio

    def __call__(self, j: int, frac: float, v: np.ndarray,
                 others: list[np.ndarray] | None = None) -> np.ndarray:
        """Particle j's load change at ``frac`` of the step, its loop at velocity ``v``;
        ``others``: every deformable particle's loop velocity at the same time, whose
        rigid rates move the forces the others' modes put on j too."""
        if self.prev is None:
            return np.zeros_like(self.now.background[j])
        d_bg = self.now.background[j] - self.prev.background[j]
        d_modes = self.now.modes[j] - self.prev.modes[j]
        q = self.solids[j].rigid_rates(self.now.loads[j], v)
        if self.ratio != 1.0:
            frac = frac * self.ratio
        change = d_bg + np.tensordot(q, d_modes, axes=1)
        if others is not None and self.now.cross and self.prev.cross:
            for i, (now, prev) in enumerate(zip(self.now.cross[j], self.prev.cross[j],
                                                strict=True)):
                if now is None or prev is None:
                    continue
                qi = self.solids[i].rigid_rates(self.now.loads[i], others[i])
                change = change + np.tensordot(qi, now - prev, axes=1)
        return frac * change


class Transfer:
    """Interface velocities between the solid at a substep time and the fluid on this
    step's (t_n) mesh.

    A velocity at t + s is attached to the material nodes, which have turned by delta
    since t_n. Imposed as is on the t_n mesh, a rigid rotation omega J R(delta) d reads
    as omega cos(delta) J d - omega sin(delta) d: a spurious dilation of rate
    omega delta = O(omega^2 dt) with a net flux (a first-order error, largest in a
    closed channel, where the pinned pressure dof absorbs it as a source). The solid's
    velocities reach the fluid as its loop's rigid motion at the rigid model's rates
    plus the deformation rate turned back (:meth:`solid_to_mesh`, the load split); the
    fluid's reach the solid as U + R(delta) (v - U), the rigid rates kept and the rest
    turned with the body (:meth:`from_mesh`, the motion split), with delta_h = dt/4
    (omega_n + omega_h) (trapezoidal), delta_1 = (dt omega_1 + 4 delta_h) / 3
    (three-point backward). The change of configuration itself is the geometric term's
    (:class:`GeometricChange`), as for rigid particles."""

    def __init__(self, solids: Sequence[StronglyCoupled], modes: RigidModes,
                 v_now: list[np.ndarray], dt: float) -> None:
        self.solids, self.modes, self.loads, self.dt = solids, modes, modes.loads, dt
        self.v_now = v_now  # the solids' loop velocities at t_n
        self.normals = [loop_normals(p.loop_points()) for p in solids]
        self.omega = [float(p.rigid_rates(ld, v)[2])
                      for p, ld, v in zip(solids, modes.loads, v_now, strict=True)]

    def turns(self, j: int, vh: np.ndarray, v1: np.ndarray) -> tuple[float, float]:
        """The turns delta_h, delta_1 of particle j over the substeps, from the rotation
        rates of its interface velocities vh, v1 (either frame: the rates agree)."""
        p, ld = self.solids[j], self.loads[j]
        dh = 0.25 * self.dt * (self.omega[j] + float(p.rigid_rates(ld, vh)[2]))
        d1 = (self.dt * float(p.rigid_rates(ld, v1)[2]) + 4.0 * dh) / 3.0
        return dh, d1

    def _turn(self, j: int, v: np.ndarray, delta: float) -> np.ndarray:
        U = self.solids[j].rigid_rates(self.loads[j], v)[:2]
        return U + (v - U) @ rotation(delta).T  # rows turned by +delta

    def solid_to_mesh(self, x0: np.ndarray, v0: np.ndarray, vh: np.ndarray,
                      v1: np.ndarray, x1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The substep velocities vh, v1 of a solid's loop (positions x0 at t_n, x1 at
        t + dt, velocity v0 at t_n) as the fluid takes them on the t_n mesh: the rigid
        motion of the loop's positions (its best rigid fit: centroid c, turn Delta) at
        the rates the rigid model's kinematics give, U_h = 4 (c_h - c_n)/dt - U_n,
        Omega_h = 4 Delta_h/dt - Omega_n, U_1 = (3 c_1 - 4 c_h + c_n)/dt, Omega_1 =
        (3 Delta_1 - 4 Delta_h)/dt, plus the velocity not explained by that motion's
        own secant velocities (the deformation rate), turned back by -Delta. A rigidly
        turning body gives exactly a rigid field, without the O(Omega^2 dt) dilation
        its nodal secant velocities carry."""
        dt = self.dt
        xh = x0 + 0.25 * dt * (v0 + vh)  # the trapezoidal substep, nodewise
        c0 = x0.mean(axis=0)
        d0 = x0 - c0
        U0, W0 = rigid_fit(d0, v0)
        ch, Dh = procrustes(d0, xh)
        c1, D1 = procrustes(d0, x1)
        rig_h = ch + d0 @ rotation(Dh).T
        rig_1 = c1 + d0 @ rotation(D1).T
        Jd = perp(d0)
        r0 = U0 + W0 * Jd  # v0's rigid part: the fitted motion's secant starts from it
        wh = vh - (4.0 * (rig_h - x0) / dt - r0)
        w1 = v1 - (x0 - 4.0 * rig_h + 3.0 * rig_1) / dt
        Uh, Wh = 4.0 * (ch - c0) / dt - U0, 4.0 * Dh / dt - W0
        U1, W1 = (3.0 * c1 - 4.0 * ch + c0) / dt, (3.0 * D1 - 4.0 * Dh) / dt
        return (Uh + Wh * Jd + wh @ rotation(Dh), U1 + W1 * Jd + w1 @ rotation(D1))

    def from_mesh(self, j: int, vh: np.ndarray, v1: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
        """The fluid's interface velocities on the t_n mesh as the solid's, at the
        substep times."""
        dh, d1 = self.turns(j, vh, v1)
        return self._turn(j, vh, dh), self._turn(j, v1, d1)

    def turn_load(self, j: int, load: np.ndarray, v: np.ndarray, delta: float
                  ) -> np.ndarray:
        """A load on solid j between the t_n mesh and the body turned by delta (+delta:
        the mesh's load as the solid at the substep time takes it; -delta: the solid's
        as the fluid on the t_n mesh must supply it), at the iterate's interface
        velocity v: its uniform pressure turned with the body, the rest kept.

        The uniform pressure p_c is the projection on the nodal normals g of the frame
        the load is in (minus a unit pressure's nodal loads,
        :func:`fsi.fluid.interface.loop_normals`, on the t_n loop, turned with the body
        for a load from the solid) of what the mesh's background force and rigid-mode
        responses do not give at v's rigid rates. In a closed channel the
        free-interface solve carries a pressure level of its own, set by the solid's
        area strain, which the pinned background and mode solves do not: on the turned
        body it pushes along the turned normals R(delta) g, and put on the t_n mesh as
        it is, p_c (R(delta) g - g) is a tangential load with a torque of order
        2 A p_c delta = O(dt) (a first-order error in time). The rest is not turned:
        the fluid's load on a deforming body is not attached to its material frame
        (turning it all makes a bending fibre's torque imbalance first order,
        benchmarks/fibre_time_order.py)."""
        q = self.solids[j].rigid_rates(self.loads[j], v)
        rigid = self.modes.background[j] + np.tensordot(q, self.modes.modes[j], axes=1)
        # the normals of the frame the load is in: the mesh's, or the turned body's
        g = self.normals[j] if delta >= 0.0 else self.normals[j] @ rotation(-delta).T
        pc = float(np.sum(g * (load - rigid)) / np.sum(g * g))
        return load + pc * (g @ rotation(delta).T - g)  # rows turned by +delta
