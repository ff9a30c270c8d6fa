"""The bead meshed with a radial slit: a cut with duplicated nodes, both faces tagged."""

from dolfinx_xfem.materials import ParameterError
from dolfinx_xfem.meshes import (
    BEAD_FACET_TAGS,
    SLIT_FACET_TAG,
    BeadGeometry,
    RadialSlit,
    create_bead_mesh,
)

import dolfinx
import numpy as np
import pytest
import ufl
from mpi4py import MPI

GEOMETRY = BeadGeometry(surface_size=0.02, interior_size=0.08)
SLIT = RadialSlit(angle_degrees=45.0, length=0.05)


@pytest.fixture(scope="module")
def slit_mesh():
    return create_bead_mesh(GEOMETRY, MPI.COMM_SELF, slit=SLIT)


def _direction(slit):
    theta = np.radians(slit.angle_degrees)
    return np.array([np.cos(theta), np.sin(theta)])


def _facet_vertices(mesh, facets):
    """Coordinates (facet, vertex, xy) of the end points of P1 facets."""
    return mesh.geometry.x[dolfinx.mesh.entities_to_geometry(mesh, 1, facets)][:, :, :2]


def test_area_and_supports(slit_mesh):
    mesh, _, _ = slit_mesh
    area = dolfinx.fem.assemble_scalar(dolfinx.fem.form(1.0 * ufl.dx(domain=mesh)))
    R = GEOMETRY.outer_radius
    assert area == pytest.approx(np.pi * R**2, rel=1e-3)
    x = mesh.geometry.x[:, :2]
    for point in ((0.0, 0.0), (GEOMETRY.core_radius, 0.0)):
        assert np.sum(np.linalg.norm(x - point, axis=1) < 1e-12) == 1


def test_slit_faces_are_tagged_and_have_twice_its_length(slit_mesh):
    mesh, _, facet_tags = slit_mesh
    slit_facets = facet_tags.find(SLIT_FACET_TAG)
    ends = _facet_vertices(mesh, slit_facets)
    lengths = np.linalg.norm(ends[:, 0] - ends[:, 1], axis=1)
    assert lengths.sum() == pytest.approx(2 * SLIT.length, rel=1e-10)
    assert lengths.max() <= GEOMETRY.surface_size * (1 + 1e-6)
    # All on the segment from the outer surface to the tip.
    d = _direction(SLIT)
    normal = np.array([-d[1], d[0]])
    assert np.all(np.abs(ends @ normal) < 1e-9)
    r = ends @ d
    R = GEOMETRY.outer_radius
    assert np.all((r > R - SLIT.length - 1e-9) & (r < R + 1e-9))
    # Each mesh edge along the slit is there twice, once per face.
    edges = {tuple(sorted(np.round(pair, 9))) for pair in r}
    assert len(slit_facets) == 2 * len(edges)
    # The outer surface keeps its tag.
    assert len(facet_tags.find(BEAD_FACET_TAGS["outer"])) > 0


def test_slit_nodes_are_duplicated_except_the_tip(slit_mesh):
    mesh, _, facet_tags = slit_mesh
    slit_facets = facet_tags.find(SLIT_FACET_TAG)
    vertices = np.unique(dolfinx.mesh.entities_to_geometry(mesh, 1, slit_facets))
    points, counts = np.unique(np.round(mesh.geometry.x[vertices, :2], 9), axis=0,
                               return_counts=True)
    r = points @ _direction(SLIT)
    tip, mouth = np.argmin(r), np.argmax(r)
    assert r[tip] == pytest.approx(GEOMETRY.outer_radius - SLIT.length, abs=1e-9)
    assert r[mouth] == pytest.approx(GEOMETRY.outer_radius, abs=1e-9)
    assert counts[tip] == 1
    assert np.all(np.delete(counts, tip) == 2)
    assert len(vertices) == 2 * len(points) - 1


def test_slit_faces_are_exterior_with_the_cells_on_opposite_sides(slit_mesh):
    mesh, _, facet_tags = slit_mesh
    mesh.topology.create_connectivity(1, 2)
    exterior = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    slit_facets = facet_tags.find(SLIT_FACET_TAG)
    outer_facets = facet_tags.find(BEAD_FACET_TAGS["outer"])
    assert np.all(np.isin(slit_facets, exterior))
    assert np.all(np.isin(outer_facets, exterior))
    assert len(exterior) == len(slit_facets) + len(outer_facets)
    f2c = mesh.topology.connectivity(1, 2)
    cells = np.array([f2c.links(f)[0] for f in slit_facets])
    centroids = mesh.geometry.x[mesh.geometry.dofmaps[0]][cells, :, :2].mean(axis=1)
    d = _direction(SLIT)
    side = np.sign(centroids @ np.array([-d[1], d[0]]))
    assert np.sum(side > 0) == np.sum(side < 0) == len(slit_facets) // 2


def test_without_a_slit_there_is_no_slit_tag():
    _, _, facet_tags = create_bead_mesh(GEOMETRY, MPI.COMM_SELF)
    assert SLIT_FACET_TAG not in facet_tags.values
    assert BEAD_FACET_TAGS == {"outer": 10}


def test_slit_is_checked():
    with pytest.raises(ParameterError):
        RadialSlit(length=0.0)
    with pytest.raises(ValueError, match="core_radius"):
        create_bead_mesh(GEOMETRY, MPI.COMM_SELF, slit=RadialSlit(length=0.3))
