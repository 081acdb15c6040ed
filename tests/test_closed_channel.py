"""A closed channel (double Couette: every wall Dirichlet, the pressure pinned at the
corner (x1, -h)) cannot take a net flux from a particle's interface: a compressible
soft particle's area change is absorbed at that corner. The run measures the flux
(timeseries.csv's interface_flux) and warns once (fsi.simulation.simulation.ClosedChannelFlux)."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

import geometries
from fsi.fluid.interface import loop_flux, loop_length, loop_normals
from fsi.io.output import read_timeseries
from fsi.simulation.simulation import Simulation

from conftest import BOUNDED_COUETTE, load_case, run_cli

# the bounded Couette ellipse (dt = 0.5 s, density 1.3e7, explicit) made soft and
# compressible: E = 1 kPa (4 mu / (E dt) = 0.14), nu = 0.3
SOFT = ["particles.0.youngs_modulus=1000", "particles.0.poisson_ratio=0.3", "time.end=2"]
# the flux scale: wall speed x the ellipse's perimeter
SCALE = 0.0015 * geometries.make("ellipse", 0.009, 3.0).perimeter()


def sets(overrides: list[str]) -> list[str]:
    return [a for o in overrides for a in ("--set", o)]


def run(tmp_path: Path, capsys: pytest.CaptureFixture[str], overrides: list[str]
        ) -> tuple[np.ndarray, str]:
    """``fsi run`` of the bounded Couette case with the overrides: the relative interface
    flux |int v.n ds| / (wall speed x perimeter) per step, and what it printed."""
    rc, out, printed = run_cli(tmp_path, BOUNDED_COUETTE, capsys, *sets(overrides))
    assert rc == 0, printed
    rel = np.abs(read_timeseries(out / "timeseries.csv")["interface_flux"]) / SCALE
    print(" ".join(overrides), ": relative interface flux per step", rel)
    return rel, printed


def test_loop_flux_is_the_rate_of_area_change():
    """On a quadratic loop (an ellipse, 40 edges): a uniform dilation v = e (x - c) has
    flux 2 e A (A the loop's own area, exact for quadratic edges), a rigid motion none;
    the length converges to the ellipse's perimeter."""
    shape = geometries.make("ellipse", 0.009, 3.0)
    verts, mids = shape.sample(40)
    loop = np.empty((80, 2))
    loop[0::2], loop[1::2] = verts, mids
    c = np.array([1e-3, -2e-3])
    loop += c
    e = 0.3
    # the loop's area int x dy, exact for quadratic edges: by the flux of v = (x, 0)
    area = loop_flux(loop, np.column_stack([loop[:, 0], np.zeros(80)]))
    assert area == pytest.approx(np.pi * 0.0045 * 0.0015, rel=1e-4)  # 40 edges: 2.7e-5
    assert loop_flux(loop, e * (loop - c)) == pytest.approx(2 * e * area, rel=1e-13)
    d = loop - c
    rigid = np.array([1e-3, 2e-3]) + 0.7 * np.column_stack([-d[:, 1], d[:, 0]])
    assert abs(loop_flux(loop, rigid)) < 1e-15 * np.abs(rigid).max() * loop_length(loop)
    assert loop_length(loop) == pytest.approx(shape.perimeter(), rel=1e-4)  # 6.8e-5
    # the nodal normals int phi_i n ds: the flux's own weights, no net force, and
    # int x . n ds = 2 A
    g = loop_normals(loop)
    f = np.random.default_rng(1).standard_normal(loop.shape)
    assert float(np.sum(g * f)) == pytest.approx(loop_flux(loop, f), rel=1e-12)
    assert np.abs(g.sum(axis=0)).max() < 1e-15
    assert float(np.sum(g * loop)) == pytest.approx(2 * area, rel=1e-12)


def test_soft_compressible_particle_in_a_closed_channel_warns(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    """The soft nu = 0.3 ellipse, explicit scheme, four steps of 0.5 s: the pinned
    pressure drives its area oscillation unstable (relative flux 4.3e-4, 2.8e-3, 1.9e-2,
    0.10 measured; it folds at t = 2.5 s; the same case with an outlet grows later,
    1.4 times a step from t = 8.5 s, the explicit step itself being unstable); the run
    warns of the flux once, at t = 1 s."""
    rel, printed = run(tmp_path, capsys, SOFT)
    print(printed)
    assert rel[0] == 0.0  # at rest
    assert rel[1] < 1e-3 < rel[2]
    assert rel[4] > 10 * rel[2]  # growing
    # once (the explicit stable-step estimate warns of dt = 0.5 s as well)
    assert printed.count("WARNING: t = ") == 1
    assert "WARNING: t = 1 s: particle 0's interface velocity has a net outflow" in printed
    assert "mass source at the corner" in printed


@pytest.mark.parametrize("variant", ["rigid", "stiff", "load", "poiseuille"])
def test_no_warning_below_the_threshold_or_with_an_outlet(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], variant: str):
    """No warning for: a rigid particle (flux 1e-18 measured); the stiff 37 GPa svk
    ellipse at 30 degrees, whose Bathe velocity while it turns has a flux up to 1.5e-4
    though its area changes by 1e-10; the soft one strongly coupled (load split), its
    flux at most 5e-5 and stable; and the soft one with an outlet (Poiseuille, explicit),
    whose flux (2e-2 at the first step, from the outlet pressure) is the outlet's to
    take (it warns of its time step instead)."""
    extra = {"rigid": [*SOFT, "particles.0.model=rigid"],
             "stiff": ["particles.0.angle=30", "time.end=2"],
             "load": [*SOFT, "coupling.scheme=strong", "coupling.split=load"],
             "poiseuille": [*SOFT, "flow.kind=poiseuille", "flow.max_speed=0.0015"]}[variant]
    rel, printed = run(tmp_path, capsys, extra)
    assert "WARNING: t = " not in printed  # no flux warning
    # explicit at dt = 0.5 s, the soft ellipse with an outlet is unstable after all
    # (its rms strain grows 1.4 times a step from t = 8.5 s): the stable-step estimate
    # (1.9e-3 s) says so, and is the only warning
    assert ("WARNING" in printed) == (variant == "poiseuille")
    if variant == "poiseuille":
        assert "is above the explicit scheme's estimated stable step" in printed
    if variant == "rigid":
        assert rel.max() < 1e-12
    elif variant == "poiseuille":
        assert rel.max() > 1e-2
    else:
        assert 1e-5 < rel.max() < 1e-3


def test_motion_split_keeps_the_particle_area(tmp_path: Path):
    """In the motion split the fluid solves with the particle's interface free and the
    pressure unpinned: the velocity it returns has no net flux (round-off), so its
    problem is consistent and there is no warning to give (the solid's own area over
    the steps: test_motion_split_particle_area_over_steps)."""
    case = load_case(tmp_path, BOUNDED_COUETTE,
                     [*SOFT, "coupling.scheme=strong", "coupling.split=motion"])
    sim = Simulation(case, MPI.COMM_WORLD)
    try:
        assert sim.split == "motion" and sim.flux_check is None
        sim.prepare()
        sim.fluid.factor_free([0])
        loop = sim.loops_now[0]
        rng = np.random.default_rng(0)
        f = 1e-6 * rng.standard_normal(loop.shape)  # any interface forces
        v = sim.fluid.solve_free([([None], True, [f])])[0][0]
        rel = abs(loop_flux(loop, v)) / (np.abs(v).max() * loop_length(loop))
        print("free-interface solve: relative flux", rel)
        assert rel < 1e-12
    finally:
        sim.close()


AREA_CHANGE = (1.532e-5, 2.858e-5)  # max |A / A0 - 1| over 3 s at dt = 0.5, 0.25 s


def _area_changes(tmp_path: Path, dt: float, end: float = 3.0) -> np.ndarray:
    """The soft ellipse, motion split, closed channel: its area (the loop's, exact for
    its quadratic edges) relative to the start, at every step to ``end``."""
    case = load_case(tmp_path / f"dt{dt}", BOUNDED_COUETTE,
                     [*SOFT, "coupling.scheme=strong", "coupling.split=motion",
                      f"time.dt={dt}", f"time.end={end}", "output.every=0"])
    sim = Simulation(case, MPI.COMM_WORLD)
    areas: list[float] = []

    def area(rec: object, s: Simulation) -> None:
        lp = s.flexible[0].loop_points()
        areas.append(loop_flux(lp, np.column_stack([lp[:, 0], np.zeros(len(lp))])))

    try:
        sim.run(area)
    finally:
        sim.close()
    a = np.array(areas)
    return a / a[0] - 1.0


def test_motion_split_particle_area_over_steps(tmp_path: Path):
    """What the motion split holds of the solid's own area over 3 s (the fluid's flux
    being zero at each solve does not by itself hold it: the solid integrates its
    motion over the step). Measured max |A / A0 - 1|: 1.53e-5 at dt = 0.5 s, 2.86e-5 at
    0.25 s (over 5 s: 1.53e-5, 2.90e-5, and 2.46e-5 at 0.125 s): it does not fall with
    dt, nor with the coupling tolerance (1e-9: the same digits), so it is a bound,
    asserted as measured. It is made
    in the start-up (at density 1300: in the first steps, then ~1e-7 over 4 s)."""
    (tmp_path / "dt0.5").mkdir()
    (tmp_path / "dt0.25").mkdir()
    coarse, fine = _area_changes(tmp_path, 0.5), _area_changes(tmp_path, 0.25)
    big = np.abs(coarse).max(), np.abs(fine).max()
    print(f"max |A/A0 - 1| at dt 0.5 s: {big[0]:.4g}, 0.25 s: {big[1]:.4g}; "
          f"at 3 s {coarse[-1]:+.4g}, {fine[-1]:+.4g}")
    assert len(coarse) == 7 and len(fine) == 13
    assert abs(big[0] / AREA_CHANGE[0] - 1) < 0.02  # as measured (it is not noise:
    assert abs(big[1] / AREA_CHANGE[1] - 1) < 0.02  # the same digits at tolerance 1e-9)
    assert max(big) < 3.5e-5
