"""A swelling gel square with XFEM cracks, for the tests: the unit square in a bath.

μ is held on the whole boundary; u is held at (1, 0) and u_y at (0, 0) (no rigid motion);
one shear modulus of 1 MPa; cohesive cracks with a stiff contact (1e4 MPa/mm).
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw

import dolfinx
import numpy as np
from mpi4py import MPI


def gel_square(points, *, n: int = 16, initial_largest_opening: float = 0.0,
               name: str = "crack"):
    """The gel square on an n × n mesh with one crack through ``points``."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, n, n)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    mesh.topology.create_connectivity(1, 2)
    supports = (dx.locate_point_constraints(mesh, (1.0, 0.0), (0, 1))
                + dx.locate_point_constraints(mesh, (0.0, 0.0), (1,)))
    return dx.SwellingProblem(
        mesh, tags, {1: dx.Material(shear_modulus=1.0)}, dx.Environment(),
        dolfinx.mesh.exterior_facet_indices(mesh.topology), supports,
        crack_model=dx.CrackModel(CohesiveLaw(contact_stiffness=1e4),
                                  initial_largest_opening=initial_largest_opening),
        cracks=[xfem.Crack(points, name=name)])
