"""Cut geometry is exact for straight cracks, and every degenerate cut stays well formed.

The references here are independent of the library: Sutherland–Hodgman clipping of each cell
by the crack's half-plane, shoelace areas, and monomial integrals by Green's theorem along the
clipped polygon's edges (no triangulation).
"""

from dolfinx_xfem.xfem import Crack, compute_cut

import os

import basix
import dolfinx
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from mpi4py import MPI
from unit_square import length_in_square

N = 8
# More fuzzing, e.g. before a release: DOLFINX_XFEM_FUZZ_EXAMPLES=2000 (random, not derandomized).
FUZZ_EXAMPLES = int(os.environ.get("DOLFINX_XFEM_FUZZ_EXAMPLES", "0"))
SETTINGS = settings(max_examples=FUZZ_EXAMPLES or 40, deadline=None, derandomize=not FUZZ_EXAMPLES,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])


def signed_areas(mesh):
    xy = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
    return ((xy[:, 1, 0] - xy[:, 0, 0]) * (xy[:, 2, 1] - xy[:, 0, 1])
            - (xy[:, 1, 1] - xy[:, 0, 1]) * (xy[:, 2, 0] - xy[:, 0, 0]))


def make_mesh(kind: str):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, N, N, diagonal=(
        dolfinx.mesh.DiagonalType.crossed if kind == "crossed" else
        dolfinx.mesh.DiagonalType.right))
    if kind == "perturbed":
        x = mesh.geometry.x
        interior = np.all((x[:, :2] > 1e-12) & (x[:, :2] < 1 - 1e-12), axis=1)
        rng = np.random.default_rng(3)
        before = signed_areas(mesh)
        x[interior, :2] += rng.uniform(-0.15, 0.15, size=(interior.sum(), 2)) / N
        assert np.all(np.sign(signed_areas(mesh)) == np.sign(before)), "tangled mesh"
    return mesh


MESHES = {kind: make_mesh(kind) for kind in ("right", "crossed", "perturbed")}


def smallest_angle(mesh):
    xy = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
    angles = []
    for i in range(3):
        u = xy[:, (i + 1) % 3] - xy[:, i]
        v = xy[:, (i + 2) % 3] - xy[:, i]
        cos = np.sum(u * v, axis=1) / np.linalg.norm(u, axis=1) / np.linalg.norm(v, axis=1)
        angles.append(np.arccos(np.clip(cos, -1, 1)))
    return float(np.min(angles))


MIN_ANGLE = {id(m): smallest_angle(m) for m in MESHES.values()}


def cells_xy(mesh):
    return mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]


def clip(polygon, point, normal):
    """Sutherland–Hodgman: the part of polygon with (x − point)·normal >= 0."""
    out = []
    for i in range(len(polygon)):
        p, q = polygon[i], polygon[(i + 1) % len(polygon)]
        dp, dq = (p - point) @ normal, (q - point) @ normal
        if dp >= 0:
            out.append(p)
        if dp * dq < 0:
            out.append(p + dp / (dp - dq) * (q - p))
    return np.array(out).reshape(-1, 2)


