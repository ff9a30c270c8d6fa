"""Field access for users: each side's total field as a dolfinx Function, crack profiles in order.

``side_function`` is checked against the cut-cell kernels: at the quadrature points of every
piece of every XFEM cell, :class:`~dolfinx_xfem.xfem.QuadratureEvaluator` gives the total
fields of the piece's side (the forms' own evaluation); dolfinx's ``Function.eval`` of the
side function of that side at the same points must agree to round-off (1e-12: both are sums
of the same nodal values times basis functions), for the P2 displacement and the P1 chemical
potential. The crack profile must run from the mouth to the tip: for a straight crack the
distance from the mouth of each Gauss point is its distance to where the crack enters the
mesh, whichever end of the polyline the mouth is.
"""

from dolfinx_xfem import xfem

import dolfinx
import numpy as np
import pytest
import ufl
from gel_square import gel_square

BOTTOM_ENTRY = 0.0
"""y of the bottom edge of the unit square, where the cracks below enter it."""


def swollen(points):
    problem = gel_square(points, n=12)
    mu0 = problem.initial_chemical_potential
    for k in range(2):
        problem.boundary_chemical_potential.value = mu0 * (1.0 - 0.3 * (k + 1))
        assert problem.solve_step(0.05).accepted
        problem.accept()
    return problem


@pytest.fixture(scope="module")
def problem():
    return swollen([[0.3, -0.1], [0.5, 0.45]])


def test_side_functions_are_the_total_fields_of_each_side(problem):
    space, enrichment = problem.space, problem.enrichment
    (u, mu, _), _ = space.split(problem.w)
    x = ufl.SpatialCoordinate(problem.mesh)
    values = xfem.QuadratureEvaluator(ufl.as_vector([x[0], x[1], u[0], u[1], mu]), space,
                                      where="pieces", quadrature_degree=3).evaluate(enrichment)
    sides = {s: [xfem.side_function(enrichment, problem.w, field, s) for field in (0, 1)]
             for s in ("+", "-")}
    checked, jumps = 0, 0.0
    for k, cell in enumerate(enrichment.xfem_cells):
        for p, (_, side) in enumerate(enrichment.pieces[k]):
            at = values[k, p]  # (points, 5)
            points = np.column_stack([at[:, :2], np.zeros(len(at))])
            cells = np.full(len(at), cell, dtype=np.int32)
            u_side, mu_side = (f.eval(points, cells) for f in sides["+" if side else "-"])
            np.testing.assert_allclose(u_side, at[:, 2:4], rtol=0, atol=1e-12)
            np.testing.assert_allclose(mu_side[:, 0], at[:, 4], rtol=0, atol=1e-12)
            other = sides["-" if side else "+"][0].eval(points, cells)
            jumps = max(jumps, float(np.abs(other - u_side).max()))
            checked += len(at)
    assert checked > 100
    assert jumps > 1e-4  # the crack is open: the other side's field differs there
    assert sides["+"][0].function_space.ufl_element().degree == 2  # P2 stays P2


def test_side_function_goes_to_dolfinx_writers(problem, tmp_path):
    plus = xfem.side_function(problem.enrichment, problem.w, 0, "+", name="u+")
    assert plus.name == "u+"
    with dolfinx.io.VTXWriter(problem.mesh.comm, tmp_path / "plus.bp", [plus]) as writer:
        writer.write(0.0)
    assert (tmp_path / "plus.bp").exists()
    again = xfem.side_function(problem.enrichment, problem.w, 0, "+", out=plus)
    assert again is plus
    with pytest.raises(ValueError, match="side must be"):
        xfem.side_function(problem.enrichment, problem.w, 0, "left")
    with pytest.raises(ValueError, match="not a standard field"):
        xfem.side_function(problem.enrichment, problem.w, 3, "+")


@pytest.mark.parametrize("points", [[[0.3, -0.1], [0.5, 0.45]], [[0.5, 0.45], [0.3, -0.1]]],
                         ids=["mouth first", "tip first"])
def test_crack_profile_runs_from_mouth_to_tip(points, problem):
    if points[0][1] > 0:
        problem = swollen(points)
    profile = problem.crack_profile()
    direction = np.subtract(points[1], points[0]) / np.linalg.norm(np.subtract(points[1],
                                                                               points[0]))
    mouth = np.array(points[0] if points[0][1] < 0 else points[1])
    entry = mouth + (BOTTOM_ENTRY - mouth[1]) / direction[1] * direction
    expected = np.linalg.norm(profile["points"] - entry, axis=1)
    np.testing.assert_allclose(profile["arc_length"], expected, rtol=0, atol=1e-12)
    assert np.all(np.diff(profile["arc_length"]) >= 0)
    assert profile["arc_length"][0] < 0.05 < 0.4 < profile["arc_length"][-1]
    # the opening is largest at the mouth, where the bath fluid comes in
    assert profile["opening"][:3].mean() > profile["opening"][-3:].mean()
