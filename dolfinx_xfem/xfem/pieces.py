"""The connected parts of a cracked body, and the refusals they allow before anything is solved.

A crack that cuts a part off the body leaves it held by nothing (the displacement has a rigid
motion there, the matrix is singular and a direct solver may still "succeed" with a
meaningless answer); a crack that runs along the boundary separates nothing. Both are found
here from the cut alone, the same on every rank:

* :func:`connected_parts` finds the parts of the cracked body: the pieces of the cells (a
  whole cell, or one side of a split cell) joined where the XFEM field is continuous between
  them, i.e. where they share a positive length of an element edge and lie on the same side
  of the crack, or are both whole cells, or meet on the edge that holds a tip (the jump
  closes there);
* :func:`unsupported_parts` compares, for each part, the rigid motions (two translations and
  the rotation in 2D) that the displacement constraints on it hold with those they hold on the
  uncracked body the part belongs to: a part that keeps a rigid motion the uncracked body did
  not is *without support* (a crack that cuts a piece off makes it free; a body that had a
  free rigid motion before the cracks, e.g. one held by a null space, is not refused for it);
* :func:`check_supports` and :func:`check_boundary_cracks` raise the ValueErrors.

The constraints are given as the points where one component of the displacement is held on
every face through the point (in the gel, :class:`~dolfinx_xfem.swelling.SwellingProblem`
holds the total displacement, both faces, at the dofs of its constraints). Cohesion of a crack
does not count as support: it softens to nothing as the crack opens.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.cut import (
    GEOMETRIC_TOLERANCE,
    CutData,
    _cell_vertices,
    _cross,
    _exterior_cell_facets,
    _inside,
)

import dataclasses
from collections.abc import Sequence

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["BodyParts", "UnsupportedPart", "check_boundary_cracks", "check_cut",
           "check_supports", "connected_parts", "held_points", "unsupported_parts"]

_ON_FACET = 1e-3
"""A piece touches an edge where its vertices lie within this × the cut's tolerance of it."""
_RANK = 1e-10
"""Relative size (of the largest) below which a rigid motion counts as free."""


@dataclasses.dataclass
class BodyParts:
    """The connected parts of a (cracked) body, the same on every rank.

    Attributes:
        cell_parts: (num_local_cells, 2) the part of each piece of each local cell (owned and
            ghost): column s the piece of side s of a split cell; for a whole cell, column 0
            (column 1 is −1).
        num_parts: the number of parts (global).
        area: (num_parts,) the area of each part.
        centroid: (num_parts, 2) the centroid of each part.
        cracks: (num_parts, num_cracks) whether a crack splits a cell of each part (the cracks
            of ``cut.cracks`` that bound it).
    """

    cell_parts: np.ndarray
    num_parts: int
    area: np.ndarray
    centroid: np.ndarray
    cracks: np.ndarray


@dataclasses.dataclass
class UnsupportedPart:
    """A part of the cracked body that keeps a rigid motion the uncracked body did not."""

    part: int
    area: float
    centroid: tuple[float, float]
    cracks: tuple[str, ...]
    free: int  # rigid motions the constraints leave free on the part
    free_before: int  # on the uncracked body the part belongs to


class _Pieces:
    """The pieces of the local cells (a whole cell, or one side of a split cell).

    Piece c is cell c (whole, or its side 0 if split); the side-1 piece of the j-th split cell
    is num_cells + j.
    """

    def __init__(self, vertices: np.ndarray, cut: CutData | None):
        num_cells = len(vertices)
        self.vertices = vertices
        self.split = np.zeros(num_cells, dtype=bool)
        self.index = np.full((num_cells, 2), -1, dtype=np.int64)
        self.index[:, 0] = np.arange(num_cells)
        self.triangles: dict[tuple[int, int], list] = {}
        if cut is not None and len(cut.sub_cell):
            split_cells = np.unique(cut.sub_cell)
            self.split[split_cells] = True
            self.index[split_cells, 1] = num_cells + np.arange(len(split_cells))
            for tri, cell, side in zip(cut.sub_triangles, cut.sub_cell, cut.sub_side,
                                       strict=True):
                self.triangles.setdefault((int(cell), int(side)), []).append(tri)
        self.count = num_cells + int(self.split.sum())
        self.cell = np.concatenate([np.arange(num_cells), np.nonzero(self.split)[0]])
        self.slot = np.concatenate([np.zeros(num_cells, np.int64),
                                    np.ones(self.count - num_cells, np.int64)])
        self.whole = ~self.split[self.cell]
        self.side = np.where(self.whole, cut.cell_side[self.cell] if cut is not None else 0,
                             self.slot).astype(np.int8)

    def of(self, cell: int) -> list[tuple[int, list]]:
        """The pieces of a cell: (piece, its triangles)."""
        if not self.split[cell]:
            return [(int(self.index[cell, 0]), [self.vertices[cell]])]
        return [(int(self.index[cell, slot]), self.triangles.get((int(cell), slot), []))
                for slot in (0, 1)]


