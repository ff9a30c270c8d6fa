"""Helpers shared by the benchmark scripts in this folder (``bench_*.py``).

Each benchmark runs every problem size in a fresh process (``ru_maxrss`` only grows within a
process): the parent launches ``python bench_X.py --single SIZE``, possibly under
``mpiexec -n NP``, once per size, reads the one JSON line that the child prints behind a result
tag and prints a table of the collected rows. This module holds the parts of that scheme that do
not depend on the problem:

* the command line: :func:`argument_parser` and :func:`main` (``--single SIZE`` runs one size
  here and prints its row, as one JSON line behind the script's result tag; else the parent);
* in the child: :class:`Stopwatch` (transparent timers of library functions);
* in the parent: :func:`mpi_job_size_and_rank`, :func:`find_mpiexec`,
  :func:`child_environment`, :func:`run_child` (launch one size and parse its row),
  :func:`run_sizes` (the loop over the sizes), :func:`format_table`, :func:`source_version` and
  :func:`finish` (the closing line, the JSON file and the exit code).

The scripts are run as ``python benchmarks/bench_X.py``, so this folder is on ``sys.path`` and
they import this module as ``import _harness``.
"""

from __future__ import annotations

import argparse
import json
import os
import pathlib
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

Column = tuple[str, str | Callable[[dict, dict], Any], str]
"""A table column: header, row key or function of (row, baseline row), and format string."""

_MPI_SIZE_VARIABLES = ("PMI_SIZE", "OMPI_COMM_WORLD_SIZE", "MPI_LOCALNRANKS")
_MPI_RANK_VARIABLES = ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "MPI_LOCALRANKID")
_MPI_JOB_PREFIXES = ("PMI_", "PMIX_", "HYDRA_", "HYDI_", "MPIR_", "OMPI_", "MPI_LOCAL")
"""Prefixes of the environment variables through which an MPI launcher describes its job."""


# -- the command line --------------------------------------------------------------------------
def argument_parser(doc: str) -> argparse.ArgumentParser:
    """The argument parser of a benchmark script, without its arguments.

    Args:
        doc: The script's module docstring; its first paragraph is the description.

    Returns:
        The parser.
    """
    return argparse.ArgumentParser(
        description=doc.split("\n\n")[0],
        epilog="See the module docstring (top of this file) for what is timed and how.")


def main(argv: Sequence[str] | None, parse_args: Callable[[Sequence[str] | None], Any],
         run_single: Callable[[float, Any], dict | None], main_parent: Callable[[Any], int],
         tag: str) -> int:
    """Run a benchmark script: one size in this process (``--single``), or the parent.

    Args:
        argv: The command line arguments (None: ``sys.argv[1:]``).
        parse_args: Parses them into a namespace with the attribute ``single`` (None or a size).
        run_single: Runs one size in this process: (size, namespace) to the row on rank 0, None
            on the other ranks.
        main_parent: Runs all sizes in child processes (see :func:`run_child`) and reports;
            returns the exit code.
        tag: Prefix of the JSON line of a ``--single`` run, by which :func:`run_child` finds it.

    Returns:
        The exit code.
    """
    args = parse_args(argv)
    if args.single is None:
        return main_parent(args)
    row = run_single(args.single, args)
    if row is not None:
        print(tag + json.dumps(row), flush=True)
    return 0


# -- in the child: one size in this process ----------------------------------------------------
class Stopwatch:
    """Wraps a function and adds the wall time spent inside it to ``total`` (and counts calls).

    Attributes:
        function: The wrapped function.
        total: Wall time spent inside ``function`` so far [s].
        calls: Number of calls so far.
    """

    def __init__(self, function: Callable):
        self.function, self.total, self.calls = function, 0.0, 0

    def __call__(self, *args, **kwargs):
        start = time.perf_counter()
        try:
            return self.function(*args, **kwargs)
        finally:
            self.total += time.perf_counter() - start
            self.calls += 1


# -- in the parent: one fresh process (group) per size -----------------------------------------
def mpi_job_size_and_rank() -> tuple[int, int]:
    """Size and rank of the MPI job this process was launched in.

    Read from the launcher's environment variables, without initialising MPI here.

    Returns:
        (size, rank) of the job; (1, 0) outside mpiexec.
    """
    size = next((int(os.environ[v]) for v in _MPI_SIZE_VARIABLES if v in os.environ), 1)
    rank = next((int(os.environ[v]) for v in _MPI_RANK_VARIABLES if v in os.environ), 0)
    return size, rank


def find_mpiexec(explicit: str | None, program: str) -> str:
    """The mpiexec to launch the runs with.

    Args:
        explicit: The one given on the command line (``--mpiexec``), if any.
        program: Name of the benchmark script, for the error message.

    Returns:
        ``explicit`` if given, else the mpiexec next to ``sys.executable``, else the one on PATH.

    Raises:
        SystemExit: If there is none.
    """
    if explicit:
        return explicit
    beside = pathlib.Path(sys.executable).parent / "mpiexec"
    if beside.exists():
        return str(beside)
    found = shutil.which("mpiexec")
    if found is None:
        raise SystemExit(f"{program}: no mpiexec next to sys.executable or on PATH; "
                         "give one with --mpiexec")
    return found


