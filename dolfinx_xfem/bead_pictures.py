"""Pictures of the whole cracked bead: the deformed split mesh coloured cell-wise, the cracks.

:func:`render_cracked_bead` draws the deformed bead on the split mesh of
:func:`dolfinx_xfem.xfem.gather_split_grid` (the cracks show open), every cell coloured by the
mean of a scalar UFL expression over it, each piece of a cut cell by its own side's value
(:func:`split_cell_values`), with the undeformed outline, the strength marked, axes in mm and
a fixed view box, so that pictures at different times compare. :func:`plot_crack_pattern`
draws the crack polylines in the bead. Both are collective over the mesh's communicator and
draw on rank 0 with matplotlib (Agg); errors are raised on every rank.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem import QuadratureEvaluator, gather_split_grid
from dolfinx_xfem.xfem.parallel import collective_errors
from dolfinx_xfem.xfem.pictures import coincident_vertices, draw_triangles

import pathlib
from collections.abc import Sequence

import basix
import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["gather_split_cell_grid", "plot_crack_pattern", "render_cracked_bead",
           "split_cell_values", "strength_marks", "view_box"]

VIEW_FACTOR = 1.25
"""Half width of the fixed view box of :func:`render_cracked_bead`, in outer radii."""


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def split_cell_values(problem, expression, *, quadrature_degree: int = 4) -> np.ndarray:
    """Mean of a scalar UFL expression over every cell of this rank's split grid, in its order.

    The order is that of :func:`dolfinx_xfem.xfem.create_split_grid`: first the owned cells
    that are not XFEM cells (ascending local index), then, for every XFEM cell in
    ``enrichment.xfem_cells`` order, its pieces in ``enrichment.pieces`` order.
    :func:`~dolfinx_xfem.xfem.gather_split_grid` concatenates the ranks' grids in rank
    order, so gathering these arrays in rank order gives the gathered grid's cell values.

    On a plain cell the value is the quadrature-weighted mean of a dolfinx ``Expression`` at
    the Gauss points of ``quadrature_degree`` (there the standard fields are the total
    fields); on a piece it is the weighted mean of the
    :class:`~dolfinx_xfem.xfem.QuadratureEvaluator` values at the piece's Gauss points, which
    see that side's total fields. Collective (compiles and assembles).

    Args:
        problem: a :class:`~dolfinx_xfem.swelling.SwellingProblem` with a crack model.
        expression: a scalar UFL expression of the problem's fields.
        quadrature_degree: the degree of the Gauss points the means are taken over.

    Returns:
        ``(cells,)`` values, one per split-grid cell of this rank.
    """
    if getattr(problem, "enrichment", None) is None or problem.space is None:
        raise ValueError("split_cell_values: the problem has no cracks (no crack model)")
    if expression.ufl_shape != ():
        raise ValueError(f"split_cell_values: the expression must be scalar, got shape "
                         f"{expression.ufl_shape}")
    mesh, enrichment = problem.mesh, problem.enrichment
    num_owned = mesh.topology.index_map(2).size_local
    plain = np.setdiff1d(np.arange(num_owned), enrichment.xfem_cells).astype(np.int32)

    points, weights = basix.make_quadrature(mesh.basix_cell(), quadrature_degree)
    at_points = fem.Expression(expression, points).eval(mesh, plain).reshape(len(plain), -1)
    plain_values = at_points @ weights / weights.sum()

    evaluator = QuadratureEvaluator(expression, problem.space, where="pieces",
                                    quadrature_degree=quadrature_degree)
    on_pieces = evaluator.evaluate(enrichment)  # (xfem cells, MAX_PIECES, points)
    w = evaluator.weights
    piece_values = [on_pieces[k, p] @ w / w.sum()
                    for k, pieces in enumerate(enrichment.pieces) for p in range(len(pieces))]
    return np.concatenate([plain_values, np.asarray(piece_values, dtype=np.float64)])


def gather_split_cell_grid(problem, expression, *, name: str = "value",
                           scalars: dict[str, int] | None = None, quadrature_degree: int = 4):
    """The deformed split grid of all ranks with the cell means of ``expression``, on rank 0.

    The grid is that of :func:`~dolfinx_xfem.xfem.gather_split_grid` (points X + u of the
    total displacement, field 0; ``scalars`` as there, as point data); its cell data ``name``
    holds :func:`split_cell_values`, gathered in rank order like the grid's cells. Collective;
    returns None on the other ranks.
    """
    comm = problem.mesh.comm
    values = split_cell_values(problem, expression, quadrature_degree=quadrature_degree)
    grid = gather_split_grid(problem.enrichment, problem.w, 0, dict(scalars or {}))
    gathered = comm.gather(values, root=0)
    with collective_errors(comm):
        if comm.rank == 0:
            values = np.concatenate(gathered)
            if grid.n_cells != len(values):
                raise RuntimeError(f"gather_split_cell_grid: {len(values)} cell values for a "
                                   f"split grid of {grid.n_cells} cells")
            grid.cell_data[name] = values
    return grid


def _strength_contour_data(triangles: np.ndarray, values: np.ndarray, scale: float):
    """Merge coincident vertices and average the cell values on them (area weighted).

    Returns ``(points, triangles, point values)`` of a connected triangulation that contours
    smoothly; vertices on the two faces of an open crack stay apart.
    """
    first, tris = coincident_vertices(triangles, scale)
    e1, e2 = triangles[:, 1] - triangles[:, 0], triangles[:, 2] - triangles[:, 0]
    area = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
    keep = (np.isfinite(values) & (area > 0) & (tris[:, 0] != tris[:, 1])
            & (tris[:, 1] != tris[:, 2]) & (tris[:, 0] != tris[:, 2]))
    total, weight = np.zeros(len(first)), np.zeros(len(first))
    for j in range(3):
        np.add.at(total, tris[keep, j], (area * values)[keep])
        np.add.at(weight, tris[keep, j], area[keep])
    with np.errstate(invalid="ignore", divide="ignore"):
        point_values = total / weight
    return triangles.reshape(-1, 2)[first], tris[keep], point_values


def view_box(outer_radius: float) -> tuple[float, float, float, float]:
    """The fixed view of the bead's pictures: ±``VIEW_FACTOR`` × the outer radius."""
    half = VIEW_FACTOR * outer_radius
    return (-half, half, -half, half)


