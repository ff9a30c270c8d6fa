"""Pictures of a cracked field in one call: the deformed split mesh, coloured, with context.

:func:`plot_field` draws a field of a cracked solution on the split mesh
(:func:`~dolfinx_xfem.xfem.output.create_split_grid`) displaced by the total displacement, so
that the cracks show open, with the undeformed outline (and the cracks in it) dashed beneath,
axes in the mesh's length unit, a colour bar beside the body and a view box that the caller
may fix so that pictures at different times compare. :func:`draw_triangles` is the drawing
itself, for any triangles and values (the plain-mesh pictures of
:mod:`dolfinx_xfem.plotting` use it too).

Colours: a one-signed quantity gets a sequential map (viridis) over its range at this time;
a quantity of both signs a diverging map (RdBu_r) centred on zero. Drawing is done on rank 0
with matplotlib (Agg, no display needed); the gathering is collective.
"""

from __future__ import annotations

from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.output import create_split_grid
from dolfinx_xfem.xfem.parallel import collective_errors

import dataclasses
import pathlib
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["EmptyViewError", "Picture", "SplitTriangles", "boundary_edges", "coincident_vertices",
           "colour_range", "draw_triangles", "gather_split_triangles", "plot_field"]

SEQUENTIAL, DIVERGING = "viridis", "RdBu_r"
"""The default colour maps of one-signed quantities and of quantities of both signs."""

DPI = 130
"""Resolution of the pictures [dots per inch]; a picture is 7 inches wide, and as high as
the view box needs (6 inches for a square)."""

ONE_SIGNED = 0.05
"""Values of the minority sign within this fraction of the largest magnitude are drawn as
one-signed (sequential map)."""


@dataclasses.dataclass(frozen=True)
class Picture:
    """A picture written by :func:`draw_triangles`.

    Attributes:
        path: the PNG file.
        clim: the colour range used (the colour bar's ends).
        box: the view box (xmin, xmax, ymin, ymax) in the mesh's length unit.
        cmap: the colour map's name.
        pixel_box: the axes' box in the image, (left, right, top, bottom) pixels from the
            image's top-left corner: the body is drawn inside it.
    """

    path: pathlib.Path
    clim: tuple[float, float]
    box: tuple[float, float, float, float]
    cmap: str
    pixel_box: tuple[int, int, int, int]


@dataclasses.dataclass(frozen=True)
class SplitTriangles:
    """The split mesh of all ranks as triangles with three vertex values each (rank 0).

    Attributes:
        reference: (m, 3, 2) the triangles in the reference (undeformed) configuration.
        deformed: (m, 3, 2) the same displaced by the total displacement (× the warp scale).
        values: (m, 3) the drawn quantity at each triangle's vertices, that side's value.
        cracks: (k, 2, 2) the cracks' segments in the mesh, reference configuration.
    """

    reference: np.ndarray
    deformed: np.ndarray
    values: np.ndarray
    cracks: np.ndarray



class EmptyViewError(ValueError):
    """A picture's view box holds nothing of the body (``clim="view"`` has no range)."""