def _intervals(triangles, a: np.ndarray, b: np.ndarray, eps: float) -> list:
    """The parameter intervals of the edge a→b that the triangles have on it (their edges)."""
    e = b - a
    length2 = e @ e
    found = []
    for tri in triangles:
        t = (tri - a) @ e / length2
        distance = np.abs((tri[:, 0] - a[0]) * e[1] - (tri[:, 1] - a[1]) * e[0]) / np.sqrt(
            length2)
        on = distance <= eps
        if on.sum() >= 2:
            ts = t[on]
            found.append((float(ts.min()), float(ts.max())))
    return found


def _joined(first, second, tip: bool, eps: float) -> bool:
    """Is the field continuous between two pieces beside a facet?

    Each piece is (gid, side, whole cell?, intervals of the facet it touches, in length). They
    must share more than eps of the facet, and be on the same side of the crack, or both whole
    cells (no crack between them), or meet on an edge that holds a tip (the jump closes there).
    """
    _, side, whole, intervals = first
    _, side_other, whole_other, intervals_other = second
    if not (side == side_other or (whole and whole_other) or tip):
        return False
    return any(min(b0, b1) - max(a0, a1) > eps for a0, b0 in intervals
               for a1, b1 in intervals_other)


def connected_parts(mesh, cut: CutData | None) -> BodyParts:
    """The connected parts of the body cut by ``cut`` (of the uncut mesh with None).

    Collective; the parts are numbered the same way on every rank.
    """
    comm = mesh.comm
    vertices = _cell_vertices(mesh)
    cell_map = mesh.topology.index_map(2)
    num_owned, num_cells = cell_map.size_local, cell_map.size_local + cell_map.num_ghosts
    exterior = _exterior_cell_facets(mesh)  # creates the facets and their connectivity
    facet_map = mesh.topology.index_map(1)
    num_facets = facet_map.size_local + facet_map.num_ghosts
    f2c = mesh.topology.connectivity(1, 2)
    c2f = mesh.topology.connectivity(2, 1).array.reshape(-1, 3)[:num_cells]
    mesh.topology.create_connectivity(1, 0)
    f2v = mesh.topology.connectivity(1, 0).array.reshape(-1, 2)[:num_facets]
    mesh.topology.create_connectivity(2, 0)
    c2v = mesh.topology.connectivity(2, 0).array.reshape(-1, 3)
    v2x = np.empty(mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts,
                   dtype=np.int64)
    # Affine triangles: a cell's vertices and geometry nodes come in the same order.
    v2x[c2v] = mesh.geometry.dofmaps[0][: len(c2v)]
    x = mesh.geometry.x[:, :2]
    h = float(comm.allreduce(float(np.max(np.linalg.norm(
        vertices - np.roll(vertices, 1, axis=1), axis=2))) if num_cells else 0.0, MPI.MAX))
    tol = cut.tolerance if cut is not None else GEOMETRIC_TOLERANCE * h
    eps = _ON_FACET * tol
    pieces = _Pieces(vertices, cut)
    split = pieces.split
    global_cells = cell_map.local_to_global(np.arange(num_cells, dtype=np.int32))
    gid = 2 * global_cells[pieces.cell].astype(np.int64) + pieces.slot
    tip_edges = cut.tip_edges if cut is not None else np.zeros((0, 2, 2))

    # Edges of the local graph, and the pieces on facets that another rank completes.
    offsets = f2c.offsets
    counts = np.diff(offsets)[:num_facets]
    two = np.nonzero(counts == 2)[0]
    c0, c1 = f2c.array[offsets[two]], f2c.array[offsets[two] + 1]
    plain = ~split[c0] & ~split[c1]
    rows, cols, pooled, pooled_pieces = [c0[plain]], [c1[plain]], [], []
    facet_exterior = np.zeros(num_facets, dtype=bool)
    facet_exterior[c2f[exterior]] = True
    single = np.nonzero((counts == 1) & ~facet_exterior)[0]
    global_facets = facet_map.local_to_global(np.arange(num_facets, dtype=np.int32))
    for f in np.concatenate([two[~plain], single]):
        a, b = sorted(x[v2x[f2v[f]]], key=tuple)
        length = float(np.linalg.norm(b - a))
        tip = any(min(np.max(np.abs(e - [a, b])), np.max(np.abs(e[::-1] - [a, b]))) <= tol
                  for e in tip_edges)
        touching = []
        for cell in f2c.links(f):
            for k, triangles in pieces.of(cell):
                found = _intervals(triangles, a, b, eps)
                if found:  # in length along the facet from its lexicographically first end
                    touching.append((int(cell), k, (int(gid[k]), int(pieces.side[k]),
                                                    bool(pieces.whole[k]),
                                                    [(t0 * length, t1 * length)
                                                     for t0, t1 in found])))
        if counts[f] == 1:
            pooled.extend((int(global_facets[f]), tip, entry) for _, _, entry in touching)
            pooled_pieces.extend(k for _, k, _ in touching)
            continue
        for cell, k, entry in touching:
            for other, m, entry_other in touching:
                if other != cell and k < m and _joined(entry, entry_other, tip, eps):
                    rows.append([k])
                    cols.append([m])
    rows, cols = np.concatenate(rows).astype(np.int64), np.concatenate(cols).astype(np.int64)
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(pieces.count, pieces.count))
    _, local_label = connected_components(graph, directed=False)
    representative = np.full(local_label.max() + 1 if pieces.count else 0,
                             np.iinfo(np.int64).max)
    np.minimum.at(representative, local_label, gid)
    piece_rep = representative[local_label]

    # Across ranks: the pieces of ghost cells and of owned cells that are ghosts elsewhere.
    marker = dolfinx.la.vector(cell_map, 1)
    marker.array[:] = 0.0
    marker.array[num_owned:] = 1.0
    marker.scatter_reverse(dolfinx.la.InsertMode.add)
    shared = np.ones(num_cells, dtype=bool)
    shared[:num_owned] = marker.array[:num_owned] > 0.5
    boundary = np.union1d(np.nonzero(shared[pieces.cell])[0],
                          np.asarray(pooled_pieces, dtype=np.int64))
    links = [np.stack([gid[boundary], piece_rep[boundary]], axis=1)]
    by_facet: dict[int, list] = {}
    for entries in comm.allgather(pooled):
        for facet, tip, entry in entries:
            by_facet.setdefault(facet, []).append((tip, entry))
    for entries in by_facet.values():
        for i, (tip, entry) in enumerate(entries):
            for _, other in entries[i + 1:]:
                if entry[0] // 2 != other[0] // 2 and _joined(entry, other, tip, eps):
                    links.append(np.array([[entry[0], other[0]]], dtype=np.int64))
    links = np.concatenate(comm.allgather(np.concatenate(links).reshape(-1, 2)))
    label = _global_labels(piece_rep, links)
    part_ids = np.unique(np.concatenate(comm.allgather(np.unique(label))))
    part = np.searchsorted(part_ids, label)
    num_parts = len(part_ids)
    cell_parts = np.full((num_cells, 2), -1, dtype=np.int64)
    cell_parts[pieces.cell, pieces.slot] = part

    # Areas, centroids and bounding cracks of the parts, from the owned cells.
    moments = np.zeros((num_parts, 3))
    whole = np.nonzero(~split[:num_owned])[0]
    tri = vertices[whole]
    area = 0.5 * np.abs(_cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
    np.add.at(moments, part[whole], np.column_stack([area, area[:, None] * tri.mean(axis=1)]))
    num_cracks = len(cut.cracks) if cut is not None else 0
    bounded = np.zeros((num_parts, max(num_cracks, 1)), dtype=np.int32)
    if cut is not None and len(cut.sub_cell):
        owned = cut.sub_cell < num_owned
        tri, cells, sides = cut.sub_triangles[owned], cut.sub_cell[owned], cut.sub_side[owned]
        area = 0.5 * np.abs(_cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]))
        of = part[pieces.index[cells, sides]]
        np.add.at(moments, of, np.column_stack([area, area[:, None] * tri.mean(axis=1)]))
        bounded[of, cut.cell_crack[cells]] = 1
    comm.Allreduce(MPI.IN_PLACE, moments, op=MPI.SUM)
    comm.Allreduce(MPI.IN_PLACE, bounded, op=MPI.MAX)
    area = moments[:, 0]
    return BodyParts(cell_parts=cell_parts, num_parts=num_parts, area=area,
                     centroid=moments[:, 1:] / np.where(area > 0, area, 1.0)[:, None],
                     cracks=bounded[:, :num_cracks].astype(bool))


