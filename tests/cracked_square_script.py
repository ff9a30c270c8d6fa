"""A gel square with a fluid-filled crack, a few steps; prints its crack history as JSON.

Run by tests/test_cracked_bead_mpi.py on 1 and 2 ranks. The square is held on its bottom and
deswells from the bath on its top; the crack runs from the top (its mouth, open to the bath) down
through the middle, where the mesh is split between the ranks. The crack fluid's suction
(p_d = μ_d < 0) holds the faces in contact: a pre-existing crack (cohesive law fully softened,
contact), the crack channel and the exchange with the faces, all across the partition.
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw

import json

import numpy as np
from crack_history import run_and_record

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

comm = MPI.COMM_WORLD
mesh = dolfinx.mesh.create_unit_square(comm, 16, 16)
cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
top = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
bottom = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 0.0))
law = CohesiveLaw(contact_stiffness=1e4)
problem = dx.SwellingProblem(
    mesh, tags, {1: dx.Material(shear_modulus=1.0)}, dx.Environment(), top,
    [dx.DisplacementConstraint(0, 1, bottom), dx.DisplacementConstraint(1, 1, bottom)],
    crack_model=dx.CrackModel(law, initial_largest_opening=1.0),
    cracks=[xfem.Crack([[0.47, 1.1], [0.53, 0.3]])])
segments = comm.allgather(len(problem.enrichment.interface_cells))
mu0 = problem.initial_chemical_potential
rows = run_and_record(problem, dx.linear_ramp(mu0, mu0 - 0.1, 0.5), end_time=2.0)
if comm.rank == 0:
    print(json.dumps({"rows": rows, "segments_per_rank": segments}))
