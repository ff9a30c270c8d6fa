"""The Jacobian is the exact derivative of the residual, so Newton converges quadratically."""

from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.bead import BeadStudy, create_bead_problem
from dolfinx_xfem.meshes import BeadGeometry

import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

TIGHT = {"snes_rtol": 1e-14, "snes_atol": 1e-14, "snes_max_it": 30}


@pytest.fixture(scope="module")
def swollen_bead():
    """The bead after one large step: μ from μ₀ to 0 on the surface, Δt = 5 s (J up to 1.08)."""
    study = BeadStudy(geometry=BeadGeometry(surface_size=0.04, interior_size=0.08))
    problem, _, _ = create_bead_problem(study, MPI.COMM_SELF, petsc_options=TIGHT)
    problem.jacobian_reuse.max_contraction = 0.0  # full Newton: its order tests the tangent
    iterates = []
    problem.snes.setMonitor(
        lambda snes, it, norm: iterates.append(snes.getSolution().array_r.copy()))
    problem.boundary_chemical_potential.value = 0.0
    result = problem.solve_step(5.0)
    problem.snes.cancelMonitor()
    return problem, result, iterates


def test_large_step_is_large_deformation(swollen_bead):
    problem, result, _ = swollen_bead
    assert result.accepted
    J = problem.expression_at_quadrature_points(-abs(problem.deformation_gradient[0, 0] - 1), 4)
    assert -problem.min_over_cells(J) > 0.05  # a stretch of more than 5 % somewhere


def test_newton_converges_quadratically(swollen_bead):
    _, result, iterates = swollen_bead
    assert result.converged and result.iterations <= 8
    solution = iterates[-1]
    errors = np.array([np.max(np.abs(x - solution)) for x in iterates[:-1]])
    orders = np.log(errors[2:] / errors[1:-1]) / np.log(errors[1:-1] / errors[:-2])
    print(f"Newton errors {errors}, orders {orders}")
    # The asymptotic order (last three errors above round-off) is that of Newton: 2.
    assert orders[-1] > 1.8


def test_jacobian_taylor_remainder_is_second_order(swollen_bead):
    problem, _, _ = swollen_bead
    residual, jacobian = fem.form(problem.residual), fem.form(problem.jacobian)
    w = problem.w
    state = w.x.array.copy()
    direction = np.random.default_rng(7).standard_normal(state.size)
    direction[collapse(problem.W.sub(0))[1]] *= 1e-3  # mm
    direction[collapse(problem.W.sub(1))[1]] *= 1e-2  # MPa
    R0 = fem.assemble_vector(residual).array.copy()
    J_direction = fem.assemble_matrix(jacobian).to_scipy() @ direction
    remainders = []
    for h in (0.1, 0.05, 0.025, 0.0125):
        w.x.array[:] = state + h * direction
        R = fem.assemble_vector(residual).array
        remainders.append(np.linalg.norm(R - R0 - h * J_direction))
    w.x.array[:] = state
    rates = np.log2(np.array(remainders[:-1]) / np.array(remainders[1:]))
    print(f"Taylor remainders {remainders}, rates {rates}")
    assert np.all(np.abs(rates - 2.0) < 0.05)
