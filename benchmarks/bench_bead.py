"""Benchmark of the swelling bead (:class:`dolfinx_xfem.bead.BeadStudy`) at several mesh sizes.

What it measures, for each shell element size ``geometry.surface_size`` (interior size fixed):

* the mesh: number of cells and of global degrees of freedom (P2 u x P1 mu);
* the set-up wall time of :func:`dolfinx_xfem.bead.create_bead_problem` (gmsh mesh and its
  distribution, forms and their JIT compilation, SNES/MUMPS solver creation), with the time spent
  meshing and inside the FFCx JIT shown separately;
* the adaptive backward-Euler loop (:func:`dolfinx_xfem.run_time_loop`) over a fixed simulated
  interval (default 5 s with the paper's 1 s ramp, equilibrium stop off, no output), so every
  mesh does the same physical work: the number of accepted steps, the mean wall time per
  accepted step (the loop's wall time, which includes rejected attempts, over the accepted
  steps; set-up and JIT are outside it), the mean Newton iterations per accepted step and the
  total number of failed (rejected) attempts;
* peak memory: the resident set size ``ru_maxrss``, max over MPI ranks (and summed, in the JSON);
* ratios against the coarsest row of the same run: DOFs, time per step, and time per step per
  DOF (1.0 means the cost grows linearly with the problem size).

``ru_maxrss`` only grows within a process, so each mesh size runs in a fresh process: the parent
launches ``mpiexec -n NP python bench_bead.py --single SIZE`` (the ``mpiexec`` next to
``sys.executable``) once per size, reads the one JSON line each prints and prints the table. By
default every size gets its own empty FFCx cache (``--jit-cache private``), so each set-up time
includes the same full JIT compilation; ``--jit-cache shared`` uses the normal cache (then only
the first run compiles). ``OMP_NUM_THREADS`` and ``OPENBLAS_NUM_THREADS`` default to 1 in the
children so that ranks do not oversubscribe the cores.

With ``--with-crack`` every size also runs with the paper's initial crack (45°, through the
shell; the pre-existing crack of ``demos/demo_cracked_bead.py``: the ELP model by XFEM, a
cohesive law fully softened, contact, the crack channel open to the bath): the table then gives,
per size, the cracked run's time per step and Newton iterations per step as ratios to the
uncracked run of the same size; ``x loop``, the ratio of the whole loops, is the cost of a
simulated second of the cracked bead over that of the bead. ``unknowns`` is the size of the
system SNES solves (the cracked bead's compressed layout), ``DOFs`` that of the dolfinx space.
``--full-newton`` turns modified Newton off (``SwellingProblem.jacobian_reuse``), for comparison.

Run it (from the checkout, with the project's venv)::

    .venv/bin/python benchmarks/bench_bead.py                      # 1 rank: 0.04, 0.02, 0.01 mm
    .venv/bin/python benchmarks/bench_bead.py --np 2               # every size on 2 ranks
    .venv/bin/mpiexec -n 2 .venv/bin/python benchmarks/bench_bead.py   # the same as --np 2
    .venv/bin/python benchmarks/bench_bead.py --sizes 0.05 0.025 --end-time 2
    .venv/bin/python benchmarks/bench_bead.py --single 0.02        # one size, one JSON line
    .venv/bin/python benchmarks/bench_bead.py --with-crack --sizes 0.02 0.01

The measured wall times depend on the machine and its load; compare rows of one run.
"""

from __future__ import annotations

import argparse
import pathlib
import resource
import sys
import tempfile
import time

import _harness  # benchmarks/_harness.py: this script's folder is on sys.path

RESULT_TAG = "BENCH_BEAD_RESULT "
"""Prefix of the JSON line a ``--single`` run prints (rank 0), so the parent can find it."""

DEFAULT_SIZES = (0.04, 0.02, 0.01)


