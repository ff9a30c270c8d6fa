"""The Newton correction ‖J(u)⁻¹ F(u)‖_∞ of a state, by plain dolfinx on u's whole space.

Independent of the solver that produced u: dolfinx's own assembly on the full (enriched) space,
the given conditions (the enrichment's zeros among them) as identity rows, a fresh MUMPS LU.
To first order it is the distance of u from the exact solution of the discrete problem.
"""

import dolfinx_xfem  # noqa: F401  (loads the wheel's MPI first)

from dolfinx.fem import petsc as fem_petsc
from petsc4py import PETSc


def newton_correction(residual, jacobian, u, bcs) -> float:
    """‖J(u)⁻¹ F(u)‖_∞ for compiled residual and Jacobian Forms and Dirichlet conditions."""
    A = fem_petsc.assemble_matrix(jacobian, bcs=bcs)
    A.assemble()
    b = fem_petsc.assemble_vector(residual)
    fem_petsc.apply_lifting(b, [jacobian], bcs=[bcs], x0=[u.x.petsc_vec], alpha=-1.0)
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, bcs, x0=u.x.petsc_vec, alpha=-1.0)
    ksp = PETSc.KSP().create(u.function_space.mesh.comm)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    delta = b.duplicate()
    ksp.solve(b, delta)
    norm = delta.norm(PETSc.NormType.INFINITY)
    for obj in (ksp, A, b, delta):
        obj.destroy()
    return norm
