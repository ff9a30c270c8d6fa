"""Pictures of the whole cracked bead (dolfinx_xfem.bead_pictures).

A coarse bead with one initial radial crack, a few steps towards a bath close to the initial
state (the crack opens a little). The cell values drawn on the split grid must be those of
the right cells and sides: checked against the cell centroids (x, y), against the split grid's
own P1 values of μ (exact for the P1 field μ), and by the sign of the hoop displacement on the
two faces of the open crack. Run as a script under ``mpiexec -n 2`` it checks the same on
the gathered grid of two ranks.
"""

import dolfinx_xfem  # noqa: F401  (loads the dolfinx wheel's MPI first)
from dolfinx_xfem import xfem
from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, create_bead_problem, hoop_stress
from dolfinx_xfem.bead_pictures import (
    gather_split_cell_grid,
    plot_crack_pattern,
    render_cracked_bead,
    split_cell_values,
)
from dolfinx_xfem.meshes import BeadGeometry

import dataclasses
import json
import pathlib
import subprocess
import sys
import tempfile

import basix
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

HERE = pathlib.Path(__file__).parent
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"
OUTER_RADIUS = 0.5


def cracked_bead(angle: float = 45.0):
    """The coarse bead with an open initial crack at ``angle`` degrees, after three steps."""
    study = dataclasses.replace(
        BeadStudy(), geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
        cracks=BeadCracks(initial=[BeadCrack(angle, 0.05)]))
    problem, _, _ = create_bead_problem(study)
    problem.boundary_chemical_potential.value = 0.9 * problem.initial_chemical_potential
    time = 0.0
    for dt in (0.01, 0.02, 0.05):
        result = problem.solve_step(dt)
        assert result.accepted, result
        problem.accept()
        time += dt
    return problem, time


def hoop_displacement(problem):
    x = ufl.SpatialCoordinate(problem.mesh)
    return (-x[1] * problem.u[0] + x[0] * problem.u[1]) / ufl.sqrt(x[0] ** 2 + x[1] ** 2)


def num_plain(problem) -> int:
    return problem.mesh.topology.index_map(2).size_local - len(problem.enrichment.xfem_cells)


def check_local_order(problem):
    """Cell values of this rank against independent values of the same split-grid cells."""
    points, triangles, mu = xfem.create_split_grid(problem.enrichment, problem.w, 1)
    centroids = points[triangles].mean(axis=1)
    x = ufl.SpatialCoordinate(problem.mesh)
    for i in range(2):  # the mean of a coordinate over a cell or piece is its centroid
        values = split_cell_values(problem, x[i])
        assert values.shape == (len(triangles),)
        assert np.allclose(values, centroids[:, i], rtol=0, atol=1e-12)
    # μ is P1: its mean over a piece is the mean of that side's values at the piece's vertices
    values = split_cell_values(problem, problem.mu)
    assert np.allclose(values, mu[triangles, 0].mean(axis=1), rtol=0, atol=1e-12)


def check_open_crack_sides(problem):
    """On every split cell the '+' pieces (Ω⁺, clockwise of the 45° crack) moved clockwise
    of the '−' pieces: the crack is open, and each piece got its own side's value."""
    values = split_cell_values(problem, hoop_displacement(problem))[num_plain(problem):]
    start, split_cells = 0, 0
    for pieces in problem.enrichment.pieces:
        sides = np.array([side for _, side in pieces])
        v = values[start:start + len(pieces)]
        start += len(pieces)
        if len(set(sides)) == 2:
            split_cells += 1
            assert v[sides == 1].max() < v[sides == 0].min(), (sides, v)
    assert start == len(values)
    return split_cells


def check_gathered_order(problem):
    """The gathered grid's cell data against its own gathered P1 values of μ (rank 0)."""
    grid = gather_split_cell_grid(problem, problem.mu, name="mu_cells", scalars={"mu": 1})
    if problem.mesh.comm.rank != 0:
        assert grid is None
        return
    cells = grid.faces.reshape(-1, 4)[:, 1:]
    expected = np.asarray(grid.point_data["mu"])[cells].mean(axis=1)
    assert np.allclose(grid.cell_data["mu_cells"], expected, rtol=0, atol=1e-12)


def distinct_colours(path) -> int:
    import matplotlib.image

    image = matplotlib.image.imread(str(path))[..., :3]
    return len(np.unique(np.round(image.reshape(-1, 3) * 255).astype(int), axis=0))


@pytest.fixture(scope="module")
def bead():
    return cracked_bead()


def test_cell_values_in_split_grid_order(bead):
    problem, _ = bead
    check_local_order(problem)
    check_gathered_order(problem)


def test_pieces_take_their_own_side(bead):
    problem, _ = bead
    assert check_open_crack_sides(problem) >= 3


