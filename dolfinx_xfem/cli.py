"""Command line: ``dolfinx-xfem run study.toml`` runs a bead study; ``sweep`` runs many.

``dolfinx-xfem template FILE`` writes the paper's study; ``dolfinx-xfem sweep FILE`` runs the
cases of a sweep file (:mod:`dolfinx_xfem.sweep`); ``dolfinx-xfem report FILE...`` writes the
reproduction report of the paper's studies (:mod:`dolfinx_xfem.reproduction`), ``dolfinx-xfem
map SWELLING FRACTURE`` the design map (:mod:`dolfinx_xfem.design_map`).

A user's mistake is one message, never a traceback: the study file (missing, a folder,
unreadable, not UTF-8, not TOML, a missing, unknown or invalid key), the run folder (a file, not
writable, already holding results), a mesh finer than the limit. Exit codes:

* 0: done;
* 1: the run started and failed (the time loop gave up, an I/O error while writing, or an
  internal error, which is shown with its traceback);
* 2: a user's mistake (the arguments, the study file, the run folder); nothing was run;
* 130: interrupted (Ctrl-C).

Under MPI only rank 0 prints and every rank exits with the same code. An error that arises on
some ranks only is agreed over all of them; where the others cannot hear of it (they are
waiting in a collective call of the solver), the failing rank aborts the job after
:data:`AGREEMENT_TIMEOUT` seconds instead of letting it hang.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import os
import pathlib
import sys
import time

__all__ = ["AGREEMENT_TIMEOUT", "EXIT_FAILED", "EXIT_INTERRUPTED", "EXIT_OK", "EXIT_USAGE", "main"]

EXIT_OK, EXIT_FAILED, EXIT_USAGE, EXIT_INTERRUPTED = 0, 1, 2, 130
"""Exit codes: done; a run that failed; a user's mistake; interrupted."""
AGREEMENT_TIMEOUT = 30.0
"""Seconds a rank that ends waits for the others before it aborts the MPI job."""

logger = logging.getLogger("dolfinx_xfem.cli")


def _launcher_rank() -> int:
    """This process's MPI rank as the launcher tells it (before MPI is imported), else 0."""
    for name in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK"):
        value = os.environ.get(name, "")
        if value.isdigit():
            return int(value)
    return 0


class _Parser(argparse.ArgumentParser):
    """An argument parser that prints (help, usage errors) on rank 0 only."""

    def _print_message(self, message, file=None):
        if _launcher_rank() == 0:
            super()._print_message(message, file)


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive integer, got {text!r}")
    return value


