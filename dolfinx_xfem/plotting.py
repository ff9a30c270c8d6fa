"""Pictures of the uncracked gel and time histories (matplotlib, off screen).

:func:`plot_deformed_field` draws a UFL expression on the deformed mesh the way
:func:`dolfinx_xfem.xfem.plot_field` draws a cracked field (undeformed outline, axes, colour
bar beside, a view box to fix across times); :func:`plot_history` draws columns of a history
table, one axis per panel, with reference lines such as a strength. Drawing happens on rank 0
from data gathered over all ranks.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.parallel import collective_errors
from dolfinx_xfem.xfem.pictures import Picture, draw_triangles

import pathlib
from collections.abc import Mapping, Sequence

import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["gather_deformed_triangles", "plot_deformed_field", "plot_history"]

LINEAR_UNTIL = 10.0
"""The longest history [s] :func:`plot_history` draws on a linear time axis."""


def gather_deformed_triangles(mesh, displacement, expression, *, warp: float = 1.0):
    """(reference, deformed (m, 3, 2), vertex values (m, 3)) of all ranks' cells, on rank 0.

    ``expression`` (scalar UFL) is interpolated into discontinuous P1, so a stress keeps its
    jumps between cells and materials; ``displacement`` (a UFL vector, or None for the
    undeformed mesh) moves the vertices, times ``warp``. Collective; returns None on the
    other ranks.
    """
    if expression.ufl_shape != ():
        raise ValueError(f"gather_deformed_triangles: the expression must be scalar, got "
                         f"shape {expression.ufl_shape}")
    V = fem.functionspace(mesh, ("DG", 1))
    Vv = fem.functionspace(mesh, ("DG", 1, (2,)))
    u, f = fem.Function(Vv), fem.Function(V)
    if displacement is not None:
        u.interpolate(fem.Expression(displacement, Vv.element.interpolation_points))
    f.interpolate(fem.Expression(expression, V.element.interpolation_points))
    num_owned = mesh.topology.index_map(2).size_local
    nodes, vector_nodes = V.dofmap.list[:num_owned], Vv.dofmap.list[:num_owned]
    reference = V.tabulate_dof_coordinates()[:, :2][nodes]
    deformed = reference + warp * u.x.array.reshape(-1, 2)[vector_nodes]
    parts = mesh.comm.gather((reference, deformed, f.x.array[nodes]), root=0)
    if mesh.comm.rank != 0:
        return None
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))


def plot_deformed_field(mesh, displacement, expression, filename: str | pathlib.Path, *,
                        title: str = "", label: str = "", box: Sequence[float] | None = None,
                        clim: Sequence[float] | None = None, cmap: str | None = None,
                        warp: float = 1.0, length_unit: str = "mm",
                        decorate=None) -> Picture | None:
    """Render a scalar UFL expression on the deformed mesh to a PNG, with its context.

    The undeformed outline is dashed beneath the body; for the same view at every time pass
    the same ``box`` (xmin, xmax, ymin, ymax); colours default to the expression's range now,
    sequential if it is one-signed (:func:`dolfinx_xfem.xfem.pictures.colour_range`). The
    other arguments are those of :func:`dolfinx_xfem.xfem.pictures.draw_triangles`.

    Returns:
        The :class:`~dolfinx_xfem.xfem.pictures.Picture` on rank 0, None elsewhere.
        Collective; an error on rank 0 is raised on every rank.
    """
    gathered = gather_deformed_triangles(mesh, displacement, expression, warp=warp)
    picture = None
    with collective_errors(mesh.comm):
        if gathered is not None:
            reference, deformed, values = gathered
            picture = draw_triangles(deformed, values, filename, reference=reference, box=box,
                                     clim=clim, cmap=cmap, title=title, label=label,
                                     length_unit=length_unit, decorate=decorate)
    return picture


def plot_history(rows: Sequence[Mapping[str, float]], x: str, panels: Sequence[tuple],
                 filename: str | pathlib.Path, xlabel: str = "time [s]") -> pathlib.Path:
    """Plot columns of a history table against column ``x``, one axis per panel.

    A panel is ``(ylabel, curves)`` or ``(ylabel, curves, lines)``: curves are
    (column name, legend label) pairs, drawn on the panel's own axis, so put only curves of
    one magnitude in a panel; lines are (value, label) horizontal reference lines, such as a
    strength. A history longer than ``LINEAR_UNTIL`` has a symlog time axis (linear up to
    1 s), so that the ramp and the long approach to equilibrium both show.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, axes = plt.subplots(len(panels), 1, figsize=(7, 2.6 * len(panels)), sharex=True,
                             squeeze=False)
    t = [row[x] for row in rows]
    for ax, (ylabel, curves, *lines) in zip(axes[:, 0], panels, strict=True):
        for column, label in curves:
            ax.plot(t, [row[column] for row in rows], marker=".", ms=3, label=label)
        for value, label in (lines[0] if lines else ()):
            ax.axhline(value, color="red", ls="--", lw=1.2, label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    axes[-1, 0].set_xlabel(xlabel)
    end = max(t) if t else 1.0
    if end > LINEAR_UNTIL:
        axes[-1, 0].set_xscale("symlog", linthresh=1.0, linscale=0.5)
        ticks = [v * 10.0**k for k in range(int(np.log10(end)) + 1) for v in (1, 2, 5)]
        axes[-1, 0].set_xticks([0.0, 0.5] + [v for v in ticks if v <= end])
        axes[-1, 0].xaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(
            lambda v, _: f"{v:g}"))
    axes[-1, 0].set_xlim(min(t) if t else 0.0, end)
    fig.tight_layout()
    filename = pathlib.Path(filename)
    fig.savefig(filename, dpi=120)
    plt.close(fig)
    return filename
