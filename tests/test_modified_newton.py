"""Modified Newton (xfem.JacobianReuse) gives the steps of full Newton, to the nonlinear tolerance.

For the plain bead, the cracked bead, the cohesive strip (through the softening of its law)
and a gel square with a fresh cohesive crack in contact (where a kept Jacobian raises the
residual and its iterate must be undone), the same step is solved from the same state with
full Newton (max_contraction = 0) and with the default rule. Both end within SNES's
tolerances; how far each is from the exact solution is, to first order, its Newton correction
δ = J(x)⁻¹ F(x), computed here independently of the solver (plain dolfinx assembly on the full
space, a fresh LU). So the two results must agree
to ‖δ_full‖ + ‖δ_modified‖; the factor 2 in the bound covers the second-order term, and
snes_rtol ‖Δw‖ (Δw the step's change) the resolution that the relative tolerance itself
gives the solution, where δ is round-off. On the small cohesive strip, whose softening
tangent is ill-conditioned, both results and their corrections are known only to the LU's
resolution of their residuals, κ(J) γ_m ‖w‖ (``solve_resolution``), which is added for each;
on an AMD EPYC machine steps near the peak differ by up to 6e-12 where 2 ‖δ‖ gives 4e-12.
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, create_bead_problem
from dolfinx_xfem.meshes import BeadGeometry

import dataclasses

import numpy as np
import pytest
from newton_correction import newton_correction, solve_resolution
from test_cohesive_strip import G_C, TAU, E, Strip, path
from test_compressed_layout import gel_square

dolfinx = dx.import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

GEOMETRY = BeadGeometry(surface_size=0.04, interior_size=0.08)

RTOL = 1e-10  # snes_rtol of the bead's defaults and of the strip


def agreement_bound(corrections, change) -> float:
    """The bound of the module docstring, from ‖δ‖ of both results and ‖Δw‖_∞."""
    return 2.0 * sum(corrections) + RTOL * change


def bead(cracked: bool):
    study = BeadStudy(geometry=GEOMETRY)
    if cracked:
        g = study.geometry
        study = dataclasses.replace(study, cracks=BeadCracks(
            initial=[BeadCrack(45.0, g.outer_radius - g.inner_radius)], pre_softened=True,
            contact_stiffness=1e4))
    problem, _, _ = create_bead_problem(study, MPI.COMM_WORLD)
    return problem


def gel_forms(problem):
    if problem.crack_model is None:
        return fem.form(problem.residual), fem.form(problem.jacobian)
    return problem.problem.F, problem.problem.J


@pytest.mark.parametrize("cracked", [False, True], ids=["bead", "cracked bead"])
def test_bead_steps_agree_with_full_newton(cracked):
    problem = bead(cracked)
    residual, jacobian = gel_forms(problem)
    # Steps of the ramp and one past it, each from the state the full-Newton step reached.
    jacobians = {"modified": 0, "full": 0}
    for t, dt in ((0.05, 0.05), (0.3, 0.25), (1.2, 0.9)):
        problem.boundary_chemical_potential.value = problem.initial_chemical_potential * (
            1.0 - min(t, 1.0))
        results, states = {}, {}
        start = problem.w_n.x.array.copy()
        for name, contraction in (("modified", 0.1), ("full", 0.0)):
            problem.jacobian_reuse.max_contraction = contraction
            results[name] = problem.solve_step(dt)
            states[name] = problem.w.x.array.copy()
            assert results[name].accepted, (name, t, results[name].reason)
            reuse = problem.jacobian_reuse
            corrections = newton_correction(residual, jacobian, problem.w, problem.bcs)
            results[name] = (results[name], reuse.assemblies, reuse.reuses, corrections)
        difference = problem.mesh.comm.allreduce(
            float(np.max(np.abs(states["modified"] - states["full"]))), op=MPI.MAX)
        (rm, am, um, dm), (rf, af, _, df) = results["modified"], results["full"]
        print(f"t = {t}: modified {rm.iterations} its ({am} Jacobians, {um} reused), full "
              f"{rf.iterations} its ({af}); |w_mod - w_full| = {difference:.2e}, Newton "
              f"corrections {dm:.2e} / {df:.2e}")
        change = problem.mesh.comm.allreduce(
            float(np.max(np.abs(states["full"] - start))), op=MPI.MAX)
        assert difference <= agreement_bound((dm, df), change)
        jacobians["modified"] += am
        jacobians["full"] += af
        problem.accept()
    assert jacobians["modified"] < jacobians["full"]  # the point of it: fewer Jacobians


def test_cohesive_strip_through_softening_agrees_with_full_newton():
    full, modified = Strip(2), Strip(2)
    modified.problem.jacobian_reuse = xfem.JacobianReuse(0.1)
    modified.problem.jacobian_reuse.attach(modified.problem.solver)
    peak_opening = 0.6 * G_C / TAU
    deltas = path(peak_opening + TAU / E, steps_per_mm=4000)[::4]
    forces, fallbacks, worst = [], 0, 0.0
    for delta in deltas:
        # each step from the same state and history (full Newton's)
        start, history = full.w.x.array.copy(), full.history.values.copy()
        force, _ = full.step(delta)
        modified.w.x.array[:] = start
        modified.history.values[:] = history
        modified.history.sync()
        modified.step(delta)
        reuse = modified.problem.jacobian_reuse
        fallbacks += reuse.assemblies > 1
        forces.append(force)
        difference = full.mesh.comm.allreduce(
            float(np.max(np.abs(full.w.x.array - modified.w.x.array))), op=MPI.MAX)
        change = full.mesh.comm.allreduce(float(np.max(np.abs(full.w.x.array - start))),
                                          op=MPI.MAX)
        bound = agreement_bound([newton_correction(s.problem.F, s.problem.J, s.w, s.problem.bcs)
                                 for s in (full, modified)], change)
        # each result, and each correction from it, is known to its residual's resolution only
        bound += 2 * solve_resolution(full.problem.J, full.w, full.problem.bcs)
        worst = max(worst, difference / bound) if bound > 0 else worst
        assert difference <= bound, (delta, difference, bound)
    softening = np.diff(forces) < 0
    print(f"\n{len(deltas)} steps, {softening.sum()} softening; modified Newton fell back to "
          f"a new Jacobian in {fallbacks}; worst difference / bound {worst:.2f}")
    assert softening.sum() >= 3  # the law softened in the steps compared
    assert fallbacks >= 1  # and the fallback was needed somewhere


def test_a_kept_jacobian_that_raises_the_residual_is_undone():
    """Without the undo, modified Newton cycled here for 20 iterations (full Newton: 7)."""
    problem = gel_square()
    residual, jacobian = gel_forms(problem)
    mu0 = problem.initial_chemical_potential
    undone = 0
    for k, dt in enumerate((0.05, 0.1, 0.2)):
        problem.boundary_chemical_potential.value = mu0 * (1.0 - 0.3 * (k + 1))
        start = problem.w_n.x.array.copy()
        states, corrections = {}, []
        for contraction in (0.1, 0.0):
            problem.jacobian_reuse.max_contraction = contraction
            result = problem.solve_step(dt)
            assert result.accepted, (contraction, result)
            undone += problem.jacobian_reuse.undone
            states[contraction] = problem.w.x.array.copy()
            corrections.append(newton_correction(residual, jacobian, problem.w, problem.bcs))
        comm = problem.mesh.comm
        difference = comm.allreduce(float(np.max(np.abs(states[0.1] - states[0.0]))),
                                    op=MPI.MAX)
        change = comm.allreduce(float(np.max(np.abs(states[0.0] - start))), op=MPI.MAX)
        assert difference <= agreement_bound(corrections, change)
        problem.accept()
    print(f"\nkept-Jacobian iterations undone: {undone}")
    assert undone >= 1


def test_kept_jacobian_only_while_it_can_converge_within_snes_max_it(monkeypatch):
    """A slow kept-Jacobian rate that would not pass the test in time gets a new Jacobian.

    With max_contraction = 0.9 and snes_max_it = 6 the large steps below converge; with the
    iteration-budget rule switched off (the control) the last one runs out of iterations.
    """
    def steps(problem):
        reasons = []
        for t, dt in ((0.05, 0.05), (0.3, 0.25), (1.2, 0.9)):
            problem.boundary_chemical_potential.value = problem.initial_chemical_potential * (
                1.0 - min(t, 1.0))
            reasons.append(problem.solve_step(dt).reason)
        return reasons

    def slow_bead():
        problem, _, _ = create_bead_problem(BeadStudy(geometry=GEOMETRY), MPI.COMM_WORLD,
                                            petsc_options={"snes_max_it": 6,
                                                           "snes_rtol": 1e-12})
        problem.jacobian_reuse.max_contraction = 0.9
        return problem

    guarded = steps(slow_bead())
    monkeypatch.setattr(xfem.JacobianReuse, "_converges_in_time", lambda *args: True)
    unguarded = steps(slow_bead())
    print(f"\nwith the rule: {guarded}\nwithout: {unguarded}")
    assert all(r.startswith("CONVERGED") for r in guarded)
    assert unguarded[-1] == "DIVERGED_MAX_IT"
