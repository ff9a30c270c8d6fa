"""Sweeps: many bead studies that differ in a few parameters, each run as its own process.

A sweep file is TOML::

    [sweep]
    name = "Fig. 2: shell shear modulus"   # a title
    base = "../demos/growing_bead.toml"    # the study every case starts from (relative to
                                           # the sweep file)
    directory = "results/fig2"             # the sweep's folder (relative to where it is run)
    ranks = 1                              # MPI ranks of each case (optional; 1)
    workers = 0                            # cases at once here (optional; 0: cores // ranks)

    [grid]                                 # every combination of these values (optional)
    "materials.shell.shear_modulus" = [2.0, 3.0, 3.5, 4.5]

    [[cases]]                              # cases, each a set of changes (optional)
    name = "weak shell"                    # its folder's name (optional; with a grid,
                                           # followed by the grid's values)
    "materials.shell.ultimate_strength" = 0.48

The cases are every ``[[cases]]`` entry combined with every point of the grid (no
``[[cases]]``: the grid alone; neither: the base study). A key is a study key with its table,
as in the study file (``time.end_time``). Every case is checked, as a whole study, before
anything runs.

Each case has its own folder in the sweep's: ``case.toml`` (its whole study), ``case.log``
(what the run printed) and the run's results (:func:`dolfinx_xfem.bead.run_bead_study`). A
case runs as ``python -m dolfinx_xfem run case.toml`` in its folder (under ``mpiexec -n ranks``
if ranks > 1); several run at once (threads that wait for their processes), or on the workers
of a dask.distributed cluster when a scheduler address is given (``pip install
dolfinx_xfem[cluster]``; the workers must see the sweep's folder, and run the same Python).
``<sweep file's stem>.summary.csv`` in the sweep's folder gets a row per finished case as it
finishes: its status, parameters and the observables of
:func:`dolfinx_xfem.bead_results.run_observables`.

Sweeps may share a directory: a case of the same name and study in several of them is one
folder, run once (``dolfinx-xfem sweep studies/paper/*.toml`` runs the paper's baseline once
for all its studies). Sweeps run together share cases across folders too: a case whose study
is that of an earlier case (another name, or another sweep's directory) runs once, and its
folder is a symbolic link to the earlier case's (``dolfinx-xfem sweep studies/paper/*.toml
studies/design_map/*.toml`` runs the paper's cases that lie on the design map's grid once).
A folder that exists already keeps its own results.

Run the sweep again to resume it: a finished case is skipped (a failed one too, unless
``retry_failed``: then it resumes from its last checkpoint, e.g. after a fix), an interrupted
one resumes from its checkpoint (or starts again if it made none). A case that another process
is still running (a sweep killed without its cases) is left to it: the process of a running
case holds a lock on its ``case.lock``.
"""

from __future__ import annotations

from dolfinx_xfem.bead import bead_study_from_table, bead_study_to_toml
from dolfinx_xfem.bead_results import OBSERVABLE_UNITS, run_observables
from dolfinx_xfem.parameters import read_toml
from dolfinx_xfem.run_folder import read_outcome

import concurrent.futures
import copy
import csv
import dataclasses
import fcntl
import io
import itertools
import json
import logging
import math
import os
import pathlib
import re
import subprocess
import sys
import time
import tomllib

__all__ = ["CASE_FILE", "Sweep", "SweepCase", "SweepResult", "load_sweep",
           "run_sweep"]

logger = logging.getLogger(__name__)

CASE_FILE, LOG_FILE, LOCK_FILE, RECORD_FILE = "case.toml", "case.log", "case.lock", "case.json"
SWEEP_KEYS = {"name": str, "base": str, "directory": str, "ranks": int, "workers": int}
_OPTIONAL = {"ranks": 1, "workers": 0}
_SINGLE_THREADED = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


@dataclasses.dataclass(frozen=True)
class SweepCase:
    """One case of a sweep: its folder's name, its changes to the base study, its study."""

    name: str
    changes: dict
    """Dotted study key → value."""
    study_text: str
    """The case's whole study (TOML), with ``output.directory = "."``: its own folder."""
    entry: str | None = None
    """The name of its ``[[cases]]`` entry, if it has one."""
    point: dict = dataclasses.field(default_factory=dict)
    """Its point of the grid: dotted study key → value."""


