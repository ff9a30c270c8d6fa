"""Results written as they are computed: VTX (ParaView) fields and a CSV history, step by step.

An interrupted run keeps every step written so far: VTX files are flushed each step by ADIOS2
and the CSV history is flushed after every row.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import collapse, import_dolfinx
from dolfinx_xfem.xfem.parallel import collective_errors

import csv
import os
import pathlib
from collections.abc import Callable, Mapping

import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["CsvRows", "HistoryWriter", "SwellingVTXOutput", "kept_on_resume", "part_file",
           "read_csv", "resume_csv"]


def part_file(path: pathlib.Path, part: int) -> pathlib.Path:
    """The file of the ``part``-th start of a resumed run: ``name.partN.bp`` (1: ``name.bp``).

    A VTX file cannot be appended to, so each start of a run writes its own.
    """
    path = pathlib.Path(path)
    return path if part == 1 else path.with_name(f"{path.stem}.part{part}{path.suffix}")


def read_csv(path: str | pathlib.Path) -> list[dict]:
    """The rows of a results CSV file as dicts.

    Column names lose their ``[unit]``; numbers are floats, other values (crack names) text.
    """
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    names = [name.split(" [")[0] for name in rows[0]]

    def value(text: str):
        try:
            return float(text)
        except ValueError:
            return text

    return [dict(zip(names, map(value, r), strict=True)) for r in rows[1:]]


def kept_on_resume(time: float, until: float) -> bool:
    """Whether a row stamped ``time`` is kept when a run resumes from a checkpoint at ``until``.

    Up to round-off of ``until``; the resumed run writes the later rows again.
    """
    return float(time) <= until + 1e-12 * max(1.0, abs(until))


def resume_csv(path: str | pathlib.Path, comm, until: float) -> list[list[str]]:
    """Cut a CSV file back to the rows up to time ``until`` (first column); they are returned.

    For a run resumed from a checkpoint at ``until``: rows written after it go (the resumed
    run writes them again). The file is replaced atomically; the header is kept. Collective:
    every rank gets the kept rows (header first); an I/O error is raised on every rank.
    """
    path = pathlib.Path(path)
    kept = None
    with collective_errors(comm):
        if comm.rank == 0:
            with open(path, newline="") as f:
                rows = list(csv.reader(f))
            kept = rows[:1] + [r for r in rows[1:] if r and kept_on_resume(r[0], until)]
            temporary = path.with_name(path.name + ".tmp")
            with open(temporary, "w", newline="") as f:
                csv.writer(f).writerows(kept)
            os.replace(temporary, path)
    return comm.bcast(kept, root=0)


class CsvRows:
    """A CSV file written on rank 0: its header when made, rows appended as they come.

    With ``until`` (a resumed run) the existing file is cut back to that time
    (:func:`resume_csv`) and continued; :attr:`kept` holds its rows. Collective: an I/O error
    on rank 0 is raised on every rank.
    """

    def __init__(self, path: str | pathlib.Path, comm, header, until: float | None = None):
        self.path, self.comm = pathlib.Path(path), comm
        self.kept: list[list[str]] = []
        if until is None:
            self._write("w", [header])
        else:
            self.kept = resume_csv(self.path, comm, until)[1:]

    def append(self, rows) -> None:
        """Append rows (sequences of values; only rank 0's are written)."""
        self._write("a", rows)

    def _write(self, mode: str, rows) -> None:
        with collective_errors(self.comm):
            if self.comm.rank == 0:
                with open(self.path, mode, newline="") as f:
                    csv.writer(f).writerows(rows)


class HistoryWriter:
    """A CSV table with one row per accepted step, written on rank 0 and flushed every row.

    The header gives each column's unit, ``time [s]`` (:func:`read_csv` reads it back).

    Args:
        path: the CSV file (its folder is created).
        comm: the MPI communicator of the run.
        columns: column name → function of the step record giving the value. Every function
            is called on every rank (they may be collective, e.g. integrals).
        until: resume: cut the file back to this time and append (see :func:`resume_csv`).
        units: column name → unit, written in the header as ``name [unit]``.
    """

    def __init__(self, path: str | pathlib.Path, comm, columns: Mapping[str, Callable],
                 until: float | None = None, units: Mapping[str, str] | None = None):
        self.path = pathlib.Path(path)
        self.comm = comm
        self.columns = dict(columns)
        units = dict(units or {})
        header = [f"{name} [{units[name]}]" if name in units else name for name in columns]
        self.rows: list[dict] = []
        """The rows (on every rank), those of the file kept on resuming first."""
        self._file = None
        if until is not None:
            kept = resume_csv(self.path, comm, until)
            if kept[0] != header:
                raise ValueError(f"{self.path}: its columns {kept[0]} are not this run's "
                                 f"{header}")
            self.rows = [{k: float(v) for k, v in zip(self.columns, r, strict=True)}
                         for r in kept[1:]]
        with collective_errors(comm):  # an I/O error on rank 0 is raised on every rank
            if comm.rank == 0:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                self._file = open(self.path, "w" if until is None else "a",  # noqa: SIM115
                                  newline="")
                self._writer = csv.DictWriter(self._file, fieldnames=list(self.columns))
                if until is None:
                    csv.writer(self._file).writerow(header)
                self._file.flush()

    def __call__(self, record) -> None:
        """Append the row of an accepted step."""
        row = {name: column(record) for name, column in self.columns.items()}
        self.rows.append(row)
        with collective_errors(self.comm):
            if self._file is not None:
                self._writer.writerow(row)
                self._file.flush()

    def close(self) -> None:
        """Close the file (rows already written stay on disk)."""
        if self._file is not None:
            self._file.close()
            self._file = None


class SwellingVTXOutput:
    """VTX files of u, μ, J, σ_e, σ_tot (and extra scalar fields), a time point per write.

    Writes ``displacement.bp`` (u, degree of the displacement space), ``chemical_potential.bp``
    (μ) and ``stress.bp`` (J, σ_e, σ_tot and the ``extra_scalars``, discontinuous P1).

    Args:
        problem: the :class:`~dolfinx_xfem.swelling.SwellingProblem`.
        directory: output folder.
        extra_scalars: name → scalar UFL expression of the state (e.g. the hoop stress).
    """

    def __init__(self, problem, directory: str | pathlib.Path,
                 extra_scalars: Mapping[str, ufl.core.expr.Expr] | None = None, part: int = 1):
        directory = pathlib.Path(directory)
        with collective_errors(problem.mesh.comm):
            if problem.mesh.comm.rank == 0:
                directory.mkdir(parents=True, exist_ok=True)
        self.problem = problem
        mesh = problem.mesh
        V_u, self._u_map = collapse(problem.W.sub(0))
        V_mu, self._mu_map = collapse(problem.W.sub(1))
        self.u = fem.Function(V_u, name="displacement")
        self.mu = fem.Function(V_mu, name="chemical_potential")

        scalar_space = fem.functionspace(mesh, ("DG", 1))
        tensor_space = fem.functionspace(mesh, ("DG", 1, (3, 3)))
        expressions = {"jacobian": (ufl.det(problem.deformation_gradient), scalar_space),
                       "effective_stress": (problem.effective_stress(), tensor_space),
                       "total_stress": (problem.total_stress(), tensor_space)}
        for name, expr in (extra_scalars or {}).items():
            expressions[name] = (expr, scalar_space)
        self.derived = []
        for name, (expr, space) in expressions.items():
            f = fem.Function(space, name=name)
            points = space.element.interpolation_points
            self.derived.append((f, fem.Expression(expr, points)))
        self.files = [part_file(directory / f"{name}.bp", part) for name in
                      ("displacement", "chemical_potential", "stress")]
        """The files written (names of the ``part``-th start of a resumed run end .partN.bp)."""
        # The mesh does not move (u is a field to warp by): written once, not every time.
        reuse = dolfinx.io.VTXMeshPolicy.reuse
        self.writers = [
            dolfinx.io.VTXWriter(mesh.comm, self.files[0], [self.u], mesh_policy=reuse),
            dolfinx.io.VTXWriter(mesh.comm, self.files[1], [self.mu], mesh_policy=reuse),
            dolfinx.io.VTXWriter(mesh.comm, self.files[2], [f for f, _ in self.derived],
                                 mesh_policy=reuse),
        ]

    def update(self) -> None:
        """Copy the current state into the output functions."""
        w = self.problem.w.x.array
        self.u.x.array[:] = w[self._u_map]
        self.mu.x.array[:] = w[self._mu_map]
        for f, expr in self.derived:
            f.interpolate(expr)

    def __call__(self, record) -> None:
        """Write the state of an accepted step."""
        self.write(record.time)

    def write(self, time: float) -> None:
        """Write the current state at ``time``."""
        self.update()
        for writer in self.writers:
            writer.write(time)

    def close(self) -> None:
        """Close the VTX files."""
        for writer in self.writers:
            writer.close()

