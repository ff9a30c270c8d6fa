"""The cracked solution as a person sees it: the total, discontinuous field on a split mesh.

Cells away from the cracks keep their vertices; an XFEM cell is replaced by its pieces, each
carrying the total field of its own side, û + Σ φ_i (H_piece − H(x_i)) ũ_i, so that a warped
picture shows the crack opened. Values are evaluated at the piece vertices (for P2 fields the
picture is piecewise linear on the pieces).
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment

import pathlib

import basix.ufl
import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["SplitVTXWriter", "create_split_grid", "gather_split_grid", "plot_crack_paths"]


def create_split_grid(enrichment: Enrichment, w, field: int = 0):
    """Triangles of the split mesh and the total field of ``field`` at their vertices.

    The values are those of the P1 interpolant of each side's field (the vertex values of the
    parent cell, with that side's enrichment), so that the picture is continuous wherever the
    field is, also along the edge that holds a crack tip, for P2 fields too.

    Returns:
        ``(points (n, 2), triangles (m, 3), values (n, block size))`` for this rank's owned
        cells; gather them for a picture of the whole mesh.
    """
    space = enrichment.space
    W = space.function_space
    mesh = W.mesh
    V, std_map = space.collapsed(field)
    bs = V.dofmap.index_map_bs
    num_owned = mesh.topology.index_map(2).size_local
    dofmap = V.dofmap.list[:num_owned]
    values_std = w.x.array[std_map].reshape(-1, bs)
    values_enr = None
    if field in space.enriched:
        _, enr_map = space.collapsed(space.enriched_subspace(field))
        values_enr = w.x.array[enr_map].reshape(-1, bs)
        slot = space.enriched.index(field)
    geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:num_owned, :, :2]

    plain = np.setdiff1d(np.arange(num_owned), enrichment.xfem_cells)
    points = [geometry[plain].reshape(-1, 2)]
    values = [values_std[dofmap[plain, :3]].reshape(-1, bs)]  # Lagrange: vertices come first
    for k, cell in enumerate(enrichment.xfem_cells):
        for (tri, _), X, shift in zip(enrichment.pieces[k], enrichment.reference_pieces[k],
                                      enrichment.shifts[k], strict=True):
            # P1 basis at the piece's vertices; Lagrange dofs list the cell's vertices first
            phi = np.column_stack([1.0 - X[:, 0] - X[:, 1], X[:, 0], X[:, 1]])
            vertices = dofmap[cell, :3]
            total = values_std[vertices]
            if values_enr is not None:
                total = total + shift[slot][:3, None] * values_enr[vertices]
            points.append(tri)
            values.append(phi @ total)
    points = np.concatenate(points)
    triangles = np.arange(len(points)).reshape(-1, 3)
    return points, triangles, np.concatenate(values)


def gather_split_grid(enrichment: Enrichment, w, displacement_field: int,
                      scalars: dict[str, int]):
    """A pyvista grid of the deformed split mesh with scalar fields, on rank 0 (None elsewhere).

    The points are X + u of the total displacement (field ``displacement_field``), so the
    cracks show open; ``scalars`` maps a name to a scalar field of the enriched space.
    """
    import pyvista

    comm = enrichment.space.function_space.mesh.comm
    points, triangles, u = create_split_grid(enrichment, w, displacement_field)
    values = {name: create_split_grid(enrichment, w, field)[2][:, 0]
              for name, field in scalars.items()}
    parts = comm.gather((points + u, len(triangles), values), root=0)
    if comm.rank != 0:
        return None
    x = np.concatenate([p[0] for p in parts])
    cells = np.arange(len(x)).reshape(-1, 3)
    faces = np.hstack([np.full((len(cells), 1), 3), cells]).ravel()
    grid = pyvista.PolyData(np.column_stack([x, np.zeros(len(x))]), faces)
    for name in scalars:
        grid.point_data[name] = np.concatenate([p[2][name] for p in parts])
    return grid


def plot_crack_paths(cut, filename: str | pathlib.Path, mesh=None, title: str = "crack paths"):
    """Plot the cracks (as analysed: tips on element edges) over the mesh, on rank 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    comm = mesh.comm if mesh is not None else MPI.COMM_WORLD
    edges = None
    if mesh is not None:
        num_owned = mesh.topology.index_map(2).size_local
        xy = mesh.geometry.x[mesh.geometry.dofmaps[0]][:num_owned, :, :2]
        edges = comm.gather(xy, root=0)
    if comm.rank != 0:
        return None
    fig, ax = plt.subplots(figsize=(6, 6))
    if edges is not None:
        for xy in edges:
            for tri in xy:
                ax.fill(tri[:, 0], tri[:, 1], fill=False, lw=0.2, color="0.7")
    for crack in cut.cracks:
        ax.plot(crack.points[:, 0], crack.points[:, 1], "-o", lw=2, ms=3, label=crack.name)
    ax.set_aspect("equal")
    ax.set_title(title)
    ax.legend(loc="best")
    filename = pathlib.Path(filename)
    fig.savefig(filename, dpi=130, bbox_inches="tight")
    plt.close(fig)
    return filename


