"""Cut analysis: which cells the cracks cut, the sub-triangles of each side, the crack segments.

Every rank analyses its owned and ghost cells, with the same floating-point operations on the
same coordinates, so shared cells are cut identically on all ranks.

Tolerance rule (one rule for every degenerate cut). In a cell K the crack is the straight
chord from where it enters to where it leaves K (segments are clipped to K grown by δ, so that
a crack on an edge is seen by both cells beside it). A vertex whose distance to the chord's
line is at most δ = ``GEOMETRIC_TOLERANCE`` × h (h the longest cell edge of the whole mesh,
so that neighbouring cells agree) lies *on* the crack: the crack is bent, by at most δ, to pass
through it (the cell is never changed, so its pieces tile it exactly). Then

* two vertices on the crack (it runs along an edge, or within δ of one): K is not split; it
  lies wholly on the side of its third vertex, and the crack segment is that edge, recorded
  once, in the cell on the − side;
* otherwise, if the chord's midpoint is outside K (the chord only lies in the δ-band around
  K, e.g. beside the edge that holds a tip), the crack is not in K;
* vertices strictly on both sides: K is **split**; each side is a triangle or a convex
  quadrilateral (two triangles), all counter-clockwise;
* one vertex on the crack and the others on one side (the crack touches a corner): K is not
  split and holds no segment.

So no sub-triangle has zero or negative area: a piece cut off a corner has legs of at least δ,
any other piece a height of at least δ. The price is that the crack near such a vertex moves
by at most δ: side areas change by at most δ times the crack length in the cell.

Tips are first moved forward along the last segment to the far edge of the cell that holds
them (:func:`snap_tips_to_edges`), so that
the jump closes on an element edge. A cell that two cracks, or two separate passes of one
crack, go through is refused with a ValueError.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.parallel import collective_errors

import dataclasses

import numpy as np

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["GEOMETRIC_TOLERANCE", "CutData", "compute_cut", "snap_tips_to_edges"]

GEOMETRIC_TOLERANCE = 1e-6
"""Relative distance (× the mesh's largest cell edge) within which a vertex lies on the crack."""
_INSIDE = 1e-10
"""Barycentric (relative) tolerance of "in the mesh"."""


@dataclasses.dataclass
class CutData:
    """The cracks' cut of one rank's local cells (owned and ghost).

    Attributes:
        cracks: the cracks as analysed (tips snapped to element edges).
        sub_triangles: (n, 3, 2) counter-clockwise sub-triangles of the split cells.
        sub_cell: (n,) local cell of each sub-triangle.
        sub_side: (n,) Heaviside value of each sub-triangle (1 on Ω⁺, 0 on Ω⁻).
        segments: (m, 2, 2) crack segments, oriented so that their left normal points to Ω⁺.
        segment_cell: (m,) the local cell that integrates each segment (on its − side).
        segment_crack: (m,) index of the crack of each segment.
        cell_side: (num_local_cells,) −1 for split cells, else the Heaviside value of the cell
            (from the signed distance of its centroid; meaningful near the cracks).
        crack_cells: local cells that touch a crack along a positive length (split cells and
            both cells beside a crack lying on an edge).
        tip_edges: (k, 2, 2) end points of the element edges that hold a tip.
        cell_crack: (num_local_cells,) the crack that cuts each cell, or the nearest one.
        cell_size: (num_local_cells,) longest edge of each cell.
        tolerance: δ, the distance within which a vertex counts as on the crack.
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

    @property
    def split_cells(self) -> np.ndarray:
        """Local cells with sub-triangles on both sides."""
        return np.unique(self.sub_cell)


def _cell_vertices(mesh) -> np.ndarray:
    """(num_local_cells, 3, 2) vertex coordinates, counter-clockwise."""
    num_cells = mesh.topology.index_map(2).size_local + mesh.topology.index_map(2).num_ghosts
    if mesh.geometry.cmaps[0].degree != 1:
        raise ValueError("cut analysis needs an affine (P1 geometry) triangle mesh")
    dofs = mesh.geometry.dofmaps[0][:num_cells]
    x = mesh.geometry.x[dofs][:, :, :2].copy()
    area2 = _cross(x[:, 1] - x[:, 0], x[:, 2] - x[:, 0])
    x[area2 < 0] = x[area2 < 0][:, [0, 2, 1]]
    return x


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


def snap_tips_to_edges(mesh, crack: Crack, vertices: np.ndarray | None = None):
    """Move each tip of ``crack`` forward along its last segment to the far edge of its cell.

    An end is a tip if the crack, continued a little beyond it, is inside the mesh; otherwise
    it is a mouth and stays. A tip already on an edge (within the tolerance) stays.

    Returns:
        ``(crack, tip_points)``: the snapped crack, and the tip positions (k, 2).
    """
    vertices = _cell_vertices(mesh) if vertices is None else vertices
    h = float(mesh.comm.allreduce(np.max(np.linalg.norm(
        vertices - np.roll(vertices, 1, axis=1), axis=2)) if len(vertices) else 0.0, MPI.MAX))
    tips = []
    for at in ("start", "end"):
        pts = crack.points if at == "end" else crack.points[::-1]
        end, before = pts[-1], pts[-2]
        t = (end - before) / np.linalg.norm(end - before)
        if not _continues_inside(mesh, vertices, end, t, h):
            continue  # a mouth: the crack leaves the mesh here
        behind, _ = _locate(mesh, vertices, end - 1e-7 * h * t)
        s = _exit_parameter(vertices[behind], end, t) if behind >= 0 else -np.inf
        s = mesh.comm.allreduce(s, MPI.MAX)
        if s > GEOMETRIC_TOLERANCE * h:
            end = end + s * t
            crack = crack.with_end(end, at)
            if not _continues_inside(mesh, vertices, end, t, h):
                continue  # snapped onto the boundary: the end is now a mouth
        tips.append(end)
    return crack, np.array(tips, dtype=np.float64).reshape(-1, 2)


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


def _split_cell(tri: np.ndarray, entry: np.ndarray, exit_: np.ndarray, tol: float):
    """Classify and split one cell by the chord entry→exit (see the module's tolerance rule).

    Returns:
        ``(kind, pieces, segment, side)``: kind is "split", "edge" or "touch"; pieces a list
        of (triangle, side); segment the oriented crack segment in the cell or None; side the
        cell's Heaviside value when not split.
    """
    d = exit_ - entry
    d = d / np.linalg.norm(d)
    n = np.array([-d[1], d[0]])
    dist = (tri - entry) @ n
    sign = np.where(np.abs(dist) <= tol, 0, np.sign(dist)).astype(int)
    if (sign == 0).sum() == 2:
        # The crack runs along an edge (both its vertices within tol of the crack's line).
        i, j = np.nonzero(sign == 0)[0]
        side = 1 if sign.max() > 0 else 0
        edge = np.array(sorted([tri[i], tri[j]], key=lambda p: (p - entry) @ d))
        return "edge", [], edge if side == 0 else None, side
    if not _inside(tri, 0.5 * (entry + exit_), 1e-6 * tol):
        # The piece lies in the tolerance band just outside K (e.g. along the edge that holds
        # a tip, or beside an edge the crack runs parallel to): the crack is not in K.
        return "touch", [], None, -1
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
        return "split", pieces, np.array([on_line[0], on_line[-1]]), -1
    side = 1 if sign.max() > 0 else 0
    return "touch", [], None, side


def compute_cut(mesh, cracks) -> CutData:
    """Cut the local cells (owned and ghost) of a triangle mesh by the given cracks.

    Timed as ``~XFEM: compute cut`` (dolfinx ``list_timings``).

    Raises:
        ValueError: if a cell is crossed by two cracks or twice by one crack (on every rank,
            whichever rank holds the cell).
    """
    with dolfinx.common.Timer("~XFEM: compute cut"):
        return _compute_cut(mesh, cracks)


def _compute_cut(mesh, cracks) -> CutData:
    cracks = [cracks] if isinstance(cracks, Crack) else list(cracks)
    vertices = _cell_vertices(mesh)
    num_cells = len(vertices)
    edges = vertices - np.roll(vertices, 1, axis=1)
    cell_size = np.max(np.linalg.norm(edges, axis=2), axis=1)
    tolerance = GEOMETRIC_TOLERANCE * mesh.comm.allreduce(
        float(cell_size.max()) if num_cells else 0.0, MPI.MAX)
    lo, hi = vertices.min(axis=1), vertices.max(axis=1)

    snapped, tip_points = [], []
    for crack in cracks:
        crack, tips = snap_tips_to_edges(mesh, crack, vertices)
        snapped.append(crack)
        tip_points.append(tips)

    owner = np.full(num_cells, -1)
    subs, sub_cell, sub_side = [], [], []
    segs, seg_cell, seg_crack = [], [], []
    cell_side = np.full(num_cells, -1, dtype=np.int8)
    crack_cells = []
    centroid_distance = np.full(num_cells, np.inf)
    nearest = np.zeros(num_cells, dtype=np.int32)
    # Refusals below concern local cells: agreed over the ranks, raised on every one.
    with collective_errors(mesh.comm):
        for c, crack in enumerate(snapped):
            distance = crack.signed_distance(vertices.mean(axis=1))
            closer = np.abs(distance) < np.abs(centroid_distance)
            centroid_distance[closer] = distance[closer]
            nearest[closer] = c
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
                chain.sort(key=lambda piece: piece[0])
                for prev, nxt in zip(chain[:-1], chain[1:], strict=False):
                    if nxt[0] - prev[1] > tolerance:
                        raise ValueError(f"crack '{crack.name}' crosses the cell at "
                                         f"{_centroid(vertices[cell])} twice; refine the mesh "
                                         "or straighten the crack")
                if owner[cell] >= 0 and owner[cell] != c:
                    first = snapped[owner[cell]].name
                    raise ValueError(f"the cell at {_centroid(vertices[cell])} is crossed by "
                                     f"cracks '{first}' and '{crack.name}'; refine the mesh or "
                                     "move the cracks apart")
                owner[cell] = c
                kind, cell_pieces, segment, side = _split_cell(vertices[cell], chain[0][2],
                                                               chain[-1][3], tolerance)
                if kind == "touch":
                    continue
                crack_cells.append(cell)
                cell_side[cell] = side
                for tri, piece_side in cell_pieces:
                    subs.append(tri)
                    sub_cell.append(cell)
                    sub_side.append(piece_side)
                if segment is not None:
                    segs.append(segment)
                    seg_cell.append(cell)
                    seg_crack.append(c)
    others = cell_side < 0
    others[np.asarray(crack_cells, dtype=np.int64)] = False
    cell_side[others] = (centroid_distance[others] >= 0).astype(np.int8)

    # A rank finds the tip edges of its own cells only; every rank needs all of them.
    local = _tip_edges(vertices, np.concatenate(tip_points) if tip_points else
                       np.zeros((0, 2)), tolerance)
    tip_edges = []
    for edge in np.concatenate(mesh.comm.allgather(local)).reshape(-1, 2, 2):
        if not any(np.max(np.abs(np.sort(edge, axis=0) - np.sort(e, axis=0))) <= tolerance
                   for e in tip_edges):
            tip_edges.append(edge)
    tip_edges = np.array(tip_edges, dtype=np.float64).reshape(-1, 2, 2)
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
        tip_edges=tip_edges,
        cell_size=cell_size,
        tolerance=tolerance,
    )


def _tip_edges(vertices, tips, tol) -> np.ndarray:
    """The element edge (as two end points) on which each tip lies; (v, v) for a vertex tip."""
    found = []
    lo, hi = vertices.min(axis=1), vertices.max(axis=1)
    for tip in tips:
        near = np.nonzero(np.all(lo - tol <= tip, axis=1) & np.all(hi + tol >= tip, axis=1))[0]
        edge = None
        for cell in near:
            tri = vertices[cell]
            at_vertex = np.linalg.norm(tri - tip, axis=1) <= tol
            if at_vertex.any():
                v = tri[np.argmax(at_vertex)]
                edge = (v, v)
                break
            for i in range(3):
                a, b = tri[i], tri[(i + 1) % 3]
                e = b - a
                s = (tip - a) @ e / (e @ e)
                if 0.0 < s < 1.0 and np.linalg.norm(a + s * e - tip) <= tol:
                    edge = (a, b)
        if edge is not None:
            found.append(edge)
    return np.array(found, dtype=np.float64).reshape(-1, 2, 2)
