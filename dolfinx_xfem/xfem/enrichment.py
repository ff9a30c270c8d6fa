"""Which nodes are enriched, which cells need cut-cell integration, and what each piece sees.

Rules (per enriched field, docs/design.md "Enrichment that keeps the space fixed"):

* H(x_i) of a node is 1 on Ω⁺ and for nodes within the tolerance of the crack, else 0;
* a node is enriched if it belongs to a cell that the crack goes through (split, or along one
  of its edges), its enrichment φ_i (H − H(x_i)) is not zero everywhere in its support, and it
  does not lie on an element edge that holds a crack tip (so the jump closes there);
* a cell needs cut-cell integration (an *XFEM cell*) if the enrichment of one of its enriched
  nodes is not zero in it: it is split, or it lies on the other side than that node. Its pieces
  are the sub-triangles of a split cell, or the whole cell with its side.

Decisions on shared nodes are reduced over MPI ranks, so every rank agrees.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.cut import CutData
from dolfinx_xfem.xfem.parallel import any_rank, collective_errors
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace, node_dofs

import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["Enrichment", "reference_coordinates", "zero_condition"]


def reference_coordinates(cell_vertices: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Points (…, 2) in the reference coordinates of an affine triangle (dolfinx vertex order)."""
    x0 = cell_vertices[0]
    J = np.array([cell_vertices[1] - x0, cell_vertices[2] - x0]).T
    return (points - x0) @ np.linalg.inv(J).T


