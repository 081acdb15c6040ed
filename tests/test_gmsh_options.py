"""gmsh options are set for one mesh and restored after it (no session-wide side effects)."""

from __future__ import annotations

from mpi4py import MPI

import gmsh
import numpy as np
import pytest

from fsi.mesh.remesh import FLUID_OPTIONS, MeshSizes, Remesher, gmsh_options


def test_gmsh_options_restores_numbers_and_strings():
    own = not gmsh.isInitialized()
    if own:
        gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("Mesh.Algorithm", 6)
        before = gmsh.option.getString("General.DefaultFileName")
        with gmsh_options({"Mesh.Algorithm": 5, "General.DefaultFileName": "x.geo"}):
            assert gmsh.option.getNumber("Mesh.Algorithm") == 5
            assert gmsh.option.getString("General.DefaultFileName") == "x.geo"
        assert gmsh.option.getNumber("Mesh.Algorithm") == 6
        assert gmsh.option.getString("General.DefaultFileName") == before
        # restored also when the block raises
        with pytest.raises(RuntimeError), gmsh_options({"Mesh.Algorithm": 8}):
            raise RuntimeError
        assert gmsh.option.getNumber("Mesh.Algorithm") == 6
    finally:
        if own:
            gmsh.finalize()


def test_fluid_mesher_leaves_the_session_options_as_it_found_them():
    gmsh.initialize(interruptible=False)  # a session owned by someone else
    try:
        gmsh.option.setNumber("Mesh.RecombineAll", 1)  # e.g. left by a quad mesher
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.5)
        before = {k: gmsh.option.getNumber(k) for k in FLUID_OPTIONS}
        with Remesher(MPI.COMM_SELF, MeshSizes(2e-3, 5e-3, 0.01)) as rm:
            mesh = rm.build(-0.03, 0.03, 0.01, [])
        after = {k: gmsh.option.getNumber(k) for k in FLUID_OPTIONS}
        assert after == before
        # and the mesh was made with the fluid's options: triangles of the far size
        # (not the 0.5 m cap), none recombined into quads
        assert mesh.topology.cell_name() == "triangle"
        assert mesh.topology.index_map(2).size_local > 0.06 * 0.02 / (5e-3) ** 2
    finally:
        gmsh.finalize()


def test_solid_mesher_leaves_the_session_options_as_it_found_them():
    """The svk particle's quad mesher sets its options (recombination, algorithm 8) for
    its own mesh only (fsi.particles.deformable.SOLID_OPTIONS)."""
    import geometries
    from fsi.particles.deformable import SOLID_OPTIONS, reference_mesh

    gmsh.initialize(interruptible=False)
    try:
        names = [*SOLID_OPTIONS, "Mesh.MeshSizeMax"]
        before = {k: gmsh.option.getNumber(k) for k in names}
        mesh = reference_mesh(geometries.make("ellipse", 0.009, 3.0), 1e-3, 0.3,
                              np.zeros(2))
        after = {k: gmsh.option.getNumber(k) for k in names}
        assert after == before
        assert mesh.topology.cell_name() == "quadrilateral"
    finally:
        gmsh.finalize()