def strength_marks(strength: float, outer_radius: float, *, quantity: str,
                   line_colour: str = "red", triangles: np.ndarray | None = None,
                   values: np.ndarray | None = None, outline: bool = True):
    """A ``decorate`` for :func:`~dolfinx_xfem.xfem.pictures.draw_triangles`: the strength.

    Marks ``strength`` on the colour bar; draws the undeformed outline, the circle of
    ``outer_radius``, dashed (if ``outline``); and, given the drawn ``triangles`` (m, 3, 2)
    with their cell ``values`` (m,), the contour where the stress reaches it.
    """
    from matplotlib.lines import Line2D
    from matplotlib.tri import Triangulation

    def decorate(ax, bar):
        handles, reached = [], False
        if triangles is not None:
            points, tris, point_values = _strength_contour_data(triangles, values, outer_radius)
            finite = np.isfinite(point_values)
            reached = bool(len(tris) and finite.any()
                           and np.nanmin(point_values) < strength < np.nanmax(point_values))
            if reached:
                triangulation = Triangulation(points[:, 0], points[:, 1], tris,
                                              mask=~np.all(finite[tris], axis=1))
                ax.tricontour(triangulation, np.where(finite, point_values, 0.0),
                              levels=[strength], colors=line_colour, linewidths=1.4, zorder=3)
            handles.append(Line2D([], [], color=line_colour, lw=1.4, label=f"{quantity} = "
                                  f"τ_ult" + ("" if reached else " (not reached)")))
        if outline:
            angles = np.linspace(0.0, 2.0 * np.pi, 721)
            ax.plot(outer_radius * np.cos(angles), outer_radius * np.sin(angles), ls="--",
                    lw=0.8, color="0.15", zorder=2)
            handles.append(Line2D([], [], ls="--", lw=0.8, color="0.15",
                                  label=f"undeformed outline, R = {outer_radius:.3g} mm"))
        bar.ax.axhline(strength, color=line_colour, lw=2)
        bar.set_label(f"{bar.ax.get_ylabel()}\n{line_colour} line: τ_ult = {strength:.3g} MPa")
        return handles

    return decorate