def gather_split_triangles(enrichment: Enrichment, w, field: int, *,
                           displacement: int | None = 0, component: int | None = None,
                           warp: float = 1.0) -> SplitTriangles | None:
    """The split mesh with a field's total values, gathered on rank 0 (None elsewhere).

    Args:
        enrichment: the crack state.
        w: the solution, a Function of ``enrichment.space``.
        field: the standard field to draw; a vector field is drawn by its magnitude, or by
            ``component``.
        displacement: the displacement field (vector, 2 components) the mesh moves by, or None
            for the undeformed mesh.
        component: the component of a vector field to draw (None: the magnitude).
        warp: the factor on the displacement (1: the true deformation).

    Collective over the mesh's communicator.
    """
    comm = enrichment.space.function_space.mesh.comm
    points, triangles, values = create_split_grid(enrichment, w, field)
    if component is not None:
        if not 0 <= component < values.shape[1]:
            raise ValueError(f"gather_split_triangles: component {component} of a field with "
                             f"{values.shape[1]} components")
        scalar = values[:, component]
    else:
        scalar = values[:, 0] if values.shape[1] == 1 else np.linalg.norm(values, axis=1)
    moved = points.copy()
    if displacement is not None:
        u = create_split_grid(enrichment, w, displacement)[2]
        if u.shape[1] != 2:
            raise ValueError(f"gather_split_triangles: field {displacement} is not a 2D "
                             "displacement")
        moved += warp * u
    cut = enrichment.cut
    num_owned = enrichment.space.function_space.mesh.topology.index_map(2).size_local
    segments = cut.segments[cut.segment_cell < num_owned].reshape(-1, 2, 2)
    parts = comm.gather((points[triangles], moved[triangles], scalar[triangles], segments),
                        root=0)
    if comm.rank != 0:
        return None
    return SplitTriangles(*(np.concatenate([p[i] for p in parts]) for i in range(4)))


def coincident_vertices(triangles: np.ndarray, scale: float):
    """(first, ids): the triangles' vertices (m, 3, 2) merged where closer than 1e-9 × scale.

    ``ids`` (m, 3) numbers each triangle's vertices by merged vertex; ``first`` is, for each
    merged vertex, the index of one of its copies in ``triangles.reshape(-1, 2)``.
    """
    keys = np.round(triangles.reshape(-1, 2) / (1e-9 * scale)).astype(np.int64)
    _, first, ids = np.unique(keys, axis=0, return_index=True, return_inverse=True)
    return first, ids.reshape(-1, 3)


def boundary_edges(triangles: np.ndarray, scale: float) -> np.ndarray:
    """The edges (k, 2, 2) that belong to one triangle only: the outline, and crack faces.

    Vertices are merged by :func:`coincident_vertices`, so triangles that are listed with
    their own copies of shared vertices (a split mesh) still join.
    """
    _, ids = coincident_vertices(triangles, scale)
    edges = np.concatenate([ids[:, [0, 1]], ids[:, [1, 2]], ids[:, [2, 0]]])
    where = np.concatenate([np.stack([triangles[:, i], triangles[:, j]], axis=1)
                            for i, j in ((0, 1), (1, 2), (2, 0))])
    _, index, counts = np.unique(np.sort(edges, axis=1), axis=0, return_index=True,
                                 return_counts=True)
    return where[index[counts == 1]]


def colour_range(values: np.ndarray, clim: Sequence[float] | None = None,
                 cmap: str | None = None) -> tuple[tuple[float, float], str]:
    """The colour range and map of ``values``: given ones, else by the sign of the values.

    One-signed values get the sequential map over (min, max); values of both signs the
    diverging map over ±max|value|, so that white is zero. Values count as one-signed when
    those of the other sign stay within ``ONE_SIGNED`` of the largest magnitude (a
    quantity that overshoots its bound a little is still drawn by its range).
    """
    finite = values[np.isfinite(values)]
    low, high = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    two_signed = min(-low, high) > ONE_SIGNED * max(-low, high, 0.0)
    if clim is None:
        if two_signed:
            top = max(-low, high)
            clim = (-top, top)
        else:
            clim = (low, high) if high > low else (low - 0.5, high + 0.5)
    if cmap is None:
        cmap = DIVERGING if clim[0] < 0.0 < clim[1] and two_signed else SEQUENTIAL
    return (float(clim[0]), float(clim[1])), cmap


