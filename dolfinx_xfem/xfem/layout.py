"""The unknowns of a crack state: enriched copies and crack fields only where they live.

The enriched space (:mod:`~dolfinx_xfem.xfem.spaces`) holds full-mesh copies of the enriched
fields and the crack fields, so that its dolfinx dofmap never changes; most of those dofs are
zero by construction. A :class:`CompressedLayout` numbers only the dofs that can be non-zero:

* every dof of the standard fields (not the crack fields);
* the enriched-copy and crack-field dofs of the nodes the enrichment makes active;
* optionally, every enriched-copy and crack-field dof on the nodes of *spare* cells (the cells
  around the cracks), so that later crack states within them keep the same unknowns and
  matrix; those of them that a crack state does not use are held at 0 (:meth:`held_bcs`).

Assembly stays dolfinx's, on the full space: a matrix whose local-to-global map sends the
dropped dofs to −1 (:meth:`lgmap`) ignores their entries (PETSc drops negative indices), and
vectors are gathered from the full ones (:attr:`owned_dofs`). So the system has no rows for
dofs that are zero by construction, and no lifting through them.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment, zero_condition
from dolfinx_xfem.xfem.parallel import any_rank
from dolfinx_xfem.xfem.spaces import node_dofs

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

dolfinx = import_dolfinx()

__all__ = ["CompressedLayout"]


class CompressedLayout:
    """The dofs of an enriched space that a crack state (and its spare cells) can use.

    Args:
        enrichment: the crack state.
        spare_cells: a marker over the local (owned and ghost) cells whose nodes keep all
            their enriched and crack-field dofs; None: the active dofs alone.

    Attributes:
        kept: bool over the space's local dofs (owned and ghost): the dofs this layout numbers.
        owned_dofs: the owned kept dofs (local indices of the full space), in the order of
            the compressed numbering.
        full_to_local: per local dof of the full space, its local index in the compressed
            numbering (owned first, then ghosts), −1 if dropped.
        full_to_global: per local dof of the full space, its global compressed index, −1 if
            dropped.
        index_map: the compressed numbering's IndexMap.

    Timed as ``~XFEM: compressed layout``.
    """

    def __init__(self, enrichment: Enrichment, spare_cells: np.ndarray | None = None):
        with dolfinx.common.Timer("~XFEM: compressed layout"):
            self._build(enrichment, spare_cells)

    def _build(self, enrichment: Enrichment, spare_cells: np.ndarray | None) -> None:
        space = enrichment.space
        W = space.function_space
        imap = W.dofmap.index_map
        if W.dofmap.index_map_bs != 1:
            raise NotImplementedError("CompressedLayout expects a mixed (unblocked) space")
        comm = W.mesh.comm
        num_owned = imap.size_local
        num_local = num_owned + imap.num_ghosts
        self.space = space
        kept = np.zeros(num_local, dtype=bool)
        standard = [f for f in range(space.num_fields) if f not in space.crack_fields]
        for field in standard:
            kept[space.collapsed(field)[1]] = True
        spare = np.zeros(0, np.int32) if spare_cells is None else np.nonzero(spare_cells)[0]
        for subspace, active in _sparse_subspaces(enrichment):
            V, to_parent = space.collapsed(subspace)
            nodes = active.copy()
            nodes[V.dofmap.list[spare].ravel()] = True
            kept[to_parent[node_dofs(V, np.nonzero(nodes)[0])]] = True
        kept = any_rank(imap, kept)
        self.kept = kept
        self.owned_dofs = np.nonzero(kept[:num_owned])[0].astype(np.int32)
        num_kept = len(self.owned_dofs)
        offset = comm.exscan(num_kept) or 0  # None on rank 0
        global_index = dolfinx.la.vector(imap, 1)
        global_index.array[:] = -1.0
        global_index.array[self.owned_dofs] = offset + np.arange(num_kept)
        global_index.scatter_forward()  # float64 holds these integers exactly
        self.full_to_global = np.rint(global_index.array).astype(np.int64)
        ghosts = num_owned + np.nonzero(kept[num_owned:])[0]
        self.index_map = dolfinx.common.IndexMap(
            comm, num_kept, self.full_to_global[ghosts],
            np.asarray(imap.owners[ghosts - num_owned], dtype=np.int32), 1)
        self.full_to_local = np.full(num_local, -1, dtype=np.int32)
        self.full_to_local[self.owned_dofs] = np.arange(num_kept, dtype=np.int32)
        self.full_to_local[ghosts] = num_kept + np.arange(len(ghosts), dtype=np.int32)

    @property
    def size_global(self) -> int:
        """The number of unknowns of the compressed system."""
        return self.index_map.size_global

    def lgmap(self) -> PETSc.LGMap:
        """Local dofs of the full space to global compressed indices, −1 for dropped dofs."""
        return PETSc.LGMap().create(self.full_to_global.astype(PETSc.IntType),
                                    comm=self.space.function_space.mesh.comm)

    def create_vector(self) -> PETSc.Vec:
        """A PETSc vector of the compressed unknowns (owned only, no ghosts)."""
        comm = self.space.function_space.mesh.comm
        return PETSc.Vec().createMPI((len(self.owned_dofs), PETSc.DECIDE), comm=comm)

    def serves(self, enrichment: Enrichment) -> bool:
        """Whether every dof ``enrichment`` makes active is kept here (agreed over ranks)."""
        comm = self.space.function_space.mesh.comm
        ok = True
        for subspace, active in _sparse_subspaces(enrichment):
            V, to_parent = self.space.collapsed(subspace)
            ok &= bool(np.all(self.kept[to_parent[node_dofs(V, np.nonzero(active)[0])]]))
        return bool(comm.allreduce(ok, op=MPI.LAND))

    def held_bcs(self, enrichment: Enrichment) -> list:
        """Zero conditions on the kept dofs that ``enrichment`` does not use (spare nodes)."""
        bcs = []
        for subspace, active in _sparse_subspaces(enrichment):
            V, to_parent = self.space.collapsed(subspace)
            nodes = np.nonzero(~active)[0]
            kept = self.kept[to_parent[node_dofs(V, nodes[:, None])]]
            held = np.zeros_like(active)
            held[nodes[kept.all(axis=1)]] = True
            bcs.append(zero_condition(self.space, subspace, held))
        return bcs


def _sparse_subspaces(enrichment: Enrichment):
    """(sub-space, active nodes) of the enriched copies and the crack fields."""
    space = enrichment.space
    pairs = [(space.enriched_subspace(f), a) for f, a in zip(space.enriched, enrichment.active,
                                                              strict=True)]
    return pairs + list(zip(space.crack_fields, enrichment.crack_field_active, strict=True))

