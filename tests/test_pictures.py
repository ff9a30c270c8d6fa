"""What the pictures show, checked by numbers: the body's size in the image and its colours.

A coarse uncracked bead swells; drawn in one fixed view box at two times, the body's extent
in pixels must follow the deformed bead's extent computed from the displacement itself, to
three pixels (antialiasing colours one partial pixel at each edge, and the axes' box in the
image is known to half a pixel at each end), so the picture shows the swelling.
Colours: with the default range the colour bar's ends are the field's extremes (μ is P1, so
its extremes are nodal values), and the image holds the colour map's two end colours; a wider
range given by hand is the control, in which those colours are absent. On a cracked gel
square, :func:`dolfinx_xfem.xfem.plot_field`'s range lies within that of the two sides'
nodal values.
"""

from dolfinx_xfem import xfem
from dolfinx_xfem.bead import BeadStudy, create_bead_problem
from dolfinx_xfem.bead_pictures import view_box
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.plotting import plot_deformed_field

import dataclasses

import matplotlib
import matplotlib.image
import numpy as np
import pytest
from gel_square import gel_square

OUTER_RADIUS = 0.5
CHROMA = 40
"""A pixel of the body: max − min of its RGB values above this (every viridis colour has
more than 80; white, black and the greys of axes and outline have 0)."""


def body_pixels(picture) -> np.ndarray:
    """(rows, cols) mask of the coloured pixels inside the axes."""
    image = np.round(matplotlib.image.imread(str(picture.path))[..., :3] * 255).astype(int)
    left, right, top, bottom = picture.pixel_box
    inside = image[top + 2:bottom - 1, left + 2:right - 1]
    return inside.max(axis=2) - inside.min(axis=2) > CHROMA, inside


def pixel_extent(picture) -> tuple[float, float]:
    """The body's width and height in the view's length unit, from the image."""
    mask, _ = body_pixels(picture)
    cols, rows = np.nonzero(mask.any(axis=0))[0], np.nonzero(mask.any(axis=1))[0]
    left, right, top, bottom = picture.pixel_box
    xmin, xmax, ymin, ymax = picture.box
    per_pixel = ((xmax - xmin) / (right - left), (ymax - ymin) / (bottom - top))
    return ((cols[-1] - cols[0] + 1) * per_pixel[0], (rows[-1] - rows[0] + 1) * per_pixel[1])


def has_colour(inside: np.ndarray, mask: np.ndarray, rgb: np.ndarray, within: int = 6) -> bool:
    return bool(np.any(np.abs(inside[mask] - rgb).max(axis=1) <= within))


def cmap_end(name: str, end: int) -> np.ndarray:
    return np.round(np.array(matplotlib.colormaps[name](float(end))[:3]) * 255).astype(int)


@pytest.fixture(scope="module")
def swelling_bead():
    study = dataclasses.replace(BeadStudy(), geometry=BeadGeometry(surface_size=0.04,
                                                                   interior_size=0.1))
    problem, _, _ = create_bead_problem(study)
    problem.boundary_chemical_potential.value = problem.environment.bath_chemical_potential
    states = []
    for dt in (0.0, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 4.0):
        if dt > 0:
            result = problem.solve_step(dt)
            assert result.accepted, result
            problem.accept()
        if dt in (0.0, 4.0):  # the deformed extent from the P2 nodes, and μ's nodal range
            V, dofs = problem.W.sub(0).collapse()
            coords = V.tabulate_dof_coordinates()[:, :2] + problem.w.x.array[dofs].reshape(-1, 2)
            mu = problem.w.x.array[problem.W.sub(1).collapse()[1]]
            states.append((np.ptp(coords, axis=0), (mu.min(), mu.max())))
    return problem, states


