"""The columns of timeseries.csv, coupling.csv and rheology.csv, each declared once
(:class:`Column`).

A column is its name, SI unit, description, how its value is computed from the step's
record, and how it is printed. :class:`fsi.io.output.ResultWriter` writes whatever
:data:`TIMESERIES` and :data:`COUPLING` say, and the README's table of columns is
generated from them (``python -m fsi.io.columns README.md`` rewrites it in place;
tests/test_columns.py fails while it is stale).

A new per-particle quantity is three edits: a field of
:class:`fsi.particles.protocols.ParticleRow`, the models' ``row()`` filling it, and one
:class:`Column` here reading it (``rec.rows[k].<field>``). A quantity the simulation
measures (of the particle in the fluid, or of the whole fluid) is a field of
:class:`fsi.simulation.record.StepRecord`, set in ``Simulation.record``, and one Column.

Light on purpose: nothing of the engine is imported (the record types only for mypy).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from fsi.simulation.record import StepRecord
    from fsi.simulation.rheology import RheologyRecord

@dataclass(frozen=True)
class Column[R]:
    """One column: ``value(rec, k)`` is its entry in row k of the step whose record is
    ``rec`` (k: the particle in timeseries.csv; coupling.csv has one row, k = 0),
    printed with the format spec ``fmt``."""

    name: str
    unit: str  # SI; "1": a dimensionless number, "": a count or an index
    doc: str
    value: Callable[[R, int], float]
    fmt: str = ".10g"

    def text(self, rec: R, k: int) -> str:
        return format(self.value(rec, k), self.fmt)


class CouplingRecord(NamedTuple):
    """A strongly coupled step's iterations, as coupling.csv has them."""

    time: float  # the end of the step [s]
    iterations: int
    residual: float  # final relative residual


TIMESERIES: tuple[Column[StepRecord], ...] = (
    Column("time", "s", "time", lambda r, k: r.time),
    Column("particle", "", "the particle's index (the case's order, from 0)",
           lambda r, k: k, "d"),
    Column("x", "m", "centre, x", lambda r, k: r.rows[k].center[0], ".12g"),
    Column("y", "m", "centre, y", lambda r, k: r.rows[k].center[1], ".12g"),
    Column("angle", "rad", "orientation, unwrapped, counter-clockwise",
           lambda r, k: r.rows[k].angle, ".12g"),
    Column("angular_velocity", "rad/s", "angular velocity (a deformable particle's: of "
           "its rigid fit)", lambda r, k: r.rows[k].velocity[2]),
    Column("angular_acceleration", "rad/s^2", "angular acceleration",
           lambda r, k: r.rows[k].acceleration[2]),
    Column("vx", "m/s", "velocity of the centre, x", lambda r, k: r.rows[k].velocity[0]),
    Column("vy", "m/s", "velocity of the centre, y", lambda r, k: r.rows[k].velocity[1]),
    Column("ax", "m/s^2", "acceleration of the centre, x",
           lambda r, k: r.rows[k].acceleration[0]),
    Column("ay", "m/s^2", "acceleration of the centre, y",
           lambda r, k: r.rows[k].acceleration[1]),
    Column("fx", "N/m", "hydrodynamic force, x, per unit depth", lambda r, k: r.force[k][0]),
    Column("fy", "N/m", "hydrodynamic force, y, per unit depth", lambda r, k: r.force[k][1]),
    Column("torque", "N", "hydrodynamic torque about the centre, per unit depth (N m/m)",
           lambda r, k: r.force[k][2]),
    Column("deformation", "1", "RMS Green strain (0 for a rigid particle)",
           lambda r, k: r.rows[k].deformation),
    Column("end_to_end_x", "m", "tip-to-tip vector of the long axis, x",
           lambda r, k: r.rows[k].end_to_end[0]),
    Column("end_to_end_y", "m", "tip-to-tip vector of the long axis, y",
           lambda r, k: r.rows[k].end_to_end[1]),
    Column("end_to_end_ratio", "1", "the tip-to-tip distance over the undeformed length",
           lambda r, k: np.linalg.norm(r.rows[k].end_to_end) / r.length[k]),
    Column("elastic_energy", "J/m", "elastic energy, per unit depth",
           lambda r, k: r.rows[k].elastic_energy),
    Column("kinetic_energy", "J/m", "kinetic energy, per unit depth",
           lambda r, k: r.rows[k].kinetic_energy),
    Column("fluid_work", "J/m", "work of the interface forces on an svk particle over the "
           "step that ended at this time (strong coupling; Simpson on t, t + dt/2, t + dt; "
           "nan where it is not computed)", lambda r, k: r.fluid_work[k]),
    Column("dissipation", "W/m", "viscous dissipation rate of the whole fluid, "
           "int 2 mu eps : eps, the same in each particle's row",
           lambda r, k: r.dissipation),
    Column("interface_flux", "m^2/s", "net outflow int v . n ds of the particle's "
           "interface velocity: the rate its area changes, which in a closed (double "
           "Couette) channel the fluid cannot take (docs/design.md, Closed channels)",
           lambda r, k: r.interface_flux[k]),
    Column("dt", "s", "the step that ended at this time (0 in the first row)",
           lambda r, k: r.dt),
)

