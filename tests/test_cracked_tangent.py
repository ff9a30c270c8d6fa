"""The Jacobian of the cracked gel is the derivative of its residual (Taylor remainder test).

A square of gel with a crack from the left edge to a tip inside, the cohesive law with a history
(some points loading, some on the secant, some in contact), the crack channel and the face
exchange, in a random state: |F(w + h δw) − F(w) − h J(w) δw| must fall as h², the mark of a
consistent tangent (a wrong one leaves an O(h) remainder).
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw

import numpy as np
import scipy.sparse

dolfinx = dx.import_dolfinx()
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402
from mpi4py import MPI  # noqa: E402


def test_cracked_gel_jacobian_is_consistent():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 8, 8)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    corner = dolfinx.mesh.locate_entities_boundary(
        mesh, 0, lambda x: np.isclose(x[0], 1.0) & np.isclose(x[1], 0.0))
    law = CohesiveLaw(contact_stiffness=1e3)
    problem = dx.SwellingProblem(
        mesh, cell_tags, {1: dx.Material(ultimate_strength=0.52, fracture_toughness=0.01)},
        dx.Environment(), bath,
        [dx.DisplacementConstraint(0, 0, corner), dx.DisplacementConstraint(1, 0, corner)],
        crack_model=dx.CrackModel(law), cracks=[xfem.Crack([[-0.1, 0.43], [0.55, 0.61]])])
    rng = np.random.default_rng(3)
    history = problem.opening_history
    problem.dt.value = 0.1
    w, bcs = problem.w, problem.bcs
    w.x.array[:] += 2e-3 * rng.standard_normal(w.x.array.size)
    direction = fem.Function(problem.W)
    direction.x.array[:] = 2e-3 * rng.standard_normal(w.x.array.size)
    for bc in bcs:  # the constrained values (0, and the bath's μ₀), kept by the direction
        bc.set(w.x.array)
        direction.x.array[bc.dof_indices()[0]] = 0.0

    residual, jacobian = problem.problem.F, problem.problem.J
    opening = problem.crack_profile()["opening"].reshape(history.values.shape)
    # Histories below (loading) and above (secant) the openings, away from the kinks.
    factor = np.where(rng.uniform(size=opening.shape) < 0.5, 0.5, 2.0)
    history.values[:] = factor * np.maximum(opening, 0.0)
    history.sync()
    loading = opening >= history.values
    print(f"\npoints: {opening.size}, loading {loading.sum()}, secant "
          f"{((opening > 0) & ~loading).sum()}, contact {(opening < 0).sum()}")
    assert loading.sum() and ((opening > 0) & ~loading).sum() and (opening < 0).sum()

    def F(state):  # noqa: N802
        w.x.array[:] = state
        return fem.assemble_vector(residual).array.copy()

    base = w.x.array.copy()
    F0 = F(base)  # noqa: N806
    w.x.array[:] = base
    A = fem.assemble_matrix(jacobian).to_scipy()  # noqa: N806
    Jd = A @ direction.x.array  # noqa: N806
    steps = [1e-1, 5e-2, 2.5e-2, 1.25e-2]
    remainders = [np.linalg.norm(F(base + h * direction.x.array) - F0 - h * Jd) for h in steps]
    first_order = [np.linalg.norm(F(base + h * direction.x.array) - F0) for h in steps]
    rates = np.log2(np.array(remainders[:-1]) / np.array(remainders[1:]))
    print(f"|F(w+hd) - F(w)|: {first_order}\nTaylor remainders: {remainders}\nrates: {rates}")
    assert np.all(rates > 1.8)


def test_pruned_matrix_equals_the_full_jacobian():
    """xfem.create_matrix drops only entries that are always zero: same matrix as dolfinx's."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 8, 8)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    problem = dx.SwellingProblem(
        mesh, cell_tags, {1: dx.Material()}, dx.Environment(), bath, [],
        crack_model=dx.CrackModel(CohesiveLaw()), cracks=[xfem.Crack([[0.43, 1.1], [0.55, 0.4]])])
    problem.w.x.array[:] += 1e-3 * np.random.default_rng(1).standard_normal(
        problem.w.x.array.size)
    full = fem_petsc.assemble_matrix(problem.problem.J, bcs=problem.bcs)
    full.assemble()
    pruned = xfem.create_matrix(problem.enrichment)
    pruned.zeroEntries()
    fem_petsc.assemble_matrix(pruned, problem.problem.J, bcs=problem.bcs)
    pruned.assemble()

    def dense(A):
        indptr, indices, values = A.getValuesCSR()
        return scipy.sparse.csr_matrix((values, indices, indptr), shape=A.getSize()).toarray()

    stored = (full.getInfo()["nz_used"], pruned.getInfo()["nz_used"])
    print(f"\nstored entries: dolfinx {stored[0]:.0f}, pruned {stored[1]:.0f}")
    assert stored[1] < 0.5 * stored[0]
    np.testing.assert_array_equal(dense(pruned), dense(full))