def draw_triangles(triangles: np.ndarray, values: np.ndarray, filename: str | pathlib.Path, *,
                   reference: np.ndarray | None = None, cracks: np.ndarray | None = None,
                   box: Sequence[float] | None = None,
                   clim: Sequence[float] | str | None = None, cmap: str | None = None,
                   title: str = "", label: str = "", length_unit: str = "mm",
                   decorate: Callable | None = None) -> Picture:
    """Draw coloured triangles to a PNG: the body, its undeformed outline, axes, a colour bar.

    Args:
        triangles: (m, 3, 2) the triangles as drawn (e.g. deformed).
        values: (m, 3) values at their vertices (shaded smoothly in each triangle) or (m,)
            one value per triangle.
        filename: the PNG to write.
        reference: (m, 3, 2) the undeformed triangles: their outline is drawn dashed.
        cracks: (k, 2, 2) crack segments in the undeformed body, drawn like the outline.
        box: the view (xmin, xmax, ymin, ymax); default: around everything drawn, 5 % margin.
            Give the same box at every time so that the pictures compare.
        clim: the colour range; ``"view"``: the range of the triangles in ``box``; default
            the range of all values (:func:`colour_range`).
        cmap: the colour map; default by the sign of the values (:func:`colour_range`).
        title: the picture's title.
        label: the colour bar's label (the quantity with its unit).
        length_unit: the unit of the coordinates, for the axes.
        decorate: called with (axes, colour bar) before saving, to draw more (e.g. a
            strength contour); may return legend handles.

    Returns:
        The :class:`Picture`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection, PolyCollection
    from matplotlib.lines import Line2D
    from matplotlib.tri import Triangulation
    from mpl_toolkits.axes_grid1 import make_axes_locatable

    triangles, values = np.asarray(triangles, dtype=float), np.asarray(values, dtype=float)
    if triangles.ndim != 3 or triangles.shape[1:] != (3, 2):
        raise ValueError(f"draw_triangles: triangles must be (m, 3, 2), got {triangles.shape}")
    if values.shape not in ((len(triangles),), (len(triangles), 3)):
        raise ValueError(f"draw_triangles: values must be (m,) or (m, 3) for m = "
                         f"{len(triangles)} triangles, got {values.shape}")
    if isinstance(clim, str):
        if clim != "view" or box is None:
            raise ValueError(f"draw_triangles: clim must be two numbers, None, or 'view' with a "
                             f"box, got {clim!r} (box {box})")
        x, y = triangles[..., 0], triangles[..., 1]
        seen = np.any((x >= box[0]) & (x <= box[1]) & (y >= box[2]) & (y <= box[3]), axis=1)
        if not seen.any():
            raise EmptyViewError(f"draw_triangles: nothing is drawn in the view box {box}")
        clim = colour_range(values[seen])[0]
    clim, cmap = colour_range(values, clim, cmap)
    norm = matplotlib.colors.Normalize(vmin=clim[0], vmax=clim[1])
    colours = matplotlib.colormaps[cmap].with_extremes(bad="0.6")
    if reference is not None:
        reference = np.asarray(reference, dtype=float)
    if box is None:
        xy = np.concatenate([t.reshape(-1, 2) for t in (triangles, reference) if t is not None])
        low, high = xy.min(axis=0), xy.max(axis=0)
        margin = 0.05 * float((high - low).max() or 1.0)
        box = (low[0] - margin, high[0] + margin, low[1] - margin, high[1] + margin)
    box = tuple(float(b) for b in box)
    aspect = (box[3] - box[2]) / (box[1] - box[0])
    fig, ax = plt.subplots(figsize=(7.0, min(8.0, max(3.5, 5.2 * aspect + 0.8))), dpi=DPI)
    if values.ndim == 2:
        xy = triangles.reshape(-1, 2)
        mesh = Triangulation(xy[:, 0], xy[:, 1], np.arange(len(xy)).reshape(-1, 3))
        body = ax.tripcolor(mesh, values.ravel(), shading="gouraud", cmap=colours, norm=norm,
                            rasterized=True)
    else:
        # Edges in the face colour close the hairline seams between the triangles.
        body = PolyCollection(triangles, array=np.ma.masked_invalid(values), cmap=colours,
                              norm=norm, edgecolors="face", linewidths=0.15)
        ax.add_collection(body)
    handles = []
    if reference is not None:
        size = float(np.ptp(reference.reshape(-1, 2), axis=0).max()) or 1.0
        lines = boundary_edges(reference, size)
        if cracks is not None:
            lines = np.concatenate([lines, np.asarray(cracks, dtype=float).reshape(-1, 2, 2)])
        ax.add_collection(LineCollection(lines, colors="0.15", linewidths=0.8, linestyles="--",
                                         zorder=3))
        with_cracks = cracks is not None and len(cracks) > 0
        handles.append(Line2D([], [], ls="--", lw=0.8, color="0.15", label="undeformed outline"
                              + (" and cracks" if with_cracks else "")))
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.set_aspect("equal")
    ax.set_xlabel(f"x [{length_unit}]")
    ax.set_ylabel(f"y [{length_unit}]")
    ax.set_title(title)
    bar_axes = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.15)
    finite = values[np.isfinite(values)]
    extend = {(True, True): "both", (True, False): "min", (False, True): "max"}.get(
        (bool(finite.size and finite.min() < clim[0] - 1e-12 * abs(clim[0])),
         bool(finite.size and finite.max() > clim[1] + 1e-12 * abs(clim[1]))), "neither")
    bar = fig.colorbar(body, cax=bar_axes, extend=extend)
    bar.set_label(label)
    if decorate is not None:
        handles += list(decorate(ax, bar) or [])
    if handles:
        ax.legend(handles=handles, loc="lower left", fontsize=8, framealpha=0.9)
    path = pathlib.Path(filename)
    fig.savefig(path, dpi=DPI)
    # the axes' box in pixels from the top-left corner, for checks of what was drawn
    height = fig.canvas.get_width_height()[1]
    bbox = ax.get_window_extent()
    pixel_box = (int(round(bbox.x0)), int(round(bbox.x1)), int(round(height - bbox.y1)),
                 int(round(height - bbox.y0)))
    plt.close(fig)
    return Picture(path, clim, box, cmap, pixel_box)


def plot_field(enrichment: Enrichment, w, filename: str | pathlib.Path, *, field: int,
               displacement: int | None = 0, component: int | None = None, warp: float = 1.0,
               title: str = "", label: str = "", box: Sequence[float] | None = None,
               clim: Sequence[float] | str | None = None, cmap: str | None = None,
               outline: bool = True, length_unit: str = "mm") -> Picture | None:
    """Render a field of a cracked solution, deformed with the cracks open, to a PNG.

    One call for what a picture of an XFEM solution needs: the split mesh displaced by the
    total displacement (× ``warp``), coloured by the total field of each side, the undeformed
    outline with the cracks dashed beneath, axes, a colour bar beside. For the same view at
    every time pass the same ``box``; for the same colours, the same ``clim``.

    Args:
        enrichment: the crack state.
        w: the solution, a Function of ``enrichment.space``.
        filename: the PNG to write (on rank 0).
        field: the standard field to colour by (a vector field by its magnitude, or
            ``component``).
        displacement: the displacement field to deform by, or None.
        component: the component of a vector ``field`` to draw.
        warp: the factor on the displacement (1: the true deformation).
        title: the title.
        label: the colour bar's label, the quantity and its unit.
        box: the view (xmin, xmax, ymin, ymax) in ``length_unit``.
        clim: the colour range; default: the field's range now (:func:`colour_range`);
            ``"view"``: the range of what ``box`` shows (for close-ups).
        cmap: a matplotlib colour map; default by the sign of the values.
        outline: draw the undeformed outline and cracks.
        length_unit: the unit of the mesh's coordinates.

    Returns:
        The :class:`Picture` on rank 0, None on the other ranks. Collective; an error on
        rank 0 is raised on every rank.
    """
    split = gather_split_triangles(enrichment, w, field, displacement=displacement,
                                   component=component, warp=warp)
    picture = None
    with collective_errors(enrichment.space.function_space.mesh.comm):
        if split is not None:
            picture = draw_triangles(split.deformed, split.values, filename,
                                     reference=split.reference if outline else None,
                                     cracks=split.cracks if outline else None, box=box,
                                     clim=clim, cmap=cmap, title=title, label=label,
                                     length_unit=length_unit)
    return picture
