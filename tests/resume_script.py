"""A bead run for the restart tests: ``run KIND FOLDER [KILL_AT [COPY]]``, ``resume FOLDER``.

KIND is ``plain`` (no cracks, 3 s), ``cracked`` (the initial crack, 0.8 s), ``growing``
(growth and nucleation, the coarse baseline to 4.1 s) or ``regrowing`` (the same to 4.19 s:
the nucleation at 3.9 s needs a new solver layout, the cracks then grow twice inside it).
With KILL_AT the process kills itself (SIGKILL, no clean-up: as ``kill -9``) after step
KILL_AT; with COPY too, it copies FOLDER to COPY there instead (what a kill would leave) and
goes on. Prints the number of history rows and the final time (JSON).

``layout FOLDER`` (one rank) prints the number of cells of the solver layout stored in the
folder's checkpoint and of the one a problem built afresh and moved to the checkpoint's cracks
has, and whether they are the same (JSON).
"""

from dolfinx_xfem.bead import (
    BeadCrack,
    BeadCracks,
    BeadStudy,
    OutputOptions,
    resume_bead_study,
    run_bead_study,
)
from dolfinx_xfem.fracture import GrowthOptions
from dolfinx_xfem.logging_utils import configure_logging
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.time_stepping import TimeStepping

import dataclasses
import json
import logging
import os
import pathlib
import shutil
import signal
import sys

import numpy as np
from mpi4py import MPI

configure_logging(MPI.COMM_WORLD, logging.WARNING)


def study(kind: str, folder: str) -> BeadStudy:
    output = OutputOptions(directory=folder, pictures=False, picture_times=[0.5],
                           checkpoint_every=4, vtx_every=3)
    if kind == "plain":
        return BeadStudy(geometry=BeadGeometry(surface_size=0.04, interior_size=0.08),
                         time=TimeStepping(end_time=3.0, initial_step=0.05, max_step=0.5,
                                           equilibrium_tolerance=0.0), output=output)
    base = BeadStudy(geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
                     time=TimeStepping(end_time=0.8, initial_step=0.05, max_step=0.25,
                                       equilibrium_tolerance=0.0), output=output,
                     cracks=BeadCracks(initial=[BeadCrack()]))
    if kind == "cracked":
        return base
    # the paper's baseline on the coarse mesh: the initial crack grows from t = 3.5 s and a
    # crack nucleates (tests/test_bead_growth.py)
    return dataclasses.replace(base, growth=GrowthOptions(enabled=True, averaging_length=0.03),
                               time=TimeStepping(end_time=4.19 if kind == "regrowing" else 4.1,
                                                 max_step=0.2, equilibrium_tolerance=0.0))


def fresh_layout(folder: pathlib.Path) -> dict:
    from dolfinx_xfem import xfem
    from dolfinx_xfem.bead import create_bead_problem, load_bead_study
    from dolfinx_xfem.restart import LAYOUT

    problem, _, _ = create_bead_problem(load_bead_study(folder / "study.toml"))
    checkpoint = xfem.Checkpoint(folder / "checkpoint.h5", MPI.COMM_WORLD)
    problem.update_cracks(checkpoint.cracks)
    stored = checkpoint.read_cells(LAYOUT, problem.mesh) != 0.0
    fresh = problem.problem.layout_cells
    return {"stored": int(stored.sum()), "fresh": int(fresh.sum()),
            "same": bool(np.array_equal(stored, fresh))}


mode = sys.argv[1]
if mode == "layout":
    if MPI.COMM_WORLD.size != 1:
        raise SystemExit("layout: one rank only")
    print(json.dumps(fresh_layout(pathlib.Path(sys.argv[2]))))
    sys.exit(0)
if mode == "run":
    kind, folder = sys.argv[2], sys.argv[3]
    kill_at = int(sys.argv[4]) if len(sys.argv) > 4 else None
    copy = sys.argv[5] if len(sys.argv) > 5 else None

    def killer(record):
        if kill_at is not None and record.index == kill_at:
            MPI.COMM_WORLD.Barrier()
            if copy is None:
                os.kill(os.getpid(), signal.SIGKILL)
            if MPI.COMM_WORLD.rank == 0:
                shutil.copytree(folder, copy)
            MPI.COMM_WORLD.Barrier()

    result = run_bead_study(study(kind, folder), progress=False, observers=[killer])
else:
    result = resume_bead_study(sys.argv[2], progress=False)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"rows": len(result.history), "time": result.history[-1]["time"]}))
