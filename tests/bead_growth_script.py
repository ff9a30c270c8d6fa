"""The baseline bead with growth to t = 3.4 s on COMM_WORLD; prints the events (JSON)."""

import dataclasses
import json

from mpi4py import MPI
from test_bead_growth import STUDY, run_growth

study = dataclasses.replace(STUDY, time=dataclasses.replace(STUDY.time, end_time=3.4))
_, growth = run_growth(study, MPI.COMM_WORLD)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps([[e.crack, e.kind, t, *e.position, *e.new_tip, e.traction]
                      for t, e in growth.events]))
