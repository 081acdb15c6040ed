"""Results directory, written while the run goes (a run that dies keeps what it had).

- ``case.toml``: the case as run (defaults filled in), the software versions in a
  comment block at the top (:func:`case_toml`); ``fsi run`` runs it again as it is;
- ``timeseries.csv``: one row per step and particle, the columns of
  :data:`fsi.io.columns.TIMESERIES` (SI units; angle unwrapped, rad);
- ``coupling.csv``: strong coupling, one row per step (:data:`fsi.io.columns.COUPLING`);
- ``fields/``: fluid velocity and pressure per output step (one VTK writer per mesh
  lifetime) and ``fields/fluid.pvd``, the index ParaView opens as one time series;
  ``fields/solid.pvd`` for svk particles (their reference mesh never changes);
- ``figures/``: PNG figures (see :mod:`fsi.io.plots`).
"""

from __future__ import annotations

import contextlib
import os
import platform
import re
import shutil
import tomllib
from collections.abc import Callable
from importlib.metadata import version
from pathlib import Path
from typing import Any

from mpi4py import MPI

import dolfinx

from fsi.config.case import Case, to_toml
from fsi.config.schema import toml_value
from fsi.io.columns import (
    COUPLING,
    RHEOLOGY,
    TIMESERIES,
    CouplingRecord,
    coupling_row,
    names,
    rheology_row,
    timeseries_rows,
)
from fsi.io.timeseries import read_timeseries  # noqa: F401 (fsi.io.output.read_timeseries)
from fsi.simulation.record import StepRecord
from fsi.simulation.rheology import RheologyRecord

COLUMNS = names(TIMESERIES)  # timeseries.csv's header (the columns: fsi.io.columns)


def _upgrade_columns(ts: Path) -> None:
    """A time series of an older fsi whose columns are the first of :data:`COLUMNS`:
    the newer columns appended (nan in its rows), so resumed rows line up."""
    lines = ts.read_text().splitlines()
    if not lines:
        return
    header = lines[0].split(",")
    if header == COLUMNS:
        return
    if header != COLUMNS[:len(header)]:
        raise ValueError(f"{ts}: its columns {header} are not fsi's {COLUMNS}: "
                         "run again without --resume (or into another directory)")
    pad = ",nan" * (len(COLUMNS) - len(header))
    ts.write_text("\r\n".join([",".join(COLUMNS), *(line + pad for line in lines[1:] if line)])
                  + "\r\n")


def versions() -> dict[str, str]:
    """Versions of fsi and the stack it runs on."""
    import gmsh
    from petsc4py import PETSc

    petsc = ".".join(str(v) for v in PETSc.Sys.getVersion())
    return {
        "fsi": version("fsi"),
        "dolfinx": dolfinx.__version__,
        "petsc": petsc,
        "gmsh": gmsh.__version__,
        "python": platform.python_version(),
        "mpi_ranks": str(MPI.COMM_WORLD.size),
    }


def case_toml(case: Case, versions: dict[str, str]) -> str:
    """The ``case.toml`` of a results directory: the case as run, headed by the
    versions as a commented-out TOML table.

    Comments rather than a ``[versions]`` table: the file is then a case
    and nothing else, so :func:`fsi.config.case.load` reads it back without an exception for
    non-case sections and still rejects any unknown section (a misspelt one) in a
    case a user writes. :func:`read_header` reads the tables back."""
    head = [f"# case as run, from {case.source}"]
    head += ["# [versions]"] + [f"# {k} = {toml_value(v)}" for k, v in versions.items()]
    return "\n".join(head) + "\n\n" + to_toml(case.to_dict())


def read_header(path: str | Path) -> dict[str, Any]:
    """The commented tables at the top of a results ``case.toml`` ({"versions": ...})."""
    body = []
    for line in Path(path).read_text().splitlines():
        if not line.startswith("#"):
            break
        body.append(line[1:].strip())
    start = next((i for i, ln in enumerate(body) if ln.startswith("[")), len(body))
    return tomllib.loads("\n".join(body[start:]))


