"""Honest crack geometry (issue 10): no crack is moved into the mesh, none jumps with the tolerance.

The probes of the issue, each as a test:

* a crack outside the mesh that touches a corner (or an edge) from outside was snapped inward
  into a crack one element long: now it is refused, or left out with ``outside="drop"``;
* tips are moved to the far edge of their cell: every move is logged and recorded, and a named
  limit (``max_tip_move``) refuses larger ones;
* a crack parallel to a mesh edge changed the energy by 5-10 % (8×8) as its offset crossed
  the on-edge tolerance δ: now the energy of the XFEM plate against the offset ε obeys the
  strip bound below, for ε from 0 to 1e-5 on both sides of the edge;
* a crack 1e-14 off an edge in the gel raised "a cell that holds a crack segment is not an
  XFEM cell": now it runs, and gives the answer of the crack on the edge;
* a crack that cuts the plate (or the gel) in two returned an energy of 1e12 with MUMPS
  reporting success: now the part without support is a ValueError before solving, and so is
  a crack that runs along the boundary;
* quadrilateral and 3D meshes failed inside numpy or dolfinx: now compute_cut refuses them.

The strip bound. The energy E = ½ ∫ t·u of a plate under a traction t is the maximum over the
discrete space of L(v) − ½ a(v, v). Two crack positions ε and 0 give spaces with the same nodal
values per side (the enriched nodes agree here), whose pieces differ only in a strip D along the
crack, which changes side. Taking the optimum of one configuration as a candidate in the other
changes its value by the strain energy of its continued side polynomials over D only, so

    |E(ε) − E(0)| ≤ |D| · ŵ,   |D| ≤ (L_c + h)(|ε| + 2δ),

L_c = 0.5 the crack's length in the plate, h the mesh size, |ε| + 2δ the largest distance
between the two analysed cracks (the tolerance rule moves a crack by at most δ), and ŵ the
largest strain energy density, in the cells that either configuration splits, of either side's
polynomial of either solution: exact at the cells' vertices, since the density is a convex
quadratic there (P2 displacement). The bound is evaluated, not fitted; round-off adds 1e-12 E.
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.xfem import Crack, compute_cut

import logging

import basix
import dolfinx
import numpy as np
import pytest
from gel_square import gel_square
from mpi4py import MPI
from test_xfem_conforming import LMBDA, MU, PlateProblem

N = 8
H = np.sqrt(2) / N  # the longest cell edge of the right-diagonal unit square
DELTA = xfem.GEOMETRIC_TOLERANCE * H
OUTSIDE = {
    "touching a corner": [[1.3, 1.2], [1.0, 1.0]],
    "touching the top edge": [[0.5, 1.2], [0.5, 1.0]],
    "beside the mesh": [[1.1, 1.1], [0.9, 1.1]],
    "along the right edge only": [[1.0, 0.0], [1.0, 0.5]],
}


def unit_square(n=N, **kwargs):
    return dolfinx.mesh.create_unit_square(MPI.COMM_SELF, n, n, **kwargs)


@pytest.fixture(scope="module")
def plate():
    return PlateProblem(unit_square(), Crack([[-0.1, 0.5], [0.5, 0.5]]))


# -- cracks outside the mesh ------------------------------------------------------------------
@pytest.mark.parametrize("where", list(OUTSIDE))
def test_a_crack_outside_the_mesh_is_refused_never_moved_inward(where):
    mesh = unit_square()
    crack = Crack(OUTSIDE[where], name="outside")
    with pytest.raises(ValueError, match=r"crack 'outside' does not enter the mesh: it lies "
                                         r"outside it or only touches its boundary.*"
                                         r"outside='drop'"):
        compute_cut(mesh, crack)


@pytest.mark.parametrize("where", list(OUTSIDE))
def test_a_crack_outside_the_mesh_can_be_left_out_by_name(where, caplog):
    mesh = unit_square()
    inside = Crack([[-0.1, 0.37], [0.43, 0.52]], name="inside")
    with caplog.at_level(logging.WARNING, logger="dolfinx_xfem.xfem.cut"):
        cut = compute_cut(mesh, [Crack(OUTSIDE[where], name="outside"), inside],
                          outside="drop")
    assert [c.name for c in cut.cracks] == ["inside"]
    assert set(cut.segment_crack.tolist()) == {0}
    assert "crack 'outside' does not enter the mesh" in caplog.text
    alone = compute_cut(mesh, inside)
    np.testing.assert_array_equal(cut.segments, alone.segments)
    np.testing.assert_array_equal(cut.sub_triangles, alone.sub_triangles)
    empty = compute_cut(mesh, Crack(OUTSIDE[where]), outside="drop")
    assert empty.cracks == () and len(empty.sub_triangles) == len(empty.segments) == 0
    with pytest.raises(ValueError, match=r"outside must be 'error' or 'drop'"):
        compute_cut(mesh, inside, outside="ignore")


# -- tip moves --------------------------------------------------------------------------------
def test_tip_moves_are_logged_recorded_and_limited(caplog):
    mesh = unit_square()
    # The tip (0.43, 0.53) lies in the cell (0.375, 0.5), (0.5, 0.5), (0.5, 0.625): forward along
    # the crack its far edge is x = 0.5, 0.07 away (0.396 of the cell's longest edge, √2/8).
    crack = Crack([[-0.1, 0.53], [0.43, 0.53]], name="probe")
    with caplog.at_level(logging.INFO, logger="dolfinx_xfem.xfem.cut"):
        cut = compute_cut(mesh, crack)
    np.testing.assert_allclose(cut.tip_points, [[0.5, 0.53]], atol=1e-15)
    np.testing.assert_allclose(cut.tip_moves, [0.07], rtol=1e-12)
    assert "crack 'probe': tip at its end moved by 0.07 (0.396 of its cell's longest edge)" \
        in caplog.text
    # on an edge already: no move, nothing logged
    caplog.clear()
    with caplog.at_level(logging.INFO, logger="dolfinx_xfem.xfem.cut"):
        again = compute_cut(mesh, cut.cracks[0])
    assert again.tip_moves.tolist() == [0.0] and "moved by" not in caplog.text
    assert compute_cut(mesh, crack, max_tip_move=0.4).tip_moves[0] == pytest.approx(0.07)
    with pytest.raises(ValueError, match=r"crack 'probe': its end at \(0\.43, 0\.53\) lies 0\.07 "
                                         r"\(0\.396 of the cell's longest edge\) before the next "
                                         r"element edge, more than max_tip_move = 0\.3 allows"):
        compute_cut(mesh, crack, max_tip_move=0.3)


# -- meshes the cut cannot handle ---------------------------------------------------------------
def test_non_triangle_and_3d_meshes_are_refused_by_compute_cut():
    crack = Crack([[-0.1, 0.5], [0.5, 0.55]])
    quads = unit_square(4, cell_type=dolfinx.mesh.CellType.quadrilateral)
    with pytest.raises(ValueError, match=r"XFEM cracks need a 2D triangle mesh; this mesh has 2D "
                                         r"quadrilateral cells"):
        compute_cut(quads, crack)
    cube = dolfinx.mesh.create_unit_cube(MPI.COMM_SELF, 2, 2, 2)
    with pytest.raises(ValueError, match=r"need a 2D triangle mesh; this mesh has 3D tetrahedron"):
        compute_cut(cube, crack)
    tilted = unit_square(4)
    tilted.geometry.x[:, 2] = 0.1 * tilted.geometry.x[:, 0]
    with pytest.raises(ValueError, match=r"need a planar mesh in the plane z = 0"):
        compute_cut(tilted, crack)


# -- the energy against the offset from an edge -------------------------------------------------
def _side_polynomial_density(space, enrichment, w, cell: int, side: int, points) -> np.ndarray:
    """The strain energy density at physical points of one side's polynomial on a cell: the
    total field with nodal values û + (s − H_i) ũ on the enriched nodes."""
    mesh = space.function_space.mesh
    V, std_map = space.collapsed(0)
    V_e, enr_map = space.collapsed(space.enriched_subspace(0))
    nodes, nodes_e = V.dofmap.list[cell], V_e.dofmap.list[cell]
    H, active = enrichment.node_side[0][nodes], enrichment.active[0][nodes]
    values = (w.x.array[std_map].reshape(-1, 2)[nodes]
              + ((side - H) * active)[:, None] * w.x.array[enr_map].reshape(-1, 2)[nodes_e])
    x = mesh.geometry.x[mesh.geometry.dofmaps[0][cell], :2]
    J = np.array([x[1] - x[0], x[2] - x[0]]).T
    reference = (np.asarray(points) - x[0]) @ np.linalg.inv(J).T
    element = basix.create_element(basix.ElementFamily.P, basix.CellType.triangle, 2)
    grad = np.einsum("ji,jpn->pni", np.linalg.inv(J),
                     element.tabulate(1, reference)[1:3, :, :, 0])  # (point, node, xy)
    du = np.einsum("na,pnb->pab", values, grad)
    eps = 0.5 * (du + du.transpose(0, 2, 1))
    return MU * np.sum(eps * eps, axis=(1, 2)) + 0.5 * LMBDA * np.trace(eps, axis1=1, axis2=2) ** 2


def _cell_pieces(mesh, cut, cell):
    """(triangle, side) of a cell: its sub-triangles, or the whole cell with its side."""
    mine = cut.sub_cell == cell
    if mine.any():
        return list(zip(cut.sub_triangles[mine], cut.sub_side[mine].tolist(), strict=True))
    x = mesh.geometry.x[mesh.geometry.dofmaps[0][cell], :2]
    if (x[1, 0] - x[0, 0]) * (x[2, 1] - x[0, 1]) < (x[1, 1] - x[0, 1]) * (x[2, 0] - x[0, 0]):
        x = x[[0, 2, 1]]
    return [(x, int(cut.cell_side[cell]))]


def _clip(polygon, triangle):
    """The convex polygon cut to the counter-clockwise triangle (Sutherland–Hodgman)."""
    for i in range(3):
        a, b = triangle[i], triangle[(i + 1) % 3]
        def inside(p, a=a, b=b):
            return (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0])

        out = []
        for j in range(len(polygon)):
            p, q = polygon[j], polygon[(j + 1) % len(polygon)]
            dp, dq = inside(p), inside(q)
            if dp >= 0:
                out.append(p)
            if dp * dq < 0:
                out.append(p + dp / (dp - dq) * (q - p))
        polygon = out
        if len(polygon) < 3:
            return []
    return polygon


def _strip_bound(space, first, w_first, second, w_second) -> float:
    """max over the two directions of Σ_R |R| max_R w(the other configuration's side
    polynomial of this solution), over the regions R whose side differs (module docstring)."""
    mesh = space.function_space.mesh
    a, b = first.cut, second.cut
    changed = (a.cell_side != b.cell_side) | np.isin(np.arange(len(a.cell_side)),
                                                     np.union1d(a.split_cells, b.split_cells))
    terms = np.zeros(2)
    for cell in np.nonzero(changed)[0]:
        for tri_a, side_a in _cell_pieces(mesh, a, cell):
            for tri_b, side_b in _cell_pieces(mesh, b, cell):
                if side_a == side_b:
                    continue
                region = _clip(list(tri_a), tri_b)
                if not region:
                    continue
                region = np.array(region)
                x, y = region[:, 0], region[:, 1]
                area = 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
                terms[0] += area * _side_polynomial_density(space, first, w_first, cell, side_b,
                                                            region).max()
                terms[1] += area * _side_polynomial_density(space, second, w_second, cell,
                                                            side_a, region).max()
    return float(terms.max())


def _offset_state(plate, offset):
    plate.update(Crack([[-0.1, 0.5 + offset], [0.5, 0.5 + offset]], name="offset"))
    w = plate.solve()
    return plate.energy(w), w, plate.enrichment


OFFSETS = [1e-14, 1e-9, 1e-7, 1.8e-7, 3e-7, 1e-6, 1e-5]


def test_plate_energy_is_continuous_in_the_offset_from_an_edge(plate):
    energy0, w0, enrichment0 = _offset_state(plate, 0.0)
    assert enrichment0.cut.tolerance == pytest.approx(DELTA)
    rows = []
    for offset in [sign * e for e in OFFSETS for sign in (1, -1)]:
        energy, w, enrichment = _offset_state(plate, offset)
        bound = _strip_bound(plate.space, enrichment0, w0, enrichment, w) + 1e-12 * energy0
        rows.append((offset, energy - energy0, bound))
        print(f"offset {offset:+.1e}: E = {energy:.12f}, E - E(0) = {energy - energy0:+.3e}, "
              f"bound {bound:.3e}")
    for offset, change, bound in rows:
        assert abs(change) <= bound, f"offset {offset:g}: E changes by {change:.3e} > {bound:.3e}"
    # The test can fail: up to 1e-6 off the edge, a jump of 1 % of E (before: 10 %) breaks it.
    assert max(bound for offset, _, bound in rows if abs(offset) <= 1e-6) < 1e-2 * energy0


# -- the gel: a crack 1e-14 off an edge -------------------------------------------------------
def _gel(points):
    return gel_square(points, n=N, initial_largest_opening=1.0, name="gel crack")


def _gel_step(problem, points):
    problem.update_cracks([xfem.Crack(points, name="gel crack")], new_largest_opening=1.0)
    problem.reset()
    problem.boundary_chemical_potential.value = problem.initial_chemical_potential + 0.02
    result = problem.solve_step(0.01)
    assert result.accepted, result.reason
    return problem.crack_opening_area()


@pytest.mark.parametrize("ends", [(0.25, 0.75), (-0.1, 0.5)], ids=["interior", "edge crack"])
def test_a_gel_crack_1e_14_off_an_edge_runs_and_is_continuous_across_the_tolerance(ends):
    """Within the tolerance the cut is that of the crack on the edge, so the answer is the same
    to round-off. Just beyond it (1.02 δ) the pieces differ by O(δ) regions and the thin pieces
    (stiffness δ/h of the others') are fixed by Newton only to its tolerance (1e-10 relative)
    over δ/h (1e-6): the opening may differ by 1e-4 relative, no more. A segment on the edge
    with its faces evaluated in one cell (before) differed by 17 %."""
    a, b = ends
    problem = _gel([[a, 0.5], [b, 0.5]])
    on_edge = _gel_step(problem, [[a, 0.5], [b, 0.5]])
    for offset in (1e-14, -1e-14, 1e-9, 1e-7):
        assert _gel_step(problem, [[a, 0.5 + offset], [b, 0.5 + offset]]) == pytest.approx(
            on_edge, rel=1e-12)
    beyond = _gel_step(problem, [[a, 0.5 + 1.02 * DELTA], [b, 0.5 + 1.02 * DELTA]])
    print(f"\n{ends}: opening area on the edge {on_edge:.8e}, 1.02 δ off {beyond:.8e}")
    assert beyond == pytest.approx(on_edge, rel=1e-4)


# -- parts without support, cracks along the boundary -----------------------------------------
def _plate_supports(mesh):
    """The plate's supports as held points: u_y on the bottom, u_x at the origin (P2 nodes)."""
    x = mesh.geometry.x[:, :2]
    bottom = x[np.isclose(x[:, 1], 0.0)]
    midpoints = 0.5 * (np.sort(bottom[:, 0])[1:] + np.sort(bottom[:, 0])[:-1])
    return [(1, np.vstack([bottom, np.column_stack([midpoints, np.zeros_like(midpoints)])])),
            (0, np.array([[0.0, 0.0]]))]


@pytest.mark.parametrize(("points", "message"), [
    ([[-0.1, 0.53], [1.1, 0.47]], r"area 0\.5, centroid \(0\.5083, 0\.7498\)\) that no "
                                  r"displacement constraint holds: 3 rigid motion\(s\) free"),
    ([[-0.1, 0.5], [1.1, 0.5]], r"area 0\.5, centroid \(0\.5, 0\.75\)\).*3 rigid motion"),
    ([[0.53, -0.1], [0.47, 1.1]], r"area 0\.5, .*: 1 rigid motion\(s\) free there, 0 on the"),
    ([[0.7, -0.1], [1.1, 0.3]], r"area 0\.02, centroid \(0\.9333, 0\.06667\)\).*1 rigid motion"),
], ids=["in two", "in two along an edge", "left and right", "a corner"])
def test_a_crack_that_cuts_off_a_part_without_support_is_refused(points, message):
    mesh = unit_square()
    cut = compute_cut(mesh, Crack(points, name="cutter"))
    parts = xfem.connected_parts(mesh, cut)
    assert parts.num_parts == 2 and parts.area.sum() == pytest.approx(1.0, rel=1e-12)
    with pytest.raises(ValueError,
                       match=r"crack 'cutter' cuts off a part of the body \(" + message):
        xfem.check_supports(mesh, cut, _plate_supports(mesh))


@pytest.mark.parametrize("points", [
    [[-0.1, 0.5], [0.5, 0.5]],  # an edge crack along an edge
    [[0.2, 0.2], [0.8, 0.2], [0.8, 0.8], [0.2, 0.8], [0.2, 0.25]],  # almost closed
    [[-0.1, 0.53], [1.1, 0.47], ],  # in two, each part held (below)
], ids=["edge crack", "almost closed", "in two, both held"])
def test_a_crack_that_leaves_every_part_held_is_accepted(points):
    mesh = unit_square()
    cut = compute_cut(mesh, Crack(points))
    supports = _plate_supports(mesh)
    if len(points) == 2 and points[1][0] > 1:  # hold the upper part too, at two top corners
        supports += [(0, np.array([[0.0, 1.0]])), (1, np.array([[0.0, 1.0], [1.0, 1.0]]))]
    xfem.check_supports(mesh, cut, supports)
    assert xfem.unsupported_parts(mesh, cut, supports) == []


def test_a_body_free_before_the_cracks_is_not_refused_for_it():
    """Only what the cracks take away counts: a body held by a roller only (its x-motion free,
    e.g. removed by a null space) keeps exactly that freedom after an edge crack."""
    mesh = unit_square()
    cut = compute_cut(mesh, Crack([[-0.1, 0.37], [0.43, 0.52]]))
    roller = _plate_supports(mesh)[:1]
    xfem.check_supports(mesh, cut, roller)
    cut = compute_cut(mesh, Crack([[-0.1, 0.53], [1.1, 0.47]], name="cutter"))
    with pytest.raises(ValueError, match=r"3 rigid motion\(s\) free there, 1 on the uncracked"):
        xfem.check_supports(mesh, cut, roller)


def test_the_gel_refuses_a_crack_that_cuts_off_a_part_before_solving():
    problem = _gel([[0.25, 0.5], [0.75, 0.5]])
    before = problem.cut
    with pytest.raises(ValueError, match=r"crack 'cutter' cuts off a part of the body \(area "
                                         r"0\.5, .*hold that part"):
        problem.update_cracks([xfem.Crack([[-0.1, 0.53], [1.1, 0.47]], name="cutter")])
    assert problem.cut is before and problem.cracks[0].name == "gel crack"
    problem.boundary_chemical_potential.value = problem.initial_chemical_potential + 0.02
    assert problem.solve_step(0.01).accepted  # the problem is as it was
    mesh = problem.mesh
    with pytest.raises(ValueError, match=r"crack 'cutter' cuts off a part of the body"):
        dx.SwellingProblem(
            mesh, dolfinx.mesh.meshtags(mesh, 2, np.arange(2 * N * N, dtype=np.int32),
                                        np.ones(2 * N * N, dtype=np.int32)),
            {1: dx.Material()}, dx.Environment(),
            dolfinx.mesh.exterior_facet_indices(mesh.topology),
            dx.locate_point_constraints(mesh, (1.0, 0.0), (0, 1))
            + dx.locate_point_constraints(mesh, (0.0, 0.0), (1,)),
            crack_model=dx.CrackModel(CohesiveLaw()),
            cracks=[xfem.Crack([[-0.1, 0.53], [1.1, 0.47]], name="cutter")])


@pytest.mark.parametrize("points", [
    [[0.25, 0.5], [0.5, 0.5], [0.5, 1.0], [0.75, 1.0]],  # in, then along the top
    [[0.75, 1.0], [0.5, 1.0], [0.5, 0.5], [0.25, 0.5]],  # the same, the other way round
], ids=["mesh on its minus side", "mesh on its plus side"])
def test_a_crack_along_the_bath_boundary_is_refused_before_solving(points):
    mesh = unit_square()
    cut = compute_cut(mesh, Crack(points, name="rim"))
    assert (cut.along_boundary >= 0).any()
    with pytest.raises(ValueError, match=r"crack 'rim' runs along the boundary of the mesh \("
                                         r"beside the cell at .*\): a crack on the boundary "
                                         r"separates nothing"):
        xfem.check_boundary_cracks(mesh, cut)
    problem = _gel([[0.25, 0.5], [0.75, 0.5]])
    with pytest.raises(ValueError, match=r"crack 'rim' runs along the boundary"):
        problem.update_cracks([xfem.Crack(points, name="rim")])
