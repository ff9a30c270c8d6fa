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


def solve_resolution(jacobian, u, bcs) -> float:
    """κ_∞(J) γ_m ‖u‖_∞: how finely the residual at u resolves u (serial, dense).

    A residual row sums at most m terms (m: the most entries in a row of J), so it carries a
    rounding error of up to γ_m = mε times the sum of their magnitudes, about γ_m ‖J‖ ‖u‖
    (Higham, Accuracy and Stability of Numerical Algorithms, §4.2); through J⁻¹ that is
    κ(J) γ_m ‖u‖ in u. Neither a Newton iterate, whose test looked at that residual, nor the
    correction J⁻¹F computed from it is known more finely.
    """
    import numpy as np
    import scipy.sparse

    if u.function_space.mesh.comm.size > 1:
        raise ValueError("solve_resolution assembles J densely: serial only")
    A = fem_petsc.assemble_matrix(jacobian, bcs=bcs)
    A.assemble()
    indptr, indices, values = A.getValuesCSR()
    dense = scipy.sparse.csr_matrix((values, indices, indptr), shape=A.getSize()).toarray()
    A.destroy()
    gamma = int(np.diff(indptr).max()) * np.finfo(float).eps
    return float(np.linalg.cond(dense, np.inf) * gamma * np.abs(u.x.array).max())
