"""Cut analysis: which cells the cracks cut, the sub-triangles of each side, the crack segments.

The mesh must be a planar affine triangle mesh (:func:`check_mesh`: quadrilaterals, 3D cells
and curved cells are refused with a ValueError). Every rank analyses its owned and ghost
cells, with the same floating-point operations on the same coordinates, so shared cells are
cut identically on all ranks.

Tolerance rule (one rule for every degenerate cut). In a cell K the crack is the straight
chord from where it enters to where it leaves K (segments are clipped to K grown by δ, so that
a crack on an edge is seen by both cells beside it). A vertex whose distance to the chord's
line is at most δ = ``GEOMETRIC_TOLERANCE`` × h (h the longest cell edge of the whole mesh,
so that neighbouring cells agree) lies *on* the crack: the crack is bent, by at most δ, to pass
through it (the cell is never changed, so its pieces tile it exactly). Then

* two vertices on the crack and the chord covering more than δ of their edge (the crack runs
  along the edge, or within δ of it): the crack is taken at the distance η = 0.99 δ inside
  one of the two cells beside the edge, parallel to it: the cell on the side of the edge where
  the crack lies (measured at the edge's midpoint; within 1e-3 δ of the edge: the cell on the
  crack's + side). That cell is split into a piece of height η along the edge and the rest,
  and holds the segment (the edge moved by η, of the edge's length); the other cell lies
  wholly on its side. So both faces of the segment are evaluated in one cell, as for a crack
  just beyond the tolerance (a segment exactly on the edge would evaluate one face's gradient
  in the wrong cell), and the answer is continuous as the crack moves across the tolerance;
* two vertices on the crack but the chord only reaching one end of their edge (a tip at a
  vertex, the edge beyond it on the crack's line): the crack is not in K;
* an edge on the boundary of the mesh that the crack runs along: the crack separates nothing
  there and is not cut; the cell is recorded in ``CutData.along_boundary``
  (:func:`dolfinx_xfem.xfem.pieces.check_boundary_cracks` refuses it);
* otherwise, if the chord's midpoint is outside K (the chord only lies in the δ-band around
  K, e.g. beside the edge that holds a tip), the crack is not in K;
* vertices strictly on both sides: K is **split**; each side is a triangle or a convex
  quadrilateral (two triangles), all counter-clockwise;
* one vertex on the crack and the others on one side (the crack touches a corner): K is not
  split and holds no segment.

So no sub-triangle has zero or negative area: a piece cut off a corner has legs of at least δ,
a piece along an edge a height of η, any other piece a height of at least δ. The price is
that the crack near such a vertex moves by at most δ: side areas change by at most δ times the
crack length in the cell.

Tips (ends inside the mesh that the crack reaches from inside) are first moved forward along
the last segment to the far edge of the cell that holds them (:func:`snap_tips_to_edges`), so
that the jump closes on an element edge; every move is logged and ``max_tip_move`` refuses
larger ones. An end that the crack reaches from outside the mesh (it only touches the
boundary there) is never moved. A tip within δ of a vertex lies at the vertex, or on the edge
from it that the crack just off the vertex would reach (see :func:`_tip_edges`).

Refused with a ValueError, on every rank: a crack that does not enter the mesh (it lies outside
or only touches the boundary; ``outside="drop"`` leaves it out instead), a cell that two
cracks, or two separate passes of one crack, go through, and a tip move beyond the limit.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.parallel import collective_errors

import dataclasses
import logging

import numpy as np

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["GEOMETRIC_TOLERANCE", "MAX_TIP_MOVE", "CutData", "check_mesh", "compute_cut",
           "snap_tips_to_edges"]

logger = logging.getLogger(__name__)

GEOMETRIC_TOLERANCE = 1e-6
"""Relative distance (× the mesh's largest cell edge) within which a vertex lies on the crack."""
MAX_TIP_MOVE = 1.0
"""Default largest tip move (× the longest edge of the tip's cell): 1 allows every move."""
_INSIDE = 1e-10
"""Barycentric (relative) tolerance of "in the mesh"."""
_EDGE_SHIFT = 0.99
"""η / δ: how far inside a cell a crack along its edge is taken (just inside the tolerance, so
that it is cut as a crack just beyond it is)."""


@dataclasses.dataclass
class CutData:
    """The cracks' cut of one rank's local cells (owned and ghost).

    Attributes:
        cracks: the cracks as analysed (tips snapped to element edges).
        sub_triangles: (n, 3, 2) counter-clockwise sub-triangles of the split cells.
        sub_cell: (n,) local cell of each sub-triangle.
        sub_side: (n,) Heaviside value of each sub-triangle (1 on Ω⁺, 0 on Ω⁻).
        segments: (m, 2, 2) crack segments, oriented so that their left normal points to Ω⁺.
        segment_cell: (m,) the local (split) cell that integrates each segment.
        segment_crack: (m,) index of the crack of each segment.
        cell_side: (num_local_cells,) −1 for split cells, else the Heaviside value of the cell
            (from the signed distance of its centroid; meaningful near the cracks).
        crack_cells: local cells that a crack goes through (the split cells; a crack along an
            edge splits one of the two cells beside it).
        tip_edges: (k, 2, 2) end points of the element edges that hold a tip.
        cell_crack: (num_local_cells,) the crack that cuts each cell, or the nearest one.
        cell_size: (num_local_cells,) longest edge of each cell.
        tolerance: δ, the distance within which a vertex counts as on the crack.
        along_boundary: (num_local_cells,) for a cell with a boundary facet along which a
            crack runs, the index of that crack (the crack is not cut there: it separates
            nothing; :func:`dolfinx_xfem.xfem.pieces.check_boundary_cracks` refuses it); −1
            for every other cell.
        tip_points: (k, 2) the tips (ends inside the mesh, on element edges), the same on
            every rank, with
        tip_crack: (k,) the index of each tip's crack in ``cracks``, and
        tip_moves: (k,) how far each tip was moved along its crack to reach an element edge.
    """

    cracks: tuple[Crack, ...]
    sub_triangles: np.ndarray
    sub_cell: np.ndarray
    sub_side: np.ndarray
    segments: np.ndarray
    segment_cell: np.ndarray
    segment_crack: np.ndarray
    cell_side: np.ndarray
    cell_crack: np.ndarray
    crack_cells: np.ndarray
    tip_edges: np.ndarray
    cell_size: np.ndarray
    tolerance: float
    along_boundary: np.ndarray = dataclasses.field(
        default_factory=lambda: np.zeros(0, dtype=np.int32))
    tip_points: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 2)))
    tip_crack: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.int32))
    tip_moves: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))

    @property
    def split_cells(self) -> np.ndarray:
        """Local cells with sub-triangles on both sides."""
        return np.unique(self.sub_cell)


