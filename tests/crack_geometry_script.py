"""Crack geometry on COMM_WORLD (tests/test_crack_geometry_mpi.py): prints one JSON line.

The plate's energy against the offset of a crack from an edge, the parts of a plate cut in two
(with and without ghost cells), and the refusals (outside, a part without support, a crack along
the boundary). Every rank must raise each refusal with the same message: each is caught, the
messages are gathered, and a rank that disagrees makes the script fail.
"""

# The dolfinx wheel needs its MPI loaded (by dolfinx_xfem) before any other FEniCS import.
import dolfinx_xfem  # noqa: F401
from dolfinx_xfem import xfem
from dolfinx_xfem.xfem import Crack, compute_cut

import json

import dolfinx
import numpy as np
from mpi4py import MPI
from test_xfem_conforming import PlateProblem

comm = MPI.COMM_WORLD


def supports(mesh):
    """u_y on the bottom, u_x at the origin, as held points (this rank's P2 nodes)."""
    x = mesh.geometry.x[:, :2]
    bottom = np.sort(x[np.isclose(x[:, 1], 0.0), 0])
    midpoints = 0.5 * (bottom[1:] + bottom[:-1])  # the P2 nodes between neighbouring vertices
    midpoints = midpoints[np.diff(bottom) < 1.0 / 8 + 1e-12]
    held = np.concatenate([bottom, midpoints])
    origin = x[np.isclose(x[:, 0], 0.0) & np.isclose(x[:, 1], 0.0)]
    return [(1, np.column_stack([held, np.zeros_like(held)])), (0, origin)]


def refusal(function) -> str:
    try:
        function()
    except ValueError as err:
        message = str(err)
    else:
        message = "accepted"
    messages = comm.allgather(message.split(" (on rank")[0])
    if len(set(messages)) != 1:
        raise SystemExit(f"ranks disagree: {messages}")
    return messages[0]


out = {}
mesh = dolfinx.mesh.create_unit_square(comm, 8, 8)
plate = PlateProblem(mesh, Crack([[-0.1, 0.5], [0.5, 0.5]]))
energies = []
for offset in (0.0, 1e-14, -1e-9, 1.8e-7, -1e-5):
    plate.update(Crack([[-0.1, 0.5 + offset], [0.5, 0.5 + offset]]))
    energies.append(comm.allreduce(plate.energy(plate.solve())))
out["energies"] = energies
out["tip_edges"] = np.round(plate.enrichment.cut.tip_edges, 12).tolist()

for ghosts in ("shared_facet", "none"):
    mesh = dolfinx.mesh.create_unit_square(comm, 8, 8,
                                           ghost_mode=getattr(dolfinx.mesh.GhostMode, ghosts))
    parts = {}
    for name, points in (("in two", [[-0.1, 0.53], [1.1, 0.47]]),
                         ("along an edge", [[-0.1, 0.5], [1.1, 0.5]]),
                         ("left and right", [[0.53, -0.1], [0.47, 1.1]]),
                         ("corner", [[0.7, -0.1], [1.1, 0.3]]),
                         ("edge crack", [[-0.1, 0.37], [0.43, 0.52]])):
        cut = compute_cut(mesh, Crack(points, name="cutter"))
        found = xfem.connected_parts(mesh, cut)
        parts[name] = {
            "areas": np.round(np.sort(found.area), 12).tolist(),
            "check": refusal(lambda cut=cut, mesh=mesh: xfem.check_supports(mesh, cut,
                                                                          supports(mesh))),
        }
    out[f"parts ({ghosts})"] = parts
    out[f"outside ({ghosts})"] = refusal(
        lambda mesh=mesh: compute_cut(mesh, Crack([[1.3, 1.2], [1.0, 1.0]], name="outside")))
    rim = Crack([[0.25, 0.5], [0.5, 0.5], [0.5, 1.0], [0.75, 1.0]], name="rim")
    out[f"rim ({ghosts})"] = refusal(
        lambda mesh=mesh, rim=rim: xfem.check_boundary_cracks(mesh, compute_cut(mesh, rim)))
if comm.rank == 0:
    print(json.dumps(out))
