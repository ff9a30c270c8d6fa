"""History at the crack's quadrature points: read by interface forms, updated, carried on growth."""

from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.xfem import Crack, compute_cut
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.evaluate import QuadratureEvaluator
from dolfinx_xfem.xfem.forms import crack_measure
from dolfinx_xfem.xfem.forms import form as xfem_form
from dolfinx_xfem.xfem.forms import jump as xfem_jump
from dolfinx_xfem.xfem.history import InterfaceHistory
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import basix.ufl
import dolfinx
import numpy as np
import pytest
from dolfinx import fem
from mpi4py import MPI

DEGREE = 4


def setup(tip):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 8, 8)
    start = np.array([-0.1, 0.43])
    cut = compute_cut(mesh, Crack([start, tip]))
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
    return mesh, space, Enrichment(space, cut)


@pytest.mark.parametrize("degree", [1, DEGREE])
def test_interface_form_reads_the_stored_point_values(degree):
    mesh, space, enrichment = setup(np.array([1.2, 0.61]))
    history = InterfaceHistory(enrichment, degree, name="kappa")
    rng = np.random.default_rng(1)
    history.values[:] = rng.uniform(0.0, 1.0, history.values.shape)
    history.sync()
    dGamma = crack_measure(mesh, metadata={"quadrature_degree": degree})
    kappa = history.function("+")
    integral = fem.assemble_scalar(xfem_form(kappa * dGamma, enrichment, histories=[history]))
    lengths = np.linalg.norm(history.segments[:, 1] - history.segments[:, 0], axis=1)
    expected = np.sum(lengths[:, None] * history.weights[None, :] * history.values)
    assert integral == pytest.approx(expected, rel=1e-13)
    # Updating the values needs no new form.
    form = xfem_form(kappa * history.function("-") * dGamma, enrichment, histories=[history])
    history.values[:] = 2.0
    history.sync()
    assert fem.assemble_scalar(form) == pytest.approx(4.0 * lengths.sum(), rel=1e-13)


def test_opening_history_from_the_jump_and_growth_keeps_it():
    direction = (np.array([1.2, 0.61]) - np.array([-0.1, 0.43]))
    tip = np.array([-0.1, 0.43]) + (0.725 / direction[0]) * direction
    mesh, space, enrichment = setup(tip)
    W = space.function_space
    w = fem.Function(W)
    c = np.array([0.01, 0.03])
    _, enr = collapse(W.sub(1))
    w.x.array[enr] = np.where(enrichment.active[0][:, None], c, 0.0).ravel()
    history = InterfaceHistory(enrichment, DEGREE, name="kappa")
    (u,), _ = space.split(w)
    jump = QuadratureEvaluator(xfem_jump(u), space, where="crack",
                               quadrature_degree=DEGREE).evaluate(enrichment)
    # Where all nodes of the segment's cell are enriched the jump is c (near the tip edge,
    # whose nodes are not enriched, it closes).
    V, _ = collapse(W.sub(0))
    full = np.array([enrichment.active[0][V.dofmap.list[cell]].all()
                     for cell in enrichment.interface_cells])
    assert full.sum() >= 3
    np.testing.assert_allclose(jump[full], np.broadcast_to(c, jump[full].shape), atol=1e-14)
    opening = np.einsum("spk,sk->sp", jump, history.normals())
    history.values[:] = np.maximum(history.values, opening)
    history.sync()

    grown = Crack(np.vstack([enrichment.cut.cracks[0].points, [[1.2, 0.61 + 0.02]]]))
    enrichment2 = Enrichment(space, compute_cut(mesh, grown))
    before, function = history.values.copy(), history.function
    history.update(enrichment2)
    assert history.function is function  # forms compiled with it stay valid
    assert len(history.segments) > len(before)
    old = {int(c): i for i, c in enumerate(enrichment.interface_cells)}
    for i, cell in enumerate(enrichment2.interface_cells):
        if int(cell) in old:
            np.testing.assert_array_equal(history.values[i], before[old[int(cell)]])
        else:
            assert np.all(history.values[i] == 0.0)
    assert set(old) <= {int(c) for c in enrichment2.interface_cells}
    assert np.any(before > 0)
