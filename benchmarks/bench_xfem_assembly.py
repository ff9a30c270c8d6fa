"""Benchmark of XFEM Jacobian assembly and of the rebuild after a crack growth step.

The problem, for each mesh size N (number of triangles, about): the structured unit square
``create_unit_square(n, n)`` with n = round(sqrt(N / 2)) (2 n² triangles), a straight edge crack
from outside the left edge, (-0.05, 0.3), to a tip inside at (0.6, 0.49), so that it cuts about
sqrt(N) cells at a generic angle, and the P2 vector displacement enriched with
:func:`dolfinx_xfem.xfem.spaces.create_enriched_functionspace` (the mixed space (u, ũ)). The form
is the Jacobian ``ufl.derivative(R, w, dw)`` of the residual R(w) = ∫ P(F(u)) : ∇v of a
compressible Neo-Hookean solid (plane strain, evaluated at a smooth non-zero displacement; or,
with ``--form linear``, of linear elasticity), where u is the standard field of w in the
enriched space.

What it measures, per size:

* N cells, cut (split) cells, XFEM cells (cells that need cut-cell integration), and the global
  DOFs of the enriched mixed space and of the standard P2 space;
* the Jacobian assembly time ``assemble_matrix(A, a); A.assemble()`` into a pre-allocated
  matrix (the sparsity never changes as cracks grow), best of ``--repeats`` (3) after one
  warm-up, the variants interleaved round by round:

  - ``xfem``: :func:`dolfinx_xfem.xfem.forms.create_form` of the Jacobian with the crack;
  - ``plain``: the same UFL form with no crack, ``dolfinx.fem.form`` on the same mixed space,
    assembled into the same matrix (same sparsity);
  - ``std``: the same physics on the standard P2 space only (no enriched copy; its own matrix);
  - ``xfem+bcs``: the XFEM Jacobian with the enrichment's Dirichlet conditions (the enriched
    unknowns of nodes that are not enriched fixed to zero), as a Newton step assembles it;

  and, to resolve the cost of the cut cells alone (a few hundred of N), the same Jacobian
  restricted (``dx(subdomain_data=...)``) to the XFEM cells: per-cell time of the numba wrapper
  (``xfem``) and of the plain FFCx kernel on the same cells, each less the time of the same
  call on an empty subdomain (the fixed per-call overhead of assemble_matrix), without zeroing
  or finalising the matrix;
* the one-off numba compile time of the cut-cell wrappers (the ``xfem.compile_form`` of the
  Jacobian and of the residual compiles one wrapper each; later forms with the same kernels
  reuse them);
* the rebuild after a growth step: ``Crack.grow`` by one segment (length 0.1, kinked by 10°,
  from the tip as analysed), :func:`compute_cut`, :class:`Enrichment`, and the ``xfem.create_form``
  of the Jacobian and of the residual, i.e. all a growth step needs before the next assembly
  (the matrix is reused: the sparsity does not change). The set-up of the initial crack is the
  warm-up; the first rebuild is the real growth step, including any wrapper the library
  compiles for the new crack (counted: none should be needed); the best total of ``--repeats``
  rebuilds (the same step again, all wrappers compiled) is reported with its phases, and its
  ratio to one XFEM Jacobian assembly;
* peak memory: ``ru_maxrss`` of the process (max over MPI ranks).

``ru_maxrss`` only grows within a process, so each size runs in a fresh process: the parent
launches ``python bench_xfem_assembly.py --single N`` (under ``mpiexec -n NP`` with ``--np``)
once per size, reads the one JSON line each prints and prints the tables. By default each size
gets empty FFCx and numba caches (``--jit-cache private``), so the compile times are those of a
first run; ``--jit-cache shared`` uses the normal caches. Ratios ``x ...`` in the growth table
are against the smallest size of the same run. Times are wall times, max over ranks; they depend
on the machine and its load: compare rows of one run.

Run it (from the checkout, with the project's venv)::

    .venv/bin/python benchmarks/bench_xfem_assembly.py                  # 1e4, 1e5, 1e6 cells
    .venv/bin/python benchmarks/bench_xfem_assembly.py --sizes 1e4 1e5  # a quick run
    .venv/bin/python benchmarks/bench_xfem_assembly.py --form linear --np 2
    .venv/bin/python benchmarks/bench_xfem_assembly.py --single 1e4     # one JSON line

1e6 cells need about 8 GB of memory and about 3 minutes on one rank (the whole default run
about 3.5 minutes).
"""

from __future__ import annotations

