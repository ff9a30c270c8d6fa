"""Crack growth and nucleation through the library (:class:`xfem.CrackGrowth`), no gel.

* An elastic plate (P2, plane strain) clamped on its right edge, pulled up on its top and down
  on its bottom, with an edge crack along its symmetry line y = 0.5 (mode I): below the
  strength nothing grows; above it every event adds one element, the tip lies on an element
  edge (off its vertices) after every event, and the path stays straight (2°). On a structured
  and an unstructured gmsh mesh of the same size the paths agree within two element sizes.
* The same plate pushed together (the tip region in compression) never grows, however weak.
* A disk under uniform hoop tension (an analytic stress field) nucleates floor(C / spacing) ± 1
  cracks around its circumference C, no two closer than the spacing, at the same sites on 1
  and 2 ranks (``nucleation_script.py``).
* Bad growth parameters are refused with the parameter's name.
"""

from dolfinx_xfem import xfem
from dolfinx_xfem.meshes import BEAD_FACET_TAGS, BeadGeometry, create_bead_mesh

import math

import basix.ufl
import dolfinx
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI
from mpi_scripts import run_json
from test_xfem_conforming import sigma, solve

N = 21  # odd: the crack line y = 0.5 is not a grid line
H = 1.0 / N


def unstructured_square(h):
    import gmsh

    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.model.add("square")
        gmsh.model.occ.addRectangle(0, 0, 0, 1, 1)
        gmsh.model.occ.synchronize()
        gmsh.model.addPhysicalGroup(2, [1], 1)
        gmsh.option.setNumber("Mesh.MeshSizeMax", h)
        gmsh.option.setNumber("Mesh.MeshSizeMin", h)
        gmsh.model.mesh.generate(2)
        return dolfinx.io.gmsh.model_to_mesh(gmsh.model, MPI.COMM_WORLD, 0, gdim=2).mesh
    finally:
        gmsh.finalize()


class Plate:
    """The clamped plate with top/bottom tractions ±T and one crack, forms compiled once."""

    def __init__(self, mesh, crack, load=1.0):
        self.mesh = mesh
        self.space = xfem.create_enriched_functionspace(
            mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
        W = self.space.function_space
        (u,), _ = self.space.split(ufl.TrialFunction(W))
        (v,), _ = self.space.split(ufl.TestFunction(W))
        fdim = 1
        mesh.topology.create_connectivity(fdim, 2)
        right = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[0], 1))
        top = dolfinx.mesh.locate_entities_boundary(mesh, fdim, lambda x: np.isclose(x[1], 1))
        bottom = dolfinx.mesh.locate_entities_boundary(mesh, fdim,
                                                       lambda x: np.isclose(x[1], 0))
        facets = np.concatenate([top, bottom])
        order = np.argsort(facets)
        tags = dolfinx.mesh.meshtags(mesh, fdim, facets[order], np.concatenate(
            [np.full_like(top, 1), np.full_like(bottom, 2)])[order])
        ds = ufl.Measure("ds", domain=mesh, subdomain_data=tags)
        self._bcs = [fem.dirichletbc(0.0, fem.locate_dofs_topological(W.sub(0).sub(c), fdim,
                                                                     right), W.sub(0).sub(c))
                     for c in range(2)]
        T = fem.Constant(mesh, load)
        self.compiled_a = xfem.compile_form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx,
                                            self.space)
        self.compiled_L = xfem.compile_form(T * v[1] * ds(1) - T * v[1] * ds(2), self.space)
        self.w = fem.Function(W)
        Q = fem.functionspace(mesh, ("DG", 0))
        self.strength = fem.Function(Q)
        self.strength.x.array[:] = 1.0
        self.update([crack])

    def update(self, cracks):
        self.enrichment = xfem.Enrichment(self.space, xfem.compute_cut(self.mesh, cracks))
        a = xfem.create_form(self.compiled_a, self.enrichment)
        L = xfem.create_form(self.compiled_L, self.enrichment)
        w = solve(a, L, self._bcs + self.enrichment.bcs, self.space.function_space)
        self.w.x.array[:] = w.x.array  # the Function the growth's stress expression reads
        self.cracks = list(self.enrichment.cut.cracks)

    def growth(self, l_a=1.5 * H):
        (u,), _ = self.space.split(self.w)
        criterion = xfem.GrowthCriterion(averaging_length=l_a)
        return xfem.CrackGrowth(self.space, sigma(u), self.strength, criterion)

    def grow(self, growth, rounds):
        """Solve–check–update ``rounds`` times (the solution is re-solved on every state)."""
        events = []
        for _ in range(rounds):
            result = growth.check(self.cracks, self.enrichment)
            events += result.events
            if not result.changed:
                break
            self.update(result.cracks)
        return events


