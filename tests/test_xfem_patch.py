"""Patch test: linear elasticity with a crack across a mesh that ignores it.

Uniaxial stress along a straight crack leaves the crack faces traction-free, so the exact
solution is affine on each side, u± = ε x + c±, with a jump c⁺ − c⁻ across the crack. With the
outer boundary held at that field, XFEM must reproduce it to round-off: the discrete solution
is û_i = u^{H(x_i)}(x_i) and ũ_i = c⁺ − c⁻ at enriched nodes.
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
import scipy.sparse.linalg
import ufl
from dolfinx import fem
from mpi4py import MPI

E, NU = 1.0, 0.3
LMBDA, MU = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))


def sigma(u):
    eps = ufl.sym(ufl.grad(u))
    return 2 * MU * eps + LMBDA * ufl.tr(eps) * ufl.Identity(2)


def exact_strain(t):
    """Strain of σ = t⊗t (unit uniaxial stress along the crack), inverting σ = 2μ ε + λ tr ε I."""
    s = np.outer(t, t)
    tr_eps = np.trace(s) / (2 * MU + 2 * LMBDA)
    return (s - LMBDA * tr_eps * np.eye(2)) / (2 * MU)


@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("angle", [0.3, 1.1, 2.5])
def test_patch_test_reproduces_affine_fields_with_a_jump(degree, angle):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 7, 7)
    t = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-t[1], t[0]])
    centre = np.array([0.52, 0.47])
    crack = Crack([centre - 2 * t, centre + 2 * t])
    cut = compute_cut(mesh, crack)
    element = basix.ufl.element("P", "triangle", degree, shape=(2,))
    space = create_enriched_functionspace(mesh, [element])
    enrichment = Enrichment(space, cut)
    W = space.function_space
    (u,), _ = space.split(ufl.TrialFunction(W))
    (v,), _ = space.split(ufl.TestFunction(W))
    a = xfem_form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx, enrichment)

    eps = exact_strain(t)
    jump = np.array([0.013, -0.021])
    V, std_map = collapse(W.sub(0))
    _, enr_map = collapse(W.sub(1))
    x = V.tabulate_dof_coordinates()[:, :2]
    H = (((x - centre) @ n) >= -cut.tolerance).astype(float)
    exact_std = (x @ eps.T) + H[:, None] * jump  # u^{H(x_i)}(x_i), c⁻ = 0
    active = enrichment.active[0]
    exact_enr = np.where(active[:, None], jump, 0.0)
    exact = np.zeros(W.dofmap.index_map.size_local * W.dofmap.index_map_bs)
    exact[std_map] = exact_std.ravel()
    exact[enr_map] = exact_enr.ravel()

    error, residual, condition = solve_with_exact_boundary(a, W, enrichment, exact)
    print(f"P{degree}, angle {angle}: {len(enrichment.xfem_cells)} XFEM cells, "
          f"{active.sum()} enriched nodes, relative residual {residual:.1e}, relative error "
          f"{error:.1e}, scaled condition number {condition:.1e}")
    assert len(enrichment.xfem_cells) > 5
    # Each residual entry sums O(100) products of size |A| |x|: round-off is ~1e-14; 1e-12
    # leaves room for other angles and meshes, far below any discretisation error.
    assert residual < 1e-12
    assert error < 10 * np.finfo(float).eps * condition


def solve_with_exact_boundary(a, W, enrichment, exact):
    """Hold the exact field on the outer boundary; return the relative error and residual."""
    mesh = W.mesh
    mesh.topology.create_connectivity(1, 2)
    boundary = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    fixed = [fem.locate_dofs_topological(W.sub(k), 1, boundary)
             for k in range(W.num_sub_spaces)]
    fixed = np.unique(np.concatenate(fixed + [bc.dof_indices()[0] for bc in enrichment.bcs]))
    A = fem.assemble_matrix(a).to_scipy().tocsr()
    free = np.setdiff1d(np.arange(A.shape[0]), fixed)
    residual = np.max(np.abs((A @ exact)[free])) / abs(A).max() / np.max(np.abs(exact))
    A_ff = A[free][:, free]
    d = 1.0 / np.sqrt(np.abs(A_ff.diagonal()))
    scaled = scipy.sparse.diags(d) @ A_ff @ scipy.sparse.diags(d)
    solution = exact.copy()
    solution[free] = d * scipy.sparse.linalg.spsolve(scaled.tocsc(),
                                                     d * (-A[free][:, fixed] @ exact[fixed]))
    error = np.max(np.abs(solution - exact)) / np.max(np.abs(exact))
    return error, residual, np.linalg.cond(scaled.toarray())


def test_two_cracks_and_a_mixed_space():
    """Two parallel cracks, P2 displacement and P1 scalar (both enriched) in one space: the
    displacement jumps by c₁ and c₂ across the cracks, the scalar (insulated cracks, gradient
    along them) by d₁ and d₂; both exact fields are affine on each of the three parts."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 10, 10)
    angle = 0.25
    t = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-t[1], t[0]])
    centres = [np.array([0.5, 0.27]), np.array([0.5, 0.71])]
    cracks = [Crack([c - 2 * t, c + 2 * t], name=f"crack {i}") for i, c in enumerate(centres)]
    cut = compute_cut(mesh, cracks)
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,)),
               basix.ufl.element("P", "triangle", 1)])
    enrichment = Enrichment(space, cut)
    W = space.function_space
    (u, p), _ = space.split(ufl.TrialFunction(W))
    (v, q), _ = space.split(ufl.TestFunction(W))
    a = xfem_form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx
                  + ufl.inner(ufl.grad(p), ufl.grad(q)) * ufl.dx, enrichment)
    eps, g = exact_strain(t), 0.7 * t
    jumps_u = [np.array([0.013, -0.021]), np.array([-0.008, 0.017])]
    jumps_p = [0.05, -0.03]
    exact = np.zeros(W.dofmap.index_map.size_local * W.dofmap.index_map_bs)
    for field, (jumps, affine) in enumerate(((jumps_u, lambda x: x @ eps.T),
                                             (jumps_p, lambda x: (x @ g)[:, None]))):
        V, std = collapse(W.sub(field))
        _, enr = collapse(W.sub(space.enriched_subspace(field)))
        x = V.tabulate_dof_coordinates()[:, :2]
        value = affine(x)
        nearest = np.argmin([np.abs((x - c) @ n) for c in centres], axis=0)
        enriched = np.zeros_like(value)
        for k, c in enumerate(centres):
            H = (((x - c) @ n) >= -cut.tolerance).astype(float)
            value = value + H[:, None] * np.atleast_1d(jumps[k])
            mine = enrichment.active[field] & (nearest == k)
            enriched[mine] = np.atleast_1d(jumps[k])
        exact[std] = value.ravel()
        exact[enr] = enriched.ravel()
    error, residual, condition = solve_with_exact_boundary(a, W, enrichment, exact)
    print(f"two cracks, P2 x P1: {len(enrichment.xfem_cells)} XFEM cells, enriched nodes "
          f"{enrichment.num_enriched_nodes}, relative residual {residual:.1e}, relative error "
          f"{error:.1e}, scaled condition number {condition:.1e}")
    assert residual < 1e-12
    assert error < 10 * np.finfo(float).eps * condition


