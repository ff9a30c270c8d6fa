"""Pictures: deformed fields (pyvista, off screen) and time histories (matplotlib).

Rendering happens on rank 0 from data gathered over all ranks.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx

import os
import pathlib
from collections.abc import Mapping, Sequence

import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["gather_deformed_grid", "plot_history", "render_field"]


def gather_deformed_grid(mesh, displacement, scalars: Mapping[str, ufl.core.expr.Expr]):
    """A pyvista grid of the deformed mesh with scalar point data, on rank 0 (None elsewhere).

    Fields are interpolated into discontinuous P1, so stresses keep their jumps between cells
    and materials. The grid's points are the deformed positions X + u.
    """
    import pyvista

    V = fem.functionspace(mesh, ("DG", 1))
    Vv = fem.functionspace(mesh, ("DG", 1, (2,)))
    u = fem.Function(Vv)
    u.interpolate(fem.Expression(displacement, Vv.element.interpolation_points))
    values = {}
    for name, expr in scalars.items():
        f = fem.Function(V)
        f.interpolate(fem.Expression(expr, V.element.interpolation_points))
        values[name] = f.x.array.copy()
    topology, cell_types, x = dolfinx.plot.vtk_mesh(V)
    x = x.copy()
    x[:, :2] += u.x.array.reshape(-1, 2)
    parts = mesh.comm.gather((topology, cell_types, x, values), root=0)
    if mesh.comm.rank != 0:
        return None
    offset, topologies, points, types = 0, [], [], []
    for top, ct, pts, _ in parts:
        top = top.reshape(-1, 4).copy()
        top[:, 1:] += offset
        topologies.append(top.ravel())
        types.append(ct)
        points.append(pts)
        offset += pts.shape[0]
    grid = pyvista.UnstructuredGrid(np.concatenate(topologies), np.concatenate(types),
                                    np.concatenate(points))
    for name in scalars:
        grid.point_data[name] = np.concatenate([p[3][name] for p in parts])
    return grid


def render_field(grid, name: str, filename: str | pathlib.Path, *, title: str, unit: str,
                 cmap: str = "viridis", clim: Sequence[float] | None = None,
                 outline=None, view: Sequence[float] | None = None) -> pathlib.Path:
    """Render point field ``name`` of ``grid`` to a PNG, seen from +z, off screen.

    ``view = (x, y, half_height)`` zooms on a window centred at (x, y).
    """
    if not os.environ.get("DISPLAY"):
        # Without a display VTK tries X first, warns and falls back; go to EGL directly.
        os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
    import pyvista

    pyvista.OFF_SCREEN = True
    plotter = pyvista.Plotter(off_screen=True, window_size=(900, 800))
    plotter.add_mesh(grid, scalars=name, cmap=cmap, clim=clim, show_edges=False, lighting=False,
                     scalar_bar_args={"title": unit, "vertical": True, "position_x": 0.85,
                                      "position_y": 0.1, "height": 0.8, "fmt": "%.3g"})
    if outline is not None:
        plotter.add_mesh(outline, color="black", line_width=1, style="wireframe")
    plotter.view_xy()
    plotter.enable_parallel_projection()
    if view is not None:
        x, y, half_height = view
        plotter.camera.focal_point = (x, y, 0.0)
        plotter.camera.position = (x, y, 10.0 * half_height)
        plotter.camera.parallel_scale = half_height
    plotter.add_text(title, font_size=12)
    filename = pathlib.Path(filename)
    plotter.screenshot(str(filename))
    plotter.close()
    return filename


def plot_history(rows: Sequence[Mapping[str, float]], x: str,
                 panels: Sequence[tuple[str, Sequence[tuple[str, str]]]],
                 filename: str | pathlib.Path, xlabel: str = "time [s]") -> pathlib.Path:
    """Plot columns of a history table against column ``x``, one panel per (ylabel, curves).

    Each curve is (column name, legend label).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.8 * len(panels)), sharex=True,
                             squeeze=False)
    t = [row[x] for row in rows]
    for ax, (ylabel, curves) in zip(axes[:, 0], panels, strict=True):
        for column, label in curves:
            ax.plot(t, [row[column] for row in rows], marker=".", label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel(xlabel)
    axes[-1, 0].set_xscale("symlog", linthresh=1.0)
    fig.tight_layout()
    filename = pathlib.Path(filename)
    fig.savefig(filename, dpi=120)
    plt.close(fig)
    return filename