def edge_crack():
    return xfem.Crack([[-0.1, 0.5], [0.31, 0.5]])


def mesh_edges(mesh):
    mesh.topology.create_entities(1)
    nodes = dolfinx.mesh.entities_to_geometry(
        mesh, 1, np.arange(mesh.topology.index_map(1).size_local, dtype=np.int32))
    return mesh.geometry.x[nodes][:, :, :2]


def on_an_edge(point, edges, margin=0.05):
    """Distance to the nearest edge, and the tip's relative distance to that edge's ends."""
    a, b = edges[:, 0], edges[:, 1]
    e = b - a
    s = np.einsum("ek,ek->e", point - a, e) / np.einsum("ek,ek->e", e, e)
    d = np.linalg.norm(a + np.clip(s, 0, 1)[:, None] * e - point, axis=1)
    k = int(np.argmin(d))
    return d[k], min(s[k], 1 - s[k])


@pytest.fixture(scope="module")
def plate_solve():
    """The plate's stress at the initial tip, as t* with a unit strength."""
    plate = Plate(dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, N, N), edge_crack())
    growth = plate.growth()
    plate.strength.x.array[:] = 1e9
    traction = growth.check(plate.cracks, plate.enrichment).max_ratio * 1e9
    return plate, growth, traction


def test_no_growth_below_the_strength(plate_solve):
    plate, growth, traction = plate_solve
    assert traction > 0
    plate.strength.x.array[:] = 1.02 * traction
    result = growth.check(plate.cracks, plate.enrichment)
    assert not result.events and len(result.cracks) == 1
    np.testing.assert_array_equal(result.cracks[0].points, plate.cracks[0].points)
    assert result.max_ratio == pytest.approx(1 / 1.02, rel=1e-12)


def grown_path(mesh, traction_factor, rounds):
    plate = Plate(mesh, edge_crack())
    growth = plate.growth()
    plate.strength.x.array[:] = 1e9
    traction = growth.check(plate.cracks, plate.enrichment).max_ratio * 1e9
    plate.strength.x.array[:] = traction_factor * traction
    start = plate.cracks[0].points.copy()
    events = plate.grow(growth, rounds)
    return plate, start, events


def check_path(plate, start, events, h):
    edges = mesh_edges(plate.mesh)
    path = plate.cracks[0].points
    assert len(events) >= 4 and all(e.kind == "propagate" for e in events)
    assert len(path) == len(start) + len(events)
    cell_size = np.max(np.linalg.norm(np.diff(edges, axis=1)[:, 0], axis=1))
    for k, event in enumerate(events):
        new = np.array(event.new_tip)
        np.testing.assert_allclose(new, path[len(start) + k], rtol=0, atol=1e-14)
        distance, from_vertex = on_an_edge(new, edges)
        assert distance < 1e-12 and from_vertex > 0.05 - 1e-9
        assert np.linalg.norm(new - np.array(event.position)) <= cell_size * (1 + 1e-12)
    d = path[-1] - start[-1]
    angle = math.degrees(math.atan2(abs(d[1]), d[0]))
    print(f"{len(events)} events, tip {start[-1]} -> {path[-1]}, angle {angle:.3f} deg")
    assert angle < 2.0


def test_mode_one_grows_straight_one_element_per_event(plate_solve):
    structured = grown_path(dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, N, N), 0.9, 6)
    check_path(*structured, H)
    unstructured = grown_path(unstructured_square(H), 0.9, 6)
    check_path(*unstructured, H)
    # the paths agree within two element sizes where both exist
    a, b = structured[0].cracks[0].points, unstructured[0].cracks[0].points
    x = np.linspace(0.31, min(a[-1, 0], b[-1, 0]), 50)
    gap = np.abs(np.interp(x, a[:, 0], a[:, 1]) - np.interp(x, b[:, 0], b[:, 1]))
    print(f"largest gap between the paths {gap.max():.3g} (h = {H})")
    assert gap.max() < 2 * H