def _add_feedback_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--quiet", action="store_true", help="log warnings only")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="dolfinx-xfem",
        description="Swelling hydrogel beads with dolfinx 0.11 (Ding et al., Polymers 2019). "
                    "Run under MPI with `mpiexec -n N dolfinx-xfem run study.toml`. Exit codes: "
                    "0 done, 1 the run failed, 2 a mistake in the arguments, the study file or "
                    "the run folder, 130 interrupted.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    run = sub.add_parser(
        "run", help="run a bead study from a TOML file",
        description="Run the bead to swelling equilibrium; writes VTX files, history.csv and "
                    "pictures to [output] directory, with a copy of the study (study.toml) and "
                    "provenance.json. A folder that holds results already is refused unless "
                    "--overwrite.")
    run.add_argument("study", type=pathlib.Path, nargs="?", help="TOML file with every parameter "
                     "(write one with `dolfinx-xfem template`)")
    run.add_argument("--resume", type=pathlib.Path, metavar="FOLDER",
                     help="continue the run in FOLDER from its last checkpoint (instead of STUDY)")
    run.add_argument("--output", type=pathlib.Path, metavar="DIR",
                     help="override [output] directory")
    run.add_argument("--overwrite", action="store_true",
                     help="replace the results of a previous run in the output folder (its "
                          "files only: provenance.json, study.toml, *.csv, *.png, *.bp, "
                          "checkpoint*)")
    run.add_argument("--max-cells", type=_positive_int, metavar="N",
                     help="refuse meshes estimated to have more than N cells (default: "
                          "dolfinx_xfem.meshes.MAX_BEAD_CELLS)")
    _add_feedback_flags(run)
    sweep = sub.add_parser(
        "sweep", help="run (or resume) a sweep of bead studies from a TOML sweep file",
        description="Run every case of a sweep file, each as its own process, several at once "
                    "(or on a dask.distributed cluster); a case's results go to its own folder "
                    "and FILE's summary (<stem>.summary.csv in the sweep's directory) gets a row "
                    "as each finishes. Run it again to resume: "
                    "finished cases are skipped, interrupted ones resume from their checkpoint. "
                    "See dolfinx_xfem.sweep for the file's format.")
    sweep.add_argument("files", type=pathlib.Path, nargs="+", metavar="FILE",
                       help="sweep files (TOML); several run together, a case they share once")
    sweep.add_argument("--workers", type=_positive_int, metavar="N",
                       help="cases at once (default: [sweep] workers, or cores // ranks)")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
                       help="run the cases on the workers of this dask.distributed scheduler "
                            "(tcp://host:8786); they must see the sweep's folder")
    sweep.add_argument("--retry-failed", action="store_true",
                       help="take the cases that failed on again, from their last "
                            "checkpoint if they have one (e.g. after a fix), else from the "
                            "start")
    _add_feedback_flags(sweep)
    report = sub.add_parser(
        "report", help="the reproduction report of the paper's studies, from their results",
        description="Read the results of the paper's studies (studies/paper/*.toml, run with "
                    "`dolfinx-xfem sweep`) and write figures like the paper's and report.md: "
                    "every statement of the paper, our number and whether it agrees.")
    report.add_argument("files", type=pathlib.Path, nargs="+", metavar="FILE",
                        help="the studies' sweep files (studies/paper/fig*.toml)")
    report.add_argument("--output", type=pathlib.Path, metavar="DIR",
                        help="folder for the report (default: the sweeps' directory)")
    report.add_argument("--sensitivity", type=pathlib.Path, nargs="+", default=[],
                        metavar="FILE", help="sensitivity sweeps (studies/sensitivity/*.toml): "
                        "say which statements hold under every modelling choice")
    design = sub.add_parser(
        "map", help="the design map: swelling capacity against fracture, from its two sweeps",
        description="Read the design map's sweeps (studies/design_map/swelling.toml and "
                    "fracture.toml, run with `dolfinx-xfem sweep`) and write design_map.csv, "
                    "design_map.png and capacity_vs_fracture.png.")
    design.add_argument("swelling", type=pathlib.Path, help="the intact beads' sweep file")
    design.add_argument("fracture", type=pathlib.Path, help="the cracked beads' sweep file")
    design.add_argument("--output", type=pathlib.Path, metavar="DIR",
                        help="folder for the map (default: the fracture sweep's directory's "
                             "parent)")
    design.add_argument("--min-radius-gain", type=float, default=0.04, metavar="MM",
                        help="outline the designs whose intact bead gains at least this much "
                             "in radius [mm] and that do not crack (default 0.04)")
    template = sub.add_parser("template", help="write the paper's study as a TOML file")
    template.add_argument("path", type=pathlib.Path, help="file to write")
    template.add_argument("--overwrite", action="store_true", help="replace an existing file")
    parser.set_defaults(run_parser=run)
    return parser


class _Stop(Exception):
    """The end of a command, agreed by every rank: its exit code and message."""

    def __init__(self, code: int, message: str):
        super().__init__(message)
        self.code, self.message = code, message


def _classify(err: BaseException) -> tuple[int, str]:
    """Exit code and message of an error."""
    from dolfinx_xfem import time_stepping

    import traceback

    if isinstance(err, _Stop):
        return err.code, err.message
    if isinstance(err, KeyboardInterrupt):
        return EXIT_INTERRUPTED, "dolfinx-xfem: interrupted"
    if isinstance(err, ValueError | NotImplementedError):
        return EXIT_USAGE, f"dolfinx-xfem: error: {err}"
    stepping_error = getattr(time_stepping, "TimeSteppingError", RuntimeError)
    if isinstance(err, stepping_error | RuntimeError):
        return EXIT_FAILED, f"dolfinx-xfem: run failed: {err}"
    if isinstance(err, OSError):
        return EXIT_FAILED, f"dolfinx-xfem: run failed: {err}"
    trace = "".join(traceback.format_exception(err)).rstrip()
    return EXIT_FAILED, ("dolfinx-xfem: internal error (a bug: please report it with what "
                         f"follows)\n{trace}")


