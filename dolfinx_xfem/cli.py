"""Command line: ``dolfinx-xfem run study.toml`` runs a bead study; ``template`` writes one."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import pathlib
import sys

__all__ = ["main"]


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="dolfinx-xfem",
        description="Swelling hydrogel beads with dolfinx 0.11 (Ding et al., Polymers 2019). "
                    "Run under MPI with `mpiexec -n N dolfinx-xfem run study.toml`.")
    sub = parser.add_subparsers(dest="command", required=True)
    run = sub.add_parser("run", help="run a bead study from a TOML file",
                         description="Run the bead to swelling equilibrium; writes VTX files, "
                                     "history.csv and pictures to [output] directory.")
    run.add_argument("study", type=pathlib.Path, help="TOML file with every parameter "
                     "(write one with `dolfinx-xfem template`)")
    run.add_argument("--output", type=pathlib.Path, help="override [output] directory")
    run.add_argument("--no-progress", action="store_true", help="no progress bar")
    run.add_argument("--quiet", action="store_true", help="log warnings only")
    template = sub.add_parser("template", help="write the paper's study as a TOML file")
    template.add_argument("path", type=pathlib.Path, help="file to write")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``dolfinx-xfem`` console script."""
    args = _parser().parse_args(argv)
    from dolfinx_xfem.bead import BeadStudy, bead_study_to_toml, load_bead_study, run_bead_study
    from dolfinx_xfem.logging_utils import configure_logging

    from mpi4py import MPI

    comm = MPI.COMM_WORLD
    if args.command == "template":
        if comm.rank == 0:
            args.path.write_text(bead_study_to_toml(BeadStudy()))
            print(f"wrote {args.path}")
        return 0
    configure_logging(comm, logging.WARNING if args.quiet else logging.INFO)
    try:
        study = load_bead_study(args.study)
    except ValueError as err:
        if comm.rank == 0:
            print(f"dolfinx-xfem: error: {err}", file=sys.stderr)
        return 2
    if args.output is not None:
        study = dataclasses.replace(
            study, output=dataclasses.replace(study.output, directory=str(args.output)))
    result = run_bead_study(study, comm, progress=not args.no_progress)
    if comm.rank == 0:
        print("wrote:\n  " + "\n  ".join(str(f) for f in result.files))
    return 0


if __name__ == "__main__":
    sys.exit(main())