def test_a_tip_stops_before_a_barrier():
    """The cells right of x = 11 h are a barrier: the tip grows to them and stops, once."""
    plate = Plate(dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, N, N), edge_crack())
    midpoints = dolfinx.mesh.compute_midpoints(
        plate.mesh, 2, np.arange(plate.mesh.topology.index_map(2).size_local
                                 + plate.mesh.topology.index_map(2).num_ghosts, dtype=np.int32))
    (u,), _ = plate.space.split(plate.w)
    growth = xfem.CrackGrowth(plate.space, sigma(u), plate.strength,
                              xfem.GrowthCriterion(averaging_length=1.5 * H),
                              barrier_cells=np.flatnonzero(midpoints[:, 0] > 11 * H))
    plate.strength.x.array[:] = 1e9
    traction = growth.check(plate.cracks, plate.enrichment).max_ratio * 1e9
    plate.strength.x.array[:] = 0.5 * traction  # every tip would grow
    events = plate.grow(growth, 12)
    kinds = [e.kind for e in events]
    assert kinds[-1] == "arrest" and kinds.count("arrest") == 1
    assert all(k == "propagate" for k in kinds[:-1]) and len(kinds) > 2
    tip = plate.cracks[0].points[-1]
    assert 10 * H - 1e-12 <= tip[0] <= 11 * H + 1e-12  # in the last column before it
    assert growth.arrested == [(plate.cracks[0].name, "end")]
    assert not growth.check(plate.cracks, plate.enrichment).events  # it stays stopped


def test_a_tip_in_compression_never_grows():
    plate = Plate(dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, N, N), edge_crack(),
                  load=-1.0)
    growth = plate.growth()
    plate.strength.x.array[:] = 1e-9
    result = growth.check(plate.cracks, plate.enrichment)
    assert not result.events and result.max_ratio < 0


def test_bad_parameters_are_refused():
    with pytest.raises(ValueError, match="averaging_length"):
        xfem.GrowthCriterion(averaging_length=0.0)
    with pytest.raises(ValueError, match="kink_limit_degrees"):
        xfem.GrowthCriterion(averaging_length=0.1, kink_limit_degrees=120.0)
    with pytest.raises(ValueError, match="vertex_margin"):
        xfem.GrowthCriterion(averaging_length=0.1, vertex_margin=0.6)
    with pytest.raises(ValueError, match="spacing"):
        xfem.GrowthCriterion(averaging_length=0.1, spacing=-1.0)


COARSE_BEAD = BeadGeometry(surface_size=0.02, interior_size=0.08)


def hoop_tension_growth(spacing):
    mesh, _, facet_tags = create_bead_mesh(COARSE_BEAD, MPI.COMM_WORLD)
    space = xfem.create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 1, shape=(2,))])
    x = ufl.SpatialCoordinate(mesh)
    r = ufl.sqrt(x[0] ** 2 + x[1] ** 2)
    e_theta = ufl.as_vector([-x[1] / r, x[0] / r])
    stress = 2.0 * ufl.outer(e_theta, e_theta)
    strength = fem.Function(fem.functionspace(mesh, ("DG", 0)))
    strength.x.array[:] = 1.0
    candidates = xfem.boundary_candidates(mesh, facet_tags.find(BEAD_FACET_TAGS["outer"]))
    criterion = xfem.GrowthCriterion(averaging_length=0.03, spacing=spacing)
    growth = xfem.CrackGrowth(space, stress, strength, criterion, candidates=candidates)
    return mesh, space, growth


def nucleated_sites(spacing):
    mesh, space, growth = hoop_tension_growth(spacing)
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, []))
    result = growth.check([], enrichment)
    # the new cracks are valid XFEM cracks: they cut, enrich and hold their mouths outside
    xfem.Enrichment(space, xfem.compute_cut(mesh, result.cracks))
    return result


def test_uniform_hoop_tension_nucleates_at_the_spacing():
    spacing = 30 * 0.02
    result = nucleated_sites(spacing)
    sites = np.array([e.position for e in result.events])
    assert all(e.kind == "nucleate" for e in result.events)
    circumference = 2 * math.pi * 0.5
    print(f"{len(sites)} cracks, floor(C / spacing) = {math.floor(circumference / spacing)}")
    assert abs(len(sites) - math.floor(circumference / spacing)) <= 1
    distances = np.linalg.norm(sites[:, None] - sites[None], axis=2)
    assert distances[np.triu_indices(len(sites), 1)].min() >= spacing
    for crack, site in zip(result.cracks, sites, strict=True):
        inward = -site / np.linalg.norm(site)
        t = (crack.points[-1] - crack.points[0]) / crack.length
        assert math.degrees(math.acos(min(1.0, t @ inward))) < 1.0  # normal to the hoop stress
        assert np.linalg.norm(crack.points[0]) > 0.5  # the mouth lies outside


def test_spacing_smaller_than_an_element_is_refused():
    with pytest.raises(ValueError, match="spacing"):
        hoop_tension_growth(spacing=0.005)


@pytest.mark.mpi
def test_nucleation_sites_same_on_1_and_2_ranks():
    serial, parallel = (np.array(run_json("nucleation_script.py", ranks)) for ranks in (1, 2))
    assert len(serial) >= 4
    np.testing.assert_allclose(parallel, serial, rtol=0, atol=1e-12)
