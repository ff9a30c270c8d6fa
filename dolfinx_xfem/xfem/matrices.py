"""PETSc matrices for operators on an enriched space, without the structural zeros.

dolfinx sizes a matrix by every cell's full element: on an enriched space each cell couples all
its standard and enriched dofs, although the enriched fields vanish outside the XFEM cells and
crack fields live on the cracks. For the swelling bead with one crack that stores 4.6 times the
non-zeros that can ever be non-zero, and a direct solver factorises them all.
:func:`create_matrix` gives a matrix whose pattern holds, per cell, only what can be non-zero:

* cells away from the cracks: the standard fields (not the crack fields) with each other;
* XFEM cells (and, if asked, cells around them kept for later crack states): all the cell's
  dofs;
* the diagonal of every dof (Dirichlet rows, fixed enriched dofs).

Assembling into it needs ``MAT_IGNORE_ZERO_ENTRIES`` (set here): dolfinx inserts the whole
element matrix of a plain cell, whose enriched blocks are exact zeros.

With a :class:`~dolfinx_xfem.xfem.layout.CompressedLayout` the matrix has rows only for the
layout's unknowns: its local-to-global map sends the other dofs to −1, so dolfinx's assembly
on the full space drops their entries.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.layout import CompressedLayout
from dolfinx_xfem.xfem.parallel import collective_errors
from dolfinx_xfem.xfem.spaces import node_dofs

import numpy as np
from mpi4py import MPI
from petsc4py import PETSc

dolfinx = import_dolfinx()

__all__ = ["covers", "create_matrix", "reserve_cells"]


def _cell_dofs(space, fields, cells: np.ndarray) -> np.ndarray:
    """(cells, dofs) of the given sub-spaces, in the numbering of the enriched space."""
    blocks = []
    for field in fields:
        V, to_parent = space.collapsed(field)
        blocks.append(to_parent[node_dofs(V, V.dofmap.list[cells])])
    return np.hstack(blocks).astype(np.int32)


def create_matrix(enrichment: Enrichment, full_cells: np.ndarray | None = None,
                  layout: CompressedLayout | None = None) -> PETSc.Mat:
    """An AIJ matrix for bilinear forms on ``enrichment``'s space, with the pruned pattern.

    Args:
        enrichment: the crack state.
        full_cells: a marker over the local cells (owned and ghost) of the cells that get the
            couplings of all their dofs; it must cover the XFEM cells (the default: those
            alone). A wider set (:func:`reserve_cells`) lets the matrix serve later crack
            states whose XFEM cells it still covers, without a new matrix or a new analysis
            of its pattern by a direct solver.
        layout: number the rows and columns by this layout's unknowns (default: every dof of
            the space); its kept dofs must include those of the full cells.

    Timed as ``~XFEM: create matrix``.
    """
    with dolfinx.common.Timer("~XFEM: create matrix"):
        return _create_matrix(enrichment, full_cells, layout)


def reserve_cells(enrichment: Enrichment, layers: int = 2) -> np.ndarray:
    """The XFEM cells and ``layers`` layers of cells around them (sharing a vertex), as a marker.

    A crack that grows by an element, or a node that becomes enriched next to the cracks, stays
    within it.
    """
    mesh = enrichment.space.function_space.mesh
    mesh.topology.create_connectivity(2, 0)
    cell_vertices = mesh.topology.connectivity(2, 0).array.reshape(-1, 3)
    num_vertices = mesh.topology.index_map(0).size_local + mesh.topology.index_map(0).num_ghosts
    marker = enrichment.xfem_cell_marker[:len(cell_vertices)].copy()
    for _ in range(layers):
        touched = np.zeros(num_vertices, dtype=bool)
        touched[cell_vertices[marker].ravel()] = True
        marker = touched[cell_vertices].any(axis=1)
    return marker


def covers(full_cells: np.ndarray, enrichment: Enrichment) -> bool:
    """Whether a matrix made with ``full_cells`` serves ``enrichment`` (agreed over ranks)."""
    comm = enrichment.space.function_space.mesh.comm
    xfem = enrichment.xfem_cell_marker[:len(full_cells)]
    return bool(comm.allreduce(bool(np.all(full_cells[xfem])), op=MPI.LAND))


def _create_matrix(enrichment: Enrichment, full_cells: np.ndarray | None,
                   layout: CompressedLayout | None) -> PETSc.Mat:
    space = enrichment.space
    W = space.function_space
    mesh = W.mesh
    if W.dofmap.index_map_bs != 1:
        raise NotImplementedError("create_matrix expects a mixed (unblocked) enriched space")
    num_cells = mesh.topology.index_map(2).size_local + mesh.topology.index_map(2).num_ghosts
    xfem = enrichment.xfem_cell_marker[:num_cells]
    with collective_errors(mesh.comm):
        if not xfem[enrichment.interface_cells].all():
            raise RuntimeError("a cell that holds a crack segment is not an XFEM cell")
    if full_cells is None:
        full_cells = xfem
    elif not np.all(full_cells[xfem]):
        raise ValueError("create_matrix: full_cells must cover the XFEM cells")
    plain_cells = np.nonzero(~full_cells)[0].astype(np.int32)
    xfem_cells = np.nonzero(full_cells)[0].astype(np.int32)
    standard = [f for f in range(space.num_fields) if f not in space.crack_fields]
    imap = W.dofmap.index_map
    renumber = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
    if layout is not None:
        imap, renumber = layout.index_map, layout.full_to_local
    # Per cell its dofs in the matrix's local numbering; a layout drops the zero ones (−1).
    full_blocks = (renumber[W.dofmap.cell_dofs(cell)] for cell in xfem_cells)
    blocks = list(renumber[_cell_dofs(space, standard, plain_cells)]) + [
        dofs[dofs >= 0] for dofs in full_blocks]
    pattern = dolfinx.cpp.la.SparsityPattern(mesh.comm, [imap, imap], [1, 1])
    for dofs in blocks:
        pattern.insert(dofs, dofs)
    pattern.insert_diagonal(np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32))
    pattern.finalize()
    A = dolfinx.cpp.la.petsc.create_matrix(mesh.comm, pattern)
    # Fill the whole pattern once, so that it stays the matrix's structure: AIJ assembly drops
    # preallocated entries that were never set, and zeros are ignored from here on; a pattern
    # that changed from one Newton iteration to the next would defeat the solver's analysis.
    # One call for all owned rows (the graph lists the ghost rows after them), in global
    # column numbering.
    columns, offsets = pattern.graph
    offsets = offsets[:imap.size_local + 1]
    columns = columns[:offsets[-1]]
    global_columns = pattern.index_map(1).local_to_global(np.asarray(columns, dtype=np.int32))
    A.setValuesCSR(np.asarray(offsets, dtype=PETSc.IntType),
                   np.asarray(global_columns, dtype=PETSc.IntType),
                   np.zeros(len(columns)), addv=PETSc.InsertMode.ADD_VALUES)
    A.assemble()
    A.setOption(PETSc.Mat.Option.IGNORE_ZERO_ENTRIES, True)
    if layout is not None:
        lgmap = layout.lgmap()
        A.setLGMap(lgmap, lgmap)
    return A