import argparse
import pathlib
import resource
import sys
import time

import _harness  # benchmarks/_harness.py: this script's folder is on sys.path

RESULT_TAG = "BENCH_XFEM_ASSEMBLY_RESULT "
"""Prefix of the JSON line a ``--single`` run prints (rank 0), so the parent can find it."""

DEFAULT_SIZES = (1e4, 1e5, 1e6)
CRACK = ((-0.05, 0.3), (0.6, 0.49))
"""Mouth (outside the square) and tip of the initial crack."""
GROWTH_LENGTH, GROWTH_KINK_DEG = 0.1, 10.0
"""The growth step: a segment of this length, turned by this angle from the last segment."""
E, NU = 1.0, 0.3


def _format_size(n: float) -> str:
    """1e4 rather than 10000 or 1e+04."""
    if n < 1e4:
        return f"{n:g}"
    mantissa, exponent = f"{n:e}".split("e")
    return f"{mantissa.rstrip('0').rstrip('.')}e{int(exponent)}"


def parse_args(argv=None) -> argparse.Namespace:
    parser = _harness.argument_parser(__doc__)
    parser.add_argument("--sizes", type=float, nargs="+", default=list(DEFAULT_SIZES),
                        metavar="N", help="approximate numbers of triangles, e.g. 1e4 1e5 "
                        f"(default: {' '.join(_format_size(n) for n in DEFAULT_SIZES)})")
    parser.add_argument("--form", choices=("neo-hookean", "linear"), default="neo-hookean",
                        help="the residual whose Jacobian is assembled (default: neo-hookean)")
    parser.add_argument("--quadrature-degree", type=int, default=None, metavar="Q",
                        help="quadrature degree of dx (default: 4 for neo-hookean, 2 for "
                        "linear, exact for P2 linear elasticity)")
    parser.add_argument("--repeats", type=int, default=3, metavar="R",
                        help="timed repeats (best taken) after one warm-up (default: 3)")
    parser.add_argument("--np", type=int, default=1, metavar="NP",
                        help="MPI ranks of each run (default: 1; > 1 launches mpiexec)")
    parser.add_argument("--jit-cache", choices=("private", "shared"), default="private",
                        help="private: empty FFCx and numba caches per size, so compile times "
                        "are those of a first run (default); shared: the normal caches")
    parser.add_argument("--mpiexec", default=None, metavar="PATH",
                        help="mpiexec for --np > 1 (default: the one next to sys.executable, "
                        "else the one on PATH)")
    parser.add_argument("--timeout", type=float, default=3600.0, metavar="S",
                        help="give up on a size after S seconds (default: 3600)")
    parser.add_argument("--json", metavar="FILE", default=None,
                        help="also write the collected rows to this JSON file")
    parser.add_argument("--single", type=float, default=None, metavar="N",
                        help="run one size in this process and print one JSON line; used by "
                        "the parent")
    args = parser.parse_args(argv)
    if any(n < 8 for n in args.sizes) or (args.single is not None and args.single < 8):
        parser.error("sizes must be at least 8 cells")
    if args.repeats < 1 or args.np < 1:
        parser.error("--repeats and --np must be >= 1")
    if args.quadrature_degree is None:
        args.quadrature_degree = 4 if args.form == "neo-hookean" else 2
    return args


# -- one mesh size, in this process ------------------------------------------------------------
def _residual(form_kind: str, u, v, dx):
    """∫ P(u) : ∇v of the chosen material (plane strain), P the first Piola-Kirchhoff stress."""
    import ufl

    lmbda, mu = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))
    identity = ufl.Identity(2)
    if form_kind == "linear":
        eps = ufl.sym(ufl.grad(u))
        return ufl.inner(2 * mu * eps + lmbda * ufl.tr(eps) * identity, ufl.grad(v)) * dx
    F = ufl.variable(identity + ufl.grad(u))
    J = ufl.det(F)
    psi = mu / 2 * (ufl.tr(F.T * F) - 2 - 2 * ufl.ln(J)) + lmbda / 2 * ufl.ln(J) ** 2
    return ufl.inner(ufl.diff(psi, F), ufl.grad(v)) * dx


def _growth_point(crack):
    """End of the growth segment from the crack's end (its tip, as analysed)."""
    import numpy as np

    a, b = crack.points[-2], crack.points[-1]
    t = (b - a) / np.linalg.norm(b - a)
    angle = np.deg2rad(GROWTH_KINK_DEG)
    turned = np.array([np.cos(angle) * t[0] - np.sin(angle) * t[1],
                       np.sin(angle) * t[0] + np.cos(angle) * t[1]])
    return b + GROWTH_LENGTH * turned


