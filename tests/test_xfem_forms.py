"""XFEM forms against dolfinx: identical without cracks, equal to a sub-triangle mesh with them.

* Identity: on an enriched space with no crack, ``xfem.create_form`` gives the same vectors and
  matrices as ``dolfinx.fem.form`` (relative 1e-14), for P1/P2, scalar/vector fields, linear
  elasticity and the gel's Neo-Hookean residual. Runs on COMM_WORLD.
* Reference: with a crack, the residual and the Jacobian (in random directions) equal those
  assembled with plain dolfinx on a mesh of the cut cells' sub-triangles and the other cells,
  carrying each side's total field (1e-12). That mesh, its fields and its forms do not use the
  transfer matrices, records or wrapper kernels of the XFEM path.
"""

from dolfinx_xfem import xfem
from dolfinx_xfem.physics import hydrogel
from dolfinx_xfem.xfem.enrichment import reference_coordinates

import basix.ufl
import dolfinx
import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

G, NS0 = 1.5, 0.17


def elasticity(u, v):
    eps = ufl.sym(ufl.grad(u))
    return ufl.inner(2.0 * eps + 0.7 * ufl.tr(eps) * ufl.Identity(2), ufl.grad(v))


def neo_hookean(u, v):
    F = hydrogel.deformation_gradient(u)
    P = hydrogel.first_piola_kirchhoff(F, hydrogel.effective_stress(F, G, NS0))
    return ufl.inner(P, ufl.grad(v))


def diffusion(u, v):
    return (1.0 + u**2) * ufl.inner(ufl.grad(u), ufl.grad(v)) + u * v


CASES = [("P1 vector, elasticity", 1, (2,), elasticity),
         ("P2 vector, Neo-Hookean", 2, (2,), neo_hookean),
         ("P1 scalar, diffusion", 1, (), diffusion),
         ("P2 scalar, diffusion", 2, (), diffusion)]


def enriched_state(space, rng):
    W = space.function_space
    w = fem.Function(W)
    w.x.array[:] = 1e-3 * rng.standard_normal(w.x.array.size)  # J stays near 1
    w.x.scatter_forward()
    return w


@pytest.mark.parametrize("name, degree, shape, law", CASES)
def test_without_cracks_xfem_forms_are_dolfinx_forms(name, degree, shape, law):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 6, 5)
    space = xfem.create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", degree, shape=shape)])
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, []))
    W = space.function_space
    w = enriched_state(space, np.random.default_rng(mesh.comm.rank))
    (u,), _ = space.split(w)
    (v,), _ = space.split(ufl.TestFunction(W))
    x = ufl.SpatialCoordinate(mesh)
    residual = law(u, v) * ufl.dx + (1.0 + x[0]) * ufl.inner(u, v) * ufl.ds
    jacobian = ufl.derivative(residual, w)
    for ufl_form in (residual, jacobian):
        ours = xfem.create_form(xfem.compile_form(ufl_form, space), enrichment)
        theirs = fem.form(ufl_form)
        if ufl_form is residual:
            a, b = (fem_petsc.assemble_vector(f) for f in (ours, theirs))
            for vec in (a, b):
                vec.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
        else:
            a, b = (fem_petsc.assemble_matrix(f) for f in (ours, theirs))
            a.assemble(), b.assemble()
        a.axpy(-1.0, b)
        difference, size = a.norm(), b.norm()
        if mesh.comm.rank == 0:
            print(f"{name}, rank {len(ufl_form.arguments())}: |ours - dolfinx| / |dolfinx| "
                  f"= {difference / size:.1e}")
        assert difference <= 1e-14 * size
        a.destroy(), b.destroy()


def split_mesh(enrichment):
    """The cells away from the cracks and the pieces of the XFEM cells, as separate triangles,
    with, per triangle, its parent cell and side (−1: a plain cell)."""
    mesh = enrichment.space.function_space.mesh
    num_cells = mesh.topology.index_map(2).size_local
    geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:num_cells, :, :2]
    triangles, parents, sides = [], [], []
    xfem_cells = set(enrichment.xfem_cells.tolist())
    for cell in range(num_cells):
        if cell not in xfem_cells:
            triangles.append(geometry[cell])
            parents.append(cell)
            sides.append(-1)
    for k, cell in enumerate(enrichment.xfem_cells):
        for tri, side in enrichment.pieces[k]:
            triangles.append(tri)
            parents.append(int(cell))
            sides.append(side)
    points = np.concatenate(triangles)
    cells = np.arange(len(points), dtype=np.int64).reshape(-1, 3)
    domain = ufl.Mesh(basix.ufl.element("Lagrange", "triangle", 1, shape=(2,)))
    split = dolfinx.mesh.create_mesh(MPI.COMM_SELF, cells, domain, points)
    original = split.topology.original_cell_index
    return split, np.array(parents)[original], np.array(sides)[original]


