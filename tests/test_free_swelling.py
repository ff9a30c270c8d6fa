"""Free swelling to equilibrium, and the stress-free start, against independent references."""

import dolfinx_xfem as dx
from dolfinx_xfem._dolfinx import collapse

import dolfinx
import numpy as np
import pytest
from mpi4py import MPI
from reference_laws import effective_stress, osmotic_pressure
from scipy.optimize import brentq

SIDE = 0.1  # mm


def free_square(shear_modulus, n=4):
    """A traction-free square, bath on its whole boundary, rigid motions removed at 2 corners."""
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [SIDE, SIDE]], [n, n],
                                         diagonal=dolfinx.mesh.DiagonalType.crossed)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    mesh.topology.create_connectivity(1, 2)
    boundary = dolfinx.mesh.exterior_facet_indices(mesh.topology)
    supports = (dx.locate_point_constraints(mesh, (0, 0), (0, 1))
                + dx.locate_point_constraints(mesh, (SIDE, 0), (1,)))
    material = dx.Material(shear_modulus=shear_modulus)
    return dx.SwellingProblem(mesh, tags, {1: material}, dx.Environment(), boundary, supports)


def equilibrium_stretch(G):
    """λ with σ_e,xx(diag(λ, λ, 1)) = π(λ²): in-plane traction-free at μ = 0 (plane strain)."""
    def imbalance(stretch):
        F = np.diag([stretch, stretch, 1.0])
        return effective_stress(F, G)[0, 0] - osmotic_pressure(stretch**2)

    return brentq(imbalance, 1.0 + 1e-12, 10.0, xtol=1e-15, rtol=1e-15)


def mean_stretches(problem):
    F = problem.deformation_gradient
    area = SIDE**2
    return [problem.assemble_scalar(F[i, j] * problem.dx) / area for i, j in
            ((0, 0), (1, 1), (0, 1))]


@pytest.mark.parametrize("shear_modulus", [0.05, 1.0, 4.5])
def test_free_swelling_reaches_donnan_equilibrium(shear_modulus):
    problem = free_square(shear_modulus)
    stepping = dx.TimeStepping(end_time=1e5, initial_step=1e-3, max_step=1e4,
                               equilibrium_tolerance=1e-10)
    records = dx.run_time_loop(problem, dx.linear_ramp(problem.initial_chemical_potential, 0.0,
                                                       0.0), stepping, progress=False)
    assert records[-1].time < stepping.end_time, "did not reach equilibrium"
    expected = equilibrium_stretch(shear_modulus)
    fxx, fyy, fxy = mean_stretches(problem)
    print(f"G = {shear_modulus}: lambda = {fxx:.12f} (reference {expected:.12f}), "
          f"rel. error {abs(fxx - expected) / expected:.2e}, {len(records)} steps")
    assert abs(fxx - expected) / expected < 1e-6
    assert abs(fyy - expected) / expected < 1e-6
    assert abs(fxy) < 1e-9
    # Homogeneous: F is the same at every quadrature point (P2 holds the affine field exactly).
    F = problem.deformation_gradient
    deviation = problem.expression_at_quadrature_points(-abs(F[0, 0] - expected), 4)
    assert -problem.min_over_cells(deviation) < 1e-6 * expected


def test_stress_free_start_does_not_move():
    problem = free_square(4.0)
    assert problem.initial_chemical_potential == pytest.approx(-osmotic_pressure(1.0), rel=1e-13)
    mu0 = problem.initial_chemical_potential
    stepping = dx.TimeStepping(end_time=10.0, initial_step=0.1, max_step=1.0,
                               equilibrium_tolerance=0.0)
    records = dx.run_time_loop(problem, lambda t: mu0, stepping, progress=False)
    assert len(records) >= 10
    u_max = problem.mesh.comm.allreduce(np.max(np.abs(problem.w.x.array[
        collapse(problem.W.sub(0))[1]])), op=MPI.MAX)
    print(f"max |u| after {len(records)} steps at mu0: {u_max:.2e} mm")
    assert u_max < 1e-12
