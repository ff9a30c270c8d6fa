"""Nucleation on a disk under uniform hoop tension on COMM_WORLD; prints the sites (JSON)."""

import json

from mpi4py import MPI
from test_xfem_crack_growth import nucleated_sites

result = nucleated_sites(30 * 0.02)
if MPI.COMM_WORLD.rank == 0:
    print(json.dumps([list(e.position) + list(e.new_tip) for e in result.events]))