COUPLING: tuple[Column[CouplingRecord], ...] = (
    Column("time", "s", "the end of the step", lambda r, k: r.time),
    Column("iterations", "", "coupling iterations the step took",
           lambda r, k: r.iterations, "d"),
    Column("residual", "1", "final relative residual", lambda r, k: r.residual, ".6g"),
)


RHEOLOGY: tuple[Column[RheologyRecord], ...] = (
    Column("time", "s", "time", lambda r, k: r.time),
    Column("strain", "1", "shear rate x time", lambda r, k: r.strain),
    Column("relative_viscosity", "1",
           "mean shear stress on the two walls over mu x shear rate",
           lambda r, k: r.relative_viscosity),
    Column("relative_viscosity_top", "1", "the top wall's",
           lambda r, k: r.relative_viscosity_top),
    Column("relative_viscosity_bottom", "1", "the bottom wall's",
           lambda r, k: r.relative_viscosity_bottom),
    Column("relative_viscosity_stresslet", "1",
           "1 + the particles' stresslets' xy sum / (channel area x mu x shear rate)",
           lambda r, k: r.relative_viscosity_stresslet),
    Column("relative_viscosity_contact", "1",
           "the contact force's share: the particles' net hydrodynamic force and torque, "
           "sum c_y fx - T/2, over area x mu x shear rate; walls = stresslets + contacts",
           lambda r, k: r.relative_viscosity_contact),
    Column("normal_stress_difference", "1",
           "N1 from the stresslets, (S_xx - S_yy) / area, over mu x shear rate",
           lambda r, k: r.normal_stress_difference),
    Column("a_xx", "1", "orientation tensor <p_x p_x> of the particles' axes",
           lambda r, k: r.a_xx),
    Column("a_xy", "1", "orientation tensor <p_x p_y>", lambda r, k: r.a_xy),
    Column("contacts", "", "pairs closer than the contact range", lambda r, k: r.contacts,
           "d"),
    Column("min_gap", "1",
           "smallest gap between two particles over their mean length (nan: no two "
           "within two lengths)", lambda r, k: r.min_gap),
)


def names[R](columns: Sequence[Column[R]]) -> list[str]:
    return [c.name for c in columns]


def timeseries_rows(rec: StepRecord) -> str:
    """The step's rows of timeseries.csv, one per particle (CSV, CR LF line ends)."""
    buf = io.StringIO()
    out = csv.writer(buf)
    for k in range(len(rec.rows)):
        out.writerow([c.text(rec, k) for c in TIMESERIES])
    return buf.getvalue()


def coupling_row(rec: CouplingRecord) -> str:
    """The step's row of coupling.csv (LF line end)."""
    return ",".join(c.text(rec, 0) for c in COUPLING) + "\n"


def rheology_row(rec: RheologyRecord) -> str:
    """The step's row of rheology.csv (LF line end)."""
    return ",".join(c.text(rec, 0) for c in RHEOLOGY) + "\n"


BEGIN = "<!-- columns: generated by `python -m fsi.io.columns README.md` from fsi/io/columns.py;" \
    " edit those, not this table -->"
END = "<!-- /columns -->"


def markdown() -> str:
    """The tables of timeseries.csv's, coupling.csv's and rheology.csv's columns
    (markdown)."""
    lines = []
    tables: tuple[tuple[str, Sequence[Column[Any]]], ...] = (
        ("timeseries.csv", TIMESERIES), ("coupling.csv", COUPLING),
        ("rheology.csv (the periodic double Couette channel)", RHEOLOGY))
    for title, columns in tables:
        lines += [f"`{title}`:", "", "| column | unit | content |", "|---|---|---|"]
        lines += [f"| `{c.name}` | {c.unit} | {c.doc} |" for c in columns]
        lines += [""]
    return "\n".join(lines)


def spliced(text: str) -> str:
    """``text`` (the README) with the block between :data:`BEGIN` and :data:`END`
    replaced by :func:`markdown`."""
    pattern = re.compile(re.escape(BEGIN) + r"\n.*?" + re.escape(END), re.S)
    if len(pattern.findall(text)) != 1:
        raise ValueError(f"the table must be marked once, by {BEGIN!r} ... {END!r}")
    return pattern.sub(lambda m: BEGIN + "\n\n" + markdown() + "\n" + END, text)


def main(argv: Sequence[str]) -> None:
    """``python -m fsi.io.columns``: the tables on stdout; with a file: its marked
    block rewritten."""
    import sys
    from pathlib import Path

    if not argv:
        sys.stdout.write(markdown())
        return
    for name in argv:
        path = Path(name)
        path.write_text(spliced(path.read_text()))


if __name__ == "__main__":
    import sys

    main(sys.argv[1:])
