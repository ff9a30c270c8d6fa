"""Solver failures inside a step are failed steps: the loop retries and ends with one message."""

import dolfinx_xfem as dx
from dolfinx_xfem.bead import BeadStudy, create_bead_problem
from dolfinx_xfem.meshes import BeadGeometry

import pytest
from mpi4py import MPI

COARSE = BeadStudy(geometry=BeadGeometry(surface_size=0.04, interior_size=0.08))


def _loop(petsc_options, **stepping):
    problem, _, _ = create_bead_problem(COARSE, MPI.COMM_SELF, petsc_options=petsc_options)
    load = dx.linear_ramp(problem.initial_chemical_potential, 0.0, 1.0)
    dx.run_time_loop(problem, load, dx.TimeStepping(end_time=0.5, initial_step=0.05,
                                                    max_step=0.5, **stepping), progress=False)


def test_petsc_error_in_a_step_is_a_failed_step():
    """A linear solver that raises (KSP not converged, as a failed MUMPS factorisation does)."""
    failing = {"ksp_type": "gmres", "pc_type": "none", "ksp_max_it": 1,
               "ksp_error_if_not_converged": True}
    with pytest.raises(dx.TimeSteppingError, match="3 steps rejected in a row"):
        _loop(failing, max_rejections=3)


def test_ksponly_is_never_a_converged_step():
    """One linear solve and SNES says CONVERGED_ITS: the residual was never tested."""
    with pytest.raises(dx.TimeSteppingError, match="rejected in a row.*CONVERGED_ITS"):
        _loop({"snes_type": "ksponly"}, max_rejections=3)


def test_newton_of_one_iteration_crawls_and_stops_with_a_message():
    with pytest.raises(dx.TimeSteppingError, match="no progress: 50 attempts in a row"):
        _loop({"snes_max_it": 1}, min_step=1e-12)