def check_mesh(mesh) -> None:
    """Refuse a mesh that the cut analysis cannot handle: it needs planar affine triangles.

    Collective.

    Raises:
        ValueError: for a mesh of another cell type or dimension (quadrilaterals,
            tetrahedra, ...), a curved (higher-order) geometry, or triangles out of the plane
            z = 0; the same on every rank.
    """
    _check_cells(mesh)
    x = mesh.geometry.x
    planar = bool(x.shape[1] < 3 or not np.any(x[:, 2])) if len(x) else True
    if not mesh.comm.allreduce(planar, op=MPI.LAND):
        raise ValueError("XFEM cracks need a planar mesh in the plane z = 0; this mesh has "
                         "points with z != 0")


def _check_cells(mesh) -> None:
    """The part of :func:`check_mesh` that every rank decides alone (cell type, geometry)."""
    tdim = mesh.topology.dim
    cell = mesh.topology.cell_type
    if tdim != 2 or cell != dolfinx.mesh.CellType.triangle:
        raise ValueError(f"XFEM cracks need a 2D triangle mesh; this mesh has {tdim}D "
                         f"{cell.name} cells (cracks are polylines cutting triangles: use "
                         "a triangle mesh, e.g. create_unit_square(..., "
                         "cell_type=CellType.triangle))")
    if mesh.geometry.cmaps[0].degree != 1:
        raise ValueError("XFEM cracks need an affine (P1 geometry) triangle mesh; this mesh "
                         f"has a degree-{mesh.geometry.cmaps[0].degree} geometry")


def _cell_vertices(mesh, with_order: bool = False):
    """(num_local_cells, 3, 2) vertex coordinates, counter-clockwise.

    With ``with_order``, also the (num_local_cells, 3) index of each counter-clockwise vertex
    in the cell's own (dolfinx) vertex order.
    """
    _check_cells(mesh)
    num_cells = mesh.topology.index_map(2).size_local + mesh.topology.index_map(2).num_ghosts
    dofs = mesh.geometry.dofmaps[0][:num_cells]
    x = mesh.geometry.x[dofs][:, :, :2].copy()
    area2 = _cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    x[area2 < 0] = x[area2 < 0][:, [0, 2, 1]]
    if not with_order:
        return x
    order = np.tile(np.arange(3), (num_cells, 1))
    order[area2 < 0] = [0, 2, 1]
    return x, order


def _centroid(triangle: np.ndarray) -> str:
    """A cell's centroid, for messages (the same on every rank, unlike local indices)."""
    x, y = triangle.mean(axis=0)
    return f"({x:.6g}, {y:.6g})"