def parse_args(argv=None) -> argparse.Namespace:
    parser = _harness.argument_parser(__doc__)
    parser.add_argument("--sizes", type=float, nargs="+", default=list(DEFAULT_SIZES),
                        metavar="H", help="shell element sizes geometry.surface_size [mm] "
                        f"(default: {' '.join(map(str, DEFAULT_SIZES))})")
    parser.add_argument("--interior-size", type=float, default=0.05, metavar="H",
                        help="element size near the centre, geometry.interior_size [mm] "
                        "(default: 0.05)")
    parser.add_argument("--end-time", type=float, default=5.0, metavar="T",
                        help="simulated interval [s] (default: 5)")
    parser.add_argument("--ramp-time", type=float, default=1.0, metavar="T",
                        help="duration of the load ramp [s] (default: 1)")
    parser.add_argument("--np", type=int, default=None, metavar="N",
                        help="MPI ranks of each run (default: the size of the MPI job this "
                        "script was started in, 1 without mpiexec)")
    parser.add_argument("--jit-cache", choices=("private", "shared"), default="private",
                        help="private: an empty FFCx cache per size, every set-up compiles "
                        "(default); shared: the user's normal cache")
    parser.add_argument("--mpiexec", default=None, metavar="PATH",
                        help="mpiexec to launch the runs with (default: the one next to "
                        "sys.executable, else the one on PATH)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the collected rows to this JSON file")
    parser.add_argument("--with-crack", action="store_true",
                        help="also run every size with the paper's initial crack and compare")
    parser.add_argument("--full-newton", action="store_true",
                        help="full Newton instead of the default modified Newton")
    parser.add_argument("--crack", action="store_true",
                        help="with --single: the bead with the initial crack")
    parser.add_argument("--single", type=float, default=None, metavar="H",
                        help="run one size in this process (under mpiexec for several ranks) "
                        "and print one JSON line; used by the parent")
    args = parser.parse_args(argv)
    if any(h <= 0 for h in args.sizes) or args.interior_size <= 0:
        parser.error("mesh sizes must be positive")
    if args.end_time <= 0 or args.ramp_time < 0:
        parser.error("--end-time must be positive and --ramp-time non-negative")
    if args.np is not None and args.np < 1:
        parser.error("--np must be >= 1")
    return args


def with_crack(study, cracked: bool):
    """The study with the initial crack of demos/cracked_bead.toml (45°, through the shell)."""
    if not cracked:
        return study
    from dolfinx_xfem.bead import BeadCrack, BeadCracks

    import dataclasses

    g = study.geometry
    return dataclasses.replace(study, cracks=BeadCracks(
        initial=[BeadCrack(45.0, g.outer_radius - g.inner_radius)], pre_softened=True,
        contact_stiffness=1e4))


