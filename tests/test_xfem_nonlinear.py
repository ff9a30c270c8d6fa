"""Nonlinear XFEM through dolfinx's NonlinearProblem: residual and Jacobian on a cracked mesh.

Neo-Hookean plane strain with a crack across the square. A homogeneous deformation gradient
F₀ whose first Piola stress is uniaxial along the crack (P₀ N = 0 on the crack faces) solves
the problem exactly on each side, u± = (F₀ − I) X + c±. With that field held on the outer
boundary, Newton on XFEM must converge to it, quadratically, and keep it to round-off.
"""

from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.xfem import Crack, compute_cut
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.forms import form as xfem_form
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import basix.ufl
import dolfinx
import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from scipy.optimize import brentq

MU, LMBDA = 1.0, 2.0


def piola_numpy(F):
    F3 = np.eye(3)
    F3[:2, :2] = F
    J = np.linalg.det(F3)
    P = MU * (F3 - np.linalg.inv(F3).T) + LMBDA * np.log(J) * np.linalg.inv(F3).T
    return P[:2, :2]


def uniaxial_gradient(t, stretch):
    """F₀ = R diag(stretch, λ₂) Rᵀ with λ₂ such that the stress across the crack vanishes."""
    R = np.array([t, [-t[1], t[0]]]).T

    def transverse(l2):
        return piola_numpy(np.diag([stretch, l2]))[1, 1]

    l2 = brentq(transverse, 0.3, 1.5)
    return R @ np.diag([stretch, l2]) @ R.T


def piola(u):
    F = ufl.Identity(2) + ufl.grad(u)
    J = ufl.det(F)
    return MU * (F - ufl.inv(F).T) + LMBDA * ufl.ln(J) * ufl.inv(F).T  # plane strain, F₃₃ = 1


@pytest.mark.parametrize("degree", [1, 2])
def test_neo_hookean_with_a_crack_converges_to_the_exact_field(degree):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 6, 6)
    angle = 0.7
    t = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-t[1], t[0]])
    centre = np.array([0.47, 0.52])
    cut = compute_cut(mesh, Crack([centre - 2 * t, centre + 2 * t]))
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", degree, shape=(2,))])
    enrichment = Enrichment(space, cut)
    W = space.function_space
    w = fem.Function(W)
    (u,), _ = space.split(w)
    (v,), _ = space.split(ufl.TestFunction(W))
    residual = ufl.inner(piola(u), ufl.grad(v)) * ufl.dx(metadata={"quadrature_degree": 4})
    F_form = xfem_form(residual, enrichment)
    J_form = xfem_form(ufl.derivative(residual, w), enrichment)

    F0 = uniaxial_gradient(t, 1.3)
    jump = np.array([0.02, -0.03])
    V, std = collapse(W.sub(0))
    _, enr = collapse(W.sub(1))
    x = V.tabulate_dof_coordinates()[:, :2]
    H = (((x - centre) @ n) >= -cut.tolerance).astype(float)
    exact = np.zeros_like(w.x.array)
    exact[std] = ((x @ (F0 - np.eye(2)).T) + H[:, None] * jump).ravel()
    exact[enr] = np.where(enrichment.active[0][:, None], jump, 0.0).ravel()

    mesh.topology.create_connectivity(1, 2)
    boundary = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    held = fem.Function(W)
    held.x.array[:] = exact
    bcs = [fem.dirichletbc(held, fem.locate_dofs_topological(W.sub(k), 1, boundary))
           for k in (0, 1)] + enrichment.bcs
    problem = fem_petsc.NonlinearProblem(
        F_form, w, J=J_form, bcs=bcs, petsc_options_prefix=f"xfem_nh{degree}_",
        petsc_options={"snes_type": "newtonls", "snes_linesearch_type": "basic",
                       "snes_rtol": 1e-14, "snes_atol": 1e-13, "snes_max_it": 25,
                       "ksp_type": "preonly", "pc_type": "lu",
                       "pc_factor_mat_solver_type": "mumps"})
    problem.solver.setConvergenceHistory()
    problem.solve()
    reason = problem.solver.getConvergedReason()
    history = problem.solver.getConvergenceHistory()[0]
    local = np.max(np.abs(w.x.array - exact))
    error = mesh.comm.allreduce(local, op=MPI.MAX)
    print(f"P{degree}: reason {reason}, {problem.solver.getIterationNumber()} Newton its, "
          f"residuals {history}, max dof error {error:.2e}")
    assert reason > 0
    assert error < 1e-9
    # Quadratic convergence: each residual at most a constant times the square of the last.
    h = history[history > 1e-11]
    assert len(h) >= 3 and np.all(h[2:] <= 10 * h[1:-1] ** 2 / h[0])