def shoelace(polygon):
    if len(polygon) < 3:
        return 0.0
    x, y = polygon[:, 0], polygon[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def green_moment(polygon, a, b):
    """∫ x^a y^b dA over a CCW polygon, as ∮ x^(a+1) y^b / (a+1) dy (Gauss–Legendre per edge)."""
    if len(polygon) < 3:
        return 0.0
    area2 = np.dot(polygon[:, 0], np.roll(polygon[:, 1], -1)) - np.dot(
        polygon[:, 1], np.roll(polygon[:, 0], -1))
    if area2 < 0:
        polygon = polygon[::-1]
    s, w = np.polynomial.legendre.leggauss(8)
    s, w = 0.5 * (s + 1), 0.5 * w
    total = 0.0
    for i in range(len(polygon)):
        p, q = polygon[i], polygon[(i + 1) % len(polygon)]
        x = p[0] + s * (q[0] - p[0])
        y = p[1] + s * (q[1] - p[1])
        total += np.sum(w * x ** (a + 1) * y**b) / (a + 1) * (q[1] - p[1])
    return total


QUADRATURE = basix.make_quadrature(basix.CellType.triangle, 8)


def triangle_moment(tri, a, b):
    """∫ x^a y^b over a triangle with a degree-8 Gauss rule mapped from the reference cell."""
    pts, wts = QUADRATURE
    J = np.array([tri[1] - tri[0], tri[2] - tri[0]]).T
    x = tri[0] + pts @ J.T
    return abs(np.linalg.det(J)) * np.sum(wts * x[:, 0] ** a * x[:, 1] ** b)


def line_through(angle, offset):
    """A crack crossing the unit square: direction at ``angle``, through (0.5, 0.5) + offset·n."""
    t = np.array([np.cos(angle), np.sin(angle)])
    n = np.array([-t[1], t[0]])
    centre = np.array([0.5, 0.5]) + offset * n
    return Crack([centre - 2 * t, centre + 2 * t]), centre, n


def check_well_formed(mesh, cut):
    tris = cut.sub_triangles
    if len(tris):
        area2 = ((tris[:, 1, 0] - tris[:, 0, 0]) * (tris[:, 2, 1] - tris[:, 0, 1])
                 - (tris[:, 1, 1] - tris[:, 0, 1]) * (tris[:, 2, 0] - tris[:, 0, 0]))
        assert np.all(area2 > 0), "inverted or zero-area sub-triangle"
        # A corner piece has legs >= δ: twice its area >= δ² sin(smallest angle of the mesh).
        assert np.all(area2 >= 0.99 * cut.tolerance**2 * np.sin(MIN_ANGLE[id(mesh)]))
    xy = cells_xy(mesh)
    for cell in cut.split_cells:
        pieces = tris[cut.sub_cell == cell]
        sides = cut.sub_side[cut.sub_cell == cell]
        assert set(sides.tolist()) == {0, 1}
        total = sum(shoelace(p) for p in pieces)
        assert total == pytest.approx(shoelace(xy[cell]), rel=1e-13)


@pytest.mark.parametrize("kind", list(MESHES))
@SETTINGS
@given(angle=st.floats(0, np.pi), offset=st.floats(-0.4, 0.4))
def test_straight_crack_areas_lengths_and_moments_are_exact(kind, angle, offset):
    mesh = MESHES[kind]
    crack, centre, n = line_through(angle, offset)
    cut = compute_cut(mesh, crack)
    check_well_formed(mesh, cut)
    xy = cells_xy(mesh)
    # Exact to round-off unless a vertex lies within δ of the crack: then the documented rule
    # moves it onto the crack, which changes areas by at most δ × (crack length in the cell).
    vertex_distance = np.abs((mesh.geometry.x[:, :2] - centre) @ n)
    near_vertex = np.min(vertex_distance) <= cut.tolerance
    area_tol = 1e-12 + (2 * cut.tolerance * cut.cell_size.max() if near_vertex else 0.0)
    expected_plus = expected_minus = 0.0
    for cell in cut.split_cells:
        tri = xy[cell]
        plus, minus = clip(tri, centre, n), clip(tri, centre, -n)
        mine = cut.sub_side[cut.sub_cell == cell]
        pieces = cut.sub_triangles[cut.sub_cell == cell]
        got_plus = sum(shoelace(p) for p, s in zip(pieces, mine, strict=True) if s == 1)
        got_minus = sum(shoelace(p) for p, s in zip(pieces, mine, strict=True) if s == 0)
        assert got_plus == pytest.approx(shoelace(plus), abs=area_tol)
        assert got_minus == pytest.approx(shoelace(minus), abs=area_tol)
        expected_plus += shoelace(plus)
        expected_minus += shoelace(minus)
        for a, b in [(0, 0), (1, 0), (0, 1), (2, 1), (0, 4), (3, 1), (2, 2)]:
            got = sum(triangle_moment(p, a, b) for p, s in zip(pieces, mine, strict=True)
                      if s == 1)
            assert got == pytest.approx(green_moment(plus, a, b), abs=1e-13 + area_tol)
    # The crack inside the square: clip its line to [0, 1]².
    exact_length = length_in_square(centre, np.array([n[1], -n[0]]))
    length = np.sum(np.linalg.norm(cut.segments[:, 1] - cut.segments[:, 0], axis=1))
    assert length == pytest.approx(exact_length, abs=1e-12 + (2 * N * cut.tolerance if
                                                                near_vertex else 0.0))
    # Segments are oriented: their left normal is the crack normal (towards H = 1).
    for seg in cut.segments:
        d = seg[1] - seg[0]
        d = d / np.linalg.norm(d)
        assert n[0] * d[1] - n[1] * d[0] == pytest.approx(-1.0, abs=1e-9)


@SETTINGS
@given(i=st.integers(0, N), j=st.integers(0, N), k=st.integers(0, N), m=st.integers(0, N),
       shift=st.sampled_from([0.0, 1e-14, -1e-13, 1e-11, 3e-10]))
def test_degenerate_cracks_through_vertices_and_along_edges(i, j, k, m, shift):
    """Lines through two mesh vertices (along edges, diagonals, through corners), shifted by
    less than, or about, the tolerance."""
    p, q = np.array([i, j]) / N, np.array([k, m]) / N
    if np.linalg.norm(q - p) < 1e-9:
        return
    if any(p[k] == q[k] and p[k] in (0.0, 1.0) for k in range(2)):
        return  # a line along the boundary has no inside to cut
    t = (q - p) / np.linalg.norm(q - p)
    n = np.array([-t[1], t[0]])
    crack = Crack([p - 2 * t + shift * n, q + 2 * t + shift * n])
    for mesh in MESHES.values():
        try:
            cut = compute_cut(mesh, crack)
        except ValueError as err:  # only the documented refusal is allowed
            assert "crosses" in str(err)
            continue
        check_well_formed(mesh, cut)
        length = np.sum(np.linalg.norm(cut.segments[:, 1] - cut.segments[:, 0], axis=1))
        assert length == pytest.approx(length_in_square(p + shift * n, t), abs=1e-8)


@SETTINGS
@given(x0=st.floats(0.1, 0.9), y0=st.floats(0.1, 0.9), angle=st.floats(0, 2 * np.pi),
       length=st.floats(0.05, 0.5))
def test_interior_crack_tips_land_on_edges(x0, y0, angle, length):
    mesh = MESHES["perturbed"]
    t = np.array([np.cos(angle), np.sin(angle)])
    crack = Crack([[x0, y0], [x0, y0] + length * t])
    try:
        cut = compute_cut(mesh, crack)
    except ValueError as err:
        assert "crosses" in str(err)
        return
    check_well_formed(mesh, cut)
    snapped = cut.cracks[0]
    # Snapping is idempotent: a tip on an edge stays where it is.
    np.testing.assert_array_equal(compute_cut(mesh, snapped).cracks[0].points, snapped.points)
    # The tips moved only forward along the crack, by less than a cell.
    h = cut.cell_size.max()
    for end, original, sign in ((snapped.points[0], crack.points[0], -1),
                                (snapped.points[-1], crack.points[-1], 1)):
        move = (end - original) @ t * sign
        assert -1e-12 <= move <= h
        assert np.linalg.norm((end - original) - sign * move * t) < 1e-12
    inside = [tip for tip in snapped.points
              if np.all((tip > cut.tolerance) & (tip < 1 - cut.tolerance))]
    assert len(cut.tip_edges) == len(inside)
    for (a, b), tip in zip(cut.tip_edges, inside, strict=True):
        e = b - a
        if np.linalg.norm(e) > 0:
            assert abs(e[0] * (tip - a)[1] - e[1] * (tip - a)[0]) / np.linalg.norm(e) < 1e-9 * h
    total = np.sum(np.linalg.norm(cut.segments[:, 1] - cut.segments[:, 0], axis=1))
    start, end = snapped.points
    inside_length = length_in_square(start, t, 0.0, np.linalg.norm(end - start))
    assert total == pytest.approx(inside_length, rel=1e-10)


def test_two_cracks_in_one_cell_are_refused():
    mesh = MESHES["right"]
    a = Crack([[-1, 0.51], [2, 0.51]], name="a")
    b = Crack([[0.52, -1], [0.52, 2]], name="b")
    with pytest.raises(ValueError, match=r"crossed by cracks 'a' and 'b'"):
        compute_cut(mesh, [a, b])


def test_bad_crack_input():
    with pytest.raises(ValueError, match=r"points must have shape"):
        Crack([[0, 0]])
    with pytest.raises(ValueError, match=r"zero length"):
        Crack([[0, 0], [0, 0]])
    with pytest.raises(ValueError, match=r"'at' must be"):
        Crack([[0, 0], [1, 0]]).grow([2, 0], at="middle")


def test_tip_on_a_vertex_closes_the_jump_there():
    from dolfinx_xfem.xfem.enrichment import Enrichment
    from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

    import basix.ufl

    mesh = MESHES["right"]
    tip = np.array([0.5, 0.5])  # a mesh vertex; the crack also passes through (0.25, 0.375)
    cut = compute_cut(mesh, Crack([[-0.1, 0.2], tip]))
    check_well_formed(mesh, cut)
    np.testing.assert_allclose(cut.cracks[0].points[-1], tip)
    assert len(cut.tip_edges) == 1
    np.testing.assert_allclose(cut.tip_edges[0], [tip, tip])
    space = create_enriched_functionspace(mesh, [basix.ufl.element("P", "triangle", 1)])
    enrichment = Enrichment(space, cut)
    x = space.collapsed(0)[0].tabulate_dof_coordinates()[:, :2]
    at_tip = np.linalg.norm(x - tip, axis=1) < 1e-12
    assert not enrichment.active[0][at_tip].any()
    assert enrichment.active[0].sum() > 4


def test_mouth_on_a_slanted_boundary_is_a_mouth():
    """On a rotated square, a crack that starts exactly on the boundary has one tip only."""
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 10, 10)
    angle = np.pi / 6
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    mesh.geometry.x[:, :2] = mesh.geometry.x[:, :2] @ R.T
    mouth, tip = R @ np.array([0.0, 0.52]), R @ np.array([0.43, 0.52])
    cut = compute_cut(mesh, Crack([mouth, tip]))
    np.testing.assert_allclose(cut.cracks[0].points[0], mouth, atol=1e-15)
    assert len(cut.tip_edges) == 1
    assert np.min(np.linalg.norm(cut.tip_edges[0] - mouth, axis=1)) > 0.3