def render_cracked_bead(problem, filename: str | pathlib.Path, *, time: float,
                        stress_expression, strength: float, outer_radius: float,
                        title: str | None = None, clim: Sequence[float] | None = None,
                        quantity: str = "hoop effective stress", cmap: str = "viridis",
                        line_colour: str = "red",
                        quadrature_degree: int = 4) -> pathlib.Path | None:
    """Render the deformed, cracked bead coloured cell-wise by a stress, to a PNG.

    The bead is drawn on the split mesh displaced by the total displacement (the cracks show
    open); every plain cell and every piece of a cut cell is coloured by the mean of
    ``stress_expression`` over it, a piece by its own side's value (:func:`split_cell_values`).
    A line of colour ``line_colour`` is the contour of the cell values (averaged onto the
    vertices) at ``strength``, also marked on the colour bar; the dashed circle is the
    undeformed outline. The view is fixed, looking down z, on the box
    ±1.25 × ``outer_radius``, so that pictures at different times compare.

    Collective over the mesh's communicator; draws on rank 0. Errors are raised on every rank.

    Args:
        problem: a :class:`~dolfinx_xfem.swelling.SwellingProblem` with a crack model.
        filename: the PNG to write.
        time: the time of the state [s], shown in the title.
        stress_expression: a scalar UFL expression [MPa], e.g. the hoop effective stress
            (:func:`dolfinx_xfem.bead.hoop_stress`).
        strength: the strength τ_ult the stress is compared with [MPa].
        outer_radius: the undeformed outer radius of the bead [mm].
        title: the title's beginning (default "cracked bead, <quantity>").
        clim: the colour range; default (0, max(1.3 × strength, the largest value)).
        quantity: the name of the quantity, for the colour bar and the legend.
        cmap: a sequential matplotlib colour map.
        line_colour: the colour of the strength line (contrasting with ``cmap``).
        quadrature_degree: the degree of the Gauss points the cell means are taken over.

    Returns:
        The path of the PNG on rank 0, None on the other ranks.
    """
    grid = gather_split_cell_grid(problem, stress_expression, name="stress",
                                  quadrature_degree=quadrature_degree)
    result = None
    with collective_errors(problem.mesh.comm):
        if grid is not None:
            values = np.asarray(grid.cell_data["stress"])
            triangles = grid.points[:, :2][grid.faces.reshape(-1, 4)[:, 1:]]
            if clim is None:
                top = float(np.nanmax(values)) if np.isfinite(values).any() else 0.0
                clim = (0.0, max(1.3 * strength, top))
            picture = draw_triangles(
                triangles, values, filename, box=view_box(outer_radius), clim=clim, cmap=cmap,
                title=f"{title or f'cracked bead, {quantity}'}, t = {time:.4g} s",
                label=f"{quantity} [MPa]", decorate=strength_marks(
                    strength, outer_radius, quantity=quantity, line_colour=line_colour,
                    triangles=triangles, values=values))
            result = picture.path
    return result


def plot_crack_pattern(cracks, filename: str | pathlib.Path, *, outer_radius: float,
                       radii: Sequence[float] = (), title: str = "crack pattern",
                       comm=MPI.COMM_WORLD) -> pathlib.Path | None:
    """Plot the crack polylines in the undeformed bead, with its outline and interfaces.

    Each crack (``crack.points``, labelled ``crack.name`` in the legend) is clipped to the
    disk of ``outer_radius``: a mouth point placed outside the bead is not drawn. The
    material interfaces ``radii`` are dashed circles.

    Collective over ``comm`` (errors are raised on every rank); draws on rank 0.

    Args:
        cracks: :class:`~dolfinx_xfem.xfem.Crack` objects (the same on every rank).
        filename: the PNG to write.
        outer_radius: the bead's radius [mm].
        radii: radii of the material interfaces [mm], e.g. (0.2, 0.45).
        title: the plot's title.
        comm: the communicator.

    Returns:
        The path of the PNG on rank 0, None on the other ranks.
    """
    result = None
    with collective_errors(comm):
        if comm.rank == 0:
            from matplotlib.patches import Circle

            plt = _pyplot()
            fig, ax = plt.subplots(figsize=(6.4, 6.0))
            ax.add_patch(Circle((0.0, 0.0), outer_radius, fill=False, lw=1.5, color="black",
                                label=f"bead, R = {outer_radius:.3g} mm"))
            for k, radius in enumerate(radii):
                ax.add_patch(Circle((0.0, 0.0), radius, fill=False, lw=1.0, ls="--",
                                    color="0.45", label="material interfaces" if k == 0 else None))
            disk = Circle((0.0, 0.0), outer_radius, transform=ax.transData, fill=False,
                          visible=False)
            ax.add_patch(disk)
            for crack in cracks:
                points = np.asarray(crack.points)
                (line,) = ax.plot(points[:, 0], points[:, 1], "-o", lw=2, ms=3,
                                  label=crack.name)
                line.set_clip_path(disk)
            half = 1.1 * outer_radius
            ax.set_xlim(-half, half)
            ax.set_ylim(-half, half)
            ax.set_aspect("equal")
            ax.set_xlabel("x [mm]")
            ax.set_ylabel("y [mm]")
            ax.set_title(title)
            ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8)
            result = pathlib.Path(filename)
            fig.savefig(result, dpi=130, bbox_inches="tight")
            plt.close(fig)
    return result
