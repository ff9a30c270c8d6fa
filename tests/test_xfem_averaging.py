"""The nonlocal average (eq. 13) against direct sums over independently built quadrature points.

* a constant field is reproduced (1e-13), on cut cells too;
* a linear field f: the average is f at the weighted centroid of the points, to round-off
  (1e-12), the centroid lying within the cell size of the query point when its disk is inside;
* beside a crack, with a different constant on each side, the average equals the sum over the
  mesh's cells and the cut's sub-triangles (basix points mapped by numpy, each sub-triangle
  with its own side's value), 1e-12;
* a repeated average (the weights kept) equals a fresh one, for a new field, new points and
  new cracks;
* 1, 2 and 3 ranks agree to 1e-12 (``averaging_script.py`` under mpiexec).

Runs on COMM_WORLD (also under ``mpiexec -n 2``).
"""

from dolfinx_xfem import xfem

import basix
import basix.ufl
import dolfinx
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from mpi_scripts import run_json

CRACK = xfem.Crack([[-0.1, 0.37], [1.1, 0.52]])  # through the square: no tip
L_A = 0.06


def set_up(n=24, crack=CRACK):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, n, n, diagonal=dolfinx.mesh.
                                           DiagonalType.crossed)
    element = basix.ufl.element("Lagrange", mesh.basix_cell(), 1)
    space = xfem.create_enriched_functionspace(mesh, [element])
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, crack))
    return mesh, space, enrichment


def side_values(space, enrichment, plus, minus):
    """The field that is ``plus`` on Ω⁺ and ``minus`` on Ω⁻ (exact in the enriched space)."""
    w = fem.Function(space.function_space)
    _, std = space.collapsed(0)
    _, enr = space.collapsed(space.enriched_subspace(0))
    H = enrichment.node_side[0]
    w.x.array[std] = np.where(H == 1, plus, minus)
    w.x.array[enr] = np.where(enrichment.active[0], plus - minus, 0.0)
    w.x.scatter_forward()
    return w


def test_constant_field_is_reproduced():
    mesh, space, enrichment = set_up()
    w = side_values(space, enrichment, 3.7, 3.7)
    average = xfem.NonlocalAverage(space.split(w)[0][0], space, length=L_A)
    points = [[0.5, 0.45], [0.3, 0.4], [0.02, 0.97], [0.9, 0.5]]
    values = average.evaluate(points, enrichment)
    np.testing.assert_allclose(values, 3.7, rtol=1e-13)


def test_linear_field_is_its_value_at_the_weighted_centroid():
    mesh, space, enrichment = set_up()
    w = fem.Function(space.function_space)
    f = lambda x: 2.0 * x[0] - 3.0 * x[1] + 1.0  # noqa: E731
    w.sub(0).interpolate(f)
    x = ufl.SpatialCoordinate(mesh)
    average = xfem.NonlocalAverage(ufl.as_vector([space.split(w)[0][0], x[0], x[1]]), space,
                                   length=L_A)
    point = np.array([0.5, 0.44])  # the disk of radius 3 l_a lies inside the square
    value = average.evaluate([point], enrichment)[0]
    print(f"average {value[0]:.15g}, f(centroid) {f(value[1:]):.15g}, "
          f"centroid - point {value[1:] - point}")
    assert value[0] == pytest.approx(f(value[1:]), abs=1e-12)
    assert np.linalg.norm(value[1:] - point) < 1.0 / 24


