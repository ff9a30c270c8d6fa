"""The folder of one run: refused when it holds another run's results, with a provenance record.

A run writes into its own folder. :meth:`RunFolder.create` refuses a folder that already holds
results (unless asked to overwrite them, which first removes that run's files and nothing
else), and writes into it a copy of the study (``study.toml``) and ``provenance.json``: the
versions of the package, dolfinx, PETSc, MPI and Python, the command line, the number of ranks,
the host, the start time and the outcome, ``"running"`` until :meth:`RunFolder.finish` records
the end. A resumed run (:meth:`RunFolder.reopen`) appends a segment to the record. Every write
goes to a temporary file first and then replaces the old one, so that a killed run never leaves
a broken record.

What counts as the results of a run (top level of the folder only): ``provenance.json``,
``history.csv`` and any other ``*.csv``, ``*.png``, ``*.bp`` (VTX folders), ``checkpoint*``
(files or folders), and ``study.toml`` when ``provenance.json`` is there too.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime
import fnmatch
import json
import logging
import os
import pathlib
import platform
import shutil
import socket
import sys
import tempfile

__all__ = ["OUTCOMES", "RESULT_PATTERNS", "RunFolder", "RunFolderError", "read_outcome"]

logger = logging.getLogger(__name__)

RESULT_PATTERNS = ("provenance.json", "*.csv", "*.png", "*.bp", "checkpoint*")
"""Names (``fnmatch`` patterns) of the entries of a folder that a run writes."""
OUTCOMES = ("completed", "failed", "interrupted")
"""The outcomes :meth:`RunFolder.finish` records."""
PROVENANCE = "provenance.json"
STUDY = "study.toml"


class RunFolderError(ValueError):
    """The run folder cannot be used (a user's mistake); the message names the folder or file."""


def _now() -> str:
    """The time now, ISO 8601 in UTC to the second."""
    return datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds")


def _versions() -> dict[str, str]:
    """Versions of the package and of the libraries a run depends on."""
    import dolfinx_xfem

    versions = {"dolfinx_xfem": dolfinx_xfem.__version__, "python": platform.python_version()}
    for name in ("dolfinx", "petsc4py", "mpi4py", "numpy", "ufl", "basix", "ffcx", "gmsh"):
        module = sys.modules.get(name)
        if module is None:
            try:
                module = __import__(name)
            except ImportError:
                continue
        versions[name] = str(getattr(module, "__version__", "unknown"))
    try:
        from petsc4py import PETSc

        versions["petsc"] = ".".join(str(v) for v in PETSc.Sys.getVersion())
    except ImportError:  # pragma: no cover  (dolfinx needs petsc4py)
        pass
    try:
        from mpi4py import MPI

        versions["mpi"] = " ".join(MPI.Get_library_version().strip().splitlines()[0].split())
    except ImportError:  # pragma: no cover
        pass
    return versions


def _source_commit() -> str | None:
    """The git commit of the package's checkout (``+changes`` if it differs from the commit).

    None when the package is not run from a git checkout (an installed release: its version
    says which code it is).
    """
    import subprocess

    folder = pathlib.Path(__file__).parent
    try:
        def git(*arguments: str) -> str:
            return subprocess.run(["git", *arguments], cwd=folder, capture_output=True,
                                  text=True, timeout=30, check=True).stdout.strip()

        commit = git("rev-parse", "HEAD")
        changed = git("status", "--porcelain", "--untracked-files=no", "--", ".")
    except (OSError, subprocess.SubprocessError):
        return None
    return commit + ("+changes" if changed else "")


def _segment(comm) -> dict:
    """What describes one start of a run: when, how, where, on how many ranks, which code."""
    return {"started": _now(), "ended": None, "outcome": "running", "message": "",
            "command_line": list(sys.argv), "python_executable": sys.executable,
            "working_directory": os.getcwd(), "ranks": comm.size, "host": socket.gethostname(),
            "source_commit": _source_commit()}


def _write_atomically(path: pathlib.Path, text: str) -> None:
    """Write ``text`` to a temporary file beside ``path``, then move it onto ``path``."""
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise


def _on_rank_0(comm, function):
    """Run ``function`` on rank 0 and give its value to every rank.

    A :class:`RunFolderError` or ``OSError`` on rank 0 is raised as a RunFolderError on every
    rank (an OSError's text with the file it names); any other error on rank 0 is raised there
    and as a RuntimeError on the other ranks, so that none of them waits.
    """
    outcome = None
    if comm.rank == 0:
        try:
            outcome = ("value", function())
        except RunFolderError as err:
            outcome = ("refused", str(err))
        except OSError as err:
            outcome = ("refused", _describe_os_error(err))
        except Exception as err:
            comm.bcast(("bug", f"{type(err).__name__}: {err}"), root=0)
            raise
    kind, value = comm.bcast(outcome, root=0)
    if kind == "refused":
        raise RunFolderError(value)
    if kind == "bug":
        raise RuntimeError(f"run folder: rank 0 failed with {value}")
    return value


def _describe_os_error(err: OSError) -> str:
    reason = err.strerror or str(err)
    where = err.filename if err.filename is not None else "the run folder"
    return f"{where}: {reason}"


def _result_entries(directory: pathlib.Path) -> list[str]:
    """Names of the entries of ``directory`` that a run writes (sorted)."""
    names = sorted(os.listdir(directory))
    found = [n for n in names if any(fnmatch.fnmatchcase(n, p) for p in RESULT_PATTERNS)]
    if PROVENANCE in names and STUDY in names:
        found.append(STUDY)
    return sorted(found)


def _listing(names: list[str], limit: int = 6) -> str:
    shown = ", ".join(names[:limit])
    return shown + (f" and {len(names) - limit} more" if len(names) > limit else "")


def _check_writable(directory: pathlib.Path) -> None:
    try:
        handle, probe = tempfile.mkstemp(dir=directory, prefix=".dolfinx-xfem-probe.")
        os.close(handle)
        os.unlink(probe)
    except OSError as err:
        raise RunFolderError(f"run folder {directory} is not writable: "
                             f"{err.strerror or err}") from err


def _read_record(directory: pathlib.Path) -> dict:
    path = directory / PROVENANCE
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as err:
        raise RunFolderError(f"{directory} is not a run folder: it has no {PROVENANCE}") from err
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise RunFolderError(f"{path} is not a provenance record (not valid JSON: {err})") from err
    if not isinstance(record, dict) or not isinstance(record.get("segments"), list):
        raise RunFolderError(f"{path} is not a provenance record of dolfinx-xfem (no segments)")
    return record


def read_outcome(directory: str | pathlib.Path) -> str | None:
    """The outcome recorded in the provenance of the run in ``directory``; None: no record.

    ``running`` is the outcome of a run killed without a word.
    """
    try:
        return _read_record(pathlib.Path(directory)).get("outcome")
    except (RunFolderError, OSError):
        return None


@dataclasses.dataclass
class RunFolder:
    """The folder a run writes into; make one with :meth:`create` or :meth:`reopen`.

    Attributes:
        path: the folder.
        record: the provenance record (as in ``provenance.json`` when the folder was made or
            reopened, on every rank; :meth:`finish` updates rank 0's).
    """

    path: pathlib.Path
    record: dict
    comm: object = dataclasses.field(repr=False, default=None)

    @property
    def study_path(self) -> pathlib.Path:
        """The copy of the study file, ``study.toml``."""
        return self.path / STUDY

    @property
    def provenance_path(self) -> pathlib.Path:
        """The provenance record, ``provenance.json``."""
        return self.path / PROVENANCE

    @property
    def segment(self) -> int:
        """Index of this start of the run in ``record["segments"]`` (0 unless resumed)."""
        return len(self.record["segments"]) - 1

    @classmethod
    def create(cls, directory, comm, *, study_text: str, overwrite: bool = False) -> RunFolder:
        """Make the folder of a new run (collective); rank 0 touches the file system.

        Args:
            directory: the folder (created with its parents).
            comm: the run's communicator.
            study_text: the study file's text, written to ``study.toml``.
            overwrite: replace the results of a previous run in the folder: its files
                (:data:`RESULT_PATTERNS`) are removed before anything is written; other files
                stay.

        Raises:
            RunFolderError: on every rank, if the path is a file, cannot be created or written,
                already holds results (and ``overwrite`` is false), holds files like results
                that no run wrote (no ``provenance.json`` or ``history.csv`` beside them), or
                holds a different ``study.toml`` of the user's.
        """
        directory = pathlib.Path(directory)

        def make() -> dict:
            if directory.exists() and not directory.is_dir():
                raise RunFolderError(f"run folder {directory} is a file, not a folder; choose "
                                     "another output folder")
            try:
                directory.mkdir(parents=True, exist_ok=True)
            except OSError as err:
                raise RunFolderError(f"cannot create run folder {directory}: "
                                     f"{err.strerror or err}") from err
            _check_writable(directory)
            results = _result_entries(directory)
            if results and not overwrite:
                raise RunFolderError(
                    f"run folder {directory} already holds results ({_listing(results)}); "
                    "pass --overwrite to replace them, or choose another output folder")
            if results:
                names = set(os.listdir(directory))
                if not {PROVENANCE, "history.csv"} & names:
                    raise RunFolderError(
                        f"run folder {directory} holds files that no run wrote "
                        f"({_listing(results)}; no {PROVENANCE} or history.csv); they are not "
                        "replaced: choose another output folder")
                _remove(directory, results)
            study = directory / STUDY
            if study.exists():  # the user's own (a previous run's copy is removed above)
                try:
                    same = study.read_text(encoding="utf-8") == study_text
                except (OSError, UnicodeDecodeError):
                    same = False
                if not same:
                    raise RunFolderError(
                        f"run folder {directory} holds a {STUDY} that is not this run's study; "
                        "it is not replaced: choose another output folder")
            else:
                _write_atomically(study, study_text)
            record = {"format": "dolfinx-xfem provenance 1", "study_file": STUDY,
                      "versions": _versions(), "started": None, "ended": None,
                      "outcome": "running", "message": "", "segments": [_segment(comm)]}
            record["started"] = record["segments"][0]["started"]
            _write_atomically(directory / PROVENANCE, json.dumps(record, indent=2) + "\n")
            return record

        return cls(directory, _on_rank_0(comm, make), comm)

    @classmethod
    def reopen(cls, directory, comm) -> RunFolder:
        """Open the folder of a run to resume it (collective); appends a segment to its record.

        Raises:
            RunFolderError: on every rank, if the folder does not exist, holds no valid
                ``provenance.json`` or no ``study.toml``, or is not writable.
        """
        directory = pathlib.Path(directory)

        def reopen() -> dict:
            if not directory.exists():
                raise RunFolderError(f"run folder {directory} does not exist")
            if not directory.is_dir():
                raise RunFolderError(f"run folder {directory} is a file, not a folder")
            record = _read_record(directory)
            if not (directory / STUDY).is_file():
                raise RunFolderError(f"run folder {directory} has no {STUDY} (the study of the "
                                     "run to resume)")
            _check_writable(directory)
            segment = _segment(comm)
            segment["previous_outcome"] = record.get("outcome")
            record["segments"].append(segment)
            record.update(ended=None, outcome="running", message="")
            record["versions"] = _versions()
            _write_atomically(directory / PROVENANCE, json.dumps(record, indent=2) + "\n")
            return record

        return cls(directory, _on_rank_0(comm, reopen), comm)

    def finish(self, outcome: str, message: str = "") -> None:
        """Record the end of the run: the time, the outcome and a message (rank 0 writes).

        Call it on every rank; nothing is communicated, so it is safe where the ranks may not
        agree (an error path). A record that cannot be written is logged, not raised: the run's
        own outcome matters more.

        Args:
            outcome: ``"completed"``, ``"failed"`` or ``"interrupted"``.
            message: what went wrong (or anything worth keeping).
        """
        if outcome not in OUTCOMES:
            raise ValueError(f"outcome must be one of {OUTCOMES}, got {outcome!r}")
        if self.comm is not None and self.comm.rank != 0:
            return
        ended = _now()
        self.record["segments"][-1].update(ended=ended, outcome=outcome, message=message)
        self.record.update(ended=ended, outcome=outcome, message=message)
        try:
            _write_atomically(self.provenance_path, json.dumps(self.record, indent=2) + "\n")
        except OSError as err:
            logger.warning("could not record the end of the run in %s: %s",
                           self.provenance_path, err)


def _remove(directory: pathlib.Path, names: list[str]) -> None:
    """Remove the previous run's entries ``names`` of ``directory``."""
    for name in names:
        entry = directory / name
        try:
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
        except OSError as err:
            raise RunFolderError(f"cannot remove {entry} of the previous run: "
                                 f"{err.strerror or err}") from err
    logger.info("removed the previous run's %s from %s", _listing(names), directory)
