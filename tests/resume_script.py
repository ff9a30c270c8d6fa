"""A bead run for the restart tests: ``run KIND FOLDER [KILL_AT]`` or ``resume FOLDER``.

KIND is ``plain`` (no cracks, 3 s), ``cracked`` (the initial crack, 0.8 s) or ``growing``
(growth and nucleation, the coarse baseline to 4.1 s). With KILL_AT the process kills itself
(SIGKILL, no clean-up: as ``kill -9``) after step KILL_AT. Prints the number of history rows
and the final time (JSON).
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
import signal
import sys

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
                               time=TimeStepping(end_time=4.1, max_step=0.2,
                                                 equilibrium_tolerance=0.0))

mode = sys.argv[1]
if mode == "run":
    kind, folder = sys.argv[2], sys.argv[3]
    kill_at = int(sys.argv[4]) if len(sys.argv) > 4 else None

    def killer(record):
        if kill_at is not None and record.index == kill_at:
            MPI.COMM_WORLD.Barrier()
            os.kill(os.getpid(), signal.SIGKILL)

    result = run_bead_study(study(kind, folder), progress=False, observers=[killer])
else:
    result = resume_bead_study(sys.argv[2], progress=False)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"rows": len(result.history), "time": result.history[-1]["time"]}))
