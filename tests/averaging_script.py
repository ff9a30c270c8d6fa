"""Nonlocal averages of a side-dependent stress field beside a crack tip; prints them (JSON)."""

from dolfinx_xfem import xfem

import json

import basix.ufl
import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI

mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 20, 20)
element = basix.ufl.element("Lagrange", mesh.basix_cell(), 2, shape=(2,))
space = xfem.create_enriched_functionspace(mesh, [element])
enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, xfem.Crack([[-0.1, 0.48],
                                                                       [0.52, 0.51]])))
w = fem.Function(space.function_space)
w.sub(0).interpolate(lambda x: np.stack([0.1 * x[0] * x[1], 0.05 * x[0] ** 2 - 0.02 * x[1]]))
w.sub(1).interpolate(lambda x: np.stack([0.03 + 0.01 * x[1], 0.04 - 0.02 * x[0]]))
w.x.array[np.concatenate([bc.dof_indices()[0] for bc in enrichment.bcs])] = 0.0
w.x.scatter_forward()
u = space.split(w)[0][0]
strain = ufl.sym(ufl.grad(u))
average = xfem.NonlocalAverage(strain, space, length=0.05)
points = np.array([[0.52, 0.51], [0.3, 0.5], [0.05, 0.95], [0.8, 0.2]])
values = average.evaluate(points, enrichment)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps(values.ravel().tolist()))