def _cross(a, b):
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _exit(tri: np.ndarray, p: np.ndarray, t: np.ndarray) -> tuple[float, int]:
    """Where the ray p + s t (p in or on the CCW triangle) leaves it: (s, edge i → i + 1)."""
    best, exit_edge = np.inf, -1
    for i in range(3):
        a, b = tri[i], tri[(i + 1) % 3]
        edge = b - a
        outward = np.array([edge[1], -edge[0]])
        rate = t @ outward
        if rate > 1e-14 * np.linalg.norm(outward):
            s = ((a - p) @ outward) / rate
            if s < best:
                best, exit_edge = s, i
    return best, exit_edge


def _exit_parameter(tri: np.ndarray, p: np.ndarray, t: np.ndarray) -> float:
    """Distance along unit direction t from p (in or on the CCW triangle) to where it leaves."""
    return max(_exit(tri, p, t)[0], 0.0)


def _continues_inside(mesh, vertices: np.ndarray, end: np.ndarray, t: np.ndarray,
                      h: float) -> bool:
    """Does the crack, continued a little beyond ``end`` along t, stay in the mesh (collective)?

    Then ``end`` is a tip; otherwise a mouth.
    """
    return _locate(mesh, vertices, end + 1e-7 * h * t)[1] >= -_INSIDE


def _locate(mesh, vertices: np.ndarray, point: np.ndarray) -> tuple[int, float]:
    """The owned cell that contains ``point`` best, chosen the same way on every rank.

    Containment is the exact barycentric test (dolfinx's collision search has an absolute
    tolerance of about 1e-6, too coarse for small cells). Returns ``(cell, margin)``: the
    local cell on the rank that has it (−1 elsewhere) and its smallest barycentric
    coordinate (negative when the point is outside the mesh).
    """
    num_owned = mesh.topology.index_map(2).size_local
    tri = vertices[:num_owned]
    best_cell, best = -1, -np.inf
    if num_owned:
        near = np.nonzero(np.all(tri.min(axis=1) <= point + 1e-9, axis=1)
                          & np.all(tri.max(axis=1) >= point - 1e-9, axis=1))[0]
        if near.size == 0:
            near = np.arange(num_owned)
        a, b, c = tri[near, 0], tri[near, 1], tri[near, 2]
        det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
        r = point - a
        l1 = (r[:, 0] * (c[:, 1] - a[:, 1]) - r[:, 1] * (c[:, 0] - a[:, 0])) / det
        l2 = ((b[:, 0] - a[:, 0]) * r[:, 1] - (b[:, 1] - a[:, 1]) * r[:, 0]) / det
        margin = np.minimum(np.minimum(l1, l2), 1 - l1 - l2)
        k = int(np.argmax(margin))
        best_cell, best = int(near[k]), float(margin[k])
    value, rank = mesh.comm.allreduce((best, mesh.comm.rank), op=MPI.MAXLOC)
    return (best_cell if rank == mesh.comm.rank else -1), value


def snap_tips_to_edges(mesh, crack: Crack, vertices: np.ndarray | None = None,
                       max_tip_move: float = MAX_TIP_MOVE):
    """Move each tip of ``crack`` forward along its last segment to the far edge of its cell.

    An end is a tip if the crack reaches it from inside the mesh and, continued a little beyond
    it, stays inside; an end where the crack leaves the mesh is a mouth, and one that the crack
    reaches from outside (it only touches the boundary there) is neither: both stay where they
    are. A tip already on an edge (within the tolerance) stays. Collective; every move larger
    than the tolerance is logged (logger ``dolfinx_xfem.xfem.cut``, INFO).

    Args:
        mesh: the triangle mesh.
        crack: the crack.
        vertices: the cells' vertices (:func:`_cell_vertices`), if known.
        max_tip_move: the largest move allowed, as a fraction of the longest edge of the cell
            the tip moves across (a move never exceeds that edge, so 1 allows every one).

    Returns:
        ``(crack, tip_points)``: the snapped crack, and the tip positions (k, 2).

    Raises:
        ValueError: if a tip would move farther than ``max_tip_move`` (on every rank).
    """
    if vertices is None:
        check_mesh(mesh)
        vertices = _cell_vertices(mesh)
    h = float(mesh.comm.allreduce(np.max(np.linalg.norm(
        vertices - np.roll(vertices, 1, axis=1), axis=2)) if len(vertices) else 0.0, MPI.MAX))
    crack, tips, _ = _snap_tips(mesh, crack, vertices, h, max_tip_move)
    return crack, tips