class ResultWriter:
    """Writes one run's results directory; rank 0 writes the shared files."""

    def __init__(self, outdir: str | Path, case: Case, comm: MPI.Comm,
                 resume_at: float | None = None) -> None:
        """A new results directory, or with ``resume_at`` = t an existing one continued
        from time t: rows and field entries at t and later are dropped (the resumed run
        writes them again)."""
        self.dir = Path(outdir)
        self.comm = comm
        self.root = comm.rank == 0
        self.fields_dir = self.dir / "fields"
        self.index: list[tuple[float, str, int]] = []
        self.solid_index: dict[int, list[tuple[float, str, int]]] = {}
        self._on_root(lambda: self._prepare(case, resume_at))
        comm.barrier()

    def _on_root(self, write: Callable[[], None]) -> None:
        """Rank 0 writes; every rank learns of a failure (a full disk, say) and raises
        it, so that no rank goes on alone into the next collective."""
        error = None
        if self.root:
            try:
                write()
            except (OSError, ValueError) as err:  # ValueError: results fsi cannot continue
                error = str(err)
        error = self.comm.bcast(error, root=0)
        if error is not None:
            raise OSError(error)

    def _prepare(self, case: Case, resume_at: float | None) -> None:
        """The directory's files: made anew, or cut back to ``resume_at``."""
        if resume_at is None:
            for sub in ("fields", "figures"):  # a forced rerun starts clean
                if (self.dir / sub).is_dir():
                    shutil.rmtree(self.dir / sub)
            (self.dir / "coupling.csv").unlink(missing_ok=True)
            (self.dir / "rheology.csv").unlink(missing_ok=True)
            (self.dir / "checkpoint.npz").unlink(missing_ok=True)
        (self.dir / "figures").mkdir(parents=True, exist_ok=True)
        self.fields_dir.mkdir(parents=True, exist_ok=True)
        (self.dir / "case.toml").write_text(case_toml(case, versions()))
        ts = self.dir / "timeseries.csv"
        if resume_at is None:
            ts.write_text(",".join(COLUMNS) + "\r\n")
        else:
            _upgrade_columns(ts)  # (this runs on rank 0: _on_root's)
            # rows at the checkpoint's time and after go: compared as printed
            # (%.10g), since the time summed step by step is not the printed one
            before = float(f"{resume_at:.10g}")
            _truncate_csv(ts, before)
            _truncate_csv(self.dir / "coupling.csv", before)
            _truncate_csv(self.dir / "rheology.csv", before)
            self.index = _read_index(self.fields_dir / "fluid.pvd", before)
            for k in range(len(case.particles)):
                if (self.fields_dir / f"solid_{k}.pvd").is_file():
                    self.solid_index[k] = _read_index(
                        self.fields_dir / f"solid_{k}.pvd", before)

    def row(self, rec: StepRecord) -> None:
        """The step's rows (one per particle, :data:`fsi.io.columns.TIMESERIES`), written
        whole or not at all: a failed write (a full disk) is cut back to the last complete
        row, then raised."""
        text = timeseries_rows(rec)
        self._on_root(lambda: _append_whole(self.dir / "timeseries.csv", text))

    def coupling_row(self, t: float, iterations: int, residual: float) -> None:
        """Strong coupling: iterations and final residual of the step ending at t
        (:data:`fsi.io.columns.COUPLING`)."""
        path = self.dir / "coupling.csv"
        new = not path.exists()
        text = (",".join(names(COUPLING)) + "\n" if new else "") + \
            coupling_row(CouplingRecord(t, iterations, residual))
        self._on_root(lambda: _append_whole(path, text))

    def rheology_row(self, rec: RheologyRecord) -> None:
        """The periodic Couette channel's rheology at this time
        (:data:`fsi.io.columns.RHEOLOGY`)."""
        path = self.dir / "rheology.csv"
        new = not path.exists()
        text = (",".join(names(RHEOLOGY)) + "\n" if new else "") + rheology_row(rec)
        self._on_root(lambda: _append_whole(path, text))

    def fluid_fields(self, step: int, t: float, u: dolfinx.fem.Function,
                     p: dolfinx.fem.Function) -> None:
        """Velocity and pressure on this step's mesh (one file per rank), then the index."""
        name = f"fluid_{step:06d}"
        error = None
        try:
            write_vtu(self.fields_dir / f"{name}_r{self.comm.rank}.vtu", u,
                      {"pressure": p}, "velocity")
        except OSError as err:
            error = str(err)
        errors = [e for e in self.comm.allgather(error) if e is not None]
        if errors:  # every rank stops, whichever failed
            raise OSError(errors[0])
        self.index += [(t, f"{name}_r{r}.vtu", r) for r in range(self.comm.size)]
        self._on_root(lambda: self._write_index("fluid.pvd", self.index))

    def solid_fields(self, k: int, t: float, u: dolfinx.fem.Function) -> None:
        """Displacement of svk particle k on its reference mesh (all steps in one index).

        The solid is replicated on every rank; rank 0 writes it."""
        def write() -> None:
            n = len(self.solid_index.setdefault(k, []))
            fname = f"solid_{k}_{n:06d}.vtu"
            write_vtu(self.fields_dir / fname, u, {}, "displacement")
            self.solid_index[k].append((t, fname, 0))
            self._write_index(f"solid_{k}.pvd", self.solid_index[k])
        self._on_root(write)

    def _write_index(self, name: str, entries: list[tuple[float, str, int]]) -> None:
        if self.root:
            write_pvd(self.fields_dir / name, entries)

    def close(self) -> None:
        """Nothing is held open between rows."""


