"""The command line on every rank of an MPI job (run by tests/test_cli_mpi.py, 2 ranks).

``cli_script.py cases ROOT``: every case of tests/test_cli.py (files made in ROOT), each
through ``dolfinx_xfem.cli.main`` on every rank; prints one JSON line on rank 0: name → the
exit code and the standard error of each rank.

``cli_script.py alone ROOT``: a run that fails on rank 1 only while rank 0 waits for it in a
collective call; the job must end (rank 1 aborts it) instead of hanging.
"""

from dolfinx_xfem import bead, cli

import contextlib
import io
import json
import pathlib
import sys

import pytest
from mpi4py import MPI
from test_cli import cases, denied

comm = MPI.COMM_WORLD
scenario, root = sys.argv[1], pathlib.Path(sys.argv[2])
table = comm.bcast(cases(root) if comm.rank == 0 else None)  # rank 0 makes the files

if scenario == "alone":
    cli.AGREEMENT_TIMEOUT = 3.0

    def run_bead_study(study, comm, *, progress=True, overwrite=False, study_text=None):
        if comm.rank == 1:
            raise ValueError("refused on rank 1 only")
        comm.barrier()  # waits for rank 1, which never comes

    bead.run_bead_study = run_bead_study
    argv, *_ = table["results_exist"]
    sys.exit(cli.main(["run", argv[1], "--output", str(root / "alone")]))

results = {}
for name, (argv, _, _, deny) in table.items():
    err = io.StringIO()
    with pytest.MonkeyPatch.context() as patch, contextlib.redirect_stderr(err):
        if deny:
            denied(patch, deny, argv)
        code = cli.main(argv)
    results[name] = {"code": code, "stderr": err.getvalue()}
gathered = comm.gather(results)
if comm.rank == 0:
    print(json.dumps({name: [ranks[name] for ranks in gathered] for name in results}))