def total_field(enrichment, w, split, parents, sides, element):
    """Each side's total field of sub-space 0, interpolated exactly in DG on the split mesh."""
    space = enrichment.space
    mesh = space.function_space.mesh
    V, std = space.collapsed(0)
    _, enr = space.collapsed(space.enriched_subspace(0))
    bs = V.dofmap.index_map_bs
    standard, enriched = w.x.array[std].reshape(-1, bs), w.x.array[enr].reshape(-1, bs)
    H, active = enrichment.node_side[0], enrichment.active[0]
    geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
    D = fem.functionspace(split, element)
    f = fem.Function(D)
    x = D.tabulate_dof_coordinates()[:, :2]
    values = f.x.array.reshape(-1, bs)
    scalar = V.ufl_element().sub_elements[0] if bs > 1 else V.ufl_element()
    for c in range(len(parents)):
        dofs = D.dofmap.cell_dofs(c)
        parent, side = parents[c], sides[c]
        nodes = V.dofmap.list[parent]
        phi = scalar.basix_element.tabulate(
            0, reference_coordinates(geometry[parent], x[dofs]))[0, :, :, 0]
        shift = np.where(active[nodes] & (side >= 0), side - H[nodes], 0.0)
        values[dofs] = phi @ (standard[nodes] + shift[:, None] * enriched[nodes])
    return f


@pytest.mark.parametrize("name, degree, shape, law", CASES)
def test_cut_cells_match_a_mesh_of_their_pieces(name, degree, shape, law):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 7, 6)
    element = basix.ufl.element("P", "triangle", degree, shape=shape)
    space = xfem.create_enriched_functionspace(mesh, [element])
    crack = xfem.Crack([[-0.1, 0.37], [0.45, 0.52], [0.78, 0.61]])
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, crack))
    assert len(enrichment.xfem_cells) > 10
    W = space.function_space
    rng = np.random.default_rng(7)
    w, d1, d2 = (enriched_state(space, rng) for _ in range(3))
    for f in (w, d1, d2):
        for bc in enrichment.bcs:
            bc.set(f.x.array)
    (u,), _ = space.split(w)
    (v,), _ = space.split(ufl.TestFunction(W))
    residual = law(u, v) * ufl.dx(metadata={"quadrature_degree": 6})
    jacobian = ufl.derivative(residual, w)
    b = fem.assemble_vector(xfem.form(residual, enrichment)).array
    A = fem.assemble_matrix(xfem.form(jacobian, enrichment)).to_scipy()
    ours = (b @ d1.x.array, d1.x.array @ (A @ d2.x.array))

    split, parents, sides = split_mesh(enrichment)
    broken = basix.ufl.element("DG", "triangle", degree, shape=shape)
    u_s, d1_s, d2_s = (total_field(enrichment, f, split, parents, sides, broken)
                       for f in (w, d1, d2))
    dx = ufl.dx(domain=split, metadata={"quadrature_degree": 6})
    reference_residual = law(u_s, d1_s) * dx
    reference_jacobian = ufl.derivative(reference_residual, u_s, d2_s)
    theirs = tuple(fem.assemble_scalar(fem.form(f))
                   for f in (reference_residual, reference_jacobian))
    errors = [abs(a - b) / abs(b) for a, b in zip(ours, theirs, strict=True)]
    print(f"{name}: residual {errors[0]:.1e}, Jacobian {errors[1]:.1e} (relative)")
    assert max(errors) < 1e-12


@pytest.mark.parametrize("degree", [1, 2])
def test_evaluator_gives_each_pieces_total_field_at_its_points(degree):
    """QuadratureEvaluator on the pieces: x at the pieces' quadrature points, and the total
    field there equal to each side's field evaluated from the parent's basis (numpy)."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 7, 6)
    element = basix.ufl.element("P", "triangle", degree, shape=(2,))
    space = xfem.create_enriched_functionspace(mesh, [element])
    crack = xfem.Crack([[-0.1, 0.37], [0.45, 0.52], [0.78, 0.61]])
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, crack))
    w = enriched_state(space, np.random.default_rng(3))
    for bc in enrichment.bcs:
        bc.set(w.x.array)
    (u,), _ = space.split(w)
    x = ufl.SpatialCoordinate(mesh)
    values = xfem.QuadratureEvaluator(ufl.as_vector([x[0], x[1], u[0], u[1]]), space,
                                      where="pieces", quadrature_degree=4).evaluate(enrichment)
    points, _ = basix.make_quadrature(basix.CellType.triangle, 4)
    split, parents, sides = split_mesh(enrichment)
    V, std = space.collapsed(0)
    _, enr = space.collapsed(space.enriched_subspace(0))
    geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
    scalar = V.ufl_element().sub_elements[0]
    worst = 0.0
    for k, cell in enumerate(enrichment.xfem_cells):
        assert np.all(np.isnan(values[k, len(enrichment.pieces[k]):]))
        for p, (tri, side) in enumerate(enrichment.pieces[k]):
            X = tri[0] + points[:, :1] * (tri[1] - tri[0]) + points[:, 1:] * (tri[2] - tri[0])
            np.testing.assert_allclose(values[k, p, :, :2], X, rtol=0, atol=1e-14)
            nodes = V.dofmap.list[cell]
            phi = scalar.basix_element.tabulate(
                0, reference_coordinates(geometry[cell], X))[0, :, :, 0]
            shift = np.where(enrichment.active[0][nodes], side - enrichment.node_side[0][nodes],
                             0.0)
            total = phi @ (w.x.array[std].reshape(-1, 2)[nodes]
                           + shift[:, None] * w.x.array[enr].reshape(-1, 2)[nodes])
            worst = max(worst, np.max(np.abs(values[k, p, :, 2:] - total)))
    print(f"P{degree}: max |evaluated - numpy| of the total field on pieces {worst:.1e}")
    assert worst < 1e-15 * 10 * np.max(np.abs(w.x.array)) + 1e-17