def test_plain_cells_and_pieces_match_their_evaluations(bead):
    problem, _ = bead
    expr = hoop_stress(problem, problem.effective_stress())
    values = split_cell_values(problem, expr, quadrature_degree=4)
    mesh, enrichment = problem.mesh, problem.enrichment
    plain = np.setdiff1d(np.arange(mesh.topology.index_map(2).size_local),
                         enrichment.xfem_cells).astype(np.int32)
    points, weights = basix.make_quadrature(mesh.basix_cell(), 4)
    direct = fem.Expression(expr, points).eval(mesh, plain).reshape(len(plain), -1)
    assert np.allclose(values[:len(plain)], direct @ weights / weights.sum(), rtol=1e-12,
                       atol=1e-14)
    evaluator = xfem.QuadratureEvaluator(expr, problem.space, where="pieces",
                                         quadrature_degree=4)
    on_pieces = evaluator.evaluate(enrichment)
    expected = [np.average(on_pieces[k, p], weights=evaluator.weights)
                for k, pieces in enumerate(enrichment.pieces) for p in range(len(pieces))]
    assert np.allclose(values[len(plain):], expected, rtol=1e-12, atol=1e-14)
    assert np.all(np.isfinite(values))
    # The stress concentrates at the crack tip: the largest value is on a piece.
    assert np.argmax(values) >= len(plain)


def test_render_cracked_bead(bead, tmp_path):
    problem, time = bead
    expr = hoop_stress(problem, problem.effective_stress())
    files = []
    for strength, name in ((0.52, "default.png"), (0.03, "low_strength.png")):
        path = render_cracked_bead(problem, tmp_path / name, time=time, stress_expression=expr,
                                   strength=strength, outer_radius=OUTER_RADIUS)
        assert path == tmp_path / name and path.exists()
        assert path.stat().st_size > 10_000
        assert distinct_colours(path) > 50
        files.append(path)
    assert files[0].read_bytes() != files[1].read_bytes()
    print(f"\npictures: {[str(f) for f in files]}")


def test_render_errors_on_every_rank(bead, tmp_path):
    problem, time = bead
    with pytest.raises(OSError):
        render_cracked_bead(problem, tmp_path / "missing" / "bead.png", time=time,
                            stress_expression=problem.mu, strength=0.5,
                            outer_radius=OUTER_RADIUS)


def test_plot_crack_pattern(bead, tmp_path):
    problem, _ = bead
    grown = problem.cracks[0].grow([0.2, 0.28])
    path = plot_crack_pattern([grown], tmp_path / "cracks.png", outer_radius=OUTER_RADIUS,
                              radii=(0.2, 0.45))
    assert path.exists() and path.stat().st_size > 10_000
    assert distinct_colours(path) > 10


@pytest.mark.mpi
def test_pictures_on_two_ranks(tmp_path):
    result = subprocess.run([str(MPIEXEC) if MPIEXEC.exists() else "mpiexec", "-n", "2",
                             sys.executable, __file__, str(tmp_path)],
                            capture_output=True, text=True, timeout=300, cwd=HERE)
    assert result.returncode == 0, result.stderr[-3000:]
    report = json.loads(result.stdout.strip().splitlines()[-1])
    print(f"\n2 ranks: {report}")
    assert sum(report["xfem_cells"]) > 0
    assert pathlib.Path(report["picture"]).stat().st_size > 10_000


def main(directory: pathlib.Path) -> None:
    """The checks on every rank of MPI.COMM_WORLD, and one picture (``mpiexec -n 2``).

    The crack at 47° has XFEM cells on both ranks of the bead's current 2-rank partition (at
    45° they all lie on rank 0); the checks hold for any partition.
    """
    comm = MPI.COMM_WORLD
    problem, time = cracked_bead(47.0)  # on 2 ranks its XFEM cells lie on both
    check_local_order(problem)
    check_gathered_order(problem)
    split_cells = comm.allreduce(check_open_crack_sides(problem))
    assert split_cells >= 3
    expr = hoop_stress(problem, problem.effective_stress())
    path = render_cracked_bead(problem, directory / "bead_2_ranks.png", time=time,
                               stress_expression=expr, strength=0.03, outer_radius=OUTER_RADIUS)
    assert (path is not None) == (comm.rank == 0)
    try:
        render_cracked_bead(problem, directory / "missing" / "bead.png", time=time,
                            stress_expression=problem.mu, strength=0.5,
                            outer_radius=OUTER_RADIUS)
    except OSError:
        pass
    else:
        raise AssertionError("an unwritable file must raise OSError on every rank")
    pattern = plot_crack_pattern(problem.cracks, directory / "cracks_2_ranks.png",
                                 outer_radius=OUTER_RADIUS, radii=(0.2, 0.45), comm=comm)
    assert (pattern is not None) == (comm.rank == 0)
    xfem_cells = comm.gather(len(problem.enrichment.xfem_cells), root=0)
    if comm.rank == 0:
        print(json.dumps({"picture": str(path), "xfem_cells": xfem_cells,
                          "split_cells": split_cells}))


if __name__ == "__main__":
    main(pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else pathlib.Path(tempfile.mkdtemp()))
