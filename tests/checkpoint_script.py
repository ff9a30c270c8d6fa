"""Writes (``write FILE``) or reads (``read FILE``) a checkpoint of an enriched P2 × P1 field,
a crack and a crack history; reading prints the largest differences from the exact data (JSON).

Run the two on different numbers of ranks to check that checkpoints do not depend on the
partition: the data are functions of position, so a reader can say what each dof must hold.
"""

from dolfinx_xfem import xfem

import json
import sys

import basix.ufl
import dolfinx
import numpy as np
from dolfinx import fem
from mpi4py import MPI

mode, path = sys.argv[1], sys.argv[2]
mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 12, 12)
elements = [basix.ufl.element("Lagrange", mesh.basix_cell(), 2, shape=(2,)),
            basix.ufl.element("Lagrange", mesh.basix_cell(), 1)]
space = xfem.create_enriched_functionspace(mesh, elements, enriched=[0, 1])
crack = xfem.Crack([[-0.1, 0.47], [0.3, 0.49], [0.61, 0.52]], name="probe")
enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, [crack]))
history = xfem.InterfaceHistory(enrichment, 2, name="kappa")


def exact_state(V):
    """Every sub-space filled with a polynomial of position (P2 fields hold them exactly)."""
    w = fem.Function(V)
    for k in range(V.num_sub_spaces):
        sub = w.sub(k)
        shape = sub.function_space.element.value_shape
        n = int(np.prod(shape)) if len(shape) else 1
        sub.interpolate(lambda x, k=k, n=n: np.stack(
            [(k + 1 + j) * x[0] ** 2 + (j + 0.5) * x[1] - k * x[0] * x[1]
             for j in range(n)]).reshape(n, -1) if n > 1 else
            (k + 1) * x[0] ** 2 + 0.5 * x[1])
    return w


def exact_history(h):
    """κ at each segment's points: a function of the segment's midpoint and the point."""
    mid = h.segments.mean(axis=1)
    return mid[:, :1] + 10 * mid[:, 1:] + np.arange(len(h.points))[None, :]


if mode == "write":
    w = exact_state(space.function_space)
    history.values[:] = exact_history(history)
    history.sync()
    xfem.write_checkpoint(path, mesh, functions={"state": (w.function_space, w.x.array)},
                          cracks=enrichment.cut.cracks, histories={"kappa": history},
                          state={"time": 0.1 + 0.2, "steps": 7})
    if mesh.comm.rank == 0:
        print(json.dumps({"written": path}))
else:
    checkpoint = xfem.Checkpoint(path, mesh.comm)
    checkpoint.check_mesh(mesh)
    w = fem.Function(space.function_space)
    checkpoint.read_array("state", space.function_space, w.x.array)
    checkpoint.read_history("kappa", history)
    exact = exact_state(space.function_space)
    local = [float(np.max(np.abs(w.x.array - exact.x.array), initial=0.0)),
             float(np.max(np.abs(history.values - exact_history(history)), initial=0.0))]
    differences = mesh.comm.allreduce(local, op=MPI.SUM)  # a sum of maxima bounds the maximum
    cracks_same = all(np.array_equal(a.points, b.points) and a.name == b.name
                      for a, b in zip(checkpoint.cracks, enrichment.cut.cracks, strict=True))
    if mesh.comm.rank == 0:
        print(json.dumps({"state": differences[0], "history": differences[1],
                          "cracks": cracks_same, "time": checkpoint.state["time"],
                          "steps": checkpoint.state["steps"]}))
