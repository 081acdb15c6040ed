"""The strong splits' order in time on a soft svk ellipse (E = 2 kPa, aspect ratio 2.5,
the bounded Couette channel, coupling tolerance 1e-8): the angle at t = 12.8 s for
dt = 1.6, 0.8, 0.4 s, its two successive differences and the order between them.

Two first-order errors are what these runs catch. The fluid's load handed between the
t_n mesh and the body turned by delta without turning its deformation part with it
(the light particle, density 1300: order 1.24 that way, both splits). A heavy
particle (density 1.3e7, m/R = 0.64 s) started by the motion split from a(0) = 0
instead of the rigid acceleration its net force and torque give (order 0.97 that way).
``benchmarks/motion_split_order.py`` prints the same at more steps."""

from __future__ import annotations

from pathlib import Path

from mpi4py import MPI

import numpy as np
import pytest

from fsi.app.runner import run_case
from fsi.io.output import read_timeseries

from conftest import BOUNDED_COUETTE, load_case

SOFT = ["particles.0.youngs_modulus=2000", "particles.0.aspect_ratio=2.5",
        "coupling.scheme=strong", "coupling.tolerance=1e-8", "output.every=0",
        "time.end=12.8"]
DTS = (1.6, 0.8, 0.4)


def angles(tmp_path: Path, split: str, density: float) -> np.ndarray:
    out = []
    for dt in DTS:
        d = tmp_path / f"{split}{dt}"
        d.mkdir()
        case = load_case(d, BOUNDED_COUETTE, [*SOFT, f"coupling.split={split}",
                                              f"particles.0.density={density}",
                                              f"time.dt={dt}"])
        summary = run_case(case, d / "out", MPI.COMM_WORLD, progress=False)
        assert summary.stopped is None, summary.stopped
        out.append(read_timeseries(d / "out" / "timeseries.csv")["angle"][-1])
    return np.array(out)


# measured: (differences, order)
MEASURED = {("motion", 1300.0): ((-2.630e-04, -6.031e-05), 2.12),
            ("motion", 1.3e7): ((-1.791e-04, -4.789e-05), 1.90),
            ("load", 1300.0): ((-2.528e-04, -5.573e-05), 2.18),
            ("load", 1.3e7): ((-1.796e-04, -3.578e-05), 2.33)}


@pytest.mark.parametrize("split, density", [
    # long: make test stays under 10 minutes
    pytest.param("motion", 1300.0, marks=pytest.mark.validate),
    pytest.param("motion", 1.3e7, marks=pytest.mark.validate),
    pytest.param("load", 1300.0, marks=pytest.mark.validate),
    pytest.param("load", 1.3e7, marks=pytest.mark.validate)])
def test_strong_split_is_second_order_in_time(tmp_path: Path, split: str, density: float):
    th = angles(tmp_path, split, density)
    d = np.diff(th)
    order = float(np.log2(d[0] / d[1]))
    print(split, density, "angles", th, "differences", d, "order", order)
    assert order >= 1.8  # first order: 1.0
    # the differences themselves, to the remeshing noise (~1e-5 rad at dt = 0.2 s)
    want, _ = MEASURED[(split, density)]
    assert d == pytest.approx(want, rel=0.05, abs=2e-6)