def _append_whole(path: Path, text: str) -> None:
    """Append ``text`` to ``path`` unbuffered; if the write fails (a full disk), cut the
    file back to where it was, so it holds whole rows only, and raise."""
    data = text.encode()
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    try:
        size = os.lseek(fd, 0, os.SEEK_END)
        try:
            done = 0
            while done < len(data):
                done += os.write(fd, data[done:])
        except OSError:
            with contextlib.suppress(OSError):
                os.ftruncate(fd, size)
            raise
    finally:
        os.close(fd)


def _truncate_csv(path: Path, before: float) -> None:
    """Keep the header and the rows of ``path`` whose time is below ``before`` (and no
    torn last row); rewritten atomically."""
    if not path.is_file():
        return
    with open(path, newline="") as fh:  # keep the line ends as written
        lines = fh.read().splitlines(keepends=True)
    keep = lines[:1]
    for line in lines[1:]:
        if not line.endswith("\n"):
            break  # a torn last row
        try:
            if float(line.split(",", 1)[0]) >= before:
                break
        except ValueError:
            break
        keep.append(line)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "w", newline="") as fh:
        fh.write("".join(keep))
    os.replace(tmp, path)


def _read_index(path: Path, before: float) -> list[tuple[float, str, int]]:
    """A .pvd index's entries with timestep below ``before``."""
    if not path.is_file():
        return []
    out = []
    for m in re.finditer(r'timestep="([^"]+)" part="(\d+)" file="([^"]+)"', path.read_text()):
        t = float(m.group(1))
        if t < before:
            out.append((t, m.group(3), int(m.group(2))))
    return out


def write_pvd(path: Path, entries: list[tuple[float, str, int]]) -> None:
    """A ParaView collection of (time, file, rank part) entries."""
    lines = ['<?xml version="1.0"?>',
             '<VTKFile type="Collection" version="0.1">', "  <Collection>"]
    lines += [f'    <DataSet timestep="{t:.10g}" part="{r}" file="{f}"/>'
              for t, f, r in entries]
    lines += ["  </Collection>", "</VTKFile>", ""]
    path.write_text("\n".join(lines))


def write_vtu(path: Path, vec: dolfinx.fem.Function, scalars: dict[str, dolfinx.fem.Function],
              vec_name: str) -> None:
    """This rank's cells as a quadratic VTK grid (:func:`fsi.mesh.grid.quadratic_grid`)."""
    from fsi.mesh.grid import quadratic_grid

    grid = quadratic_grid(vec, scalars, vec_name)
    grid.save(str(path), compression=None)  # uncompressed: several times faster to write
