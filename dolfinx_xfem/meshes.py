"""Meshes of the paper's sample: a disk of core, middle and shell (paper §2, Figure 1), by gmsh.

The mesh is graded: ``surface_size`` through the shell (where cracks start and the paper's
spacing rule asks for about 0.01 mm), growing to ``interior_size`` towards the centre. The
centre and the point (R_core, 0) are mesh vertices, for the two point supports.

With a :class:`RadialSlit` the mesh is cut along a radial segment from the outer surface
inwards: gmsh's Crack plugin duplicates the nodes on it (the mouth on the outer circle too, the
tip not), so a plain conforming computation sees a crack open to the bath, as reference for
XFEM. Both faces of the cut are tagged :data:`SLIT_FACET_TAG`.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.materials import ParameterError, check_fields

import dataclasses
import logging

import numpy as np

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["BEAD_CELL_TAGS", "BEAD_FACET_TAGS", "MAX_BEAD_CELLS", "SLIT_FACET_TAG", "BeadGeometry",
           "RadialSlit", "check_bead_tags", "check_cell_count", "create_bead_mesh",
           "estimate_cell_count", "read_bead_mesh"]

logger = logging.getLogger(__name__)

BEAD_CELL_TAGS = {"core": 1, "middle": 2, "shell": 3}
"""Physical-group name and cell tag of each material region."""
BEAD_FACET_TAGS = {"outer": 10}
"""Physical-group name and facet tag of the outer surface (the bath)."""
SLIT_FACET_TAG = 11
"""Facet tag (physical group ``slit``) of both faces of a :class:`RadialSlit`."""
MAX_BEAD_CELLS = 1_000_000
"""The most cells :func:`create_bead_mesh` makes unless told otherwise (``max_cells``).

