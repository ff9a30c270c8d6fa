"""Checkpoints in HDF5 that do not depend on the partition: restart on any number of ranks.

What a restart needs of a dolfinx state is stored by the mesh's *original* cell index (the
index of the cell in the mesh's input, the same whatever the number of ranks), as
adios4dolfinx does:

* the mesh as the coordinates of every cell's vertices (``/mesh/cell_coordinates``), so that a
  restart can check that it rebuilt the same mesh;
* a Function (or any array of a space's local dofs) as the values of every cell's dofs, in
  the order of the cell's dof list (``/functions/<name>``); reading gives every local cell
  (owned and ghost) its row, so every dof is set. Elements that need dof transformations
  (e.g. Nédélec) are refused: their cell values depend on the cell's orientation;
* the cracks' polylines (``/cracks/<k>``) and histories on the crack segments
  (``/histories/<name>``, by the original index of the cell that integrates each segment);
* per-cell values (``/cells/<name>``, e.g. a marker of cells), by original cell index;
* small metadata (times, counters, lists) as JSON (attribute ``state`` of the root).

The file is written on rank 0 (h5py, serial HDF5) from data gathered there, to a temporary
name first and then renamed, so a run killed while writing keeps its previous checkpoint.
"""

from __future__ import annotations

from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.parallel import collective_errors
from dolfinx_xfem.xfem.spaces import node_dofs

import json
import os
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np
from mpi4py import MPI

__all__ = ["Checkpoint", "CheckpointError", "write_checkpoint"]

FORMAT_VERSION = 1


class CheckpointError(ValueError):
    """A checkpoint that does not fit: another mesh, space or crack state, or a broken file."""


def _owned_cells(mesh) -> np.ndarray:
    return np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)


def _local_cells(mesh) -> np.ndarray:
    imap = mesh.topology.index_map(2)
    return np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)


def _check_orientation_free(V) -> None:
    """Refuse elements whose cell-local dof order depends on the cell's orientation."""
    element = V.element
    if element.needs_dof_transformations:
        raise CheckpointError(f"checkpoints store dofs cell by cell; the element "
                              f"{element.signature} needs dof transformations")


def _gather_rows(comm, keys: np.ndarray, rows: np.ndarray, num_rows: int):
    """Rows of the ranks, placed at their keys, on rank 0 (None elsewhere)."""
    gathered = comm.gather((keys, rows), root=0)
    if comm.rank != 0:
        return None
    width = rows.shape[1:]
    table = np.full((num_rows, *width), np.nan)
    for k, r in gathered:
        table[k] = r
    return table


def _mesh_cell_coordinates(mesh) -> np.ndarray:
    cells = _owned_cells(mesh)
    dofs = mesh.geometry.dofmaps[0][cells]
    return mesh.geometry.x[dofs][:, :, :2]


def write_checkpoint(path: str | pathlib.Path, mesh, *,
                     functions: Mapping[str, tuple[object, np.ndarray]] | None = None,
                     cracks: Sequence[Crack] = (), histories: Mapping[str, object] | None = None,
                     cells: Mapping[str, np.ndarray] | None = None,
                     state: Mapping | None = None) -> pathlib.Path:
    """Write a checkpoint (collective); an I/O error on rank 0 is raised on every rank.

    Args:
        path: the HDF5 file; it is replaced only once the new one is complete.
        mesh: the mesh the data lives on.
        functions: name → (function space, array of its local dofs, ghosts up to date), e.g.
            ``{"state": (w.function_space, w.x.array)}``.
        cracks: the cracks.
        histories: name → :class:`~dolfinx_xfem.xfem.history.InterfaceHistory`.
        cells: name → an array over the local cells (owned first, then ghosts; only the
            owned rows are written), e.g. a marker; stored as float64.
        state: JSON-serialisable metadata.

    Returns:
        The path written.
    """
    import h5py

    path = pathlib.Path(path)
    comm = mesh.comm
    num_cells = mesh.topology.index_map(2).size_global
    owned = _owned_cells(mesh)
    original = np.asarray(mesh.topology.original_cell_index)[owned]
    data = {"mesh/cell_coordinates": _gather_rows(comm, original, _mesh_cell_coordinates(mesh),
                                                  num_cells)}
    signatures = {}
    for name, (V, values) in (functions or {}).items():
        _check_orientation_free(V)
        rows = np.asarray(values)[node_dofs(V, V.dofmap.list[owned])]
        data[f"functions/{name}"] = _gather_rows(comm, original, rows, num_cells)
        signatures[name] = V.element.signature
    for name, history in (histories or {}).items():
        where = np.asarray(mesh.topology.original_cell_index)[history.enrichment.interface_cells]
        data[f"histories/{name}/values"] = _gather_rows(comm, where, history.values, num_cells)
        data[f"histories/{name}/segments"] = _gather_rows(comm, where, history.segments,
                                                          num_cells)
    for name, values in (cells or {}).items():
        rows = np.asarray(values, dtype=np.float64)[owned]
        data[f"cells/{name}"] = _gather_rows(comm, original, rows, num_cells)
    with collective_errors(comm):
        if comm.rank == 0:
            path.parent.mkdir(parents=True, exist_ok=True)
            temporary = path.with_name(path.name + ".tmp")
            with h5py.File(temporary, "w") as f:
                f.attrs["format_version"] = FORMAT_VERSION
                f.attrs["state"] = json.dumps(dict(state or {}))
                f.attrs["signatures"] = json.dumps(signatures)
                f.attrs["num_cells"] = num_cells
                for key, table in data.items():
                    f.create_dataset(key, data=table)
                for k, crack in enumerate(cracks):
                    d = f.create_dataset(f"cracks/{k}", data=crack.points)
                    d.attrs["name"], d.attrs["tag"] = crack.name, int(crack.tag)
            os.replace(temporary, path)
    return path


