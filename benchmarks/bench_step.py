"""One time step of the bead and of the cracked bead, side by side in one process: cost and floors.

For one surface size (default 0.01 mm, the paper's), the bead and the bead with the paper's
initial crack (45°, through the shell, pre-softened, contact) are built in the same process
and run to t = 1.5 s (after the 1 s ramp; the crack is open). From that state the same step
(Δt = 0.1 s) is attempted three times with full Newton and three times with modified Newton
(:class:`dolfinx_xfem.xfem.JacobianReuse`, the default), each attempt rejected again; the
medians are reported. The *floors* are the parts a Newton solve cannot avoid, each timed
alone (median of three) through the SNES's own callbacks: a residual, a Jacobian assembly, a
numeric LU factorisation (MUMPS, same pattern) and a pair of triangular solves. A step's floor
sum is (iterations + 1) residuals + Jacobians × (assembly + factorisation) + iterations
solves: a ratio of step / floors near 1 means no time goes elsewhere.

Printed, per case: DOFs (of the system SNES solves and of the dolfinx space), the step with
full and modified Newton (iterations, Jacobians, seconds), the floors, and the ratios

* cracked step / uncracked step, with each Newton;
* step / its floor sum;
* modified / full.

With ``--np 2`` the parent runs it on 1 and on 2 ranks (each in its own ``mpiexec`` job) and
adds the speed-up 1 rank / 2 ranks of each step. Wall times depend on the machine and its
load; compare the rows of one run.

Run (from the checkout, with the project's venv)::

    .venv/bin/python benchmarks/bench_step.py                  # 1 rank, 0.01 mm
    .venv/bin/python benchmarks/bench_step.py --np 2           # 1 and 2 ranks
    .venv/bin/python benchmarks/bench_step.py --size 0.02
"""

from __future__ import annotations

import argparse
import pathlib
import statistics
import sys
import tempfile
import time

import _harness  # benchmarks/_harness.py: this script's folder is on sys.path

RESULT_TAG = "BENCH_STEP_RESULT "
STATE_TIME, STEP = 1.5, 0.1


def parse_args(argv=None) -> argparse.Namespace:
    parser = _harness.argument_parser(__doc__)
    parser.add_argument("--size", type=float, default=0.01, metavar="H",
                        help="shell element size geometry.surface_size [mm] (default: 0.01)")
    parser.add_argument("--np", type=int, default=1, metavar="N",
                        help="also run on N ranks and give the speed-up (default: 1 only)")
    parser.add_argument("--repeats", type=int, default=3, metavar="K",
                        help="attempts of each step and timings of each floor (default: 3)")
    parser.add_argument("--mpiexec", default=None, metavar="PATH",
                        help="mpiexec to launch the runs with (default: next to sys.executable)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the rows to this JSON file")
    parser.add_argument("--single", type=float, default=None, metavar="H",
                        help="run in this process (under mpiexec for several ranks) and print "
                        "one JSON line; used by the parent")
    args = parser.parse_args(argv)
    if args.size <= 0 or args.np < 1 or args.repeats < 1:
        parser.error("--size must be positive, --np and --repeats at least 1")
    return args


def _median_time(function, repeats: int, comm, prepare=None) -> float:
    """Median over ``repeats`` calls of the wall time, max over ranks (``prepare`` untimed)."""
    from mpi4py import MPI

    times = []
    for _ in range(repeats):
        if prepare is not None:
            prepare()
        comm.Barrier()
        start = time.perf_counter()
        function()
        comm.Barrier()
        times.append(comm.allreduce(time.perf_counter() - start, op=MPI.MAX))
    return statistics.median(times)


def _floors(problem, repeats: int) -> dict:
    """Residual, Jacobian assembly, LU factorisation and solve times at the current state."""
    comm = problem.mesh.comm
    snes = problem.snes
    x = snes.getSolution()
    b = snes.getFunction()[0]
    A = snes.getJacobian()[0]
    ksp = snes.getKSP()
    reuse = problem.jacobian_reuse
    y = b.duplicate()

    def jacobian():  # a new matrix state: the next set-up factorises again
        reuse.assemble_next = True
        snes.computeJacobian(x, A, A)

    result = {"residual_s": _median_time(lambda: snes.computeFunction(x, b), repeats, comm),
              "jacobian_s": _median_time(jacobian, repeats, comm),
              "factorisation_s": _median_time(ksp.getPC().setUp, repeats, comm,
                                              prepare=jacobian),
              "solve_s": _median_time(lambda: ksp.solve(b, y), repeats, comm)}
    y.destroy()
    return result