def _global_labels(piece_rep: np.ndarray, links: np.ndarray) -> np.ndarray:
    """The smallest gid of each piece's component over all ranks (the same on every rank)."""
    if len(links) == 0:
        return piece_rep
    nodes, inverse = np.unique(links.ravel(), return_inverse=True)
    inverse = inverse.reshape(-1, 2)
    graph = coo_matrix((np.ones(len(inverse)), (inverse[:, 0], inverse[:, 1])),
                       shape=(len(nodes), len(nodes)))
    _, component = connected_components(graph, directed=False)
    smallest = np.full(component.max() + 1, np.iinfo(np.int64).max)
    np.minimum.at(smallest, component, nodes)
    position = np.searchsorted(nodes, piece_rep)
    known = (position < len(nodes)) & (nodes[np.minimum(position, len(nodes) - 1)] == piece_rep)
    label = piece_rep.copy()
    label[known] = smallest[component[position[known]]]
    return label


def _part_rows(mesh, parts: BodyParts, cut: CutData | None, supports) -> np.ndarray:
    """Σ r rᵀ (num_parts, 3, 3) of each part over the rows r of its held points, summed over ranks.

    A point held in component 0 gives r = (1, 0, −y), in component 1 r = (0, 1, x): the
    displacement of the rigid motion (u_x, u_y, rotation) there (coordinates relative to the
    mesh's centre, over its size). A point holds the pieces whose closure holds it.
    """
    comm = mesh.comm
    vertices = _cell_vertices(mesh)
    x = mesh.geometry.x[:, :2]
    lo = x.min(axis=0) if len(x) else np.full(2, np.inf)
    hi = x.max(axis=0) if len(x) else np.full(2, -np.inf)
    comm.Allreduce(MPI.IN_PLACE, lo, op=MPI.MIN)
    comm.Allreduce(MPI.IN_PLACE, hi, op=MPI.MAX)
    centre, size = 0.5 * (lo + hi), float(np.linalg.norm(hi - lo))
    tol = cut.tolerance if cut is not None else GEOMETRIC_TOLERANCE * size
    pieces = _Pieces(vertices, cut)
    num_cells = len(vertices)
    # candidate cells of a point: those whose centroid is within their largest size of it
    centroids = vertices.mean(axis=1)
    reach = float(np.max(np.linalg.norm(vertices - centroids[:, None], axis=2))) + 2 * tol \
        if num_cells else 0.0
    tree = cKDTree(centroids) if num_cells else None
    gram = np.zeros((parts.num_parts, 3, 3))
    for component, points in supports:
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        if not len(points) or tree is None:
            continue
        for point, near in zip(points, tree.query_ball_point(points, reach), strict=True):
            held = set()
            for cell in near:
                for k, triangles in pieces.of(cell):
                    if any(_inside(t, point, tol) for t in triangles):
                        held.add(int(parts.cell_parts[pieces.cell[k], pieces.slot[k]]))
            r = (np.array([1.0, 0.0, -(point[1] - centre[1]) / size]) if component == 0 else
                 np.array([0.0, 1.0, (point[0] - centre[0]) / size]))
            for p in held:
                gram[p] += np.outer(r, r)
    comm.Allreduce(MPI.IN_PLACE, gram, op=MPI.SUM)
    return gram


