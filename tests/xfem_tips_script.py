"""Global enriched-node counts for cracks with tips at many places; used under mpiexec."""

import dolfinx_xfem  # noqa: F401  (loads the dolfinx wheel's MPI first)
from dolfinx_xfem.xfem import Crack, compute_cut
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import json

import basix.ufl
import dolfinx
import numpy as np
from mpi4py import MPI

comm = MPI.COMM_WORLD
mesh = dolfinx.mesh.create_unit_square(comm, 12, 12)
counts = []
for tip_y in np.linspace(0.2, 0.8, 13):
    cut = compute_cut(mesh, Crack([[0.0, 0.45], [0.61, tip_y]]))
    for degree in (1, 2):
        space = create_enriched_functionspace(mesh, [basix.ufl.element("P", "triangle", degree)])
        enrichment = Enrichment(space, cut)
        V, _ = space.collapsed(0)
        owned = V.dofmap.index_map.size_local
        x = V.tabulate_dof_coordinates()[:owned, :2][enrichment.active[0][:owned]]
        counts.append([comm.allreduce(len(x)), comm.allreduce(len(enrichment.xfem_cells)),
                       comm.allreduce(float(x[:, 0].max()) if len(x) else -1.0, op=MPI.MAX)])
if comm.rank == 0:
    print(json.dumps(counts))