def run_single(size: float, args: argparse.Namespace) -> dict | None:
    from dolfinx_xfem._dolfinx import import_dolfinx

    import dataclasses

    import_dolfinx()
    import dolfinx_xfem as dx
    from dolfinx_xfem import bead

    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    rows = {}
    with tempfile.TemporaryDirectory(prefix="bench_step_") as scratch:
        base = bead.BeadStudy()
        study = dataclasses.replace(
            base, geometry=dataclasses.replace(base.geometry, surface_size=size),
            time=dataclasses.replace(base.time, end_time=STATE_TIME, equilibrium_tolerance=0.0),
            output=bead.OutputOptions(directory=str(pathlib.Path(scratch) / "bead"),
                                      vtx=False, pictures=False))
        g = study.geometry
        cracked = dataclasses.replace(study, cracks=bead.BeadCracks(
            initial=[bead.BeadCrack(45.0, g.outer_radius - g.inner_radius)],
            pre_softened=True, contact_stiffness=1e4))
        for name, s in (("bead", study), ("cracked bead", cracked)):
            problem, _, _ = bead.create_bead_problem(s, comm)
            load = dx.linear_ramp(problem.initial_chemical_potential,
                                  s.environment.bath_chemical_potential, s.loading.ramp_time)
            dx.run_time_loop(problem, load, s.time, progress=False)
            problem.boundary_chemical_potential.value = load(STATE_TIME + STEP)
            row = {"space_dofs": problem.W.dofmap.index_map.size_global,
                   "dofs": problem.snes.getSolution().getSize()}
            modified = dx.swelling.JACOBIAN_REUSE_CONTRACTION
            for mode, contraction in (("full", 0.0), ("modified", modified)):
                problem.jacobian_reuse.max_contraction = contraction
                outcome = {}

                def attempt(outcome=outcome, problem=problem):
                    result = problem.solve_step(STEP)
                    outcome.update(iterations=result.iterations, jacobians=result.jacobians,
                                   converged=result.converged)
                    problem.reject()

                row[f"{mode}_s"] = _median_time(attempt, args.repeats, comm)
                row[f"{mode}_iterations"] = outcome["iterations"]
                row[f"{mode}_jacobians"] = outcome["jacobians"]
                if not outcome["converged"]:
                    raise RuntimeError(f"{name}: the {mode}-Newton step did not converge")
            problem.solve_step(STEP)  # the floors at a converged state of the step
            row.update(_floors(problem, args.repeats))
            problem.reject()
            rows[name] = row
    if comm.rank != 0:
        return None
    return {"size": size, "ranks": comm.size, "cases": rows}


def floor_sum(case: dict, mode: str) -> float:
    its, jacobians = case[f"{mode}_iterations"], case[f"{mode}_jacobians"]
    return ((its + 1) * case["residual_s"] + jacobians * (case["jacobian_s"]
            + case["factorisation_s"]) + its * case["solve_s"])


def report(row: dict) -> str:
    lines = [f"{row['ranks']} rank(s), surface size {row['size']:g} mm, step {STEP:g} s from "
             f"t = {STATE_TIME:g} s (medians of the attempts)",
             f"{'case':<14}{'DOFs (space)':>16}{'residual':>10}{'Jacobian':>10}{'LU':>8}"
             f"{'solve':>8}   {'Newton':<9}{'its':>4}{'J':>4}{'step [s]':>10}{'/floors':>9}"]
    for name, c in row["cases"].items():
        for k, mode in enumerate(("full", "modified")):
            head = (f"{name:<14}{c['dofs']:>7d} ({c['space_dofs']:>6d}){c['residual_s']:>10.4f}"
                    f"{c['jacobian_s']:>10.4f}{c['factorisation_s']:>8.4f}{c['solve_s']:>8.4f}"
                    if k == 0 else " " * 66)
            lines.append(f"{head}   {mode:<9}{c[f'{mode}_iterations']:>4d}"
                         f"{c[f'{mode}_jacobians']:>4d}{c[f'{mode}_s']:>10.3f}"
                         f"{c[f'{mode}_s'] / floor_sum(c, mode):>9.2f}")
    bead, cracked = row["cases"]["bead"], row["cases"]["cracked bead"]
    for mode in ("full", "modified"):
        lines.append(f"cracked / uncracked step, {mode} Newton: "
                     f"{cracked[f'{mode}_s'] / bead[f'{mode}_s']:.2f}")
    for name, c in row["cases"].items():
        lines.append(f"{name}: modified / full Newton step: {c['modified_s'] / c['full_s']:.2f}")
    return "\n".join(lines)


def main_parent(args: argparse.Namespace) -> int:
    mpiexec = _harness.find_mpiexec(args.mpiexec, "bench_step.py")
    print(f"step benchmark, source {_harness.source_version()}", flush=True)
    ranks = sorted({1, args.np})
    rows, failures, total = _harness.run_sizes(
        ranks, lambda n: _harness.run_child(
            [mpiexec, "-n", str(n), sys.executable, str(pathlib.Path(__file__).resolve()),
             "--single", repr(args.size), "--repeats", str(args.repeats)],
            tag=RESULT_TAG, label=f"{n} rank(s)", private_cache=False,
            cache_prefix="bench_step_jit_", numba=True),
        lambda n: f"  running on {n} rank(s) ...")
    for row in rows:
        print("\n" + report(row))
    if len(rows) == 2:
        one, many = rows
        print(f"\nspeed-up 1 rank / {many['ranks']} ranks:")
        for name in one["cases"]:
            for mode in ("full", "modified"):
                print(f"  {name}, {mode} Newton: "
                      f"{one['cases'][name][f'{mode}_s'] / many['cases'][name][f'{mode}_s']:.2f}")
    return _harness.finish(rows, failures, total, args.json)


def main(argv=None) -> int:
    return _harness.main(argv, parse_args, run_single, main_parent, RESULT_TAG)


if __name__ == "__main__":
    sys.exit(main())