def _snap_tips(mesh, crack: Crack, vertices: np.ndarray, h: float, max_tip_move: float):
    """:func:`snap_tips_to_edges`, with the distance each tip moved (k,) too."""
    tips, moves = [], []
    for at in ("start", "end"):
        pts = crack.points if at == "end" else crack.points[::-1]
        end, before = pts[-1], pts[-2]
        t = (end - before) / np.linalg.norm(end - before)
        if not _continues_inside(mesh, vertices, end, t, h):
            continue  # a mouth: the crack leaves the mesh here
        behind, margin = _locate(mesh, vertices, end - 1e-7 * h * t)
        if margin < -_INSIDE:
            continue  # the crack comes from outside and only touches the boundary here
        s, size = (_exit_parameter(vertices[behind], end, t), float(np.max(np.linalg.norm(
            vertices[behind] - np.roll(vertices[behind], 1, axis=0), axis=1)))) \
            if behind >= 0 else (-np.inf, 0.0)
        s, size = mesh.comm.allreduce(s, MPI.MAX), mesh.comm.allreduce(size, MPI.MAX)
        move = 0.0
        if s > GEOMETRIC_TOLERANCE * h:
            if s > max_tip_move * size:
                raise ValueError(
                    f"crack '{crack.name}': its {at} at ({end[0]:.6g}, {end[1]:.6g}) lies "
                    f"{s:.3g} ({s / size:.3g} of the cell's longest edge) before the next "
                    f"element edge, more than max_tip_move = {max_tip_move:g} allows; end "
                    "the crack on an element edge (or closer to one), or raise max_tip_move")
            logger.info("crack '%s': tip at its %s moved by %.3g (%.3g of its cell's longest "
                        "edge) along the crack, from (%.6g, %.6g) to the element edge at "
                        "(%.6g, %.6g)", crack.name, at, s, s / size, *end, *(end + s * t))
            end = end + s * t
            move = s
            crack = crack.with_end(end, at)
            if not _continues_inside(mesh, vertices, end, t, h):
                continue  # snapped onto the boundary: the end is now a mouth
        tips.append(end)
        moves.append(move)
    return crack, np.array(tips, dtype=np.float64).reshape(-1, 2), np.array(moves)


def _clip_segment(tri: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float):
    """Parameter interval [s0, s1] of segment a→b inside the CCW triangle (boundary included)."""
    s0, s1 = 0.0, 1.0
    d = b - a
    for i in range(3):
        p, q = tri[i], tri[(i + 1) % 3]
        edge = q - p
        inward = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
        num = (a - p) @ inward + tol  # inside when >= 0
        den = d @ inward
        if abs(den) < 1e-300:
            if num < 0:
                return None
            continue
        s = -num / den
        if den > 0:
            s0 = max(s0, s)
        else:
            s1 = min(s1, s)
        if s0 > s1:
            return None
    return s0, s1


def _inside(tri: np.ndarray, x: np.ndarray, eps: float) -> bool:
    """Is x in the closed CCW triangle, up to eps?"""
    for i in range(3):
        a, e = tri[i], tri[(i + 1) % 3] - tri[i]
        if (e[0] * (x - a)[1] - e[1] * (x - a)[0]) / np.linalg.norm(e) < -eps:
            return False
    return True


def _offset(crack: Crack, x: np.ndarray) -> float:
    """Signed distance of x from the line of the crack's segment nearest to it (+ on Ω⁺)."""
    a, b = crack.points[:-1], crack.points[1:]
    t = b - a
    s = np.clip(np.einsum("sk,sk->s", x - a, t) / np.einsum("sk,sk->s", t, t), 0.0, 1.0)
    k = int(np.argmin(np.linalg.norm(a + s[:, None] * t - x, axis=1)))
    return float(_cross(t[k], x - a[k]) / np.linalg.norm(t[k]))


def _edge_pieces(tri: np.ndarray, i: int, j: int, k: int, tol: float, d: np.ndarray):
    """The pieces and segment of a cell that holds a crack running along its edge (i, j).

    The crack is taken _EDGE_SHIFT × tol inside the cell, parallel to the edge: a thin piece
    of that height along the edge, on the far side of the crack from vertex k, and the rest on
    the side of k; the segment is the edge moved as far (its ends may lie just outside the
    cell, within tol of the edge's ends: a mouth stays a mouth).
    Both faces of the segment are then evaluated in this cell, as for a crack that runs just
    inside it: a crack exactly on an edge has one face in each cell, and the forms evaluate
    both faces in the cell that holds the segment.
    """
    a, b, c = tri[i], tri[j], tri[k]
    e = b - a
    inward = np.array([-e[1], e[0]]) / np.linalg.norm(e)
    height = (c - a) @ inward
    if height < 0:
        inward, height = -inward, -height
    shift = _EDGE_SHIFT * tol
    p = a + shift / height * (c - a)
    q = b + shift / height * (c - b)
    side_k = 1 if (c - a) @ np.array([-d[1], d[0]]) > 0 else 0
    pieces = [(_ccw(np.array([a, b, q])), 1 - side_k),
              (_ccw(np.array([a, q, p])), 1 - side_k),
              (_ccw(np.array([p, q, c])), side_k)]
    segment = np.array(sorted([a + shift * inward, b + shift * inward], key=lambda x: x @ d))
    return pieces, segment


