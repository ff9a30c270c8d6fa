"""One refusal that arises on some MPI ranks only (argv[1] names it); every rank reports it.

Run by tests/test_mpi_refusals.py under ``mpiexec -n 2``: each rank prints
``rank R refused: <message>`` and exits with status 3, or ``rank R accepted`` and exits 0.
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.output import HistoryWriter

import pathlib
import sys

import basix.ufl
import numpy as np

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

comm = MPI.COMM_WORLD
scenario = sys.argv[1]
mesh = dolfinx.mesh.create_unit_square(comm, 16, 16)
space = xfem.create_enriched_functionspace(
    mesh, [basix.ufl.element("P", "triangle", 1, shape=(2,))])
try:
    if scenario == "crossed_twice":
        # a zigzag in the corner cell at the origin: only the ranks holding it see it
        cut = xfem.compute_cut(mesh, xfem.Crack([[-0.1, 0.01], [0.06, 0.02], [-0.1, 0.05]]))
    elif scenario == "crossing_cracks":
        xfem.compute_cut(mesh, [xfem.Crack([[-0.1, 0.02], [0.2, 0.05]], name="a"),
                                xfem.Crack([[0.03, -0.1], [0.05, 0.2]], name="b")])
    elif scenario == "zones_overlap":
        cut = xfem.compute_cut(mesh, [xfem.Crack([[-0.1, 0.04], [0.3, 0.04]], name="a"),
                                      xfem.Crack([[-0.1, 0.1], [0.3, 0.1]], name="b")])
        xfem.Enrichment(space, cut)
    elif scenario == "output_on_rank_0":
        # rank 0 writes the history; its folder is a file there
        blocker = pathlib.Path(sys.argv[2])
        HistoryWriter(blocker / "history.csv", comm, {"time": lambda r: r.time})
    elif scenario == "nan_on_one_rank":
        cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
        tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
        bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
        problem = dx.SwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), bath,
                                     dx.locate_point_constraints(mesh, (0.0, 0.0), (0, 1)))
        solve = problem.problem.solve

        def poisoned():
            solve()
            if comm.rank == comm.size - 1:
                problem.w.x.array[0] = np.nan

        problem.problem.solve = poisoned
        result = problem.solve_step(0.01)
        if not result.converged:
            raise RuntimeError(f"step not converged ({result.reason})")
    else:
        raise SystemExit(f"unknown scenario {scenario}")
except (ValueError, RuntimeError, OSError) as err:
    # One rank after the other, each line whole; all have reported before any exits (mpiexec
    # then stops the others). A rank that did not refuse never gets here: the run hangs and the
    # test's timeout fails it.
    for rank in range(comm.size):
        if rank == comm.rank:
            print(f"rank {comm.rank} refused: {err}", flush=True)
        comm.Barrier()
    sys.exit(3)
print(f"rank {comm.rank} accepted", flush=True)
