"""Changing the cracks of a running gel problem: nothing moves that should not, nothing compiles.

* ``update_cracks`` with the same cracks: the next step is the same to 1e-14.
* After a segment is added at the tip: u and μ at 1000 random points are unchanged to 1e-14
  (newly enriched unknowns start at 0), so is the fluid in the gel and the cracks (1e-12),
  the cohesive history of the old segments is kept, neither FFCx nor numba compile, and the
  matrix serves on (its pattern holds the cells around the cracks).
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.xfem.enrichment import reference_coordinates
from dolfinx_xfem.xfem.kernels import compilation_count

import numpy as np
import pytest

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

TIP = np.array([0.55, 0.55])  # moved to the far edge of its cell by the cut
SOFTENED = 2.0  # mm: κ far beyond G_c/τ_ult, a crack without cohesion that resists closing


def square_gel():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 8, 8)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    # the corner (1, 0) fixed, (0, 0) on a roller: no rigid motion
    supports = (dx.locate_point_constraints(mesh, (1.0, 0.0), (0, 1))
                + dx.locate_point_constraints(mesh, (0.0, 0.0), (1,)))
    crack = xfem.Crack([[0.45, 1.1], TIP], name="edge")  # its mouth in the bath
    problem = dx.SwellingProblem(
        mesh, cell_tags, {1: dx.Material()}, dx.Environment(), bath, supports,
        # bath fluid in the crack (π_d = 0): the test is about the update, not the inflation
        crack_model=dx.CrackModel(CohesiveLaw(), dx.CrackFluid(osmotic_pressure=0.0),
                                  initial_largest_opening=SOFTENED),
        cracks=[crack])
    return problem


def advance(problem, end_time):
    """The adaptive time loop up to ``end_time``, the bath ramped in over 1 s."""
    dx.run_time_loop(problem, dx.linear_ramp(problem.initial_chemical_potential, 0.0, 1.0),
                     dx.TimeStepping(end_time=end_time, initial_step=0.01, max_step=0.05),
                     progress=False)


def next_step(problem):
    """One more step of 0.01 s with the load moved on."""
    problem.boundary_chemical_potential.value = 0.8 * problem.initial_chemical_potential
    result = problem.solve_step(0.01)
    assert result.accepted, result.reason


def total_fields(problem, points):
    """u and μ at points: each point's cell, and its piece's side in an XFEM cell."""
    space, enrichment = problem.space, problem.enrichment
    mesh = problem.mesh
    geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
    xfem_index = {int(c): k for k, c in enumerate(enrichment.xfem_cells)}
    out = []
    for field in (0, 1):
        V, std = space.collapsed(field)
        _, enr = space.collapsed(space.enriched_subspace(field))
        bs = V.dofmap.index_map_bs
        scalar = V.ufl_element().sub_elements[0] if bs > 1 else V.ufl_element()
        standard = problem.w.x.array[std].reshape(-1, bs)
        enriched = problem.w.x.array[enr].reshape(-1, bs)
        H, active = enrichment.node_side[field], enrichment.active[field]
        values = []
        for x in points:
            X = np.array([reference_coordinates(geometry[c], x) for c in range(len(geometry))])
            cell = int(np.argmax(np.minimum(np.minimum(X[:, 0], X[:, 1]), 1 - X.sum(axis=1))))
            nodes = V.dofmap.list[cell]
            phi = scalar.basix_element.tabulate(0, X[cell][None])[0, 0, :, 0]
            value = phi @ standard[nodes]
            if cell in xfem_index:
                for tri, side in enrichment.pieces[xfem_index[cell]]:
                    Y = reference_coordinates(tri, x)
                    if min(Y[0], Y[1], 1 - Y.sum()) >= -1e-12:
                        shift = np.where(active[nodes], side - H[nodes], 0.0)
                        value = value + (phi * shift) @ enriched[nodes]
                        break
            values.append(value)
        out.append(np.array(values))
    return out


def test_same_cracks_change_nothing():
    problem = square_gel()
    advance(problem, 0.2)
    next_step(problem)
    first = problem.w.x.array.copy()
    problem.reject()
    problem.update_cracks(problem.cracks)
    next_step(problem)
    difference = np.max(np.abs(problem.w.x.array - first))
    print(f"\nsame cracks: next step differs by {difference:.1e} (max |w| "
          f"{np.max(np.abs(first)):.2e})")
    assert difference <= 1e-14 * np.max(np.abs(first))


def test_a_grown_crack_keeps_the_fields_and_compiles_nothing(monkeypatch):
    problem = square_gel()
    advance(problem, 0.2)
    rng = np.random.default_rng(5)
    points = rng.uniform(0.0, 1.0, (1000, 2))
    before = total_fields(problem, points)
    fluid_before = problem.gel_fluid_volume() + problem.crack_fluid_volume()
    kappa_before = dict(zip(problem.enrichment.interface_cells.tolist(),
                            problem.opening_history.values, strict=True))
    problem.opening_history.values[0] = 3.0  # a history to keep
    problem.opening_history.sync()
    kappa_before = dict(zip(problem.enrichment.interface_cells.tolist(),
                            problem.opening_history.values.copy(), strict=True))

    ffcx_calls = []
    jit = dolfinx.jit.ffcx_jit
    monkeypatch.setattr(dolfinx.jit, "ffcx_jit",
                        lambda *a, **k: ffcx_calls.append(1) or jit(*a, **k))
    compiled = compilation_count()
    matrix = problem.problem.A
    grown = problem.cracks[0].grow(problem.cracks[0].points[-1] + np.array([0.02, -0.1]))
    problem.update_cracks([grown], new_largest_opening=1.5)
    assert compilation_count() == compiled and not ffcx_calls
    monkeypatch.undo()
    # One element further: within the cells the matrix was made for, so it serves on (and a
    # direct solver keeps its analysis); the step below checks that it is right.
    assert problem.problem.A is matrix
    assert len(problem.enrichment.interface_cells) > len(kappa_before)

    after = total_fields(problem, points)
    for name, b, a in zip(("u", "mu"), before, after, strict=True):
        change = np.max(np.abs(a - b))
        print(f"\n{name}: max change at 1000 points {change:.1e} (max |{name}| "
              f"{np.max(np.abs(b)):.2e})")
        assert change <= 1e-14 * np.max(np.abs(b))
    fluid_after = problem.gel_fluid_volume() + problem.crack_fluid_volume()
    print(f"fluid in gel and cracks: {fluid_before:.15e} -> {fluid_after:.15e}")
    assert fluid_after == pytest.approx(fluid_before, rel=1e-12)
    for cell, values in zip(problem.enrichment.interface_cells.tolist(),
                            problem.opening_history.values, strict=True):
        if cell in kappa_before:
            np.testing.assert_array_equal(values, kappa_before[cell])
        else:
            assert np.all(values == 1.5)  # new segments take the value named
    # The grown problem steps on; three elements further the matrix is made anew.
    next_step(problem)
    problem.update_cracks([grown.grow(grown.points[-1] + np.array([0.05, -0.3]))])
    assert problem.problem.A is not matrix
    next_step(problem)