def reference_points(mesh, cut, degree=4):
    """Owned cells' quadrature points (positions, weights, side), sub-triangles on split cells."""
    points, weights = basix.make_quadrature(basix.CellType.triangle, degree)
    num_owned = mesh.topology.index_map(2).size_local
    vertices = mesh.geometry.x[mesh.geometry.dofmaps[0][:num_owned]][:, :, :2]
    split = np.isin(np.arange(num_owned), cut.sub_cell)
    triangles = [vertices[~split]]
    sides = [cut.cell_side[:num_owned][~split]]
    owned = cut.sub_cell < num_owned
    triangles.append(cut.sub_triangles[owned])
    sides.append(cut.sub_side[owned])
    triangles, sides = np.concatenate(triangles), np.concatenate(sides)
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    det = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    x = (triangles[:, None, 0] + points[None, :, 0, None] * e1[:, None]
         + points[None, :, 1, None] * e2[:, None])
    return (x.reshape(-1, 2), (det[:, None] * weights[None]).ravel(),
            np.repeat(sides, len(weights)))


def test_beside_a_crack_each_piece_counts_with_its_own_side():
    mesh, space, enrichment = set_up()
    plus, minus = 2.0, -1.0
    w = side_values(space, enrichment, plus, minus)
    average = xfem.NonlocalAverage(space.split(w)[0][0], space, length=L_A)
    points = np.array([[0.5, 0.45], [0.31, 0.42], [0.7, 0.47], [0.5, 0.2]])
    values = average.evaluate(points, enrichment)
    x, weight, side = reference_points(mesh, enrichment.cut)
    sums = np.zeros((len(points), 2))
    for j, p in enumerate(points):
        r2 = np.sum((x - p) ** 2, axis=1)
        g = np.where(r2 <= (3 * L_A) ** 2, weight * np.exp(-r2 / (2 * L_A**2)), 0.0)
        sums[j] = g @ np.where(side == 1, plus, minus), g.sum()
    sums = mesh.comm.allreduce(sums, op=MPI.SUM)
    reference = sums[:, 0] / sums[:, 1]
    print(f"average {values}, direct sum {reference}")
    assert np.all(((reference > minus + 0.1) & (reference < plus - 0.1))[:3])  # both sides
    np.testing.assert_allclose(values, reference, rtol=1e-12, atol=1e-12)


def test_a_repeated_average_follows_the_field_the_points_and_the_cracks():
    """The weights kept from the last call serve only where they are the same."""
    mesh, space, enrichment = set_up()
    w = side_values(space, enrichment, 2.0, -1.0)
    average = xfem.NonlocalAverage(space.split(w)[0][0], space, length=L_A)
    points = np.array([[0.5, 0.45], [0.31, 0.42], [0.7, 0.47]])
    average.evaluate(points, enrichment)
    kept = average._kept[3]
    w.x.array[:] = side_values(space, enrichment, 5.0, 0.5).x.array  # a new field
    again = average.evaluate(points, enrichment)
    assert average._kept[3] is kept
    fresh = xfem.NonlocalAverage(space.split(w)[0][0], space, length=L_A)
    np.testing.assert_array_equal(again, fresh.evaluate(points, enrichment))
    moved = points + [0.0, 0.01]  # other points
    np.testing.assert_array_equal(average.evaluate(moved, enrichment),
                                  fresh.evaluate(moved, enrichment))
    other = xfem.Enrichment(space, xfem.compute_cut(mesh, xfem.Crack([[-0.1, 0.6],
                                                                      [1.1, 0.4]])))
    w.x.array[:] = side_values(space, other, 3.0, 1.0).x.array
    np.testing.assert_array_equal(average.evaluate(points, other),
                                  xfem.NonlocalAverage(space.split(w)[0][0], space,
                                                       length=L_A).evaluate(points, other))


def test_bad_length_is_refused():
    mesh, space, enrichment = set_up(4)
    w = fem.Function(space.function_space)
    with pytest.raises(ValueError, match="averaging length"):
        xfem.NonlocalAverage(space.split(w)[0][0], space, length=0.0)


@pytest.mark.mpi
def test_same_on_1_2_and_3_ranks():
    serial = np.array(run_json("averaging_script.py", 1))
    for ranks in (2, 3):
        np.testing.assert_allclose(np.array(run_json("averaging_script.py", ranks)), serial,
                                   rtol=1e-12, atol=1e-14)