# -- one mesh size, in this process ------------------------------------------------------------
def run_single(surface_size: float, args: argparse.Namespace) -> dict | None:
    """Set up and run the bead at one mesh size; return the row (on rank 0, else None)."""
    from dolfinx_xfem._dolfinx import import_dolfinx

    import dataclasses

    dolfinx = import_dolfinx()  # the wheel's MPI and PETSc must load before mpi4py
    import dolfinx_xfem as dx
    from dolfinx_xfem import bead

    from mpi4py import MPI

    jit = dolfinx.jit
    comm = MPI.COMM_WORLD
    # Transparent timers: bead.create_bead_problem calls bead.create_bead_mesh, and every form
    # and expression dolfinx compiles goes through dolfinx.jit.ffcx_jit.
    mesh_timer = _harness.Stopwatch(bead.create_bead_mesh)
    jit_timer = _harness.Stopwatch(jit.ffcx_jit)
    bead.create_bead_mesh, jit.ffcx_jit = mesh_timer, jit_timer

    with tempfile.TemporaryDirectory(prefix="bench_bead_") as scratch:
        base = bead.BeadStudy()
        study = dataclasses.replace(
            base,
            geometry=dataclasses.replace(base.geometry, surface_size=surface_size,
                                         interior_size=args.interior_size),
            loading=bead.Loading(ramp_time=args.ramp_time),
            time=dataclasses.replace(base.time, end_time=args.end_time,
                                     equilibrium_tolerance=0.0),
            output=bead.OutputOptions(directory=str(pathlib.Path(scratch) / "bead"), vtx=False,
                                      pictures=False))

        comm.Barrier()
        start = time.perf_counter()
        problem, _, _ = bead.create_bead_problem(with_crack(study, args.crack), comm)
        if args.full_newton:
            problem.jacobian_reuse.max_contraction = 0.0
        comm.Barrier()
        setup = time.perf_counter() - start
        setup_jit, setup_jit_calls = jit_timer.total, jit_timer.calls
        jit_timer.total, jit_timer.calls = 0.0, 0  # from here on: JIT inside the time loop

        dofmap = problem.W.dofmap
        num_dofs = dofmap.index_map.size_global * dofmap.index_map_bs
        num_cells = problem.mesh.topology.index_map(2).size_global

        step_ends: list[float] = []
        load = dx.linear_ramp(problem.initial_chemical_potential,
                              study.environment.bath_chemical_potential,
                              study.loading.ramp_time)
        comm.Barrier()
        loop_start = time.perf_counter()
        records = dx.run_time_loop(problem, load, study.time,
                                   [lambda record: step_ends.append(time.perf_counter())],
                                   progress=False)
        loop = time.perf_counter() - loop_start
        unknowns = problem.snes.getSolution().getSize()  # the system SNES solved
    step_times = [b - a for a, b in zip([loop_start, *step_ends[:-1]], step_ends, strict=True)]

    max_over_ranks = {name: comm.allreduce(value, op=MPI.MAX) for name, value in {
        "setup_s": setup, "mesh_s": mesh_timer.total, "loop_s": loop,
        "max_step_s": max(step_times, default=0.0),
        "first_step_s": step_times[0] if step_times else 0.0,
        "jit_s": setup_jit, "jit_in_loop_s": jit_timer.total}.items()}
    rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    rss_max = comm.allreduce(rss_kib, op=MPI.MAX)
    rss_sum = comm.allreduce(rss_kib, op=MPI.SUM)
    if comm.rank != 0:
        return None
    steps = len(records)
    return {
        "surface_size": surface_size,
        "crack": bool(args.crack),
        "interior_size": args.interior_size,
        "ranks": comm.size,
        "cells": num_cells,
        "dofs": num_dofs,
        "unknowns": unknowns,
        "simulated_time_s": records[-1].time if records else 0.0,
        "steps": steps,
        "setup_s": max_over_ranks["setup_s"],
        "mesh_s": max_over_ranks["mesh_s"],
        "jit_s": max_over_ranks["jit_s"],
        "jit_calls": setup_jit_calls,
        "loop_s": max_over_ranks["loop_s"],
        "step_s": max_over_ranks["loop_s"] / steps if steps else float("nan"),
        "first_step_s": max_over_ranks["first_step_s"],
        "max_step_s": max_over_ranks["max_step_s"],
        "jit_in_loop_s": max_over_ranks["jit_in_loop_s"],
        "newton_per_step": sum(r.iterations for r in records) / steps if steps else float("nan"),
        "failed_attempts": sum(r.attempts - 1 for r in records),
        "peak_rss_mib_max": rss_max / 1024.0,
        "peak_rss_mib_sum": rss_sum / 1024.0,
    }


# -- the parent: one fresh process (group) per size, then the table ------------------------------
def run_size(case: tuple[float, bool], args: argparse.Namespace, ranks: int,
             mpiexec: str) -> dict:
    """Run ``--single surface_size [--crack]`` in a fresh ``mpiexec -n ranks`` job."""
    surface_size, cracked = case
    command = [mpiexec, "-n", str(ranks), sys.executable, str(pathlib.Path(__file__).resolve()),
               "--single", repr(surface_size), "--interior-size", repr(args.interior_size),
               "--end-time", repr(args.end_time), "--ramp-time", repr(args.ramp_time)]
    if args.full_newton:
        command.append("--full-newton")
    if cracked:
        command.append("--crack")
    return _harness.run_child(command, tag=RESULT_TAG,
                              label=f"surface size {surface_size} mm{' cracked' * cracked}",
                              private_cache=args.jit_cache == "private",
                              cache_prefix="bench_bead_jit_", numba=cracked)