class Enrichment:
    """The enrichment of an :class:`EnrichedFunctionSpace` by the cracks of a :class:`CutData`.

    Attributes:
        xfem_cells: owned cells that need cut-cell integration.
        pieces: per XFEM cell, a list of (triangle (3, 2) counter-clockwise, Heaviside side).
        reference_pieces: the same triangles in the parent cell's reference coordinates.
        shifts: per XFEM cell, per piece, per enriched field: (H_piece − H(x_i)) for the
            cell's nodes in element order, 0 for nodes that are not enriched.
        active: per enriched field, a bool array over the field's local nodes.
        crack_field_active: per crack field, a bool array over its local nodes: those on the
            cells that hold crack segments.
        node_side: per enriched field, H(x_i) of the field's local nodes (0 or 1).
        bcs: Dirichlet conditions fixing to zero the enriched unknowns of the other nodes, and
            the crack fields' unknowns away from the cracks.
        interface_cells: owned cells that integrate a crack segment, with
        interface_crack: the index of the segment's crack in ``cut.cracks``, and
        interface_pieces, interface_reference, interface_shifts: the segment's two pieces,
            '+' then '−' (see :meth:`_build_interface`), laid out like ``pieces``.
    """

    def __init__(self, space: EnrichedFunctionSpace, cut: CutData):
        with dolfinx.common.Timer("~XFEM: enrichment"):
            self._build(space, cut)

    def _build(self, space: EnrichedFunctionSpace, cut: CutData) -> None:
        self.space, self.cut = space, cut
        W = space.function_space
        mesh = W.mesh
        num_owned = mesh.topology.index_map(2).size_local
        num_cells = num_owned + mesh.topology.index_map(2).num_ghosts
        split = np.zeros(num_cells, dtype=bool)
        split[cut.sub_cell] = True
        side = cut.cell_side
        crack_cells = cut.crack_cells
        self.active, self.node_side, self._dofmaps, self.bcs = [], [], [], []
        self.crack_field_active = []
        nonzero_cells = np.zeros(num_cells, dtype=bool)
        nonzero_by_field, node_crack = [], []
        for field in space.enriched:
            V, _ = space.collapsed(field)
            dofmap = V.dofmap.list[:num_cells]
            x = V.tabulate_dof_coordinates()[:, :2]
            H, crack_of = self._node_heaviside(cut, x)
            candidate = np.zeros(len(x), dtype=bool)
            candidate[dofmap[crack_cells].ravel()] = True
            candidate &= ~self._on_tip_edges(cut, x)
            # Enrichment of node i is non-zero in cell c if c is split or on the other side.
            nonzero = split[:, None] | (side[:, None] != H[dofmap])
            supported = np.zeros(len(x), dtype=bool)
            np.logical_or.at(supported, dofmap[nonzero], True)
            # The rule is (candidate on some rank) and (supported on some rank).
            active = (any_rank(V.dofmap.index_map, candidate)
                      & any_rank(V.dofmap.index_map, supported))
            self.active.append(active)
            self.node_side.append(H)
            self._dofmaps.append(dofmap)
            nonzero_cells |= np.any(nonzero & active[dofmap], axis=1)
            nonzero_by_field.append(nonzero)
            node_crack.append(crack_of)
            self.bcs.append(zero_condition(space, space.enriched_subspace(field), ~active))
        for field in space.crack_fields:
            # A crack field lives on the nodes of the cells that hold crack segments.
            V, _ = space.collapsed(field)
            on_crack = np.zeros(V.dofmap.index_map.size_local + V.dofmap.index_map.num_ghosts,
                                dtype=bool)
            on_crack[V.dofmap.list[cut.segment_cell].ravel()] = True
            on_crack = any_rank(V.dofmap.index_map, on_crack)
            self.crack_field_active.append(on_crack)
            self.bcs.append(zero_condition(space, field, ~on_crack))
        self.xfem_cells = np.nonzero(nonzero_cells[:num_owned])[0].astype(np.int32)
        self.xfem_cell_marker = nonzero_cells  # owned and ghost cells
        # Local refusals (cracks too close): agreed over the ranks, raised on every one.
        with collective_errors(mesh.comm):
            self._check_separation(np.nonzero(nonzero_cells)[0], nonzero_by_field, node_crack)
            self._build_pieces(mesh, split)
            self._build_interface(mesh)

    @staticmethod
    def _node_heaviside(cut: CutData, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """H(x_i) w.r.t. the nearest crack (1 on Ω⁺ or within the tolerance), and that crack."""
        best = np.full(len(x), np.inf)
        H = np.zeros(len(x), dtype=np.int8)
        crack_of = np.zeros(len(x), dtype=np.int32)
        for c, crack in enumerate(cut.cracks):
            d = crack.signed_distance(x)
            closer = np.abs(d) < best
            best[closer] = np.abs(d[closer])
            H[closer] = (d[closer] >= -cut.tolerance).astype(np.int8)
            crack_of[closer] = c
        return H, crack_of

    def _check_separation(self, cells: np.ndarray, nonzero_by_field, node_crack) -> None:
        """Each XFEM cell must see one crack only: enriched supports of cracks do not overlap."""
        cut = self.cut
        for nonzero, dofmap, active, crack_of in zip(nonzero_by_field, self._dofmaps,
                                                     self.active, node_crack, strict=True):
            seen = np.where(nonzero[cells] & active[dofmap[cells]], crack_of[dofmap[cells]],
                            cut.cell_crack[cells, None])
            bad = np.nonzero(np.any(seen != cut.cell_crack[cells, None], axis=1))[0]
            if bad.size:
                cell = cells[bad[0]]
                pair = sorted({int(cut.cell_crack[cell]), *seen[bad[0]].tolist()})
                names = " and ".join(f"'{cut.cracks[c].name}'" for c in pair)
                x, y = self.space.function_space.mesh.geometry.x[
                    self.space.function_space.mesh.geometry.dofmaps[0][cell], :2].mean(axis=0)
                raise ValueError(f"the enriched zones of cracks {names} overlap (at "
                                 f"({x:.6g}, {y:.6g})); cracks must be at least two elements "
                                 "apart")

    @staticmethod
    def _on_tip_edges(cut: CutData, x: np.ndarray) -> np.ndarray:
        on = np.zeros(len(x), dtype=bool)
        for a, b in cut.tip_edges:
            e = b - a
            s = np.clip((x - a) @ e / max(e @ e, 1e-300), 0.0, 1.0)
            on |= np.linalg.norm(a + s[:, None] * e - x, axis=1) <= cut.tolerance
        return on

    def _build_pieces(self, mesh, split: np.ndarray) -> None:
        cut = self.cut
        geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
        by_cell: dict[int, list] = {}
        for tri, cell, s in zip(cut.sub_triangles, cut.sub_cell, cut.sub_side, strict=True):
            by_cell.setdefault(int(cell), []).append((tri, int(s)))
        self.pieces, self.reference_pieces, self.shifts = [], [], []
        for cell in self.xfem_cells:
            x = geometry[cell]
            if split[cell]:
                pieces = by_cell[int(cell)]
            else:
                tri = x.copy()
                if (tri[1, 0] - tri[0, 0]) * (tri[2, 1] - tri[0, 1]) < (
                        tri[1, 1] - tri[0, 1]) * (tri[2, 0] - tri[0, 0]):
                    tri = tri[[0, 2, 1]]
                pieces = [(tri, int(cut.cell_side[cell]))]
            self.pieces.append(pieces)
            self.reference_pieces.append([reference_coordinates(x, tri) for tri, _ in pieces])
            self.shifts.append([self._piece_shifts(cell, s) for _, s in pieces])

    def _build_interface(self, mesh) -> None:
        """Two pieces per owned crack segment, for crack integrals.

        Both pieces are triangles whose facet 0 is the segment, parametrised the same way
        (from its first to its second end), so that their facet quadrature points coincide:
        the '+' piece lies on Ω⁺ (H = 1) and the '−' piece on Ω⁻, each equilateral, so that
        the outward normal of the '−' piece is the crack normal N (towards Ω⁺). Their shifts
        give each face's total field, as for the pieces of a cut cell.
        """
        cut = self.cut
        num_owned = mesh.topology.index_map(2).size_local
        geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
        owned = cut.segment_cell < num_owned
        self.interface_cells = cut.segment_cell[owned].astype(np.int32)
        self.interface_crack = cut.segment_crack[owned].astype(np.int32)
        if len(np.unique(self.interface_cells)) != len(self.interface_cells):
            raise RuntimeError("a cell holds more than one crack segment")
        self.interface_pieces, self.interface_reference, self.interface_shifts = [], [], []
        for (p, q), cell in zip(cut.segments[owned], self.interface_cells, strict=True):
            t = q - p
            apex = 0.5 * np.sqrt(3.0) * np.array([-t[1], t[0]])  # towards Ω⁺
            mid = 0.5 * (p + q)
            pieces = [(np.array([mid + apex, p, q]), 1), (np.array([mid - apex, p, q]), 0)]
            x = geometry[cell]
            self.interface_pieces.append(pieces)
            self.interface_reference.append([reference_coordinates(x, tri) for tri, _ in pieces])
            self.interface_shifts.append([self._piece_shifts(cell, side) for _, side in pieces])

    def _piece_shifts(self, cell: int, side: int) -> list[np.ndarray]:
        """Per enriched field, H_piece − H(x_i) of the cell's nodes (0 where not enriched)."""
        return [np.where(active[dofmap[cell]], side - H[dofmap[cell]], 0).astype(np.float64)
                for active, H, dofmap in zip(self.active, self.node_side, self._dofmaps,
                                             strict=True)]

    def mouth_dofs(self, field: int, boundary_facets: np.ndarray | None = None) -> np.ndarray:
        """Dofs of sub-space ``field`` on the boundary facets where a crack meets the boundary.

        A crack with a mouth on the outer surface is open to the bath there: hold its crack
        field (μ_d) at the bath value on these dofs (docs/model.md, "Crack laws").

        Args:
            field: the sub-space.
            boundary_facets: consider only these exterior facets (local indices), e.g. those
                in contact with the bath; a crack that ends on another wall is sealed there.
        """
        W = self.space.function_space
        mesh = W.mesh
        mesh.topology.create_connectivity(1, 2)
        mesh.topology.create_connectivity(1, 0)
        facets = dolfinx.mesh.exterior_facet_indices(mesh.topology)
        if boundary_facets is not None:
            facets = np.intersect1d(facets, np.asarray(boundary_facets, dtype=np.int32))
        f2v = mesh.topology.connectivity(1, 0)
        vertex_x = mesh.geometry.x[:, :2]
        c2g = mesh.geometry.dofmaps[0]
        mesh.topology.create_connectivity(2, 0)
        c2v = mesh.topology.connectivity(2, 0)
        v2g = np.empty(mesh.topology.index_map(0).size_local
                       + mesh.topology.index_map(0).num_ghosts, dtype=np.int64)
        # Affine triangles: a cell's vertices and geometry nodes come in the same order.
        v2g[c2v.array.reshape(-1, 3)] = c2g[: len(c2v.array) // 3]
        ends = self.cut.segments.reshape(-1, 2)
        tol = self.cut.tolerance
        mouths = []
        for f in facets:
            a, b = vertex_x[v2g[f2v.links(f)]]
            e = b - a
            s = np.clip((ends - a) @ e / (e @ e), 0.0, 1.0)
            if np.any(np.linalg.norm(a + s[:, None] * e - ends, axis=1) <= tol):
                mouths.append(f)
        return fem.locate_dofs_topological(W.sub(field), 1, np.array(mouths, dtype=np.int32))

    @property
    def num_enriched_nodes(self) -> list[int]:
        """Local (owned and ghost) enriched nodes per enriched field."""
        return [int(a.sum()) for a in self.active]


def zero_condition(space: EnrichedFunctionSpace, subspace: int, nodes: np.ndarray):
    """A Dirichlet condition holding sub-space ``subspace`` at 0 on ``nodes`` (a node marker)."""
    W = space.function_space
    V, to_parent = space.collapsed(subspace)
    collapsed = node_dofs(V, np.nonzero(nodes)[0]).astype(np.int32)
    zero = fem.Function(V)
    return fem.dirichletbc(zero, [to_parent[collapsed], collapsed], W.sub(subspace))