def _ccw(tri: np.ndarray) -> np.ndarray:
    """The triangle with its vertices in counter-clockwise order."""
    return tri if _cross(tri[1] - tri[0], tri[2] - tri[0]) > 0 else tri[[0, 2, 1]]


def _split_cell(tri: np.ndarray, entry: np.ndarray, exit_: np.ndarray, tol: float,
                crack: Crack):
    """Classify and split one cell by the chord entry→exit (see the module's tolerance rule).

    Returns:
        ``(kind, pieces, segment, side, opposite)``: kind is "split", "edge" (the crack runs
        along an edge and this cell holds it), "beside" (it runs along an edge and the cell on
        the other side holds it) or "touch"; pieces a list of (triangle, side); segment the
        oriented crack segment in the cell or None; side the cell's Heaviside value when not
        split; opposite, for "edge" and "beside", the vertex opposite that edge (else −1).
    """
    length = np.linalg.norm(exit_ - entry)
    d = (exit_ - entry) / length
    n = np.array([-d[1], d[0]])
    dist = (tri - entry) @ n
    sign = np.where(np.abs(dist) <= tol, 0, np.sign(dist)).astype(int)
    if (sign == 0).sum() == 2:
        # Both vertices of an edge lie within tol of the crack's line. The crack runs along
        # that edge if the chord covers more than tol of it; otherwise it only reaches one of
        # its ends (a tip at a vertex, the edge beyond it on the crack's line): K is touched.
        i, j = np.nonzero(sign == 0)[0]
        k = 3 - i - j
        along = sorted(((tri[i] - entry) @ d, (tri[j] - entry) @ d))
        if min(along[1], length) - max(along[0], 0.0) <= tol:
            return "touch", [], None, -1, -1
        # The cell on the side of the edge where the crack lies holds it; on the edge (within
        # 1e-3 tol), the cell on its + side. Both cells decide alike (the same arithmetic on
        # the edge's midpoint and the crack's nearest segment).
        crack_below = _offset(crack, 0.5 * (tri[i] + tri[j])) > 1e-3 * tol
        holder = dist[k] < 0 if crack_below else dist[k] > 0
        if not holder:
            return "beside", [], None, 1 if dist[k] > 0 else 0, k
        pieces, segment = _edge_pieces(tri, i, j, k, tol, d)
        return "edge", pieces, segment, -1, k
    if not _inside(tri, 0.5 * (entry + exit_), 1e-6 * tol):
        # The piece lies in the tolerance band just outside K (e.g. along the edge that holds
        # a tip, or beside an edge the crack runs parallel to): the crack is not in K.
        return "touch", [], None, -1, -1
    if (sign > 0).any() and (sign < 0).any():
        plus, minus, on_line = [], [], []
        for i in range(3):
            j = (i + 1) % 3
            vi = tri[i]
            if sign[i] >= 0:
                plus.append(vi)
            if sign[i] <= 0:
                minus.append(vi)
            if sign[i] == 0:
                on_line.append(vi)
            if sign[i] * sign[j] < 0:
                p = tri[i] + dist[i] / (dist[i] - dist[j]) * (tri[j] - tri[i])
                plus.append(p)
                minus.append(p)
                on_line.append(p)
        pieces = [(np.array([poly[0], poly[k], poly[k + 1]]), side)
                  for poly, side in ((np.array(plus), 1), (np.array(minus), 0))
                  for k in range(1, len(poly) - 1)]
        on_line = sorted(on_line, key=lambda p: (p - entry) @ d)
        return "split", pieces, np.array([on_line[0], on_line[-1]]), -1, -1
    side = 1 if sign.max() > 0 else 0
    return "touch", [], None, side, -1