@dataclasses.dataclass(frozen=True)
class Sweep:
    """A sweep file, read and checked: see the module's docstring."""

    name: str
    path: pathlib.Path
    directory: pathlib.Path
    ranks: int
    workers: int
    cases: list[SweepCase]
    keys: list[str]
    """The varied keys, in the order of the file."""

    def folder(self, case: SweepCase) -> pathlib.Path:
        """The case's folder."""
        return self.directory / case.name

    @property
    def summary_path(self) -> pathlib.Path:
        """The sweep's summary: ``<directory>/<sweep file's stem>.summary.csv``."""
        return self.directory / f"{self.path.stem}.summary.csv"


@dataclasses.dataclass(frozen=True)
class SweepResult:
    """How the cases of a sweep stand after :func:`run_sweep`."""

    status: dict[str, str]
    """Case folder (from the working directory) → ``completed``, ``failed``, ``interrupted``,
    ``busy`` (run by another process) or ``pending``."""
    summaries: list[pathlib.Path]
    """The summary of each sweep."""

    @property
    def failed(self) -> list[str]:
        """The cases that failed (their folders)."""
        return [name for name, s in self.status.items() if s == "failed"]


def load_sweep(path: str | pathlib.Path) -> Sweep:
    """Read a sweep file and check every case as a whole study.

    Raises:
        ValueError: naming the file and what is wrong (a missing or unknown key, a grid that is
            not a list of values, a case whose study is invalid, two cases of one name).
    """
    path = pathlib.Path(path)
    table = read_toml(path, "sweep file")
    unknown = sorted(set(table) - {"sweep", "grid", "cases"})
    if unknown:
        raise ValueError(f"{path}: unknown table(s) {unknown}; a sweep file has [sweep], "
                         f"[grid] and [[cases]]")
    settings = _settings(path, table.get("sweep"))
    base = read_toml((path.parent / settings["base"]).resolve(), "base study")
    grid = table.get("grid", {})
    if not isinstance(grid, dict):
        raise ValueError(f"{path}: grid must be a table of lists of values")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ValueError(f"{path}: grid.{key} must be a non-empty list of values, got "
                             f"{values!r}")
    entries = table.get("cases", [{}])
    if not isinstance(entries, list) or not all(isinstance(e, dict) for e in entries):
        raise ValueError(f"{path}: cases must be an array of tables ([[cases]])")
    keys = list(dict.fromkeys([k for e in entries for k in e if k != "name"] + list(grid)))
    cases = []
    for entry, values in itertools.product(entries, itertools.product(*grid.values())):
        point = dict(zip(grid, values, strict=True))
        changes = {k: v for k, v in entry.items() if k != "name"} | point
        name = _case_name(entry.get("name"), changes, point, keys)
        cases.append(SweepCase(name, changes, _case_study(path, base, changes, name),
                               entry.get("name"), point))
    names = [c.name for c in cases]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise ValueError(f"{path}: two cases have the name(s) {twice}: give them names, or "
                         f"different values")
    return Sweep(settings["name"], path, pathlib.Path(settings["directory"]), settings["ranks"],
                 settings["workers"], cases, keys)


def _settings(path: pathlib.Path, table) -> dict:
    if not isinstance(table, dict):
        raise ValueError(f"{path}: missing table [sweep] (with name, base and directory)")
    unknown = sorted(set(table) - set(SWEEP_KEYS))
    if unknown:
        raise ValueError(f"{path}: unknown key(s) {['sweep.' + k for k in unknown]}; [sweep] "
                         f"takes {', '.join(SWEEP_KEYS)}")
    missing = [k for k in SWEEP_KEYS if k not in table and k not in _OPTIONAL]
    if missing:
        raise ValueError(f"{path}: missing key(s) {['sweep.' + k for k in missing]}")
    settings = {**_OPTIONAL, **table}
    for key, kind in SWEEP_KEYS.items():
        if type(settings[key]) is not kind:
            raise ValueError(f"{path}: sweep.{key} must be a {kind.__name__}, got "
                             f"{settings[key]!r}")
    if settings["ranks"] < 1 or settings["workers"] < 0:
        raise ValueError(f"{path}: sweep.ranks must be at least 1 and sweep.workers at least 0 "
                         f"(0: as many as the cores allow)")
    if not settings["name"].strip() or not settings["directory"].strip():
        raise ValueError(f"{path}: sweep.name and sweep.directory must not be empty")
    return settings


