"""Steady flow along a crack of fixed opening in an impermeable matrix: the cubic law.

A crack across the unit square (mouths on the bottom and top) with a uniform opening w; the
crack chemical potential μ_d is held at μ₁ and μ₂ on the boundary facets that hold the mouths.
In steady state q_d = −(w³/12 μ_visc) ∂μ_d/∂s is uniform and μ_d linear along the crack, which
the P1 crack field represents exactly: the discharge must match (w³/12μ)(μ₁ − μ₂)/L.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.physics.crack_flow import channel_flux, channel_residual

import basix.ufl
import dolfinx
import numpy as np
import pytest
import scipy.sparse.linalg
import ufl
from dolfinx import fem
from mpi4py import MPI
from unit_square import chord

VISCOSITY = 1e-9  # MPa·s
OPENING = 2e-3  # mm


@pytest.mark.parametrize("angle", [1.3, 1.9])
def test_steady_channel_flow_is_the_cubic_law(angle):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 9, 9)
    t = np.array([np.cos(angle), np.sin(angle)])
    centre = np.array([0.47, 0.52])
    cut = xfem.compute_cut(mesh, xfem.Crack([centre - 2 * t, centre + 2 * t]))
    space = xfem.create_enriched_functionspace(
        mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,)),
               basix.ufl.element("P", "triangle", 1)], crack_fields=[1])
    enrichment = xfem.Enrichment(space, cut)
    W = space.function_space
    w = fem.Function(W)
    (_, mu_d), _ = space.split(w)
    (_, eta), _ = space.split(ufl.TestFunction(W))
    n = xfem.crack_normal(mesh)
    dGamma = xfem.crack_measure(mesh)
    opening = fem.Constant(mesh, OPENING)
    dt = fem.Constant(mesh, 1.0)
    # Steady state: the opening does not change, so only the channel flow remains. μ_d is a
    # crack field: the same on both faces.
    residual = channel_residual(opening, opening, opening, mu_d("+"), eta("+"), n, dt,
                                VISCOSITY, dGamma)
    J = xfem.form(ufl.derivative(residual, w), enrichment)
    A = fem.assemble_matrix(J).to_scipy().tocsr()

    # The crack's ends on the boundary, and the exact linear field along it.
    s = np.array(chord(centre, t))
    length = s[1] - s[0]
    mu1, mu2 = -0.3, 0.1
    V, mu_map = collapse(W.sub(1))
    x = V.tabulate_dof_coordinates()[:, :2]
    exact = mu1 + (mu2 - mu1) * (((x - centre) @ t) - s[0]) / length
    # The crack is open to the outside at its mouths: μ_d is held on the mouths' facets.
    held = enrichment.mouth_dofs(1)
    held = np.unique(held)
    assert len(held) >= 4
    inactive = np.unique(np.concatenate([bc.dof_indices()[0] for bc in enrichment.bcs]))
    free = np.setdiff1d(np.setdiff1d(mu_map, inactive), held)
    values = np.zeros(A.shape[0])
    lookup = {int(d): i for i, d in enumerate(mu_map)}
    values[held] = exact[[lookup[int(d)] for d in held]]
    values[free] = scipy.sparse.linalg.spsolve(A[free][:, free].tocsc(),
                                               -A[free][:, held] @ values[held])
    w.x.array[:] = values
    # Discharge along the crack, averaged over its length: ∫ q_d ds / L.
    discharge = fem.assemble_scalar(xfem.form(
        channel_flux(opening, mu_d("+"), n, VISCOSITY) * dGamma, enrichment)) / length
    cubic_law = -(OPENING**3 / (12 * VISCOSITY)) * (mu2 - mu1) / length
    print(f"angle {angle}: discharge {discharge:.12e}, cubic law {cubic_law:.12e}, "
          f"rel. error {discharge / cubic_law - 1:.1e}")
    assert discharge == pytest.approx(cubic_law, rel=1e-6)
    mu_values = values[mu_map]
    crack_nodes = np.setdiff1d(np.arange(len(x)), [lookup[int(d)] for d in inactive
                                                   if int(d) in lookup])
    np.testing.assert_allclose(mu_values[crack_nodes], exact[crack_nodes], atol=1e-10)
