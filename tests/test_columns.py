"""The columns of timeseries.csv and coupling.csv (fsi/io/columns.py), without FEM: a
made-up step record gives the text fsi has always written, and the README's table of
columns is the one the declarations generate."""

from pathlib import Path

import numpy as np

from fsi.io import columns
from fsi.particles.protocols import ParticleRow
from fsi.simulation.record import StepRecord

README = Path(__file__).parents[1] / "README.md"

HEADER = ("time,particle,x,y,angle,angular_velocity,angular_acceleration,vx,vy,ax,ay,fx,fy,"
          "torque,deformation,end_to_end_x,end_to_end_y,end_to_end_ratio,elastic_energy,"
          "kinetic_energy,fluid_work,dissipation,interface_flux,dt")


def record() -> StepRecord:
    """Two particles with known numbers (0.1 + 0.2 prints as 0.3 at 10 digits)."""
    rigid = ParticleRow(np.array([1 / 3, -2.5e-3]), 2 / 3, np.array([1e-5, -2e-6, 1 / 7]),
                        np.array([0.0, 3.5e-7, -1.25]), 0.0, np.array([0.006, 0.008]),
                        0.0, 1.5e-12)
    soft = ParticleRow(np.array([-0.02, 0.0125]), -3.0, np.array([0.0, 0.0, 0.0]),
                       np.array([1e300, -1e-300, 2.0]), 0.0123, np.array([0.0, -0.003]),
                       4.25e-9, 0.0)
    return StepRecord(time=0.1 + 0.2, rows=[rigid, soft],
                      force=[np.array([0.5, -0.25, 1e-9]), np.array([-7.0, 1 / 3, 0.0])],
                      fluid_work=[np.nan, 1.25e-10], dissipation=2.5e-6,
                      interface_flux=[-3e-15, 0.0], length=[0.01, 0.004], dt=0.05)


def test_rows_are_the_text_fsi_writes():
    # x, y, angle at 12 significant digits, the rest at 10, the index as an integer
    # nan as "nan"; CR LF line ends (the csv module's)
    assert columns.timeseries_rows(record()) == (
        "0.3,0,0.333333333333,-0.0025,0.666666666667,0.1428571429,-1.25,1e-05,-2e-06,0,"
        "3.5e-07,0.5,-0.25,1e-09,0,0.006,0.008,1,0,1.5e-12,nan,2.5e-06,-3e-15,0.05\r\n"
        "0.3,1,-0.02,0.0125,-3,0,2,0,0,1e+300,-1e-300,-7,0.3333333333,0,0.0123,0,-0.003,"
        "0.75,4.25e-09,0,1.25e-10,2.5e-06,0,0.05\r\n")
    assert ",".join(columns.names(columns.TIMESERIES)) == HEADER


def test_coupling_row():
    rec = columns.CouplingRecord(0.1 + 0.2, 3, 1.234567891e-7)
    assert columns.coupling_row(rec) == "0.3,3,1.23457e-07\n"
    assert columns.names(columns.COUPLING) == ["time", "iterations", "residual"]


def test_units_are_si():
    si = {"s", "m", "rad", "rad/s", "rad/s^2", "m/s", "m/s^2", "N/m", "N", "J/m", "W/m",
          "m^2/s", "1", ""}
    for c in (*columns.TIMESERIES, *columns.COUPLING):
        assert c.unit in si, c.name
        assert c.doc, c.name


def test_readme_table_is_generated():
    """README.md's table of columns is what `python -m fsi.io.columns README.md` writes."""
    text = README.read_text()
    assert columns.markdown() in text
    assert columns.spliced(text) == text, (
        "README.md's table of columns is out of date: run `python -m fsi.io.columns "
        "README.md` (from the repository root) and commit it")
