"""Crack integrals: length, normal, jump and average, and springs across a crack."""

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.xfem import Crack, compute_cut
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import basix.ufl
import dolfinx
import numpy as np
import pytest
import scipy.sparse.linalg
import ufl
from dolfinx import fem
from mpi4py import MPI
from unit_square import chord


def xfem_form(form, space, enrichment):
    return xfem.create_form(xfem.compile_form(form, space), enrichment)


def setup(degree, angle, n=9, centre=(0.48, 0.53), comm=MPI.COMM_SELF):
    mesh = dolfinx.mesh.create_unit_square(comm, n, n)
    t = np.array([np.cos(angle), np.sin(angle)])
    centre = np.array(centre)
    cut = compute_cut(mesh, Crack([centre - 2 * t, centre + 2 * t]))
    element = basix.ufl.element("P", "triangle", degree, shape=(2,))
    space = create_enriched_functionspace(mesh, [element])
    return mesh, space, Enrichment(space, cut), centre, t


@pytest.mark.parametrize("degree", [1, 2])
@pytest.mark.parametrize("angle", [0.4, 2.2])
def test_length_normal_jump_and_average(degree, angle):
    """On COMM_WORLD: the crack crosses the partition when run on several ranks."""
    mesh, space, enrichment, centre, t = setup(degree, angle, comm=MPI.COMM_WORLD)
    n = np.array([-t[1], t[0]])
    W = space.function_space
    w = fem.Function(W)
    (u,), _ = space.split(w)
    normal = xfem.crack_normal(mesh)
    dGamma = xfem.crack_measure(mesh)
    s0, s1 = chord(centre, t)
    length = s1 - s0
    # û_i = f(x_i) + H(x_i) c and ũ_i = c (as in the patch test): u⁻ = f, u⁺ = f + c.
    grad_f, c = np.array([[0.3, -0.2], [0.1, 0.4]]), np.array([0.05, -0.02])
    V, std = collapse(W.sub(0))
    _, enr = collapse(W.sub(1))
    x = V.tabulate_dof_coordinates()[:, :2]
    H = (((x - centre) @ n) >= -enrichment.cut.tolerance).astype(float)
    w.x.array[std] = (x @ grad_f.T + H[:, None] * c).ravel()
    w.x.array[enr] = np.where(enrichment.active[0][:, None], c, 0.0).ravel()

    def integral(expr):
        return mesh.comm.allreduce(fem.assemble_scalar(xfem_form(expr * dGamma, space,
                                                                 enrichment)))

    assert integral(fem.Constant(mesh, 1.0)) == pytest.approx(length, rel=1e-12)
    # FacetArea on a crack is the length of each segment, so its reciprocal integrates to the
    # number of segments (one per cell that holds the crack).
    segments = mesh.comm.allreduce(len(enrichment.interface_cells))
    assert integral(1 / ufl.FacetArea(mesh)("+")) == pytest.approx(segments, rel=1e-12)
    midpoint = centre + 0.5 * (s0 + s1) * t
    # A DG0 coefficient read on both faces (it is the parent cell's value), next to P1/P2 ones:
    # its slot in the packed two-sided data must not be confused with the field's.
    h = xfem.parent_cell_size(mesh)
    h_min = 2**0.5 / 9  # the diagonal of every cell of the 9 × 9 mesh
    np.testing.assert_allclose(h.x.array, h_min, rtol=1e-14)
    for k in range(2):
        assert integral(normal[k]) == pytest.approx(n[k] * length, rel=1e-12, abs=1e-13)
        assert integral(xfem.jump(u)[k]) == pytest.approx(c[k] * length, rel=1e-12)
        assert integral(u("-")[k] * h("-") / h_min) == pytest.approx(
            (grad_f @ midpoint)[k] * length, rel=1e-11)
        # ⟨u⟩ = f + c/2 on the crack; f is affine, so ∫ f ds = f(chord midpoint) × length.
        expected = (grad_f @ midpoint + 0.5 * c)[k] * length
        assert integral(xfem.avg(u)[k] * h("+") / h_min) == pytest.approx(expected, rel=1e-11)
        # ∇u is grad_f on both faces
        assert integral(xfem.avg(ufl.grad(u))[k, 1]) == pytest.approx(grad_f[k, 1] * length,
                                                                      rel=1e-11, abs=1e-13)