def run_single(size: float, args: argparse.Namespace) -> dict | None:
    """Set up, assemble and grow at one mesh size; return the row (on rank 0, else None)."""
    from dolfinx_xfem._dolfinx import import_dolfinx

    dolfinx = import_dolfinx()  # the wheel's MPI and PETSc must load before mpi4py
    import dolfinx_xfem
    from dolfinx_xfem.xfem import Crack, compute_cut
    from dolfinx_xfem.xfem import forms as xfem_forms
    from dolfinx_xfem.xfem.enrichment import Enrichment
    from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

    import basix.ufl
    import numpy as np
    import ufl
    from dolfinx import fem
    from dolfinx.fem import petsc as fem_petsc
    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    # Transparent timers: every form dolfinx compiles goes through dolfinx.jit.ffcx_jit, every
    # cut-cell wrapper through forms.build_wrapper (a numba cfunc, compiled on creation).
    jit_timer = _harness.Stopwatch(dolfinx.jit.ffcx_jit)
    wrapper_timer = _harness.Stopwatch(xfem_forms.build_wrapper)
    dolfinx.jit.ffcx_jit, xfem_forms.build_wrapper = jit_timer, wrapper_timer
    xfem_form = xfem_forms.form
    times: dict[str, float] = {}

    def timed(name, function, *fargs, **fkwargs):
        comm.Barrier()
        start = time.perf_counter()
        result = function(*fargs, **fkwargs)
        comm.Barrier()
        times[name] = time.perf_counter() - start
        return result

    n = max(2, round(np.sqrt(size / 2)))
    mesh = timed("mesh_s", dolfinx.mesh.create_unit_square, comm, n, n)
    num_owned = mesh.topology.index_map(2).size_local
    element = basix.ufl.element("P", "triangle", 2, shape=(2,))
    space = timed("space_s", create_enriched_functionspace, mesh, [element])
    W = space.function_space
    V = fem.functionspace(mesh, element)
    metadata = {"quadrature_degree": args.quadrature_degree}
    dx = ufl.Measure("dx", domain=mesh, metadata=metadata)

    def displacement(x):
        return np.vstack([0.01 * x[0] + 0.005 * x[1] ** 2, -0.003 * x[1] + 0.002 * x[0] * x[1]])

    # The Jacobian on the enriched space (w = (u, ũ)) and on the standard space.
    w = fem.Function(W)
    w.sub(0).interpolate(displacement)
    (u,), _ = space.split(w)
    (v,), _ = space.split(ufl.TestFunction(W))
    R_W = _residual(args.form, u, v, dx)
    J_W = ufl.derivative(R_W, w, ufl.TrialFunction(W))
    u_V = fem.Function(V)
    u_V.interpolate(displacement)
    J_V = ufl.derivative(_residual(args.form, u_V, ufl.TestFunction(V), dx), u_V,
                         ufl.TrialFunction(V))

    # The initial crack; the first xfem forms compile the wrappers (and the FFCx kernels).
    crack = Crack(np.array(CRACK), name="edge crack")
    cut = timed("setup_cut_s", compute_cut, mesh, crack)
    enrichment = timed("setup_enrichment_s", Enrichment, space, cut)
    jit_before = jit_timer.total
    compiled_J = timed("setup_form_J_s", xfem_forms.compile_form, J_W, space)
    compiled_R = timed("setup_form_R_s", xfem_forms.compile_form, R_W, space)
    a_xfem = xfem_forms.create_form(compiled_J, enrichment)
    setup_jit = jit_timer.total - jit_before
    compile_s, compile_calls = wrapper_timer.total, wrapper_timer.calls
    a_plain = timed("form_plain_s", fem.form, J_W)
    a_std = timed("form_std_s", fem.form, J_V)
    A_W = timed("create_matrix_W_s", fem_petsc.create_matrix, a_plain)
    A_V = timed("create_matrix_V_s", fem_petsc.create_matrix, a_std)

    def assemble(A, a, bcs=None):
        A.zeroEntries()
        fem_petsc.assemble_matrix(A, a, bcs=bcs)
        A.assemble()

    def best_of(variants):
        """Best time of each (name, A, a, bcs, zero) after one warm-up, rounds interleaved."""
        samples: dict[str, list[float]] = {name: [] for name, *_ in variants}
        for round_ in range(args.repeats + 1):
            for name, A, a, bcs, zero in variants:
                comm.Barrier()
                start = time.perf_counter()
                if zero:
                    assemble(A, a, bcs)
                else:  # only the integration (no zeroing of the whole matrix), adding up
                    fem_petsc.assemble_matrix(A, a, bcs=bcs)
                comm.Barrier()
                if round_ > 0:
                    samples[name].append(comm.allreduce(time.perf_counter() - start, MPI.MAX))
                if not zero:
                    A.assemble()
        return {name: min(s) for name, s in samples.items()}

    assembly = best_of([("plain", A_W, a_plain, None, True),
                        ("xfem", A_W, a_xfem, None, True),
                        ("std", A_V, a_std, None, True),
                        ("xfem_bcs", A_W, a_xfem, enrichment.bcs, True)])

    # The Jacobian on the XFEM cells only: the wrapper vs the plain kernel, per cell.
    xfem_cells = enrichment.xfem_cells
    tags = dolfinx.mesh.meshtags(mesh, 2, xfem_cells, np.ones_like(xfem_cells))
    dx_cut = ufl.Measure("dx", domain=mesh, subdomain_data=tags, subdomain_id=1,
                         metadata=metadata)
    J_cut = ufl.derivative(_residual(args.form, u, v, dx_cut), w, ufl.TrialFunction(W))
    J_none = ufl.derivative(_residual(args.form, u, v, dx_cut(2)), w, ufl.TrialFunction(W))
    cut_only = best_of([("plain", A_W, fem.form(J_cut), None, False),
                        ("xfem", A_W, xfem_form(J_cut, enrichment), None, False),
                        ("none", A_W, fem.form(J_none), None, False)])

    # The growth step, wrappers compiled: grow, cut, enrichment, forms (Jacobian and residual).
    tip_crack = cut.cracks[0]  # as analysed: the tip snapped to an element edge
    wrappers_before = wrapper_timer.calls
    jit_before = jit_timer.total
    rebuilds = []
    for _ in range(args.repeats):
        phases = {}
        calls, compiling = wrapper_timer.calls, wrapper_timer.total
        comm.Barrier()
        start = time.perf_counter()
        grown = tip_crack.grow(_growth_point(tip_crack))
        cut2 = compute_cut(mesh, grown)
        phases["cut_s"] = time.perf_counter() - start
        enrichment2 = Enrichment(space, cut2)
        phases["enrichment_s"] = time.perf_counter() - start - phases["cut_s"]
        a_grown = xfem_forms.create_form(compiled_J, enrichment2)
        xfem_forms.create_form(compiled_R, enrichment2)
        comm.Barrier()
        phases["total_s"] = time.perf_counter() - start
        phases["forms_s"] = phases["total_s"] - phases["cut_s"] - phases["enrichment_s"]
        phases["compile_s"] = wrapper_timer.total - compiling
        rebuilds.append({k: comm.allreduce(t, MPI.MAX) for k, t in phases.items()})
        rebuilds[-1]["compiles"] = wrapper_timer.calls - calls
    rebuild = min(rebuilds, key=lambda r: r["total_s"])
    rebuild_jit = jit_timer.total - jit_before
    rebuild_compiles = wrapper_timer.calls - wrappers_before
    timed("assemble_after_growth_s", assemble, A_W, a_grown, enrichment2.bcs)

    def owned_count(cells):
        return comm.allreduce(int(np.sum(np.asarray(cells) < num_owned)), MPI.SUM)

    maxima = {k: comm.allreduce(t, MPI.MAX) for k, t in times.items()}
    rss_kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux
    rss_max, rss_sum = comm.allreduce(rss_kib, MPI.MAX), comm.allreduce(rss_kib, MPI.SUM)
    num_xfem = owned_count(xfem_cells)
    row = {
        "size": size,
        "n": n,
        "ranks": comm.size,
        "form": args.form,
        "quadrature_degree": args.quadrature_degree,
        "library": str(pathlib.Path(dolfinx_xfem.__file__).parent),
        "cells": mesh.topology.index_map(2).size_global,
        "cut_cells": owned_count(cut.split_cells),
        "xfem_cells": num_xfem,
        "enriched_nodes": comm.allreduce(
            int(np.sum(enrichment.active[0][:V.dofmap.index_map.size_local])), MPI.SUM),
        "dofs": W.dofmap.index_map.size_global * W.dofmap.index_map_bs,
        "dofs_std": V.dofmap.index_map.size_global * V.dofmap.index_map_bs,
        "nnz": A_W.getInfo(A_W.InfoType.GLOBAL_SUM)["nz_used"],
        "nnz_std": A_V.getInfo(A_V.InfoType.GLOBAL_SUM)["nz_used"],
        "assemble_plain_s": assembly["plain"],
        "assemble_xfem_s": assembly["xfem"],
        "assemble_std_s": assembly["std"],
        "assemble_xfem_bcs_s": assembly["xfem_bcs"],
        "cut_only_plain_s": cut_only["plain"],
        "cut_only_xfem_s": cut_only["xfem"],
        "cut_only_empty_s": cut_only["none"],
        "us_per_cut_cell_plain": 1e6 * (cut_only["plain"] - cut_only["none"]) / max(num_xfem, 1),
        "us_per_cut_cell_xfem": 1e6 * (cut_only["xfem"] - cut_only["none"]) / max(num_xfem, 1),
        "compile_s": comm.allreduce(compile_s, MPI.MAX),
        "compile_calls": compile_calls,
        "setup_jit_s": comm.allreduce(setup_jit, MPI.MAX),
        "ffcx_jit_total_s": comm.allreduce(jit_timer.total, MPI.MAX),
        "rebuild_s": rebuild["total_s"],
        "rebuild_cut_s": rebuild["cut_s"],
        "rebuild_enrichment_s": rebuild["enrichment_s"],
        "rebuild_forms_s": rebuild["forms_s"],
        "rebuild_all_s": [r["total_s"] for r in rebuilds],
        "rebuild_first_s": rebuilds[0]["total_s"],
        "rebuild_first_compiles": rebuilds[0]["compiles"],
        "rebuild_first_compile_s": rebuilds[0]["compile_s"],
        "rebuild_jit_s": comm.allreduce(rebuild_jit, MPI.MAX),
        "rebuild_compiles": rebuild_compiles,
        "cut_cells_grown": owned_count(cut2.split_cells),
        "xfem_cells_grown": owned_count(enrichment2.xfem_cells),
        "peak_rss_mib_max": rss_max / 1024.0,
        "peak_rss_mib_sum": rss_sum / 1024.0,
        **maxima,
    }
    return row if comm.rank == 0 else None