def compute_cut(mesh, cracks, *, outside: str = "error",
                max_tip_move: float = MAX_TIP_MOVE) -> CutData:
    """Cut the local cells (owned and ghost) of a triangle mesh by the given cracks.

    Collective. Timed as ``~XFEM: compute cut`` (dolfinx ``list_timings``).

    Args:
        mesh: a 2D affine triangle mesh (:func:`check_mesh`).
        cracks: a :class:`Crack` or a sequence of them.
        outside: what to do with a crack that does not enter the mesh (it lies outside, or
            only touches the boundary, at points or along boundary facets): "error" (the
            default) refuses it; "drop" leaves it out of the cut (logged as a warning).
        max_tip_move: the largest distance a tip may be moved to reach an element edge, as a
            fraction of the longest edge of its cell (:func:`snap_tips_to_edges`).

    Raises:
        ValueError: if the mesh is not a planar affine triangle mesh; if a crack does not
            enter the mesh (with ``outside="error"``); if a tip would move farther than
            ``max_tip_move``; if a cell is crossed by two cracks or twice by one crack. On
            every rank, whichever rank holds the cell.
    """
    if outside not in ("error", "drop"):
        raise ValueError(f"compute_cut: outside must be 'error' or 'drop', got {outside!r}")
    if not max_tip_move > 0:
        raise ValueError(f"compute_cut: max_tip_move must be positive, got {max_tip_move!r}")
    with dolfinx.common.Timer("~XFEM: compute cut"):
        return _compute_cut(mesh, cracks, outside, max_tip_move)


def _exterior_cell_facets(mesh) -> np.ndarray:
    """(num_local_cells, 3): is facet i of each local cell (dolfinx numbering) on the boundary.

    Collective: dolfinx lists the exterior facets each rank owns; the owners' marks are
    scattered to the ranks that hold the facets as ghosts.
    """
    mesh.topology.create_connectivity(1, 2)
    mesh.topology.create_connectivity(2, 1)
    facets = mesh.topology.index_map(1)
    marker = dolfinx.la.vector(facets, 1)
    marker.array[:] = 0.0
    marker.array[dolfinx.mesh.exterior_facet_indices(mesh.topology)] = 1.0
    marker.scatter_forward()
    num_cells = mesh.topology.index_map(2).size_local + mesh.topology.index_map(2).num_ghosts
    c2f = mesh.topology.connectivity(2, 1).array.reshape(-1, 3)[:num_cells]
    return marker.array[c2f] > 0.5


@dataclasses.dataclass
class _CrackCut:
    """One crack's cut of the local cells, before the cracks are put together."""

    cells: list  # (cell, pieces, segment) of every cell it splits
    along_boundary: list = dataclasses.field(default_factory=list)  # cells it runs along
    twice: int = -1  # a cell it crosses twice (refused)
    entered: bool = False  # splits a cell (local)


def _cut_crack(crack: Crack, vertices, lo, hi, tolerance, order, exterior) -> _CrackCut:
    result = _CrackCut(cells=[])
    pieces: dict[int, list] = {}
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(crack.points, axis=0),
                                                           axis=1))])
    for k, (a, b) in enumerate(crack.segments):
        seg_lo, seg_hi = np.minimum(a, b), np.maximum(a, b)
        candidates = np.nonzero(np.all(lo - tolerance <= seg_hi, axis=1)
                                & np.all(hi + tolerance >= seg_lo, axis=1))[0]
        length = np.linalg.norm(b - a)
        # Only cells with vertices on both sides of (or on) the segment's line can hold it.
        normal = np.array([a[1] - b[1], b[0] - a[0]]) / length
        side = (vertices[candidates] - a) @ normal
        candidates = candidates[(side.min(axis=1) <= tolerance)
                                & (side.max(axis=1) >= -tolerance)]
        for cell in candidates:
            clipped = _clip_segment(vertices[cell], a, b, tolerance)
            if clipped is None or (clipped[1] - clipped[0]) * length <= tolerance:
                continue
            s0, s1 = clipped
            pieces.setdefault(cell, []).append(
                (arc[k] + s0 * length, arc[k] + s1 * length, a + s0 * (b - a),
                 a + s1 * (b - a)))
    for cell, chain in pieces.items():
        tri = vertices[cell]
        # Pieces that only lie in the δ-band around a vertex of K (the crack passes through or
        # ends at that vertex, outside K) are not in K; a piece in the band beside an edge
        # runs along that edge (at least half the shortest edge long).
        shortest = np.min(np.linalg.norm(tri - np.roll(tri, 1, axis=0), axis=1))
        chain = [piece for piece in chain if piece[1] - piece[0] >= 0.5 * shortest
                 or _inside(tri, 0.5 * (piece[2] + piece[3]), 1e-3 * tolerance)]
        if not chain:
            continue
        chain.sort(key=lambda piece: piece[0])
        if result.twice < 0 and (any(nxt[0] - prev[1] > tolerance for prev, nxt in
                                     zip(chain[:-1], chain[1:], strict=False))
                                 or np.linalg.norm(chain[-1][3] - chain[0][2]) <= tolerance):
            result.twice = int(cell)  # two passes, or one that turns back where it came in
        if np.linalg.norm(chain[-1][3] - chain[0][2]) <= tolerance:
            continue
        kind, cell_pieces, segment, side, opposite = _split_cell(
            vertices[cell], chain[0][2], chain[-1][3], tolerance, crack)
        if kind in ("edge", "beside") and exterior[cell, order[cell, opposite]]:
            # along the boundary: it separates nothing there (refused by xfem.pieces)
            result.along_boundary.append(int(cell))
            continue
        if kind in ("touch", "beside"):
            continue
        result.entered = True
        result.cells.append((int(cell), cell_pieces, segment))
    return result