def _case_study(path: pathlib.Path, base: dict, changes: dict, name: str) -> str:
    """The case's whole study as TOML text, checked."""
    from dolfinx_xfem import meshes

    table = copy.deepcopy(base)
    for key, value in changes.items():
        if key == "output.directory":
            raise ValueError(f"{path}: a case cannot set output.directory: its folder is "
                             f"the sweep's directory / its name")
        *parents, last = key.split(".")
        node = table
        for part in parents:
            node = node.get(part) if isinstance(node, dict) else None
        if not isinstance(node, dict) or last not in node:
            raise ValueError(f"{path}: case {name!r}: the base study has no key {key}")
        node[last] = value
    table.setdefault("output", {})["directory"] = "."
    try:
        study = bead_study_from_table(table, f"case {name!r}")
        meshes.check_cell_count(study.geometry)
    except ValueError as err:  # a ParameterError too
        raise ValueError(f"{path}: case {name!r}: {err}") from err
    return bead_study_to_toml(study)


def _case_name(given, changes: dict, point: dict, keys: list[str]) -> str:
    """The case's folder name: its changes, or its entry's name and its point of the grid.

    ``shear_modulus=2``, ``baseline,averaging_length=0.02``. A key keeps as many of its
    tables as tell it from the others (``shell.shear_modulus=2``).
    """
    def pairs(table: dict) -> list[str]:
        return [f"{_short_key(k, keys)}={_format(v)}" for k, v in table.items()]

    if given is not None:
        if not isinstance(given, str) or not given.strip():
            raise ValueError(f"a case's name must be a non-empty string, got {given!r}")
        text = ",".join([given.strip(), *pairs(point)])
    elif not changes:
        text = "base"
    else:
        text = ",".join(pairs(changes))
    return re.sub(r"[^A-Za-z0-9._,=+@-]", "_", text.strip())


def _short_key(key: str, keys: list[str]) -> str:
    """The fewest last components of ``key`` that no other key ends with."""
    parts = key.split(".")
    for n in range(1, len(parts)):
        suffix = ".".join(parts[-n:])
        if not any(k != key and (k == suffix or k.endswith("." + suffix)) for k in keys):
            return suffix
    return key


def _format(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, list):
        return "+".join(_format(v) for v in value)
    return str(value)


# -- running -----------------------------------------------------------------------------------
def run_case_process(command: list[str], folder: str) -> dict:
    """Run one case's command in its folder, its output appended to ``case.log``.

    This is what a thread here, or a dask worker, runs; the case's BLAS and OpenMP get one
    thread unless the environment says otherwise (a case per core).

    Returns:
        ``exit_code``; ``started`` and ``ended`` (seconds since the epoch); ``peak_memory``:
        the largest resident set of the process or of one of its children [MB] (a rank, under
        mpiexec).
    """
    start = time.time()
    folder = pathlib.Path(folder)
    env = dict(os.environ)
    for name in _SINGLE_THREADED:
        env.setdefault(name, "1")
    lock = _CaseLock(folder)
    if not lock.held:
        return {"exit_code": None, "busy": True, "started": start, "ended": time.time()}
    try:
        with open(folder / LOG_FILE, "a", encoding="utf-8") as log:
            log.write(f"\n$ {' '.join(command)}\n")
            log.flush()
            process = subprocess.Popen(command, cwd=folder, stdout=log,
                                       stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                       env=env, pass_fds=(lock.fd,))
            _, status, usage = os.wait4(process.pid, 0)
            process.returncode = os.waitstatus_to_exitcode(status)
    finally:
        lock.release()
    return {"exit_code": process.returncode, "started": start, "ended": time.time(),
            "peak_memory": usage.ru_maxrss / 1024}


def _launcher(ranks: int) -> list[str]:
    if ranks == 1:
        return [sys.executable]
    beside = pathlib.Path(sys.executable).parent / "mpiexec"
    return [str(beside) if beside.exists() else "mpiexec", "-n", str(ranks), sys.executable]


def _outcome(folder: pathlib.Path) -> str:
    """The run's outcome as its provenance records it; ``pending`` if it has none."""
    return read_outcome(folder) or "pending"