# -- the parent: one fresh process per size, then the tables ------------------------------------
def run_size(size: float, args: argparse.Namespace) -> dict:
    """Run ``--single size`` in a fresh process (or mpiexec job) and return its row."""
    command = [sys.executable, str(pathlib.Path(__file__).resolve()), "--single", repr(size),
               "--form", args.form, "--quadrature-degree", str(args.quadrature_degree),
               "--repeats", str(args.repeats)]
    if args.np > 1:
        command = [_harness.find_mpiexec(args.mpiexec, "bench_xfem_assembly.py"), "-n",
                   str(args.np), *command]
    return _harness.run_child(command, tag=RESULT_TAG, label=f"size {size:g}",
                              private_cache=args.jit_cache == "private",
                              cache_prefix="bench_xfem_jit_", numba=True, timeout=args.timeout)


ASSEMBLY_COLUMNS = [
    # header, row key or function of (row, baseline row), format
    ("N cells", "cells", "{:d}"),
    ("cut", "cut_cells", "{:d}"),
    ("XFEM", "xfem_cells", "{:d}"),
    ("DOFs", "dofs", "{:d}"),
    ("std DOFs", "dofs_std", "{:d}"),
    ("plain [s]", "assemble_plain_s", "{:.3f}"),
    ("xfem [s]", "assemble_xfem_s", "{:.3f}"),
    ("xfem/plain", lambda r, b: r["assemble_xfem_s"] / r["assemble_plain_s"], "{:.3f}"),
    ("std [s]", "assemble_std_s", "{:.3f}"),
    ("xfem/std", lambda r, b: r["assemble_xfem_s"] / r["assemble_std_s"], "{:.2f}"),
    ("xfem+bcs [s]", "assemble_xfem_bcs_s", "{:.3f}"),
    ("us/cell plain", "us_per_cut_cell_plain", "{:.1f}"),
    ("us/cell xfem", "us_per_cut_cell_xfem", "{:.1f}"),
    ("RSS [MiB]", "peak_rss_mib_max", "{:.0f}"),
]