def _free_motions(gram: np.ndarray) -> np.ndarray:
    """How many rigid motions each Σ r rᵀ leaves free (3 − its numerical rank)."""
    eigenvalues = np.linalg.eigvalsh(gram)
    largest = eigenvalues.max(axis=1, keepdims=True)
    return 3 - np.sum(eigenvalues > _RANK * np.maximum(largest, 1e-300), axis=1) \
        * (largest[:, 0] > 0)


def unsupported_parts(mesh, cut: CutData, supports: Sequence) -> list[UnsupportedPart]:
    """The parts of the cracked body that keep a rigid motion the uncracked body did not.

    Collective; the same list on every rank.

    Args:
        mesh: the mesh.
        cut: the cracks' cut.
        supports: ``(component, points)`` pairs: the points (k, 2) of this rank where that
            component (0: x, 1: y) of the displacement is held on every face through them.
    """
    supports = list(supports)
    parts = connected_parts(mesh, cut)
    whole = connected_parts(mesh, None)
    free = _free_motions(_part_rows(mesh, parts, cut, supports))
    free_whole = _free_motions(_part_rows(mesh, whole, None, supports))
    # The uncracked part each part belongs to (every part holds at least one whole cell side).
    owner = np.full(parts.num_parts, -1, dtype=np.int64)
    for slot in (0, 1):
        used = parts.cell_parts[:, slot] >= 0
        np.maximum.at(owner, parts.cell_parts[used, slot], whole.cell_parts[used, 0])
    mesh.comm.Allreduce(MPI.IN_PLACE, owner, op=MPI.MAX)
    names = [crack.name for crack in cut.cracks]
    return [UnsupportedPart(part=p, area=float(parts.area[p]),
                            centroid=tuple(float(c) for c in parts.centroid[p]),
                            cracks=tuple(n for n, bounds in zip(names, parts.cracks[p],
                                                                 strict=True) if bounds),
                            free=int(free[p]), free_before=int(free_whole[owner[p]]))
            for p in range(parts.num_parts) if free[p] > free_whole[owner[p]]]


