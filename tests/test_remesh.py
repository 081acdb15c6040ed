"""Remeshing: conforming curved interface, element areas, no memory growth."""

from __future__ import annotations

from mpi4py import MPI

import dolfinx
import numpy as np
import pytest
import ufl

import geometries
from fsi.fluid.stokes import StokesSolver
from fsi.mesh.remesh import MeshSizes, Remesher, straighten
from fsi.physics import flows


def ellipse_loop(n: int, angle: float = 0.3) -> tuple[np.ndarray, float]:
    shape = geometries.make("ellipse", 0.009, 3.0)
    v, m = shape.sample(n)
    c, s = np.cos(angle), np.sin(angle)
    R = np.array([[c, -s], [s, c]])
    loop = np.empty((2 * n, 2))
    loop[0::2], loop[1::2] = v @ R.T, m @ R.T
    return loop, np.pi * 0.0045 * 0.0015


def fluid_area(data) -> float:
    form = dolfinx.fem.form(1.0 * ufl.dx(domain=data))
    return MPI.COMM_WORLD.allreduce(dolfinx.fem.assemble_scalar(form), MPI.SUM)


def test_curved_interface_follows_the_particle():
    """Curved (P2) interface edges through the loop midpoints: the fluid area misses the
    exact one by far less than with straight edges, and the interface nodes match."""
    errs = {}
    for n in (40, 80):
        loop, particle_area = ellipse_loop(n)
        exact = 0.06 * 0.02 - particle_area
        with Remesher(MPI.COMM_WORLD, MeshSizes(5e-4, 2e-3, 0.01)) as rm:
            curved = fluid_area(rm.build(-0.03, 0.03, 0.01, [loop])) - exact
            straight = fluid_area(rm.build(-0.03, 0.03, 0.01, [straighten(loop)])) - exact
        errs[n] = (abs(curved), abs(straight))
    print("area errors (curved, straight) for 40 and 80 edges:", errs)
    assert errs[40][0] < 1e-2 * errs[40][1]
    # straight edges converge as h^2, quadratic ones as h^4
    assert errs[40][1] / errs[80][1] > 3.5
    assert errs[40][0] / errs[80][0] > 12.0
    loop, _ = ellipse_loop(40)
    # the fluid solver finds a dof at every loop point (it raises otherwise)
    st = StokesSolver(MPI.COMM_WORLD, flows.make("double_couette", 1.0, 0.02, 1e-3, 0.0))
    with Remesher(MPI.COMM_WORLD, MeshSizes(5e-4, 2e-3, 0.01)) as rm:
        st.set_mesh(rm.build(-0.03, 0.03, 0.01, [loop]), [loop], (-0.03, 0.03))
    itf = st.interfaces[0]
    found = np.unique(np.concatenate(itf.point))
    assert len(found) == len(loop)
    st.close()


def rss_mb() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS"):
                return float(line.split()[1]) / 1024
    return 0.0


@pytest.mark.validate  # (long: make test stays under 10 minutes)
def test_no_memory_growth_over_many_remeshes():
    """400 remesh + assemble + factorise + solve cycles: resident memory stays flat."""
    st = StokesSolver(MPI.COMM_WORLD, flows.make("double_couette", 17.0, 0.02, 1.5e-3, 0.0))
    rss = []
    with Remesher(MPI.COMM_WORLD, MeshSizes(6e-4, 3e-3, 0.01)) as rm:
        for k in range(400):
            loop, _ = ellipse_loop(40, angle=0.01 * k)
            st.set_mesh(rm.build(-0.03, 0.03, 0.01, [loop]), [loop], (-0.03, 0.03))
            st.solve([None])
            if k % 50 == 0:
                rss.append(rss_mb())
    st.close()
    growth = rss[-1] - rss[2]
    print("RSS [MB] every 50 remeshes:", [round(r, 1) for r in rss], "growth", growth)
    assert growth < 10.0


def test_curved_elements_are_checked_for_inversion():
    """The interface midside nodes are moved onto the curved boundary: the P2 Jacobian
    of every element must keep its sign (measured min det J / straight det J 0.77 for
    40 edges on the 9 mm ellipse); a midpoint pushed across its element stops the
    meshing with a message instead of handing an inverted mesh to the solver."""
    from fsi.mesh.remesh import MeshingError, min_jacobian_ratio

    loop, _ = ellipse_loop(40)
    with Remesher(MPI.COMM_WORLD, MeshSizes(6e-4, 3e-3, 0.01)) as rm:
        mesh = rm.build(-0.03, 0.03, 0.01, [loop])
        ratio = min_jacobian_ratio(mesh)
        print("min det J ratio", ratio)
        assert 0.5 < ratio < 1.0
        bad = loop.copy()
        v = bad[0::2]
        chord = v[1] - v[0]
        normal = np.array([-chord[1], chord[0]])  # into the fluid (counter-clockwise loop)
        bad[1] = 0.5 * (v[0] + v[1]) - 3.0 * normal  # far inside the particle
        with pytest.raises(MeshingError, match="inverted"):
            rm.build(-0.03, 0.03, 0.01, [bad])