GROWTH_COLUMNS = [
    ("N cells", "cells", "{:d}"),
    ("cut after", "cut_cells_grown", "{:d}"),
    ("XFEM after", "xfem_cells_grown", "{:d}"),
    ("compile [s]", "compile_s", "{:.2f}"),
    ("1st rebuild [s]", "rebuild_first_s", "{:.3f}"),
    ("recompiles", "rebuild_first_compiles", "{:d}"),
    ("rebuild [s]", "rebuild_s", "{:.3f}"),
    ("cut [s]", "rebuild_cut_s", "{:.3f}"),
    ("enrichment [s]", "rebuild_enrichment_s", "{:.3f}"),
    ("forms [s]", "rebuild_forms_s", "{:.3f}"),
    ("rebuild/xfem asm", lambda r, b: r["rebuild_s"] / r["assemble_xfem_s"], "{:.2f}"),
    ("create_matrix [s]", "create_matrix_W_s", "{:.2f}"),
    ("x cells", lambda r, b: r["cells"] / b["cells"], "{:.1f}"),
    ("x rebuild", lambda r, b: r["rebuild_s"] / b["rebuild_s"], "{:.1f}"),
    ("x xfem asm", lambda r, b: r["assemble_xfem_s"] / b["assemble_xfem_s"], "{:.1f}"),
]