def test_bead_grows_in_the_picture(swelling_bead, tmp_path):
    problem, states = swelling_bead
    # the problem holds the later state; the undeformed one is drawn with u = 0
    picture = plot_deformed_field(problem.mesh, problem.u, problem.mu, tmp_path / "late.png",
                                  box=view_box(OUTER_RADIUS), label="μ [MPa]")
    extent = np.array(pixel_extent(picture))
    expected = states[1][0]
    pixel = (picture.box[1] - picture.box[0]) / (picture.pixel_box[1] - picture.pixel_box[0])
    print(f"\nbody in the image {extent} mm, deformed bead {expected} mm, pixel {pixel:.2e} mm")
    assert np.all(np.abs(extent - expected) <= 3 * pixel)
    # the undeformed bead (2 R) is measurably smaller: the picture shows the swelling
    assert np.all(expected - 2 * OUTER_RADIUS > 10 * pixel)
    first = plot_deformed_field(problem.mesh, None, problem.mu, tmp_path / "reference.png",
                                box=view_box(OUTER_RADIUS))
    early = np.array(pixel_extent(first))
    assert np.all(np.abs(early - states[0][0]) <= 3 * pixel)
    assert np.all(extent - early > 10 * pixel)


def test_colour_range_is_the_fields(swelling_bead, tmp_path):
    problem, states = swelling_bead
    low, high = states[1][1]
    picture = plot_deformed_field(problem.mesh, problem.u, problem.mu, tmp_path / "mu.png",
                                  box=view_box(OUTER_RADIUS))
    assert picture.cmap == "viridis"  # μ < 0 everywhere: one-signed, sequential
    assert picture.clim == pytest.approx((low, high), rel=1e-12, abs=1e-14)
    mask, inside = body_pixels(picture)
    for end in (0, 1):
        assert has_colour(inside, mask, cmap_end("viridis", end)), end
    span = high - low
    wide = plot_deformed_field(problem.mesh, problem.u, problem.mu, tmp_path / "wide.png",
                               box=view_box(OUTER_RADIUS), clim=(low - span, high + span))
    mask, inside = body_pixels(wide)
    for end in (0, 1):
        assert not has_colour(inside, mask, cmap_end("viridis", end)), end


def test_cracked_field_in_one_call(tmp_path):
    problem = gel_square([[0.3, -0.1], [0.5, 0.45]], n=12)
    mu0 = problem.initial_chemical_potential
    for k in range(3):  # towards the bath in three steps
        problem.boundary_chemical_potential.value = mu0 * (1.0 - 0.3 * (k + 1))
        assert problem.solve_step(0.05).accepted
        problem.accept()
    picture = xfem.plot_field(problem.enrichment, problem.w, tmp_path / "mu.png", field=1,
                              label="μ [MPa]", box=(-0.2, 1.2, -0.2, 1.2))
    mu = problem.w.x.array[problem.space.collapsed(1)[1]]
    enriched = problem.w.x.array[problem.space.collapsed(problem.space.enriched_subspace(1))[1]]
    # the extremes of the two sides' P1 fields: û + (s − H_i) ũ at the nodes
    sides = [mu + (s - problem.enrichment.node_side[1]) * enriched for s in (0, 1)]
    assert picture.clim[0] >= min(v.min() for v in sides) - 1e-12
    assert picture.clim[1] <= max(v.max() for v in sides) + 1e-12
    assert picture.clim[1] - picture.clim[0] > 0.5 * (max(mu.max(), 0) - mu.min())
    mask, inside = body_pixels(picture)
    assert mask.sum() > 0.3 * mask.size


def test_a_view_box_with_nothing_in_it_is_its_own_error(tmp_path):
    from dolfinx_xfem.xfem import EmptyViewError, draw_triangles

    triangles = np.array([[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]])
    with pytest.raises(EmptyViewError, match="nothing is drawn in the view box"):
        draw_triangles(triangles, np.array([1.0]), tmp_path / "empty.png",
                       box=(5.0, 6.0, 5.0, 6.0), clim="view")
    assert not (tmp_path / "empty.png").exists()