_SIZE, _DOFS = ("h [mm]", "surface_size", "{:g}"), ("DOFs", "dofs", "{:d}")
_RUN = [  # header, row key or function of (row, baseline row), format
    ("steps", "steps", "{:d}"),
    ("setup [s]", "setup_s", "{:.2f}"),
    ("mesh [s]", "mesh_s", "{:.2f}"),
    ("JIT [s]", "jit_s", "{:.2f}"),
    ("s/step", "step_s", "{:.3f}"),
    ("Newton/step", "newton_per_step", "{:.2f}"),
    ("failed", "failed_attempts", "{:d}"),
    ("RSS [MiB]", "peak_rss_mib_max", "{:.0f}"),
]
_RATIOS = [
    ("KiB/DOF", lambda r, b: r["peak_rss_mib_max"] * 1024.0 / r["dofs"], "{:.2f}"),
    ("x DOFs", lambda r, b: r["dofs"] / b["dofs"], "{:.2f}"),
    ("x s/step", lambda r, b: r["step_s"] / b["step_s"], "{:.2f}"),
]
COLUMNS = [_SIZE, ("cells", "cells", "{:d}"), _DOFS, *_RUN, *_RATIOS,
           ("x s/step/DOF", lambda r, b: (r["step_s"] / r["dofs"]) / (b["step_s"] / b["dofs"]),
            "{:.2f}")]
CRACK_COLUMNS = [_SIZE, _DOFS, ("unknowns", "unknowns", "{:d}"),
                 *[c for c in _RUN if c[0] not in ("mesh [s]", "JIT [s]")],
                 *_RATIOS,
                 ("x Newton/step", lambda r, b: r["newton_per_step"] / b["newton_per_step"],
                  "{:.2f}"),
                 ("x steps", lambda r, b: r["steps"] / b["steps"], "{:.2f}"),
                 ("x loop", lambda r, b: r["loop_s"] / b["loop_s"], "{:.2f}")]


def format_table(rows: list[dict]) -> str:
    """The table; ratios are against the coarsest row (largest surface size)."""
    plain = [r for r in rows if not r.get("crack")]
    table = _harness.format_table(plain, COLUMNS, max(plain, key=lambda r: r["surface_size"]))
    cracked = [r for r in rows if r.get("crack")]
    if not cracked:
        return table
    lines = []
    for row in cracked:
        same = [r for r in plain if r["surface_size"] == row["surface_size"]]
        if same:
            lines.append(_harness.format_table([row], CRACK_COLUMNS, same[0]).splitlines())
    if lines:
        body = [lines[0][0], lines[0][1]] + [line[2] for line in lines]
        table += ("\n\nwith the initial crack (x ... = ratio to the uncracked run of the same "
                  "size):\n" + "\n".join(body))
    return table


def main_parent(args: argparse.Namespace) -> int:
    job_size, job_rank = _harness.mpi_job_size_and_rank()
    if job_rank != 0:
        return 0  # under mpiexec, rank 0 alone drives the runs (each with job_size ranks)
    ranks = args.np if args.np is not None else job_size
    mpiexec = _harness.find_mpiexec(args.mpiexec, "bench_bead.py")
    sizes = sorted(set(args.sizes), reverse=True)
    print(f"bead benchmark: surface sizes {' '.join(f'{h:g}' for h in sizes)} mm, interior "
          f"size {args.interior_size:g} mm, {args.end_time:g} s simulated (ramp "
          f"{args.ramp_time:g} s), {ranks} MPI rank(s), JIT cache {args.jit_cache}, "
          f"{'full' if args.full_newton else 'modified'} Newton, "
          f"source {_harness.source_version()}", flush=True)
    cases = [(h, cracked) for h in sizes for cracked in ((False, True) if args.with_crack
                                                          else (False,))]
    rows, failures, total = _harness.run_sizes(
        cases, lambda case: run_size(case, args, ranks, mpiexec),
        lambda case: f"  running surface size {case[0]:g} mm{' with the crack' * case[1]} ...")
    if rows:
        jit_in_loop = max(r["jit_in_loop_s"] for r in rows)
        print(f"\n{format_table(rows)}\n\n"
              "setup = mesh + forms/JIT + solver creation (mesh and JIT are parts of it); "
              "s/step = time-loop wall time\n(rejected attempts included) per accepted step; "
              "times max over ranks; JIT inside the time loops: "
              f"{jit_in_loop:.2f} s.\nRSS = peak ru_maxrss, max over ranks. x ... = ratio to "
              f"the coarsest row (h = {max(r['surface_size'] for r in rows):g} mm).")
    return _harness.finish(rows, failures, total, args.json)


def main(argv=None) -> int:
    return _harness.main(argv, parse_args, run_single, main_parent, RESULT_TAG)


if __name__ == "__main__":
    sys.exit(main())