def format_table(rows: list[dict], columns) -> str:
    """A table of the rows; ratio columns are against the smallest row."""
    return _harness.format_table(rows, columns, min(rows, key=lambda r: r["cells"]))


def main_parent(args: argparse.Namespace) -> int:
    sizes = sorted(set(args.sizes))
    print(f"XFEM assembly benchmark: sizes {' '.join(_format_size(n) for n in sizes)} cells, "
          f"{args.form} Jacobian, P2 vector u enriched, quadrature degree "
          f"{args.quadrature_degree}, best of {args.repeats} after a warm-up, {args.np} MPI "
          f"rank(s), JIT cache {args.jit_cache}, checkout {_harness.source_version()}", flush=True)
    rows, failures, total = _harness.run_sizes(
        sizes, lambda size: run_size(size, args),
        lambda size: f"  running {_format_size(size)} cells ...", report_done=True)
    if rows:
        print(f"library: {rows[0]['library']}")
        print(f"\nJacobian assembly (assemble_matrix + A.assemble into a pre-allocated matrix)"
              f"\n{format_table(rows, ASSEMBLY_COLUMNS)}\n\n"
              "cut = split cells, XFEM = cells integrated piece by piece (owned, summed over "
              "ranks); DOFs = enriched mixed\nspace (u, ũ), std DOFs = P2 space alone. plain = "
              "the same UFL form with no crack on the mixed space (same matrix),\nstd = on the "
              "standard space only, xfem+bcs = with the enrichment's Dirichlet conditions; no "
              "other BCs.\nus/cell = the Jacobian restricted to the XFEM cells, per XFEM cell: "
              "plain FFCx kernel vs cut-cell wrapper\n(less the same call on an empty "
              "subdomain). RSS = peak ru_maxrss, max over ranks.")
        print(f"\nGrowth step (grow one segment, compute_cut, Enrichment, xfem forms of J and R)"
              f"\n{format_table(rows, GROWTH_COLUMNS)}\n\n"
              "compile = one-off numba compile of the wrappers (xfem.compile_form of J and R); "
              "1st rebuild = the first growth\nstep, with the wrappers the library compiles "
              "for the new crack (recompiles = how many; 0 expected);\nrebuild = best total of "
              "the repeats (the same growth step again), with its phases; create_matrix "
              "(sparsity\nand allocation, once: it never changes) for comparison. x ... = ratio "
              f"to the smallest row ({min(r['cells'] for r in rows)} cells).")
        recompiles = sum(r["rebuild_first_compiles"] for r in rows)
        if recompiles:
            seconds = " ".join(f"{r['rebuild_first_compile_s']:.2f}" for r in rows)
            print(f"WARNING: growth steps compiled {recompiles} wrapper(s) in all (numba "
                  f"compile in the 1st rebuilds: {seconds} s)")
        for r in rows:
            print(f"  {r['cells']} cells: process {r['process_wall_s']:.1f} s, FFCx JIT "
                  f"{r['ffcx_jit_total_s']:.2f} s in all, rebuild totals "
                  f"{' '.join(f'{t:.3f}' for t in r['rebuild_all_s'])} s, assembly after "
                  f"growth (with bcs) {r['assemble_after_growth_s']:.3f} s")
    return _harness.finish(rows, failures, total, args.json)


def main(argv=None) -> int:
    return _harness.main(argv, parse_args, run_single, main_parent, RESULT_TAG)


if __name__ == "__main__":
    sys.exit(main())
