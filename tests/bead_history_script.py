"""Run a small bead and save its history (time, outer radius) as .npy; used under mpiexec."""

from dolfinx_xfem.bead import BeadStudy, OutputOptions, run_bead_study
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.time_stepping import TimeStepping

import sys

import numpy as np
from mpi4py import MPI

out = sys.argv[1]
study = BeadStudy(geometry=BeadGeometry(surface_size=0.04, interior_size=0.08),
                  time=TimeStepping(end_time=3.0, initial_step=0.05, max_step=0.5,
                                    equilibrium_tolerance=0.0),
                  output=OutputOptions(directory=out, vtx=True, pictures=True,
                                       picture_times=[1.0]))
result = run_bead_study(study, MPI.COMM_WORLD, progress=False)
if MPI.COMM_WORLD.rank == 0:
    np.save(f"{out}/history.npy", np.array([[r["time"], r["outer_radius"],
                                             r["max_shell_hoop_effective_stress"]]
                                            for r in result.history]))
