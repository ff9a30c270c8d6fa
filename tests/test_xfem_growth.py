"""Growing a crack between solves: the old field is kept exactly, and the result is the same as
a fresh set-up with the final crack."""

from dolfinx_xfem.xfem import Crack
from dolfinx_xfem.xfem.forms import form as xfem_form
from dolfinx_xfem.xfem.kernels import compilation_count
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import basix.ufl
import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from mpi4py import MPI
from test_xfem_conforming import MOUTH, PlateProblem, solve

N = 16
FIRST_TIP = np.array([0.375, 0.5125])
FINAL_TIP = np.array([0.5, 0.55])  # both on vertical grid lines of the N = 16 mesh


def setup():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, N, N)
    space = create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
    return mesh, space


def field_norms(space, enrichment, w):
    """∫ u·u and ∫ ∇u:∇u of the total field, integrated piece by piece."""
    (u,), _ = space.split(w)
    return [fem.assemble_scalar(xfem_form(q * ufl.dx, enrichment))
            for q in (ufl.dot(u, u), ufl.inner(ufl.grad(u), ufl.grad(u)))]


def test_grown_crack_keeps_the_old_field_and_matches_a_fresh_set_up(monkeypatch):
    mesh, space = setup()
    direction = (FINAL_TIP - MOUTH) / np.linalg.norm(FINAL_TIP - MOUTH)
    first = Crack([MOUTH - 0.1 * direction, FIRST_TIP])
    plate = PlateProblem(mesh, first, space)
    enrichment, a, L, bcs = plate.enrichment, plate.a, plate.L, plate.bcs
    w = solve(a, L, bcs, space.function_space)
    before = field_norms(space, enrichment, w)

    grown = first.grow(FINAL_TIP)
    ffcx_calls = []
    jit = dolfinx.jit.ffcx_jit
    monkeypatch.setattr(dolfinx.jit, "ffcx_jit", lambda *a, **k: ffcx_calls.append(1) or jit(
        *a, **k))
    compiled = compilation_count()
    plate.update(grown)
    enrichment2, a2, L2, bcs2 = plate.enrichment, plate.a, plate.L, plate.bcs
    # a new crack state needs no new compile, neither FFCx nor numba
    assert compilation_count() == compiled and not ffcx_calls
    monkeypatch.undo()
    assert len(enrichment2.xfem_cells) > len(enrichment.xfem_cells)
    newly = enrichment2.active[0] & ~enrichment.active[0]
    assert newly.any()
    # The same unknowns, the new enriched ones at zero, are the same field on the grown crack.
    after = field_norms(space, enrichment2, w)
    print(f"field norms before growth {before}, after {after}")
    np.testing.assert_allclose(after, before, rtol=1e-12)

    # The sparsity is that of the full mixed space: growing a crack does not change it.
    patterns = [fem.assemble_matrix(form).to_scipy() for form in (a, a2)]
    assert np.array_equal(patterns[0].indptr, patterns[1].indptr)
    assert np.array_equal(patterns[0].indices, patterns[1].indices)

    w_grown = solve(a2, L2, bcs2, space.function_space)
    mesh_f, space_f = setup()
    fresh = PlateProblem(mesh_f, Crack([MOUTH - 0.1 * direction, FINAL_TIP]), space_f)
    w_fresh = solve(fresh.a, fresh.L, fresh.bcs, space_f.function_space)
    difference = np.max(np.abs(w_grown.x.array - w_fresh.x.array))
    print(f"grown vs fresh: max dof difference {difference:.2e}")
    assert difference < 1e-10 * np.max(np.abs(w_fresh.x.array))