def test_every_particle_gets_its_curved_edges():
    """Two ellipses: both loops' midside nodes moved onto them by the one search (the
    fluid area is the curved one's, not the straight one's), and a loop the mesh does
    not have is named."""
    from fsi.mesh.remesh import curve_interface

    a, particle_area = ellipse_loop(40)
    b = a + np.array([0.015, 0.0])
    exact = 0.06 * 0.02 - 2 * particle_area
    with Remesher(MPI.COMM_WORLD, MeshSizes(5e-4, 2e-3, 0.01)) as rm:
        curved = abs(fluid_area(rm.build(-0.03, 0.03, 0.01, [a, b])) - exact)
        one = abs(fluid_area(rm.build(-0.03, 0.03, 0.01, [a, straighten(b)]))
                  - exact)
        # straight edges: their midside nodes are at the chords' midpoints
        mesh = rm.build(-0.03, 0.03, 0.01, [straighten(a)])
    assert curved < 1e-2 * one  # the second loop's edges are curved too
    with pytest.raises(RuntimeError, match="particle 1: no interface midside nodes"):
        curve_interface(mesh, [straighten(a), b])


def test_strips_join_into_one_conforming_mesh():
    """Three strips (seams through the ellipses near x = -0.01 and 0.01, a small third
    ellipse a hole in the middle strip, each strip its own gmsh model): the joined
    mesh has the seams' wall points as nodes and the one-strip mesh's area and
    boundary length, so no seam node is left doubled (a seam would count as
    boundary), and a seam keeps clear of the particles' x-extremes."""
    from fsi.geometry.seams import find_seams
    from fsi.mesh.remesh import join_strips, seam_edges

    a, particle_area = ellipse_loop(80, angle=0.0)
    a = a + np.array([-0.01, 0.0])
    b = a + np.array([0.02, 0.003])
    small = 0.3 * ellipse_loop(40, angle=0.0)[0] + np.array([0.0, -0.005])
    loops = [a, b, small]  # the third a hole in the middle strip
    seams = find_seams(loops, -0.03, 0.03, 0.01, 3, 4e-4)
    assert [[c.particle for c in s.crossings] for s in seams] == [[0], [1]]
    for s in seams:
        k = s.crossings[0].particle
        xs = loops[k][0::2, 0]
        assert xs.min() + 4e-4 < s.x < xs.max() - 4e-4
    # the tip of the ellipse is not a seam's place: the line moves off it
    tip = float(a[0::2, 0].max())
    near_tip = find_seams([a], tip - 0.03, tip + 0.03, 0.01, 2, 4e-4)
    assert len(near_tip) == 1 and abs(near_tip[0].x - tip) > 4e-4
    lengths, cells = {}, {}
    for strips in (1, 3):
        with Remesher(MPI.COMM_WORLD, MeshSizes(3e-4, 2e-3, 0.01), strips=strips) as rm:
            assert len(rm.seams(-0.03, 0.03, 0.01, loops)) == strips - 1
            mesh = rm.build(-0.03, 0.03, 0.01, loops)
        ds = dolfinx.fem.form(1.0 * ufl.ds(domain=mesh))
        lengths[strips] = (MPI.COMM_WORLD.allreduce(dolfinx.fem.assemble_scalar(ds), MPI.SUM),
                           fluid_area(mesh))
        cells[strips] = mesh.topology.index_map(2).size_global
        x = mesh.geometry.x
        # the seams' wall points are mesh nodes: the strips were meshed apart
        for s in seams:
            for y in (-0.01, 0.01):
                at = np.hypot(x[:, 0] - s.x, x[:, 1] - y).min()
                at = MPI.COMM_WORLD.allreduce(at, MPI.MIN)
                assert (at < 1e-12) == (strips == 3), (strips, s.x, y, at)
    print("boundary length, area (1 strip, 3 strips):", lengths, "cells", cells)
    assert cells[1] != cells[3]
    assert lengths[3][0] == pytest.approx(lengths[1][0], rel=1e-12)
    assert lengths[3][1] == pytest.approx(lengths[1][1], rel=1e-12)
    # a seam node is one node: two strips sharing a seam of three nodes
    left = (np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.5], [1.0, 1.0]]),
            np.array([[0, 1, 2], [0, 2, 3]]))
    right = (np.array([[1.0, 1.0], [1.0, 0.0], [2.0, 0.0], [1.0, 0.5]]),
             np.array([[1, 2, 3], [3, 2, 0]]))
    x, joined = join_strips([left, right])
    assert len(x) == 5
    assert joined.tolist() == [[0, 1, 2], [0, 2, 3], [1, 4, 2], [2, 4, 3]]
    # and the check that no seam edge is left open finds those of strips not joined
    seam = [np.array([[1.0, 0.0], [1.0, 1.0]])]
    assert seam_edges(x, joined, seam) == 0
    apart = np.concatenate([left[1], right[1] + len(left[0])])
    assert seam_edges(np.concatenate([left[0], right[0]]), apart, seam) == 4