def _compute_cut(mesh, cracks, outside: str, max_tip_move: float) -> CutData:
    cracks = [cracks] if isinstance(cracks, Crack) else list(cracks)
    check_mesh(mesh)
    comm = mesh.comm
    vertices, order = _cell_vertices(mesh, with_order=True)
    exterior = _exterior_cell_facets(mesh)
    num_cells = len(vertices)
    edges = vertices - np.roll(vertices, 1, axis=1)
    cell_size = np.max(np.linalg.norm(edges, axis=2), axis=1)
    h = comm.allreduce(float(cell_size.max()) if num_cells else 0.0, MPI.MAX)
    tolerance = GEOMETRIC_TOLERANCE * h
    lo, hi = vertices.min(axis=1), vertices.max(axis=1)

    snapped, tip_points, tip_moves = [], [], []
    for crack in cracks:
        crack, tips, moves = _snap_tips(mesh, crack, vertices, h, max_tip_move)
        snapped.append(crack)
        tip_points.append(tips)
        tip_moves.append(moves)
    cuts = [_cut_crack(crack, vertices, lo, hi, tolerance, order, exterior)
            for crack in snapped]
    # A crack through a cell twice is refused first (its chord in the cell would be wrong).
    with collective_errors(comm):
        for crack, cut in zip(snapped, cuts, strict=True):
            if cut.twice >= 0:
                raise ValueError(f"crack '{crack.name}' crosses the cell at "
                                 f"{_centroid(vertices[cut.twice])} twice; refine the mesh "
                                 "or straighten the crack")
    entered = np.array([cut.entered for cut in cuts], dtype=np.int32)
    comm.Allreduce(MPI.IN_PLACE, entered, op=MPI.MAX)
    for crack in (crack for crack, inside in zip(snapped, entered, strict=True) if not inside):
        if outside == "error":
            raise ValueError(f"crack '{crack.name}' does not enter the mesh: it lies outside "
                             "it or only touches its boundary (at points or along boundary "
                             "facets); move it into the mesh, or pass outside='drop' to leave "
                             "it out")
        logger.warning("crack '%s' does not enter the mesh (it lies outside or only touches "
                       "the boundary): left out", crack.name)
    kept = np.nonzero(entered)[0]
    snapped = [snapped[c] for c in kept]
    cuts = [cuts[c] for c in kept]
    tip_crack = np.concatenate([np.full(len(tip_points[c]), i, dtype=np.int32)
                                for i, c in enumerate(kept)] or [np.zeros(0, np.int32)])
    tip_points = np.concatenate([tip_points[c] for c in kept] or [np.zeros((0, 2))])
    tip_moves = np.concatenate([tip_moves[c] for c in kept] or [np.zeros(0)])

    owner = np.full(num_cells, -1)
    subs, sub_cell, sub_side = [], [], []
    segs, seg_cell, seg_crack = [], [], []
    cell_side = np.full(num_cells, -1, dtype=np.int8)
    along_boundary = np.full(num_cells, -1, dtype=np.int32)
    crack_cells = []
    centroid_distance = np.full(num_cells, np.inf)
    nearest = np.zeros(num_cells, dtype=np.int32)
    # Refusals below concern local cells: agreed over the ranks, raised on every one.
    with collective_errors(comm):
        for c, (crack, cut) in enumerate(zip(snapped, cuts, strict=True)):
            distance = crack.signed_distance(vertices.mean(axis=1))
            closer = np.abs(distance) < np.abs(centroid_distance)
            centroid_distance[closer] = distance[closer]
            nearest[closer] = c
            along_boundary[cut.along_boundary] = c
            for cell, cell_pieces, segment in cut.cells:
                if owner[cell] >= 0 and owner[cell] != c:
                    first = snapped[owner[cell]].name
                    raise ValueError(f"the cell at {_centroid(vertices[cell])} is crossed by "
                                     f"cracks '{first}' and '{crack.name}'; refine the mesh or "
                                     "move the cracks apart")
                owner[cell] = c
                crack_cells.append(cell)
                for tri, piece_side in cell_pieces:
                    subs.append(tri)
                    sub_cell.append(cell)
                    sub_side.append(piece_side)
                if segment is not None:
                    segs.append(segment)
                    seg_cell.append(cell)
                    seg_crack.append(c)
    boundary_runs = np.zeros(len(snapped), dtype=np.int32)
    boundary_runs[np.unique(along_boundary[along_boundary >= 0])] = 1
    comm.Allreduce(MPI.IN_PLACE, boundary_runs, op=MPI.MAX)
    for crack in (crack for crack, run in zip(snapped, boundary_runs, strict=True) if run):
        logger.warning("crack '%s' runs along the boundary of the mesh in places: it is not cut "
                       "there", crack.name)
    others = cell_side < 0
    others[np.asarray(crack_cells, dtype=np.int64)] = False
    cell_side[others] = (centroid_distance[others] >= 0).astype(np.int8)
    return CutData(
        cracks=tuple(snapped),
        sub_triangles=np.array(subs, dtype=np.float64).reshape(-1, 3, 2),
        sub_cell=np.array(sub_cell, dtype=np.int32),
        sub_side=np.array(sub_side, dtype=np.int8),
        segments=np.array(segs, dtype=np.float64).reshape(-1, 2, 2),
        segment_cell=np.array(seg_cell, dtype=np.int32),
        segment_crack=np.array(seg_crack, dtype=np.int32),
        cell_side=cell_side,
        cell_crack=np.where(owner >= 0, owner, nearest).astype(np.int32),
        crack_cells=np.unique(np.array(crack_cells, dtype=np.int32)),
        tip_edges=_tip_edges(comm, vertices, tip_points,
                             [snapped[c] for c in tip_crack], tolerance),
        cell_size=cell_size,
        tolerance=tolerance,
        along_boundary=along_boundary,
        tip_points=tip_points,
        tip_crack=tip_crack,
        tip_moves=tip_moves,
    )


