"""A strip pulled apart through a cohesive crack across it (XFEM, history, Newton).

The strip [0, 1] × [0, L] is cut by a straight crack across it at x = 0.51, on a mesh that
ignores it (mode I: the opening is uniform). The left end is held, the right end pulled
(u_x = δ); the bulk is linear elastic and stiff enough that the response is stable in
displacement control. After full separation the work of the end force must be G_c L (paper
eq. 14 integrates to G_c); the force follows the law's curve on loading and its secant on
unloading and reloading, which create no energy.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw

import basix.ufl
import dolfinx
import numpy as np
import pytest
import ufl
from dolfinx import fem
from mpi4py import MPI

LENGTH = 0.25  # crack length = strip height [mm]
E, NU = 100.0, 0.0
LAW = CohesiveLaw(initial_opening=1e-5, shear_stiffness=1.0, contact_stiffness=1e4)
TAU, G_C = 0.52, 0.01  # strength and toughness of the strip's material
DEGREE_Q = 4


class Strip:
    def __init__(self, degree):
        mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[0, 0], [1, LENGTH]], [16, 4])
        self.mesh = mesh
        cut = xfem.compute_cut(mesh, xfem.Crack([[0.51, -0.1], [0.51, LENGTH + 0.1]]))
        space = xfem.create_enriched_functionspace(
            mesh, [basix.ufl.element("P", "triangle", degree, shape=(2,))])
        self.space, self.enrichment = space, xfem.Enrichment(space, cut)
        self.history = xfem.InterfaceHistory(self.enrichment, DEGREE_Q, name="kappa")
        W = space.function_space
        self.w = fem.Function(W)
        (u,), _ = space.split(self.w)
        (v,), _ = space.split(ufl.TestFunction(W))
        n = xfem.crack_normal(mesh)
        lmbda, mu = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))
        eps = ufl.sym(ufl.grad(u))
        sigma = 2 * mu * eps + lmbda * ufl.tr(eps) * ufl.Identity(2)
        dGamma = xfem.crack_measure(mesh, metadata={"quadrature_degree": DEGREE_Q})
        jump = xfem.jump(u)
        traction = LAW.traction(jump, n, self.history.function("+"), TAU, G_C)
        F = (ufl.inner(sigma, ufl.grad(v)) * ufl.dx
             + ufl.dot(traction, xfem.jump(v)) * dGamma)
        histories = [self.history]
        compiled_F = xfem.compile_form(F, space, histories=histories)
        self.force_form = xfem.form(ufl.dot(traction, n) * dGamma, self.enrichment,
                                    histories=histories)
        self.opening_form = xfem.form(ufl.dot(jump, n) * dGamma, self.enrichment)
        self.updated_history = xfem.QuadratureEvaluator(
            LAW.updated_history(ufl.dot(jump, n), self.history.function("+")), space,
            where="crack", quadrature_degree=DEGREE_Q, histories=histories)
        Wx, Wy = W.sub(0).sub(0), W.sub(0).sub(1)
        left = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[0], 0))
        right = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[0], 1))
        corners = dolfinx.mesh.locate_entities_boundary(
            mesh, 0, lambda x: np.isclose(x[1], 0) & (np.isclose(x[0], 0) | np.isclose(x[0], 1)))
        mesh.topology.create_connectivity(1, 2)
        self.pull = fem.Constant(mesh, 0.0)
        bcs = [fem.dirichletbc(0.0, fem.locate_dofs_topological(Wx, 1, left), Wx),
               fem.dirichletbc(self.pull, fem.locate_dofs_topological(Wx, 1, right), Wx),
               fem.dirichletbc(0.0, fem.locate_dofs_topological(Wy, 0, corners), Wy)]
        self.problem = xfem.NonlinearProblem(
            compiled_F, self.w, self.enrichment, bcs=bcs, petsc_options_prefix=f"strip{degree}_",
            petsc_options={"snes_type": "newtonls", "snes_linesearch_type": "basic",
                           "snes_rtol": 1e-10, "snes_atol": 1e-12, "snes_max_it": 30,
                           "ksp_type": "preonly", "pc_type": "lu",
                           "pc_factor_mat_solver_type": "mumps"})

    def step(self, delta):
        self.pull.value = delta
        self.problem.solve()
        reason = self.problem.solver.getConvergedReason()
        assert reason > 0, f"Newton failed at delta = {delta}: {reason}"
        comm = self.mesh.comm
        force = comm.allreduce(fem.assemble_scalar(self.force_form))
        opening = comm.allreduce(fem.assemble_scalar(self.opening_form)) / LENGTH
        # Only a converged step updates the history.
        self.history.values[:] = self.updated_history.evaluate(self.enrichment)
        self.history.sync()
        return force, opening


def path(*legs, steps_per_mm=4000):
    """Piecewise-linear δ path through the given end values, starting at 0."""
    points, out = [0.0, *legs], []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(2, int(abs(b - a) * steps_per_mm))
        out.extend(np.linspace(a, b, n + 1)[1:])
    return np.array(out)


@pytest.mark.parametrize("degree", [1, 2])
def test_strip_dissipates_fracture_toughness_and_follows_the_law(degree):
    strip = Strip(degree)
    tau, G = TAU, G_C
    peak_opening = 0.6 * G / tau
    # Load to past the peak, unload to zero, reload, then pull to full separation.
    deltas = path(peak_opening + tau / E, 0.0, peak_opening + tau / E, 16 * G / tau)
    work, previous, records = 0.0, (0.0, 0.0), []
    for delta in deltas:
        force, opening = strip.step(delta)
        work += 0.5 * (force + previous[0]) * (delta - previous[1])
        previous = (force, delta)
        records.append((delta, force / LENGTH, opening))
    records = np.array(records)
    dissipated = work  # the end force is ~0 at full separation: no elastic energy is left
    print(f"P{degree}: work of separation {dissipated:.6e} N/mm·mm vs G_c L = {G * LENGTH:.6e} "
          f"(rel. error {dissipated / (G * LENGTH) - 1:.2e}); final traction {records[-1, 1]:.2e}")
    assert abs(records[-1, 1]) < 1e-4 * tau
    assert dissipated == pytest.approx(G * LENGTH, rel=0.01)
    # The mean traction against the mean opening follows eq. 14 on loading (the crack opens
    # uniformly, so mean values are pointwise ones) and the secant on unloading.
    kappa = np.maximum.accumulate(records[:, 2])
    loading = (records[:, 2] >= kappa - 1e-12) & (records[:, 2] > 2 * LAW.initial_opening)
    expected = tau * np.exp(-(records[:, 2] - LAW.initial_opening) * tau
                            / LAW.softening_toughness(tau, G))
    np.testing.assert_allclose(records[loading, 1], expected[loading], rtol=1e-6)
    unloading = (records[:, 2] < kappa - 1e-9) & (kappa > 2 * LAW.initial_opening)
    assert unloading.sum() > 20
    secant = tau * np.exp(-(kappa - LAW.initial_opening) * tau / LAW.softening_toughness(tau, G))
    np.testing.assert_allclose(records[unloading, 1], (secant * records[:, 2] / kappa)[unloading],
                               rtol=1e-6, atol=1e-9)