class _Agreement:
    """Decisions taken by all ranks together, on a communicator of their own."""

    def __init__(self, comm):
        self.rank, self.size = comm.rank, comm.size
        self.comm = comm.Dup() if comm.size > 1 else None

    def check(self, function, *args, rank_0_only: bool = False):
        """``function(*args)`` on every rank; if it fails on any, raise :class:`_Stop` on all.

        ``function`` must make no collective call. With ``rank_0_only`` it runs on rank 0 alone
        (the other ranks return None) and its message is not marked with the rank.
        """
        value, failure = None, None
        try:
            if self.rank == 0 or not rank_0_only:
                value = function(*args)
        except (Exception, KeyboardInterrupt) as err:
            failure = _classify(err)
        if rank_0_only and self.comm is not None:
            failure = self.comm.bcast(failure, root=0)
        failures = [failure] if self.comm is None else self.comm.allgather(failure)
        failed = [(rank, f) for rank, f in enumerate(failures) if f is not None]
        if failed:
            raise _Stop(*self._choose(failed))
        return value

    def _choose(self, failed) -> tuple[int, str]:
        """The lowest failing rank's code and message (its rank named unless all said it)."""
        rank, (code, message) = failed[0]
        if len(failed) < self.size or any(f != failed[0][1] for _, f in failed):
            message = f"{message} (on rank {rank})"
        return code, message

    def finish(self, code: int, message: str | None) -> tuple[int, str | None]:
        """The exit code and message of the job, agreed at its end by every rank.

        A rank that waits longer than :data:`AGREEMENT_TIMEOUT` for the others (they are stuck
        waiting for it in a collective call) prints its message and aborts the job.
        """
        if self.comm is None:
            return code, message
        import numpy as np

        codes = np.zeros(self.size, dtype=np.int64)
        request = self.comm.Iallgather(np.array([code], dtype=np.int64), codes)
        deadline = time.monotonic() + AGREEMENT_TIMEOUT
        while not request.Test():
            if time.monotonic() > deadline:
                print(f"{message or 'dolfinx-xfem: error'} (rank {self.rank}: the other ranks "
                      f"did not answer within {AGREEMENT_TIMEOUT:g} s; aborting the job)",
                      file=sys.stderr, flush=True)
                self.comm.Abort(code or EXIT_FAILED)
            time.sleep(0.005)
        messages = self.comm.allgather(message)
        failed = [(r, (int(c), messages[r])) for r, c in enumerate(codes) if c != EXIT_OK]
        self.comm.Free()
        self.comm = None
        if not failed:
            return EXIT_OK, None
        return self._choose(failed)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dolfinx-xfem`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)  # a usage error exits with EXIT_USAGE (argparse's 2)
    if args.command == "run":
        if (args.study is None) == (args.resume is None):
            args.run_parser.error("give either STUDY or --resume FOLDER")
        if args.resume is not None and (args.output is not None or args.overwrite):
            args.run_parser.error("--resume continues in its own folder: no --output or "
                                  "--overwrite")
    import dolfinx_xfem  # noqa: F401  (loads the MPI that mpi4py uses)

    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    agreement = _Agreement(comm)
    code, message = EXIT_OK, None
    try:
        commands = {"run": _run, "sweep": _sweep, "report": _report_command,
                    "map": _map_command, "template": _template}
        commands[args.command](args, comm, agreement)
    except (Exception, KeyboardInterrupt) as err:
        code, message = _classify(err)
    code, message = agreement.finish(code, message)
    if comm.rank == 0 and message:
        print(message, file=sys.stderr, flush=True)
    return code


def _template(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem.bead import BeadStudy, bead_study_to_toml

    path: pathlib.Path = args.path

    def write() -> None:
        if path.is_dir():
            raise ValueError(f"{path} is a folder: name the study file to write")
        if path.exists() and not args.overwrite:
            raise ValueError(f"{path} exists: pass --overwrite to replace it, or name a new file")
        try:
            path.write_text(bead_study_to_toml(BeadStudy()), encoding="utf-8")
        except OSError as err:
            raise ValueError(f"cannot write {path}: {err.strerror or err}") from err

    agreement.check(write, rank_0_only=True)
    if comm.rank == 0:
        print(f"wrote {path}")


def _sweep(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem import sweep
    from dolfinx_xfem.logging_utils import configure_logging

    if comm.size > 1:
        raise ValueError("run the sweep itself as one process: the ranks of each case are "
                         "[sweep] ranks in the sweep file")
    configure_logging(comm, logging.WARNING if args.quiet else logging.INFO)
    plans = [sweep.load_sweep(path) for path in args.files]
    result = sweep.run_sweep(plans, workers=args.workers, scheduler=args.scheduler,
                             retry_failed=args.retry_failed, progress=not args.no_progress)
    print("summary: " + ", ".join(map(str, result.summaries)))
    if result.failed:
        raise _Stop(EXIT_FAILED, f"dolfinx-xfem: {len(result.failed)} of {len(result.status)} "
                                 f"cases failed: {', '.join(result.failed)} (their case.log says "
                                 f"why; --retry-failed runs them again)")
    busy = [name for name, s in result.status.items() if s == "busy"]
    if busy:
        raise _Stop(EXIT_FAILED, f"dolfinx-xfem: {len(busy)} cases are run by another "
                                 f"process: {', '.join(busy)} (run the sweep again when it ends)")


def _report_command(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem.reproduction import write_report

    if comm.size > 1:
        raise ValueError("write the report as one process")
    print(f"wrote {write_report(args.files, args.output, args.sensitivity)}")


def _map_command(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem.design_map import write_design_map
    from dolfinx_xfem.sweep import load_sweep

    if comm.size > 1:
        raise ValueError("draw the map as one process")
    output = args.output or load_sweep(args.fracture).directory.parent
    files = write_design_map(args.swelling, args.fracture, output, args.min_radius_gain)
    print("wrote:\n  " + "\n  ".join(map(str, files)))


def _run(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem import meshes
    from dolfinx_xfem.logging_utils import configure_logging

    configure_logging(comm, logging.WARNING if args.quiet else logging.INFO)
    limit = meshes.MAX_BEAD_CELLS
    if args.max_cells is not None:
        meshes.MAX_BEAD_CELLS = args.max_cells  # for this command only
    try:
        _run_or_resume(args, comm, agreement)
    finally:
        meshes.MAX_BEAD_CELLS = limit


def _run_or_resume(args, comm, agreement: _Agreement) -> None:
    from dolfinx_xfem import bead, meshes
    from dolfinx_xfem.parameters import read_text

    progress = not args.no_progress
    if args.resume is not None:
        try:
            result = bead.resume_bead_study(args.resume, comm, progress=progress)
        except ValueError as err:  # name the folder: its study.toml may be what is wrong
            text = str(err)
            raise ValueError(text if str(args.resume) in text else f"{args.resume}: {text}"
                             ) from err
        except (RuntimeError, OSError) as err:
            code, message = _classify(err)
            raise _Stop(code, f"{message} (the results so far are in {args.resume})") from err
        _report(comm, result)
        return
    path: pathlib.Path = args.study
    text = agreement.check(read_text, path)

    def load():
        try:
            study = bead.load_bead_study(path)
            meshes.check_cell_count(study.geometry)  # before a folder is made or gmsh runs
        except ValueError as err:
            raise ValueError(str(err) if str(path) in str(err) else f"{path}: {err}") from err
        if args.output is not None:
            study = dataclasses.replace(study, output=dataclasses.replace(
                study.output, directory=str(args.output)))
        return study

    study = agreement.check(load)
    try:
        result = bead.run_bead_study(study, comm, progress=progress, overwrite=args.overwrite,
                                     study_text=text)
    except (RuntimeError, OSError) as err:
        code, message = _classify(err)
        raise _Stop(code, f"{message} (the results so far are in {study.output.directory})"
                    ) from err
    _report(comm, result)


def _report(comm, result) -> None:
    if comm.rank == 0:
        print("wrote:\n  " + "\n  ".join(str(f) for f in result.files))


if __name__ == "__main__":
    sys.exit(main())