class _CaseLock:
    """``case.lock`` (flock), held while the case runs.

    The process that runs the case passes it on to the case's own process, so that it stays
    held while the case runs even if the sweep dies.
    """

    def __init__(self, folder: pathlib.Path):
        self.fd = os.open(folder / LOCK_FILE, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(self.fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(self.fd)
            self.fd = None

    @property
    def held(self) -> bool:
        """Whether this process got the lock (else another runs the case)."""
        return self.fd is not None

    def release(self) -> None:
        if self.fd is not None:
            os.close(self.fd)
            self.fd = None


def _prepare(job: _Job) -> None:
    """Make the case's folder and write its study; refuse a folder of another study."""
    job.folder.mkdir(parents=True, exist_ok=True)
    existing = job.folder / CASE_FILE
    if not existing.exists():
        existing.write_text(job.case.study_text, encoding="utf-8")
    elif (tomllib.loads(existing.read_text(encoding="utf-8"))
          != tomllib.loads(job.case.study_text)):
        # values, not text: a newer version's comments (the fields' docstrings) do not count
        raise ValueError(f"{job.folder} holds another study than case {job.case.name!r} of "
                         f"{job.sweep} (was the base study or the sweep file changed?): remove "
                         f"the folder, or give the sweep another directory")


def _command(job: _Job, retry_failed: bool) -> list[str] | None:
    """The command that takes the case on, or None if it is finished."""
    folder = job.folder
    outcome = _outcome(folder)
    run = [*_launcher(job.ranks), "-m", "dolfinx_xfem", "run"]
    if outcome == "completed" or (outcome == "failed" and not retry_failed):
        return None
    if outcome in ("running", "interrupted", "failed") and (folder / "checkpoint.h5").exists():
        return [*run, "--resume", ".", "--no-progress"]
    return [*run, CASE_FILE, "--no-progress", *(["--overwrite"] if outcome != "pending" else [])]


def run_sweep(sweeps: Sweep | list[Sweep], *, workers: int | None = None,
              scheduler: str | None = None, retry_failed: bool = False,
              progress: bool = True) -> SweepResult:
    """Run (or resume) the cases of one or several sweeps; their summaries grow as they finish.

    Sweeps may share a directory: a case of the same folder and study in two of them runs once
    (the paper's baseline is a case of several of its studies). A case of the same study as an
    earlier one, in a folder that does not exist yet, runs once too: its folder becomes a link
    to the earlier case's.

    Args:
        sweeps: from :func:`load_sweep`.
        workers: cases at once here (default: the first sweep's ``workers``; 0: cores // the
            most ranks of a case). Not used with a scheduler, whose workers take the cases as
            they come.
        scheduler: address of a dask.distributed scheduler (``tcp://host:8786``) to run the
            cases on its workers.
        retry_failed: take failed cases on again, from their last checkpoint (the state where
            they failed) if they have one, else from the start.
        progress: a progress bar on a terminal, else a log line per finished case.

    Returns:
        how every case stands. A case that fails does not stop the others.

    Raises:
        ValueError: if two sweeps give one folder different studies or ranks, or a folder
            holds another study than its case (nothing is run then).
    """
    sweeps = [sweeps] if isinstance(sweeps, Sweep) else list(sweeps)
    jobs, links = _jobs(sweeps)
    for job in jobs.values():
        _prepare(job)
    for folder, target in links.items():
        _link(folder, target)
    status = {key: _outcome(job.folder) for key, job in jobs.items()}
    todo = []
    for key, job in jobs.items():
        command = _command(job, retry_failed)
        if command is None:
            continue
        probe = _CaseLock(job.folder)
        free = probe.held
        probe.release()
        if not free:
            logger.warning("case %s is being run by another process: left to it", key)
            status[key] = "busy"
            continue
        todo.append((key, command))
    results = _CaseResults()
    summaries = [_Summary(sweep, results) for sweep in sweeps]
    for summary in summaries:
        summary.write(status)
    count = workers if workers is not None else sweeps[0].workers
    count = count or max(1, (os.cpu_count() or 1) // max(job.ranks for job in jobs.values()))
    taken = {key for key, _ in todo}  # a failed case taken on again is not done
    done = sum(s in ("completed", "failed") and key not in taken for key, s in status.items())
    bar = _Progress(len(jobs), done, progress and bool(todo))
    logger.info("%s: %d cases, %d to run (%s)",
                f"sweep {sweeps[0].name}" if len(sweeps) == 1 else f"{len(sweeps)} sweeps",
                len(jobs), len(todo),
                f"scheduler {scheduler}" if scheduler else f"{min(count, len(todo))} at once")
    try:
        with _executor(scheduler, count) as submit:
            futures = {}
            for key, command in todo:
                status[key] = "queued"
                futures[submit(command, str(jobs[key].folder.resolve()))] = key
            for future in _as_completed(futures, scheduler):
                key = futures[future]
                record = future.result()
                code, seconds = record["exit_code"], record["ended"] - record["started"]
                if record.get("busy"):  # another process took it since the probe
                    logger.warning("case %s is being run by another process: left to it", key)
                    status[key] = "busy"
                    continue
                status[key] = _finish(jobs[key].folder, record)
                results.forget(jobs[key].folder)
                for summary in summaries:
                    summary.write(status)
                waiting = [f for f in futures if not f.done()]
                running = sum(f.running() for f in waiting) if scheduler is None else None
                bar.finished(key, status[key], seconds, status, len(waiting), running)
                if status[key] == "failed":
                    logger.warning("case %s failed (exit code %d): %s", key, code,
                                   _last_line(jobs[key].folder / LOG_FILE))
    except KeyboardInterrupt:
        for key, s in status.items():
            if s == "queued":
                status[key] = _outcome(jobs[key].folder)
                results.forget(jobs[key].folder)
        for summary in summaries:
            summary.write(status)
        raise
    finally:
        bar.close()
    return SweepResult(status, [summary.path for summary in summaries])


@dataclasses.dataclass(frozen=True)
class _Job:
    """A case to take on: its folder, its study and its ranks (shared by the sweeps)."""

    folder: pathlib.Path
    case: SweepCase
    ranks: int
    sweep: pathlib.Path


def _key(folder: pathlib.Path) -> str:
    """How a case is named in messages and results: its folder from here."""
    return os.path.relpath(folder.resolve())


def _jobs(sweeps: list[Sweep]) -> tuple[dict[str, _Job], dict[pathlib.Path, pathlib.Path]]:
    """The cases of all sweeps by folder (:func:`_key`), once each, and the links.

    A case whose study (and ranks) is an earlier case's, in a folder that does not exist yet,
    is that case: the second of the pair is its folder → the earlier case's folder.
    """
    jobs: dict[str, _Job] = {}
    links: dict[pathlib.Path, pathlib.Path] = {}
    by_study: dict[tuple[str, int], _Job] = {}
    for sweep in sweeps:
        for case in sweep.cases:
            job = _Job(sweep.folder(case), case, sweep.ranks, sweep.path)
            if job.folder.is_symlink() and not job.folder.exists():
                raise ValueError(f"{job.folder} is a link to {os.readlink(job.folder)}, which "
                                 f"does not exist: remove the link to run the case here")
            key = _key(job.folder)
            same = by_study.setdefault((case.study_text, sweep.ranks), job)
            if (key not in jobs and not os.path.lexists(job.folder)
                    and _key(same.folder) != key):
                links[job.folder] = same.folder
                continue
            other = jobs.setdefault(key, job)
            if (other.case.study_text, other.ranks) != (case.study_text, sweep.ranks):
                raise ValueError(f"{job.sweep} and {other.sweep} give the folder {key} different "
                                 f"studies or ranks: name one of the cases differently")
    return jobs, links


def _link(folder: pathlib.Path, target: pathlib.Path) -> None:
    """Make ``folder`` a relative symbolic link to the case folder ``target``."""
    folder.parent.mkdir(parents=True, exist_ok=True)
    os.symlink(os.path.relpath(target.resolve(), folder.parent.resolve()), folder,
               target_is_directory=True)
    logger.info("case %s is case %s (the same study): linked", folder, target)


def _finish(folder: pathlib.Path, record: dict) -> str:
    """The case's status after its process ended; recorded in ``case.json`` with the times."""
    outcome = _outcome(folder)
    status = outcome if record["exit_code"] == 0 or outcome != "completed" else "failed"
    if status in ("running", "pending"):  # it died without a word
        status = "failed"
    record = {**record, "status": status, "seconds": record["ended"] - record["started"]}
    (folder / RECORD_FILE).write_text(json.dumps(record) + "\n", encoding="utf-8")
    return status


class _executor:
    """``submit(command, folder)`` → a future: on threads here, or on dask workers."""

    def __init__(self, scheduler: str | None, workers: int):
        self.scheduler, self.workers = scheduler, workers

    def __enter__(self):
        if self.scheduler is None:
            self.pool = concurrent.futures.ThreadPoolExecutor(self.workers)
            return lambda *args: self.pool.submit(run_case_process, *args)
        try:
            from distributed import Client
        except ImportError as err:
            raise ValueError("a scheduler needs dask.distributed: pip install "
                             "'dolfinx_xfem[cluster]'") from err
        try:
            self.pool = Client(self.scheduler, timeout="20s")
        except OSError as err:
            raise ValueError(f"cannot reach the dask scheduler at {self.scheduler}: {err}"
                             ) from err
        return lambda *args: self.pool.submit(run_case_process, *args, pure=False)

    def __exit__(self, kind, error, trace):
        if self.scheduler is None:
            self.pool.shutdown(wait=kind is None, cancel_futures=True)
        else:
            self.pool.close()
        return False


def _as_completed(futures, scheduler):
    if scheduler is None:
        return concurrent.futures.as_completed(futures)
    from distributed import as_completed

    return as_completed(list(futures))


class _CaseResults:
    """Each finished case's ``case.json`` and observables, read once for all the summaries."""

    def __init__(self):
        self._read: dict[pathlib.Path, tuple[dict, dict]] = {}

    def get(self, folder: pathlib.Path) -> tuple[dict, dict]:
        """(the sweep's record of the case, :func:`run_observables` or {} without a history)."""
        folder = folder.resolve()
        if folder not in self._read:
            try:
                observed = run_observables(folder)
            except (OSError, ValueError, KeyError):  # the run made no history
                observed = {}
            self._read[folder] = _read_json(folder / RECORD_FILE), observed
        return self._read[folder]

    def forget(self, folder: pathlib.Path) -> None:
        """The case has run again: read it anew."""
        self._read.pop(folder.resolve(), None)


class _Summary:
    """A sweep's summary: a row per finished case, rewritten (atomically) as each finishes."""

    def __init__(self, sweep: Sweep, results: _CaseResults):
        self.sweep, self.results = sweep, results
        self.path = sweep.summary_path

    def write(self, status: dict) -> None:
        header = ["case", "status", "exit_code", "wall_time [s]", "peak_memory [MB]",
                  *self.sweep.keys,
                  *(f"{n} [{u}]" if u else n for n, u in OBSERVABLE_UNITS.items())]
        rows = []
        for case in self.sweep.cases:
            folder = self.sweep.folder(case)
            if status[_key(folder)] not in ("completed", "failed", "interrupted"):
                continue
            record, observed = self.results.get(folder)
            rows.append([case.name, status[_key(folder)], record.get("exit_code", ""),
                         _number(record.get("seconds", "")),
                         _number(record.get("peak_memory", "")),
                         *(_format(case.changes.get(k, "")) for k in self.sweep.keys),
                         *(_number(observed.get(n, "")) for n in OBSERVABLE_UNITS)])
        text = io.StringIO()
        csv.writer(text).writerows([header, *rows])
        temporary = self.path.with_name(self.path.name + ".tmp")
        temporary.write_text(text.getvalue(), encoding="utf-8")
        os.replace(temporary, self.path)


def _last_line(path: pathlib.Path) -> str:
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as err:
        return f"(no {path.name}: {err})"
    return next((line for line in reversed(lines) if line.strip()), "(it printed nothing)")


def _read_json(path: pathlib.Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _number(value):
    if isinstance(value, float):
        return "" if math.isnan(value) else repr(value)
    return value


class _Progress:
    """Cases done, running and failed: a bar on a terminal, else a log line per case."""

    def __init__(self, total: int, done: int, show: bool):
        self.total, self.done = total, done
        self.bar = None
        if show and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="case", dynamic_ncols=True)

    def finished(self, name: str, outcome: str, seconds: float, status: dict, waiting: int,
                 running: int | None) -> None:
        """A case ended; ``waiting`` are not done, ``running`` of them run (None: on a cluster)."""
        self.done += 1
        failed = sum(s == "failed" for s in status.values())
        if running is None:
            state = {"running_or_queued": waiting}
            text = f"{waiting} running or queued"
        else:
            state = {"running": running, "queued": waiting - running}
            text = f"{running} running, {waiting - running} queued"
        if self.bar is not None:
            self.bar.set_postfix(**state, failed=failed, refresh=False)
            self.bar.update()
        else:
            logger.info("[%d/%d] %s: %s after %.0f s; %s, %d failed", self.done, self.total,
                        name, outcome, seconds, text, failed)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