def child_environment(cache_dir: str | None, numba: bool = False) -> dict[str, str]:
    """The environment of a run.

    It is this process's environment without the enclosing MPI job's variables (so that the
    child's own mpiexec starts a new job), with single-threaded BLAS unless set, and with the
    chosen JIT caches.

    Args:
        cache_dir: Folder of private JIT caches (FFCx under ``XDG_CACHE_HOME``), or None for the
            user's normal caches.
        numba: Also put numba's cache (``NUMBA_CACHE_DIR``) under ``cache_dir``.

    Returns:
        The environment variables.
    """
    env = {k: v for k, v in os.environ.items() if not k.startswith(_MPI_JOB_PREFIXES)}
    env.setdefault("OMP_NUM_THREADS", "1")
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    if cache_dir is not None:
        env["XDG_CACHE_HOME"] = cache_dir
        if numba:
            env["NUMBA_CACHE_DIR"] = str(pathlib.Path(cache_dir) / "numba")
    return env


def run_child(command: Sequence[str], *, tag: str, label: str, private_cache: bool,
              cache_prefix: str, numba: bool = False, timeout: float | None = None) -> dict:
    """Run one ``--single`` child in a fresh process (or mpiexec job) and return its row.

    Args:
        command: The command line of the child.
        tag: Prefix of the child's JSON line (see :func:`main`).
        label: What the child runs, for the error messages (e.g. ``"size 1e+04"``).
        private_cache: Give the child empty JIT caches in a temporary folder.
        cache_prefix: Prefix of the name of that temporary folder.
        numba: Put numba's cache there too (see :func:`child_environment`).
        timeout: Give up after this many seconds (None: wait for ever).

    Returns:
        The child's row, with the wall time of the whole process added as ``process_wall_s``.

    Raises:
        RuntimeError: If the child times out, fails or does not print exactly one row.
    """
    with tempfile.TemporaryDirectory(prefix=cache_prefix) as cache:
        env = child_environment(cache if private_cache else None, numba=numba)
        start = time.perf_counter()
        try:
            done = subprocess.run(list(command), env=env, capture_output=True, text=True,
                                  check=False, timeout=timeout)
        except subprocess.TimeoutExpired as err:
            raise RuntimeError(f"{label} timed out after {timeout:g} s") from err
        elapsed = time.perf_counter() - start
    rows = [json.loads(line[len(tag):]) for line in done.stdout.splitlines()
            if line.startswith(tag)]
    if done.returncode != 0 or len(rows) != 1:
        tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-25:])
        raise RuntimeError(f"{label} failed (exit code {done.returncode}):\n{tail}")
    rows[0]["process_wall_s"] = elapsed
    return rows[0]


def run_sizes(sizes: Iterable[float], run: Callable[[float], dict],
              describe: Callable[[float], str],
              report_done: bool = False) -> tuple[list[dict], list[str], float]:
    """Run every size in turn, reporting progress (and failures) on stderr.

    Args:
        sizes: The sizes, in the order to run them.
        run: Runs one size and returns its row; raises RuntimeError if the run fails.
        describe: The progress message of a size (``"  running ... ..."``).
        report_done: Also report the process wall time of each successful run.

    Returns:
        The rows of the successful runs, the error messages of the failed ones, and the total
        wall time [s].
    """
    start = time.perf_counter()
    rows, failures = [], []
    for size in sizes:
        print(describe(size), file=sys.stderr, flush=True)
        try:
            rows.append(run(size))
            if report_done:
                print(f"  ... done in {rows[-1]['process_wall_s']:.1f} s", file=sys.stderr,
                      flush=True)
        except RuntimeError as err:
            failures.append(str(err))
            print(err, file=sys.stderr, flush=True)
    return rows, failures, time.perf_counter() - start


def format_table(rows: list[dict], columns: Sequence[Column], baseline: dict) -> str:
    """A right-aligned text table of the rows.

    Args:
        rows: The rows, one line each.
        columns: The columns (see :data:`Column`).
        baseline: The row that ratio columns (functions of (row, baseline)) compare against.

    Returns:
        The table: headers, a rule of dashes, then the rows.
    """
    cells = [[header for header, _, _ in columns]]
    for row in rows:
        cells.append([fmt.format(key(row, baseline) if callable(key) else row[key])
                      for _, key, fmt in columns])
    widths = [max(len(line[i]) for line in cells) for i in range(len(columns))]
    lines = ["  ".join(c.rjust(w) for c, w in zip(line, widths, strict=True)) for line in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def source_version() -> str:
    """The git commit of this checkout ("+dirty" with uncommitted changes), if there is one.

    Returns:
        The short commit hash, or "unknown" outside a git checkout.
    """
    root = pathlib.Path(__file__).resolve().parent.parent
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, check=True,
                                capture_output=True, text=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=root, check=True, capture_output=True, text=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return commit + ("+dirty" if dirty.strip() else "")


def finish(rows: list[dict], failures: list[str], total: float, json_path: str | None) -> int:
    """Print the total wall time and write the rows to ``json_path`` (if given).

    Args:
        rows: The collected rows.
        failures: The error messages of the failed runs.
        total: Total wall time of the benchmark [s].
        json_path: File to write the rows to, or None.

    Returns:
        The exit code: 1 if any run failed, else 0.
    """
    print(f"total benchmark wall time: {total:.1f} s", flush=True)
    if json_path:
        pathlib.Path(json_path).write_text(json.dumps(rows, indent=2) + "\n")
    return 1 if failures else 0