def check_supports(mesh, cut: CutData, supports: Sequence) -> None:
    """Refuse cracks that cut off a part the displacement constraints do not hold.

    Collective (:func:`unsupported_parts`).

    Raises:
        ValueError: on every rank, naming the cracks around the first such part, where it is
            and how large.
    """
    found = unsupported_parts(mesh, cut, supports)
    if not found:
        return
    # the largest part first (the numbering of the parts depends on the partition)
    part = min(found, key=lambda p: (-round(p.area, 10), *(round(c, 8) for c in p.centroid)))
    names = " and ".join(f"'{name}'" for name in part.cracks) or "(none)"
    raise ValueError(
        f"crack {names} cuts off a part of the body (area {part.area:.4g}, centroid "
        f"({part.centroid[0]:.4g}, {part.centroid[1]:.4g})) that no displacement constraint "
        f"holds: {part.free} rigid motion(s) free there, {part.free_before} on the uncracked "
        "body; hold that part (a point or facet constraint on it), or change the crack so that "
        "it does not separate it" + (f" ({len(found)} such parts)" if len(found) > 1 else ""))


def check_boundary_cracks(mesh, cut: CutData) -> None:
    """Refuse cracks that run along the boundary of the mesh (they separate nothing there).

    Collective.

    Raises:
        ValueError: on every rank, naming the crack and where it runs along the boundary.
    """
    num_owned = mesh.topology.index_map(2).size_local
    along = cut.along_boundary[:num_owned] if len(cut.along_boundary) else np.zeros(0, int)
    cells = np.nonzero(along >= 0)[0]
    centroids = mesh.geometry.x[mesh.geometry.dofmaps[0][cells], :2].mean(axis=1)
    # the same cell named on every rank, whatever the partition: the least (crack, x, y)
    local = min(((int(along[c]), *map(float, x)) for c, x in zip(cells, centroids, strict=True)),
                default=None)
    found = [entry for entry in mesh.comm.allgather(local) if entry is not None]
    if found:
        crack, x, y = min(found)
        raise ValueError(
            f"crack '{cut.cracks[crack].name}' runs along the boundary of the mesh (beside the "
            f"cell at ({x:.6g}, {y:.6g})): a crack on the boundary separates nothing; end it "
            "where it meets the boundary, or move it into the body")


def held_points(V, constraints) -> list[tuple[int, np.ndarray]]:
    """The points where displacement constraints hold their component: their dofs' nodes.

    Args:
        V: the displacement's (collapsed, vector Lagrange) function space.
        constraints: objects with ``component``, ``dim`` and ``entities`` (e.g.
            :class:`~dolfinx_xfem.swelling.DisplacementConstraint`): that component is held on
            the dofs of these mesh entities of that dimension.

    Returns:
        ``(component, points (k, 2))`` per constraint, for :func:`check_supports`.
    """
    mesh = V.mesh
    bs = V.dofmap.index_map_bs
    x = V.tabulate_dof_coordinates()[:, :2]
    held = []
    for c in constraints:
        mesh.topology.create_connectivity(c.dim, mesh.topology.dim)
        dofs = dolfinx.fem.locate_dofs_topological(V.sub(c.component), c.dim,
                                                   np.asarray(c.entities, dtype=np.int32))
        held.append((int(c.component), x[dofs // bs]))
    return held


def check_cut(mesh, cut: CutData, supports: Sequence) -> None:
    """:func:`check_boundary_cracks` and :func:`check_supports`: the cut is fit to solve on.

    Collective.

    Raises:
        ValueError: on every rank, for a crack along the boundary or a part without support.
    """
    check_boundary_cracks(mesh, cut)
    check_supports(mesh, cut, supports)