The count is estimated before gmsh runs (:func:`estimate_cell_count`), so that a mistyped mesh
size is refused at once instead of meshing for minutes; the paper's mesh has about 8000 cells.
"""


@dataclasses.dataclass(slots=True, frozen=True)
class BeadGeometry:
    """Radii of the bead and its mesh sizes [mm] (paper Figure 1)."""

    core_radius: float = 0.2
    """R_core, outer radius of the soft core [mm]."""
    inner_radius: float = 0.45
    """R_inner, radius where the cross-linked shell begins [mm]."""
    outer_radius: float = 0.5
    """R_shell, outer radius of the bead [mm]."""
    surface_size: float = 0.01
    """Element size in the shell [mm]."""
    interior_size: float = 0.05
    """Element size near the centre [mm]."""

    def __post_init__(self):
        check_fields(self, {"core_radius": {"low": 0.0}, "inner_radius": {"low": 0.0},
                            "outer_radius": {"low": 0.0}, "surface_size": {"low": 0.0},
                            "interior_size": {"low": 0.0}})
        if not self.core_radius < self.inner_radius < self.outer_radius:
            raise ValueError("BeadGeometry needs core_radius < inner_radius < outer_radius, got "
                             f"{self.core_radius}, {self.inner_radius}, {self.outer_radius}")
        if self.surface_size > self.interior_size:
            raise ValueError(f"BeadGeometry.surface_size = {self.surface_size} must not exceed "
                             f"interior_size = {self.interior_size}")


@dataclasses.dataclass(slots=True, frozen=True)
class RadialSlit:
    """A straight radial cut from the outer surface inwards (a crack meshed conformingly) [mm].

    The segment runs from r = outer_radius to r = outer_radius − length at the polar angle
    ``angle_degrees``; it must end outside the core (length < outer_radius − core_radius).
    """

    angle_degrees: float = 45.0
    """Polar angle of the slit, counter-clockwise from the x axis [degrees]."""
    length: float = 0.05
    """Radial length of the slit from the outer surface [mm]."""

    def __post_init__(self):
        check_fields(self, {"angle_degrees": {}, "length": {"low": 0.0}})


def estimate_cell_count(geometry: BeadGeometry) -> int:
    """About how many triangles :func:`create_bead_mesh` makes (no slit), before meshing.

    The area of the disk divided by that of an equilateral triangle of the local size: the
    shell at ``surface_size``, the interior graded linearly in r from ``surface_size`` at
    ``inner_radius`` to ``interior_size`` at the centre, as the gmsh size field is. Measured
    against gmsh from 900 to 70 000 cells: 0.83 to 0.99 times the cells made.
    """
    g = geometry
    area = np.sqrt(3.0) / 4.0
    shell = np.pi * (g.outer_radius**2 - g.inner_radius**2) / (area * g.surface_size**2)
    n = 2000  # midpoint rule over the interior disk, in r
    r = (np.arange(n) + 0.5) * (g.inner_radius / n)
    h = g.interior_size + (g.surface_size - g.interior_size) * r / g.inner_radius
    interior = float(np.sum(2.0 * np.pi * r / (area * h**2)) * (g.inner_radius / n))
    return max(1, round(shell + interior))


def check_cell_count(geometry: BeadGeometry, max_cells: int | None = None) -> int:
    """The estimated cell count of the bead mesh, refused above the limit.

    Args:
        geometry: radii and mesh sizes.
        max_cells: the limit; None: :data:`MAX_BEAD_CELLS` (read when called).

    Returns:
        The estimate (:func:`estimate_cell_count`).

    Raises:
        ParameterError: naming the mesh sizes, the estimate and the limit, if it is exceeded.
    """
    limit = MAX_BEAD_CELLS if max_cells is None else max_cells
    estimate = estimate_cell_count(geometry)
    if estimate > limit:
        raise ParameterError(
            f"geometry.surface_size = {geometry.surface_size:g} mm and geometry.interior_size = "
            f"{geometry.interior_size:g} mm give about {estimate:.3g} cells, more than the limit "
            f"of {limit} cells (dolfinx_xfem.meshes.MAX_BEAD_CELLS; the command line's "
            "--max-cells): choose larger mesh sizes, or raise the limit")
    return estimate


def create_bead_mesh(geometry: BeadGeometry, comm=MPI.COMM_WORLD, rank: int = 0,
                     slit: RadialSlit | None = None, max_cells: int | None = None):
    """Mesh the bead with gmsh on ``rank`` and distribute it over ``comm``.

    Args:
        geometry: radii and mesh sizes.
        comm: communicator to distribute the mesh over.
        rank: rank of ``comm`` that runs gmsh.
        slit: if given, cut the mesh along this radial slit: its nodes are duplicated (the
            mouth node on the outer circle too, the tip node not), the mesh size along it is
            ``surface_size``, and the facets on both of its faces carry :data:`SLIT_FACET_TAG`.
        max_cells: refuse (ParameterError, before gmsh runs) a mesh estimated to have more
            cells than this; None: :data:`MAX_BEAD_CELLS`.

    Returns:
        ``(mesh, cell_tags, facet_tags)``; tags as in :data:`BEAD_CELL_TAGS` and
        :data:`BEAD_FACET_TAGS` (and :data:`SLIT_FACET_TAG` with a slit).
    """
    import gmsh

    if slit is not None and not slit.length < geometry.outer_radius - geometry.core_radius:
        raise ValueError(f"RadialSlit.length = {slit.length} must be less than outer_radius - "
                         f"core_radius = {geometry.outer_radius - geometry.core_radius}")
    estimate = check_cell_count(geometry, max_cells)
    logger.info("bead mesh: about %d cells expected (limit %d)", estimate,
                MAX_BEAD_CELLS if max_cells is None else max_cells)

    initialized_here = not gmsh.isInitialized()
    if initialized_here:
        gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.model.add("bead")
    try:
        if comm.rank == rank:
            _build_bead_model(gmsh, geometry, slit)
        data = dolfinx.io.gmsh.model_to_mesh(gmsh.model, comm, rank, gdim=2)
    finally:
        gmsh.model.remove()
        if initialized_here:
            gmsh.finalize()
    check_bead_tags(data.cell_tags, data.facet_tags, comm)
    if slit is not None:
        check_bead_tags(data.cell_tags, data.facet_tags, comm, {"slit": SLIT_FACET_TAG})
    return data.mesh, data.cell_tags, data.facet_tags


def read_bead_mesh(filename: str, comm=MPI.COMM_WORLD, rank: int = 0):
    """Read a bead mesh from a gmsh ``.msh`` file with the physical groups of a bead.

    Raises:
        ValueError: if the file lacks one of the cell groups ``core``, ``middle``, ``shell``
            (tags 1, 2, 3) or the facet group ``outer`` (tag 10).
    """
    data = dolfinx.io.gmsh.read_from_msh(filename, comm, rank, gdim=2)
    check_bead_tags(data.cell_tags, data.facet_tags, comm)
    return data.mesh, data.cell_tags, data.facet_tags


def check_bead_tags(cell_tags, facet_tags, comm, facet_groups: dict[str, int] | None = None
                    ) -> None:
    """Raise ValueError unless every bead region and the outer surface are tagged (globally).

    ``facet_groups`` replaces :data:`BEAD_FACET_TAGS` as the facet groups demanded.
    """
    facet_groups = BEAD_FACET_TAGS if facet_groups is None else facet_groups
    for kind, tags, expected in (("cell", cell_tags, BEAD_CELL_TAGS),
                                 ("facet", facet_tags, facet_groups)):
        if tags is None:
            raise ValueError(f"the bead mesh has no {kind} physical groups; it needs "
                             f"{_describe(expected)}")
        present = set(np.unique(np.concatenate(comm.allgather(np.unique(tags.values)))).tolist())
        missing = {name: tag for name, tag in expected.items() if tag not in present}
        if missing:
            raise ValueError(f"the bead mesh lacks the {kind} physical group(s) "
                             f"{_describe(missing)} (present tags: {sorted(present)})")


def _describe(groups: dict[str, int]) -> str:
    return ", ".join(f"'{name}' (tag {tag})" for name, tag in groups.items())


def _build_bead_model(gmsh, g: BeadGeometry, slit: RadialSlit | None = None) -> None:
    occ = gmsh.model.occ
    disks = [occ.addDisk(0, 0, 0, r, r) for r in (g.core_radius, g.inner_radius, g.outer_radius)]
    tools = [(2, disks[0]), (2, disks[1])]
    if slit is not None:
        direction = np.array([np.cos(np.radians(slit.angle_degrees)),
                              np.sin(np.radians(slit.angle_degrees)), 0.0])
        mouth_xyz = g.outer_radius * direction
        tip_xyz = (g.outer_radius - slit.length) * direction
        # Fragmenting with the segment embeds it in the shell (and the middle, if it reaches
        # there) and splits the outer circle at the mouth.
        tools.append((1, occ.addLine(occ.addPoint(*mouth_xyz), occ.addPoint(*tip_xyz))))
    fragments, children = occ.fragment([(2, disks[2])], tools)
    occ.synchronize()
    centre = occ.addPoint(0, 0, 0)
    occ.synchronize()

    def radius_of(surface: int) -> float:
        bbox = gmsh.model.getBoundingBox(2, surface)
        return bbox[3]

    surfaces = sorted((s for d, s in fragments if d == 2), key=radius_of)
    core, middle, shell = surfaces
    gmsh.model.mesh.embed(0, [centre], 2, core)
    for name, surface in zip(("core", "middle", "shell"), surfaces, strict=True):
        gmsh.model.addPhysicalGroup(2, [surface], BEAD_CELL_TAGS[name], name=name)
    outer = [c for _, c in gmsh.model.getBoundary([(2, shell)], oriented=False)
             if abs(radius_of_curve(gmsh, c) - g.outer_radius) < 1e-6 * g.outer_radius]
    gmsh.model.addPhysicalGroup(1, outer, BEAD_FACET_TAGS["outer"], name="outer")
    if slit is not None:
        slit_curves = sorted({c for _, c in children[-1]})
        gmsh.model.addPhysicalGroup(1, slit_curves, SLIT_FACET_TAG, name="slit")
        tol = 1e-6 * g.outer_radius
        mouth = gmsh.model.getEntitiesInBoundingBox(*(mouth_xyz - tol), *(mouth_xyz + tol), 0)
        if len(mouth) != 1:
            raise RuntimeError(f"gmsh: expected one point at the slit mouth, found {mouth}")
        mouth_group = gmsh.model.addPhysicalGroup(0, [mouth[0][1]])

    # Fine through the whole shell, graded to interior_size at the centre.
    field = gmsh.model.mesh.field
    distance = field.add("Distance")
    field.setNumbers(distance, "CurvesList", outer)
    field.setNumber(distance, "Sampling", 400)
    threshold = field.add("Threshold")
    field.setNumber(threshold, "InField", distance)
    field.setNumber(threshold, "SizeMin", g.surface_size)
    field.setNumber(threshold, "SizeMax", g.interior_size)
    field.setNumber(threshold, "DistMin", g.outer_radius - g.inner_radius)
    field.setNumber(threshold, "DistMax", g.outer_radius)
    background = threshold
    if slit is not None:
        # surface_size along the slit also where it leaves the shell, graded as the shell is;
        # inside the shell this field is never below the first.
        slit_distance = field.add("Distance")
        field.setNumbers(slit_distance, "CurvesList", slit_curves)
        field.setNumber(slit_distance, "Sampling", 400)
        slit_threshold = field.add("Threshold")
        field.setNumber(slit_threshold, "InField", slit_distance)
        field.setNumber(slit_threshold, "SizeMin", g.surface_size)
        field.setNumber(slit_threshold, "SizeMax", g.interior_size)
        field.setNumber(slit_threshold, "DistMin", 0.0)
        field.setNumber(slit_threshold, "DistMax", g.inner_radius)
        background = field.add("Min")
        field.setNumbers(background, "FieldsList", [threshold, slit_threshold])
    field.setAsBackgroundMesh(background)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromPoints", 0)
    gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
    gmsh.option.setNumber("Mesh.Algorithm", 6)
    gmsh.model.mesh.generate(2)
    if slit is not None:
        _cut_along(gmsh, SLIT_FACET_TAG, mouth_group)


def _cut_along(gmsh, curve_group: int, mouth_group: int) -> None:
    """Duplicate the nodes on the physical curve ``curve_group`` (gmsh's Crack plugin).

    The end points of the curve stay shared except those in the physical point group
    ``mouth_group`` (the crack is open there), which is removed afterwards. The plugin puts the
    duplicated line elements in a new curve in ``curve_group``, so the group holds both faces.
    """
    options = {"Dimension": 1, "PhysicalGroup": curve_group,
               "OpenBoundaryPhysicalGroup": mouth_group, "NewPhysicalGroup": 0,
               "NormalX": 0, "NormalY": 0, "NormalZ": 1, "SwapOrientation": 0, "DebugView": 0}
    for name, value in options.items():  # plugin options outlive the model: set them all
        gmsh.plugin.setNumber("Crack", name, value)
    gmsh.plugin.run("Crack")
    gmsh.model.removePhysicalGroups([(0, mouth_group)])
    # The plugin leaves a gap in the node tags; dolfinx.io.gmsh needs them to be 1, ..., N.
    gmsh.model.mesh.renumberNodes()


def radius_of_curve(gmsh, curve: int) -> float:
    """Largest |x| on a curve's bounding box (the radius of a circle centred at the origin)."""
    x0, y0, _, x1, y1, _ = gmsh.model.getBoundingBox(1, curve)
    return max(abs(x0), abs(y0), abs(x1), abs(y1))
