"""An interior crack (both ends tips, no mouth) in a gel square: a few swelling steps.

The square is in the bath on all its sides, held at (1, 0) and on a y-roller at (0, 0). Each
crack lies inside, so no μ_d dof is held: without the normal-gradient stabilisation of μ_d
(:mod:`dolfinx_xfem.models`) one nodal mode of μ_d vanishes on the crack and the Jacobian's μ_d
block is singular (smallest/largest singular value ~1e-17), Newton gives NaN. Here the ratio
must exceed 1e-6 and four swelling steps must be accepted.

Serial (the conditioning is measured on one rank's dense block).
"""

import dolfinx_xfem as dx

import numpy as np
import pytest
from gel_square import gel_square
from petsc4py import PETSc

dolfinx = dx.import_dolfinx()
from dolfinx.fem import petsc as fem_petsc  # noqa: E402

CRACKS = {
    "generic, fresh": ([[0.47, 0.8], [0.53, 0.3]], 0.0),
    "generic, pre-softened": ([[0.47, 0.8], [0.53, 0.3]], 1.0),
    "through vertices, fresh": ([[0.3, 0.7], [0.7, 0.3]], 0.0),
    "along edges, pre-softened": ([[0.3, 0.3], [0.7, 0.7]], 1.0),
}


def crack_potential_conditioning(problem) -> float:
    """Smallest over largest singular value of the Jacobian's block of the free μ_d dofs."""
    p = problem.problem
    A = fem_petsc.assemble_matrix(p.J, bcs=p.bcs)
    A.assemble()
    _, crack_dofs = problem.space.collapsed(2)
    held = np.concatenate([bc.dof_indices()[0] for bc in p.bcs])
    free = np.setdiff1d(crack_dofs, held).astype(np.int32)
    is_free = PETSc.IS().createGeneral(free)
    block = A.createSubMatrix(is_free, is_free).convert("dense").getDenseArray()
    s = np.linalg.svd(block, compute_uv=False)
    return float(s[-1] / s[0])


@pytest.mark.parametrize("name", list(CRACKS))
def test_interior_crack_swells_without_a_singular_crack_potential(name):
    points, kappa = CRACKS[name]
    problem = gel_square(points, initial_largest_opening=kappa)
    mu0 = problem.initial_chemical_potential
    problem.dt.value = 0.1
    conditioning = crack_potential_conditioning(problem)
    print(f"\n{name}: crack {problem.cut.cracks[0].points.round(4).tolist()}, μ_d block "
          f"σ_min/σ_max = {conditioning:.2e}")
    assert conditioning > 1e-6  # ~1e-17 and below without the stabilisation
    for step in range(4):
        problem.boundary_chemical_potential.value = mu0 + 0.02 * (step + 1)
        result = problem.solve_step(0.1)
        print(f"  step {step}: {result.reason}, {result.iterations} Newton its, min J - n_s0 = "
              f"{result.min_fluid_fraction:.4f}")
        assert result.accepted, result.reason
        problem.accept()
    assert np.isfinite(problem.mean_opening())
