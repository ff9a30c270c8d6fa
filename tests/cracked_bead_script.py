"""The bead with a fluid-filled initial crack, a few steps; prints its crack history as JSON.

Run by tests/test_cracked_bead_mpi.py on 1 and 2 ranks: a pre-existing crack (cohesive law,
fully softened, contact), the crack channel with its mouth open to the bath, sudden immersion.
"""

from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, create_bead_problem
from dolfinx_xfem.meshes import BeadGeometry

import json

from crack_history import run_and_record
from mpi4py import MPI

study = BeadStudy(geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
                  cracks=BeadCracks(initial=[BeadCrack(45.0, 0.05)], pre_softened=True,
                                    contact_stiffness=1e4))
problem, _, _ = create_bead_problem(study, MPI.COMM_WORLD)
rows = run_and_record(problem, lambda t: 0.0, end_time=2.5)
points = len(problem.crack_profile()["opening"])  # collective
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps({"rows": rows, "points": points}))