class SplitVTXWriter:
    """VTX (ParaView) output of total fields on the split mesh of one crack state.

    The split mesh has three nodes per triangle (so every field is discontinuous, and open at
    the cracks); each rank keeps its own triangles. Open the file in ParaView and warp by the
    displacement to see the cracks open. A grown crack needs a new writer (a new file).

    Args:
        enrichment: the enrichment of the current crack state.
        w: the solution Function in the enriched space.
        fields: output name → field index in the enriched space.
        filename: the ``.bp`` folder to write.
    """

    def __init__(self, enrichment: Enrichment, w, fields: dict[str, int], filename):
        self.enrichment, self.w, self.fields = enrichment, w, dict(fields)
        comm = enrichment.space.function_space.mesh.comm
        points, triangles, _ = create_split_grid(enrichment, w, next(iter(self.fields.values())))
        offset = comm.exscan(len(points)) or 0
        domain = basix.ufl.element("Lagrange", "triangle", 1, shape=(2,))

        def keep_local(comm_, nparts, cell_types, cells):
            return dolfinx.graph.adjacencylist(
                np.full(len(triangles), comm_.rank, dtype=np.int32))._cpp_object

        import ufl

        self.mesh = dolfinx.mesh.create_mesh(comm, (triangles + offset).astype(np.int64),
                                             ufl.Mesh(domain), points, partitioner=keep_local)
        original = self.mesh.geometry.input_global_indices - offset
        nodes = self.mesh.geometry.dofmaps[0]
        self.functions, self._maps = [], []
        W = enrichment.space.function_space
        for name, field in self.fields.items():
            shape = W.sub(field).ufl_element().reference_value_shape
            V = fem.functionspace(self.mesh, ("Lagrange", 1, tuple(shape)))
            f = fem.Function(V, name=name)
            dofs = V.dofmap.list
            self._maps.append((dofs.ravel(), original[nodes.ravel()]))
            self.functions.append(f)
        # the split mesh of one crack state does not change: written once
        self.writer = dolfinx.io.VTXWriter(comm, pathlib.Path(filename), self.functions,
                                           mesh_policy=dolfinx.io.VTXMeshPolicy.reuse)

    def write(self, time: float) -> None:
        """Write the current state of ``w`` at ``time``."""
        for f, (dofs, source), field in zip(self.functions, self._maps, self.fields.values(),
                                            strict=True):
            _, _, values = create_split_grid(self.enrichment, self.w, field)
            bs = f.function_space.dofmap.index_map_bs
            f.x.array.reshape(-1, bs)[dofs] = values[source]
            f.x.scatter_forward()
        self.writer.write(time)

    def close(self) -> None:
        """Close the file."""
        self.writer.close()