class Checkpoint:
    """A checkpoint opened for reading (collective): rank 0 reads, every rank gets its part.

    Raises:
        CheckpointError: if the file is not a checkpoint of this format.
    """

    def __init__(self, path: str | pathlib.Path, comm):
        self.path, self.comm = pathlib.Path(path), comm
        header = None
        with collective_errors(comm):
            if comm.rank == 0:
                header = self._read_header()
        self.state, self._signatures, crack_data, self.num_cells, cell_data = comm.bcast(
            header, root=0)
        self.cracks = [Crack(points, name=name, tag=tag) for points, name, tag in crack_data]
        """The cracks, as written."""
        self.cell_data: list[str] = cell_data
        """The names of the per-cell values written (``/cells/<name>``)."""

    def _read_header(self):
        import h5py

        try:
            with h5py.File(self.path, "r") as f:
                if f.attrs.get("format_version") != FORMAT_VERSION:
                    raise CheckpointError(f"{self.path}: not a dolfinx_xfem checkpoint of "
                                          f"format {FORMAT_VERSION}")
                state = json.loads(f.attrs["state"])
                signatures = json.loads(f.attrs["signatures"])
                num_cells = int(f.attrs["num_cells"])
                group = f.get("cracks", {})
                cracks = [(group[k][()], str(group[k].attrs["name"]), int(group[k].attrs["tag"]))
                          for k in sorted(group, key=int)]
                cell_data = sorted(f.get("cells", {}))
        except OSError as err:
            raise CheckpointError(f"{self.path}: cannot read the checkpoint ({err})") from err
        return state, signatures, cracks, num_cells, cell_data

    def _rows(self, key: str, keys: np.ndarray):
        """The rows of dataset ``key`` at ``keys`` on every rank (collective)."""
        import h5py

        requests = self.comm.gather(keys, root=0)
        answers = None
        with collective_errors(self.comm):
            if self.comm.rank == 0:
                with h5py.File(self.path, "r") as f:
                    if key not in f:
                        raise CheckpointError(f"{self.path}: the checkpoint has no {key}")
                    table = f[key][()]
                if any(len(k) and (k.max() >= len(table) or k.min() < 0) for k in requests):
                    raise CheckpointError(f"{self.path} was written on another mesh (fewer "
                                          "cells): restart with the study that wrote it")
                answers = [table[k] for k in requests]
        return self.comm.scatter(answers, root=0)

    def check_mesh(self, mesh, tolerance: float = 1e-12) -> None:
        """Raise CheckpointError unless ``mesh`` is the mesh written (same cells, same places)."""
        if mesh.topology.index_map(2).size_global != self.num_cells:
            raise CheckpointError(
                f"{self.path} was written on another mesh ({self.num_cells} cells, this one has "
                f"{mesh.topology.index_map(2).size_global}): restart with the study that wrote "
                "it")
        owned = _owned_cells(mesh)
        original = np.asarray(mesh.topology.original_cell_index)[owned]
        stored = self._rows("mesh/cell_coordinates", original)
        x = _mesh_cell_coordinates(mesh)
        scale = float(np.max(np.abs(x))) if x.size else 1.0
        same = stored.shape == x.shape and bool(np.all(np.abs(stored - x) <= tolerance * scale))
        if not self.comm.allreduce(same, op=MPI.LAND):
            raise CheckpointError(f"{self.path} was written on another mesh (its cells' vertices "
                                  "differ): restart with the study that wrote it")

    def read_array(self, name: str, V, values: np.ndarray) -> None:
        """Fill ``values``, an array of V's local dofs (owned and ghost), from function ``name``.

        Raises:
            CheckpointError: if the function was written on another element.
        """
        if self._signatures.get(name) != V.element.signature:
            raise CheckpointError(f"{self.path}: function {name!r} was written on another "
                                  "element (another discretisation or crack model)")
        cells = _local_cells(V.mesh)
        original = np.asarray(V.mesh.topology.original_cell_index)[cells]
        rows = self._rows(f"functions/{name}", original)
        values[node_dofs(V, V.dofmap.list[cells])] = rows

    def read_cells(self, name: str, mesh) -> np.ndarray:
        """The per-cell values ``name`` of every local cell (owned and ghost), as float64.

        Raises:
            CheckpointError: if the checkpoint has no such values.
        """
        original = np.asarray(mesh.topology.original_cell_index)[_local_cells(mesh)]
        return self._rows(f"cells/{name}", original)

    def read_history(self, name: str, history) -> None:
        """Set an :class:`~dolfinx_xfem.xfem.history.InterfaceHistory`'s values (collective).

        Its enrichment must be the crack state written (the same segments in the same cells).
        """
        mesh = history.function.function_space.mesh
        cells = np.asarray(mesh.topology.original_cell_index)[history.enrichment.interface_cells]
        values = self._rows(f"histories/{name}/values", cells)
        segments = self._rows(f"histories/{name}/segments", cells)
        scale = float(np.max(np.abs(history.segments))) if history.segments.size else 1.0
        same = values.shape == history.values.shape and bool(
            np.all(np.abs(segments - history.segments) <= 1e-12 * scale))
        if not self.comm.allreduce(same, op=MPI.LAND):
            raise CheckpointError(f"{self.path}: the crack segments of history {name!r} differ "
                                  "from those written")
        history.values[:] = values
        history.sync()