def _tip_edges(comm, vertices, tips, cracks, tol) -> np.ndarray:
    """The element edge (as two end points) on which each tip lies; (v, v) for a vertex tip.

    A tip off the vertices lies on the nearest edge within tol. A tip within tol of a vertex
    v lies at v, unless an edge from v holds the point q = v ± η n (n the crack's normal
    there, on the side where the crack is taken when it runs along an edge): then on that
    edge, as for the crack just off v (so that the answer does not jump as the crack moves
    across the tolerance). Each rank looks at its own cells; the ranks' candidates are
    compared with the same key (kind, distance, the edge's coordinates), so that every rank
    chooses the same edge, whatever the partition.
    """
    lo, hi = vertices.min(axis=1), vertices.max(axis=1)
    local = []
    for tip, crack in zip(tips, cracks, strict=True):
        at_end = np.linalg.norm(crack.points[-1] - tip) <= np.linalg.norm(crack.points[0] - tip)
        a0, b0 = (crack.points[-2], crack.points[-1]) if at_end else crack.points[:2]
        normal = np.array([a0[1] - b0[1], b0[0] - a0[0]]) / np.linalg.norm(b0 - a0)
        near = np.nonzero(np.all(lo - tol <= tip, axis=1) & np.all(hi + tol >= tip, axis=1))[0]
        best = None
        for cell in near:
            tri = vertices[cell]
            for i in range(3):
                a, b = tri[i], tri[(i + 1) % 3]
                candidates = []
                for v, w in ((a, b), (b, a)):
                    if np.linalg.norm(v - tip) <= tol:
                        below = _offset(crack, v) > 1e-3 * tol
                        q = v + (-_EDGE_SHIFT if below else _EDGE_SHIFT) * tol * normal
                        e = w - v
                        s = (q - v) @ e / (e @ e)
                        if 0.0 < s < 1.0 and np.linalg.norm(v + s * e - q) <= 1e-3 * tol:
                            candidates.append((0, float(np.linalg.norm(v + s * e - q)),
                                               *sorted([v, w], key=tuple)))
                        candidates.append((1, float(np.linalg.norm(v - tip)), v, v))
                e = b - a
                s = (tip - a) @ e / (e @ e)
                distance = float(np.linalg.norm(a + s * e - tip))
                if 0.0 < s < 1.0 and distance <= tol:
                    candidates.append((2, distance, *sorted([a, b], key=tuple)))
                for kind, dist, p, q in candidates:
                    key = (kind, dist, *p, *q)
                    if best is None or key < best:
                        best = key
        local.append(best)
    found = []
    for choices in zip(*comm.allgather(local), strict=True):
        choices = [key for key in choices if key is not None]
        if not choices:
            continue
        edge = np.array(min(choices)[2:]).reshape(2, 2)
        if not any(np.max(np.abs(edge - e)) <= tol for e in found):
            found.append(edge)
    return np.array(found, dtype=np.float64).reshape(-1, 2, 2)
