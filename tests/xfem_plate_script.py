"""The XFEM plate of test_xfem_conforming on COMM_WORLD; prints energy and mouth opening."""

# The dolfinx wheel needs its MPI loaded (by dolfinx_xfem) before any other FEniCS import.
import dolfinx_xfem  # noqa: F401
from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.xfem.forms import form as xfem_form

import json

import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from test_xfem_conforming import MOUTH, PlateProblem, edge_crack

comm = MPI.COMM_WORLD
mesh = dolfinx.mesh.create_unit_square(comm, 16, 16)
plate = PlateProblem(mesh, edge_crack())
space, enrichment, W = plate.space, plate.enrichment, plate.space.function_space
w = plate.solve()
(uh,), _ = space.split(w)
energy = comm.allreduce(plate.energy(w))
norms = [comm.allreduce(fem.assemble_scalar(xfem_form(q * ufl.dx, enrichment)))
         for q in (ufl.dot(uh, uh), ufl.inner(ufl.grad(uh), ufl.grad(uh)))]
jump_space, jump_map = collapse(W.sub(1))
jump = fem.Function(jump_space)
jump.x.array[:] = w.x.array[jump_map]
p = np.array([[*MOUTH, 0.0]])
tree = dolfinx.geometry.bb_tree(mesh, 2)
cells = dolfinx.geometry.compute_colliding_cells(
    mesh, dolfinx.geometry.compute_collisions_points(tree, p), p).links(0)
cells = cells[cells < mesh.topology.index_map(2).size_local]
local = jump.eval(p, cells[:1]) if len(cells) else np.zeros(2)
found = comm.allreduce(int(len(cells) > 0))
opening = comm.allreduce(local) / found
num_xfem = comm.allreduce(len(enrichment.xfem_cells))
if comm.rank == 0:
    print(json.dumps({"energy": energy, "opening": list(opening), "norms": norms,
                      "xfem_cells": num_xfem}))
