"""The cost of changing the cracks of a running gel problem, against one cracked time step.

For the cracked bead (the paper's initial crack, surface sizes 0.02 and 0.01 mm) and a cracked
gel square of about 1e4 and 1e5 cells, each in its own process: run to an open crack, time one
cracked step (median of three attempts of the same step), grow the crack by one element
(``SwellingProblem.update_cracks``: cut, enrichment, history, conditions, forms, matrix,
solver; the new segment pre-softened like the initial crack) and time the first step after
it, whose extra cost over a second attempt of the same step is the new MUMPS analysis.
Reports

* ``update``: update_cracks, with its phases from the library's dolfinx Timers;
* ``analysis``: the new MUMPS analysis the new pattern needs: the first set-up of the
  preconditioner on the new matrix minus a second one (factorisation only);
* ``ratio``: (update + analysis) / cracked step;
* Newton iterations of the step before, of the first step after the update and of a repeat
  (more iterations after it are the physics of the longer crack, not a cost of the update);
* the number of cells and of XFEM cells, so that the scaling of each phase with the mesh and
  with the cut cells can be read from two sizes.

Run: ``python benchmarks/bench_crack_update.py`` (all four cases, a few minutes), or
``--cases bead0.02 square1e4`` for some of them.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time

CASES = ("bead0.02", "bead0.01", "square1e4", "square1e5")
PHASES = ("~XFEM: compute cut", "~XFEM: enrichment", "~XFEM: create form",
          "~XFEM: create matrix", "~XFEM: update problem")


def build(case: str):
    """The problem of a case, run until its crack is open; and a grown crack."""
    import dolfinx_xfem as dx
    from dolfinx_xfem import bead, xfem

    import dataclasses

    import numpy as np
    from mpi4py import MPI

    dolfinx = dx.import_dolfinx()
    if case.startswith("bead"):
        h = float(case[4:])
        base = bead.BeadStudy()
        study = dataclasses.replace(
            base, geometry=dataclasses.replace(base.geometry, surface_size=h),
            cracks=bead.BeadCracks(initial=[bead.BeadCrack(45.0, 0.05)], pre_softened=True))
        problem, _, _ = bead.create_bead_problem(study, MPI.COMM_WORLD)
        end, size = 1.5, h
    else:
        cells = float(case[6:])
        n = int(round(np.sqrt(cells / 2)))
        mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, n, n)
        local = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
        tags = dolfinx.mesh.meshtags(mesh, 2, local, np.ones_like(local))
        bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
        supports = (dx.locate_point_constraints(mesh, (0.0, 0.0), (0, 1))
                    + dx.locate_point_constraints(mesh, (1.0, 0.0), (1,)))
        problem = dx.SwellingProblem(
            mesh, tags, {1: dx.Material(shear_modulus=1.0)}, dx.Environment(), bath, supports,
            crack_model=dx.CrackModel(dx.physics.CohesiveLaw(contact_stiffness=1e4),
                                      initial_largest_opening=2.0),
            cracks=[xfem.Crack([[0.5013, 1.05], [0.5101, 0.6]], name="crack")])
        end, size = 0.3, 1.0 / n
    dx.run_time_loop(problem, dx.linear_ramp(problem.initial_chemical_potential, 0.0, 1.0),
                     dx.TimeStepping(end_time=end, initial_step=0.01, max_step=0.1,
                                     equilibrium_tolerance=0.0), progress=False)
    crack = problem.cracks[0]
    direction = crack.points[-1] - crack.points[-2]
    direction /= np.linalg.norm(direction)
    grown = crack.grow(crack.points[-1] + 1.5 * size * direction)
    return problem, grown


def timed_step(problem, dt: float) -> tuple[float, int]:
    """(wall time, Newton iterations) of one attempt of the step; the state goes back."""
    start = time.perf_counter()
    result = problem.solve_step(dt)
    elapsed = time.perf_counter() - start
    if not result.accepted:
        raise RuntimeError(f"the timed step failed: {result.reason}")
    problem.reject()
    return elapsed, result.iterations


def factorisation_times(problem) -> tuple[float, float]:
    """(first, second) preconditioner set-up on the Jacobian of the new crack state.

    The first includes a MUMPS analysis if the matrix (its pattern) is new; the second, after
    the Jacobian is assembled again (new values, the same pattern), is the factorisation alone.
    """
    nonlinear = problem.problem
    ksp = nonlinear.solver.getKSP()
    times = []
    for _ in range(2):
        nonlinear.solver.computeJacobian(nonlinear.x, nonlinear.A)
        ksp.setOperators(nonlinear.A)
        start = time.perf_counter()
        ksp.setUp()
        times.append(time.perf_counter() - start)
    return times[0], times[1]


def run_single(case: str) -> dict:
    """One case in this process; the row."""
    import dolfinx_xfem as dx

    dolfinx = dx.import_dolfinx()
    timing = dolfinx.common.timing

    problem, grown = build(case)
    dt = 0.01
    attempts = [timed_step(problem, dt) for _ in range(3)]
    step = statistics.median(t for t, _ in attempts)
    before = {name: timing(name)[1].total_seconds() for name in PHASES}
    xfem_cells = len(problem.enrichment.xfem_cells)
    start = time.perf_counter()
    # The new segment without cohesion, like the pre-softened crack: a fresh cohesive segment
    # makes Newton cycle at 0.01 mm (noted for the growth issue), which is not what is timed.
    problem.update_cracks([grown], new_largest_opening=2.0)
    update = time.perf_counter() - start
    phases = {name: timing(name)[1].total_seconds() - before[name] for name in PHASES}
    with_analysis, factorisation = factorisation_times(problem)
    first, first_iterations = timed_step(problem, dt)
    again_attempts = [timed_step(problem, dt) for _ in range(2)]
    again = statistics.median(t for t, _ in again_attempts)
    mesh = problem.mesh
    phase_columns = {name.split(": ")[1].replace(" ", "_") + "_s": seconds
                     for name, seconds in phases.items()}
    return {"case": case, "cells": mesh.topology.index_map(2).size_global,
            "dofs": problem.W.dofmap.index_map.size_global, "xfem_cells_before": xfem_cells,
            "xfem_cells_after": len(problem.enrichment.xfem_cells), "step_s": step,
            "update_s": update, "first_solve_extra_s": first - again,
            "newton_before": attempts[0][1], "newton_first_after": first_iterations,
            "newton_after": again_attempts[0][1], "analysis_s": with_analysis - factorisation,
            "factorisation_s": factorisation,
            "ratio": (update + with_analysis - factorisation) / step, **phase_columns}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", nargs="+", choices=CASES, default=list(CASES))
    parser.add_argument("--single", choices=CASES, help=argparse.SUPPRESS)
    parser.add_argument("--json", help="also write the rows to this JSON file")
    args = parser.parse_args()
    if args.single:
        print("ROW " + json.dumps(run_single(args.single)), flush=True)
        return 0
    rows = []
    for case in args.cases:
        out = subprocess.run([sys.executable, __file__, "--single", case], capture_output=True,
                             text=True, check=False)
        lines = [line for line in out.stdout.splitlines() if line.startswith("ROW ")]
        if out.returncode or not lines:
            print(f"{case}: failed\n{out.stderr[-2000:]}", file=sys.stderr)
            return 1
        rows.append(json.loads(lines[-1][4:]))
        r = rows[-1]
        print(f"{r['case']:>10}: {r['cells']:7d} cells, {r['dofs']:8d} dofs, XFEM cells "
              f"{r['xfem_cells_before']} -> {r['xfem_cells_after']}; step {r['step_s']:.3f} s, "
              f"update {r['update_s']:.3f} s (cut {r['compute_cut_s']:.3f}, enrichment "
              f"{r['enrichment_s']:.3f}, forms {r['create_form_s']:.3f}, matrix "
              f"{r['create_matrix_s']:.3f}, problem {r['update_problem_s']:.3f}), new MUMPS "
              f"analysis {r['analysis_s']:.3f} s (factorisation {r['factorisation_s']:.3f} s); "
              f"(update + analysis) / step = {r['ratio']:.2f}; Newton its per step "
              f"{r['newton_before']} before, {r['newton_first_after']} first after, "
              f"{r['newton_after']} again", flush=True)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