@pytest.mark.parametrize("degree", [1, 2])
def test_springs_across_a_crack_in_a_bar(degree):
    """The unit square cut at x = 0.47 by a crack with springs k: two bars in series with a
    spring. With ν = 0 and free top and bottom, u_x is affine on each side, jumping by F/k."""
    mesh, space, enrichment, centre, t = setup(degree, np.pi / 2, n=8, centre=(0.47, 0.5))
    E, k, delta = 1.0, 3.0, 0.01
    W = space.function_space
    (u,), _ = space.split(ufl.TrialFunction(W))
    (v,), _ = space.split(ufl.TestFunction(W))
    spring = fem.Constant(mesh, k)
    bulk = ufl.inner(E * ufl.sym(ufl.grad(u)), ufl.grad(v)) * ufl.dx  # 2μ = E when ν = 0
    springs = spring * ufl.inner(xfem.jump(u), xfem.jump(v)) * xfem.crack_measure(mesh)
    a = xfem_form(bulk + springs, space, enrichment)
    A = fem.assemble_matrix(a).to_scipy().tocsr()

    def dofs(sub, marker):
        Wc = W.sub(0).sub(sub)
        return fem.locate_dofs_geometrical((Wc, collapse(Wc)[0]), marker)[0]

    left, right = dofs(0, lambda x: np.isclose(x[0], 0)), dofs(0, lambda x: np.isclose(x[0], 1))
    corners = dofs(1, lambda x: np.isclose(x[1], 0) & (np.isclose(x[0], 0) | np.isclose(x[0], 1)))
    inactive = np.concatenate([bc.dof_indices()[0] for bc in enrichment.bcs])
    fixed = np.unique(np.concatenate([left, right, corners, inactive]))
    values = np.zeros(A.shape[0])
    values[right] = delta
    free = np.setdiff1d(np.arange(A.shape[0]), fixed)
    A_ff = A[free][:, free]
    d = 1 / np.sqrt(np.abs(A_ff.diagonal()))
    scaled = scipy.sparse.diags(d) @ A_ff @ scipy.sparse.diags(d)
    values[free] = d * scipy.sparse.linalg.spsolve(scaled.tocsc(), d * (-A[free][:, fixed]
                                                                         @ values[fixed]))
    force = delta / (1 / E + 1 / k)  # bars of total length 1 in series with the spring
    _, enr = collapse(W.sub(1))
    jumps = values[enr].reshape(-1, 2)[enrichment.active[0]]
    normal = np.array([-t[1], t[0]])  # (−1, 0): Ω⁺ is the left part, so [[u]]·n is the opening
    opening = jumps @ normal
    print(f"P{degree}: opening {opening.min():.12f} .. {opening.max():.12f}, "
          f"expected F/k = {force / k:.12f}")
    np.testing.assert_allclose(opening, force / k, rtol=1e-10)
    np.testing.assert_allclose(jumps @ t, 0.0, atol=1e-12)


def test_crack_field_lives_on_the_crack():
    """A P1 crack field (like μ_d) in a space with an enriched P2 displacement: projecting a
    linear function of arc length onto the crack recovers it at the crack's nodes' traces."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 8, 8)
    t = np.array([np.cos(0.3), np.sin(0.3)])
    centre = np.array([0.5, 0.45])
    cut = compute_cut(mesh, Crack([centre - 2 * t, centre + 2 * t]))
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,)),
               basix.ufl.element("P", "triangle", 1)], crack_fields=[1])
    assert space.enriched == (0,) and space.crack_fields == (1,)
    enrichment = Enrichment(space, cut)
    W = space.function_space
    (_, mu_d), _ = space.split(ufl.TrialFunction(W))
    (_, eta), _ = space.split(ufl.TestFunction(W))
    x = ufl.SpatialCoordinate(mesh)
    g = 0.3 + 0.7 * (x[0] * t[0] + x[1] * t[1])  # linear along the crack
    dGamma = xfem.crack_measure(mesh)
    a = xfem_form(mu_d("+") * eta("+") * dGamma, space, enrichment)
    L = xfem_form(g("+") * xfem.avg(eta) * dGamma, space, enrichment)
    A = fem.assemble_matrix(a).to_scipy().tocsr()
    b = fem.assemble_vector(L).array
    fixed = np.unique(np.concatenate([bc.dof_indices()[0] for bc in enrichment.bcs]))
    V, mu_map = collapse(W.sub(1))
    free = np.setdiff1d(mu_map, fixed)  # the crack field's unknowns left free: on the crack
    on_crack_cells = np.unique(V.dofmap.list[enrichment.interface_cells])
    np.testing.assert_array_equal(np.sort(free), np.sort(mu_map[on_crack_cells]))
    solution = np.zeros(A.shape[0])
    solution[free] = scipy.sparse.linalg.spsolve(A[free][:, free].tocsc(), b[free])
    # The projection of a linear function onto the P1 traces is the function itself, so the
    # field evaluated on the crack equals g there.
    mu = fem.Function(V)
    mu.x.array[:] = solution[mu_map]
    for s in np.linspace(-0.3, 0.3, 7):
        p = centre + s * t
        point = np.array([[*p, 0.0]])
        tree = dolfinx.geometry.bb_tree(mesh, 2)
        cells = dolfinx.geometry.compute_colliding_cells(
            mesh, dolfinx.geometry.compute_collisions_points(tree, point), point).links(0)
        assert mu.eval(point, cells[:1])[0] == pytest.approx(0.3 + 0.7 * (p @ t), rel=1e-10)
