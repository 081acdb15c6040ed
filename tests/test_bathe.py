"""The Bathe integrator alone (fsi.solid.bathe, paper Eq. 3.15) on one degree of freedom,
m u'' + c u' + k u = f(t), each substep a scalar linear solve: no FEM, milliseconds."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fsi.solid import bathe


def solve(sub: bathe.Substep, m: float, c: float, k: float, f: float) -> float:
    """The substep's equation m (A0 u + a_k) + c (B0 u + v_k) + k u = f for u."""
    return float((f - m * sub.a_known - c * sub.v_known) / (m * sub.A0 + c * sub.B0 + k))


def run(m: float, c: float, k: float, f: Callable[[float], float], u: float, v: float,
        dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """n Bathe steps from (u, v) with a consistent a(0); the (u, v) history."""
    a = (f(0.0) - c * v - k * u) / m
    us, vs = [u], [v]
    t = 0.0
    for _ in range(n):
        first = bathe.first_substep(dt, u, v, a)
        uh = solve(first, m, c, k, f(t + 0.5 * dt))
        vh = bathe.half_velocity(dt, u, v, uh)
        second = bathe.second_substep(dt, u, v, uh, vh)
        u1 = solve(second, m, c, k, f(t + dt))
        v1, a1 = bathe.end_rates(dt, u, v, uh, vh, u1)
        u, v, a = u1, float(v1), float(a1)
        t += dt
        us.append(u)
        vs.append(v)
    return np.array(us), np.array(vs)


def free(t: float) -> float:
    return 0.0


def test_second_order_in_time():
    """The undamped oscillator (omega = 2 pi) over one period: the error of the end state
    (u, v/omega) falls ~4x per halving of dt (measured orders 1.991, 1.998, 1.999)."""
    w = 2.0 * np.pi
    errors = []
    for n in (20, 40, 80, 160):
        us, vs = run(1.0, 0.0, w**2, free, 1.0, 0.0, 1.0 / n, n)
        errors.append(np.hypot(us[-1] - np.cos(w), (vs[-1] + w * np.sin(w)) / w))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("errors", errors, "orders", orders)
    assert np.all(orders >= 1.95)
    assert np.all(orders <= 2.1)


def energy(u: np.ndarray, v: np.ndarray, m: float, k: float) -> np.ndarray:
    return 0.5 * m * v**2 + 0.5 * k * u**2


def test_undamped_energy_does_not_grow_and_small_dissipation():
    """Undamped: the energy never grows, at any omega dt; at omega dt = 0.1 the scheme
    loses 4.4e-5 of it per period (measured), at omega dt = 1 0.59 % per step and at
    omega dt = 1000 all but 2.5e-5 per step (Bathe's high-frequency damping)."""
    k = 1.0
    for wdt in (0.1, 1.0, 10.0, 1000.0):
        us, vs = run(1.0, 0.0, k, free, 1.0, 0.0, wdt, 200)
        e = energy(us, vs, 1.0, k)
        assert np.all(np.diff(e) <= 1e-15 * e[0])
    steps = int(round(2.0 * np.pi / 0.1))  # ~ one period at omega dt = 0.1
    us, vs = run(1.0, 0.0, k, free, 1.0, 0.0, 0.1, 10 * steps)
    loss = (1.0 - energy(us, vs, 1.0, k)[-1] / energy(us, vs, 1.0, k)[0]) / 10.0
    print("energy lost per period at omega dt = 0.1:", loss)
    assert 0.0 < loss < 5e-5
    us, vs = run(1.0, 0.0, k, free, 1.0, 0.0, 1.0, 1)
    per_step = 1.0 - energy(us, vs, 1.0, k)[-1] / 0.5
    print("energy lost in one step at omega dt = 1:", per_step)
    assert 0.005 < per_step < 0.007
    us, vs = run(1.0, 0.0, k, free, 1.0, 0.0, 1000.0, 2)
    e = energy(us, vs, 1.0, k) / 0.5
    print("energy left after one and two steps at omega dt = 1000:", e[1:])
    assert e[1] < 3e-5 and e[2] < 1e-9


def test_forced_damped_oscillator():
    """m u'' + c u' + k u = F cos(W t) from rest: the exact solution (steady response
    plus the decaying transient) matched to 8e-5 at dt = T/400 (measured 6.8e-5), the
    error falling ~4x per halving of dt."""
    m, c, k, F, W = 2.0, 0.6, 18.0, 1.5, 2.0
    wn = np.sqrt(k / m)
    zeta = c / (2.0 * np.sqrt(k * m))
    wd = wn * np.sqrt(1.0 - zeta**2)
    H = F / (k - m * W**2 + 1j * c * W)  # steady response u_p = Re(H e^{iWt})
    up0, vp0 = H.real, -W * H.imag
    A, B = -up0, (-vp0 - zeta * wn * up0) / wd  # transient from u(0) = v(0) = 0

    def exact(t: float) -> float:
        transient = np.exp(-zeta * wn * t) * (A * np.cos(wd * t) + B * np.sin(wd * t))
        return float(transient + (H * np.exp(1j * W * t)).real)

    T = 5.0
    errors = []
    for n in (400, 800):
        us, _ = run(m, c, k, lambda t: F * np.cos(W * t), 0.0, 0.0, T / n, n)
        ts = np.linspace(0.0, T, n + 1)
        errors.append(max(abs(us[i] - exact(ts[i])) for i in range(n + 1)))
    print("max errors", errors)
    assert errors[0] < 8e-5
    assert 3.8 < errors[0] / errors[1] < 4.2