def test_cracks_too_close_are_refused():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 10, 10)
    cracks = [Crack([[-1, 0.43], [2, 0.43]], name="a"), Crack([[-1, 0.56], [2, 0.56]], name="b")]
    space = create_enriched_functionspace(mesh, [basix.ufl.element("P", "triangle", 1)])
    with pytest.raises(ValueError, match=r"enriched zones of cracks 'a' and 'b' overlap"):
        Enrichment(space, compute_cut(mesh, cracks))


def test_split_mesh_output_carries_the_field_of_each_side(tmp_path):
    """The split mesh written for ParaView holds u± = ε x + c± on the two sides exactly."""
    from dolfinx_xfem.xfem.output import SplitVTXWriter

    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 7, 7)
    angle, centre = 0.9, np.array([0.52, 0.47])
    t = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-t[1], t[0]])
    cut = compute_cut(mesh, Crack([centre - 2 * t, centre + 2 * t]))
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
    enrichment = Enrichment(space, cut)
    W = space.function_space
    w = fem.Function(W)
    grad, jump = np.array([[0.1, 0.2], [-0.3, 0.05]]), np.array([0.013, -0.021])
    V, std = collapse(W.sub(0))
    _, enr = collapse(W.sub(1))
    x = V.tabulate_dof_coordinates()[:, :2]
    H = (((x - centre) @ n) >= -cut.tolerance).astype(float)
    w.x.array[std] = (x @ grad.T + H[:, None] * jump).ravel()
    w.x.array[enr] = np.where(enrichment.active[0][:, None], jump, 0.0).ravel()
    writer = SplitVTXWriter(enrichment, w, {"displacement": 0}, tmp_path / "split.bp")
    writer.write(0.0)
    writer.close()
    f = writer.functions[0]
    split = writer.mesh
    centroids = split.geometry.x[split.geometry.dofmaps[0]][:, :, :2].mean(axis=1)
    side = ((centroids - centre) @ n > 0).astype(float)
    dofs = f.function_space.dofmap.list
    coords = f.function_space.tabulate_dof_coordinates()[:, :2]
    expected = coords[dofs] @ grad.T + side[:, None, None] * jump
    np.testing.assert_allclose(f.x.array.reshape(-1, 2)[dofs], expected, atol=1e-13)
    assert (tmp_path / "split.bp").exists()
    assert split.topology.index_map(2).size_local > mesh.topology.index_map(2).size_local
