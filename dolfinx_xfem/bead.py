"""The paper's study: a surface-cross-linked bead swelling in a bath (paper §2, Figure 1).

A disk of core, middle and shell; the centre fixed, the point (R_core, 0) fixed in y; the
chemical potential on the outer surface ramps from the stress-free value μ₀ = −π(J = 1) to the
bath value μ_ex over ``loading.ramp_time`` and is then held until swelling equilibrium.
:func:`run_bead_study` writes VTX fields and a CSV history as it goes, and pictures at the end.
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.cracked_swelling import CrackedSwellingProblem, CrackFluid
from dolfinx_xfem.materials import Environment, Material, ParameterError, check_fields
from dolfinx_xfem.meshes import (
    BEAD_CELL_TAGS,
    BEAD_FACET_TAGS,
    BeadGeometry,
    RadialSlit,
    create_bead_mesh,
)
from dolfinx_xfem.output import HistoryWriter, SwellingVTXOutput
from dolfinx_xfem.parameters import dataclass_from_table, read_toml, to_toml
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.swelling import SwellingProblem, locate_point_constraints
from dolfinx_xfem.time_stepping import TimeStepping, linear_ramp, run_time_loop

import dataclasses
import logging
import pathlib
import time as _time

import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["BeadObservables", "BeadResult", "BeadStudy", "Discretisation", "Loading",
           "OutputOptions", "bead_study_to_toml", "create_bead_problem", "load_bead_study",
           "radial_crack", "run_bead_study"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(slots=True, frozen=True)
class Loading:
    """The chemical-potential load on the outer surface."""

    ramp_time: float = 1.0
    """Duration of the linear ramp μ₀ → μ_ex [s]; 0 is a sudden immersion."""

    def __post_init__(self):
        check_fields(self, {"ramp_time": {"low": 0.0, "low_open": False}})


@dataclasses.dataclass(slots=True, frozen=True)
class Discretisation:
    """Finite-element choices (MODEL.md: P2 displacement, P1 chemical potential)."""

    displacement_degree: int = 2
    """Lagrange degree of the displacement u."""
    chemical_potential_degree: int = 1
    """Lagrange degree of the chemical potential μ."""
    quadrature_degree: int = 4
    """Quadrature degree of the nonlinear bulk forms."""

    def __post_init__(self):
        check_fields(self, {"displacement_degree": {"low": 1, "low_open": False},
                            "chemical_potential_degree": {"low": 1, "low_open": False},
                            "quadrature_degree": {"low": 1, "low_open": False}})


@dataclasses.dataclass(slots=True, frozen=True)
class OutputOptions:
    """What the run writes, and where."""

    directory: str = "results/bead"
    """Output folder (created)."""
    vtx: bool = True
    """Write VTX (ParaView) files of the fields every step."""
    pictures: bool = True
    """Render PNG pictures and the history plot."""
    picture_times: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    """Times [s] at which to render pictures (the first step at or after each), besides the end."""


@dataclasses.dataclass(slots=True, frozen=True)
class BeadStudy:
    """Everything that defines one bead computation; defaults are the paper's Table 1."""

    geometry: BeadGeometry = BeadGeometry()
    materials: dict[str, Material] = dataclasses.field(default_factory=lambda: {
        "core": Material(shear_modulus=0.05, ultimate_strength=0.01),
        "middle": Material(shear_modulus=1.5, ultimate_strength=0.4),
        "shell": Material(shear_modulus=4.0, ultimate_strength=0.52),
    })
    environment: Environment = Environment()
    loading: Loading = Loading()
    time: TimeStepping = TimeStepping(end_time=1000.0, max_step=50.0, equilibrium_tolerance=1e-4)
    discretisation: Discretisation = Discretisation()
    output: OutputOptions = OutputOptions()

    def __post_init__(self):
        if set(self.materials) != set(BEAD_CELL_TAGS):
            raise ParameterError(f"BeadStudy.materials needs exactly the regions "
                                 f"{sorted(BEAD_CELL_TAGS)}, got {sorted(self.materials)}")


_SECTIONS = {"geometry": BeadGeometry, "environment": Environment, "loading": Loading,
             "time": TimeStepping, "discretisation": Discretisation, "output": OutputOptions}


def load_bead_study(path: str | pathlib.Path) -> BeadStudy:
    """Read a :class:`BeadStudy` from a TOML file that gives every parameter.

    Raises:
        ParameterError: naming the missing, unknown or invalid key.
    """
    table = read_toml(path)
    known = set(_SECTIONS) | {"materials"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ParameterError(f"{path}: unknown TOML table(s) {unknown}; allowed {sorted(known)}")
    sections = {name: dataclass_from_table(cls, table.get(name), name)
                for name, cls in _SECTIONS.items()}
    materials_table = table.get("materials")
    if not isinstance(materials_table, dict):
        raise ParameterError("missing TOML table [materials]")
    materials = {}
    for region in BEAD_CELL_TAGS:
        materials[region] = dataclass_from_table(Material, materials_table.get(region),
                                                 f"materials.{region}")
    extra = sorted(set(materials_table) - set(BEAD_CELL_TAGS))
    if extra:
        raise ParameterError(f"unknown TOML table(s) {['materials.' + e for e in extra]}")
    return BeadStudy(materials=materials, **sections)


def bead_study_to_toml(study: BeadStudy) -> str:
    """The TOML text of a study (every key, with its unit), readable by :func:`load_bead_study`."""
    return to_toml({f.name: getattr(study, f.name) for f in dataclasses.fields(study)})


def create_bead_problem(study: BeadStudy, comm=MPI.COMM_WORLD, petsc_options: dict | None = None,
                        *, crack: RadialSlit | None = None,
                        cohesive_law: CohesiveLaw | None = None,
                        crack_fluid: CrackFluid | None = None,
                        initial_largest_opening: float = 0.0):
    """Mesh the bead and set up its swelling problem.

    Args:
        study: the bead study.
        comm: communicator of the mesh.
        petsc_options: SNES/KSP options added to the defaults.
        crack: an initial radial crack from the surface (the paper's: 45°, the shell's
            thickness); then the problem is a
            :class:`~dolfinx_xfem.cracked_swelling.CrackedSwellingProblem`.
        cohesive_law: the crack's cohesive law (None: faces carry the fluid pressure only).
        crack_fluid: the crack fluid (default :class:`CrackFluid`).
        initial_largest_opening: the crack's initial κ (0: a fresh cohesive crack; ≫ G_c/τ_ult:
            a pre-existing crack without cohesion).

    Returns:
        ``(problem, cell_tags, facet_tags)``.
    """
    mesh, cell_tags, facet_tags = create_bead_mesh(study.geometry, comm)
    materials = {BEAD_CELL_TAGS[name]: m for name, m in study.materials.items()}
    supports = (locate_point_constraints(mesh, (0.0, 0.0), (0, 1))
                + locate_point_constraints(mesh, (study.geometry.core_radius, 0.0), (1,)))
    d = study.discretisation
    args = (mesh, cell_tags, materials, study.environment,
            facet_tags.find(BEAD_FACET_TAGS["outer"]), supports)
    options = {"displacement_degree": d.displacement_degree,
               "chemical_potential_degree": d.chemical_potential_degree,
               "quadrature_degree": d.quadrature_degree, "petsc_options": petsc_options,
               "petsc_options_prefix": "bead_"}
    if crack is None:
        problem = SwellingProblem(*args, **options)
    else:
        problem = CrackedSwellingProblem(
            *args, cracks=[radial_crack(mesh, study.geometry, crack)],
            cohesive_law=cohesive_law, crack_fluid=crack_fluid,
            initial_largest_opening=initial_largest_opening, **options)
    return problem, cell_tags, facet_tags


def radial_crack(mesh, geometry: BeadGeometry, slit: RadialSlit) -> xfem.Crack:
    """The XFEM crack of a radial slit: from outside the bead in to r = R − length.

    The tip moves forward to the far edge of its cell (XFEM tips lie on element edges); on the
    polygonal mesh of a circle r = R − length that is a move of about h²/(8 r).
    """
    theta = np.radians(slit.angle_degrees)
    direction = np.array([np.cos(theta), np.sin(theta)])
    outside = geometry.outer_radius + 2 * geometry.surface_size
    tip = geometry.outer_radius - slit.length
    crack, _ = xfem.snap_tips_to_edges(mesh, xfem.Crack([outside * direction, tip * direction],
                                                        name="initial"))
    return crack


def hoop_stress(problem, stress):
    """σ_θθ = e_θ·σ e_θ, with e_θ the hoop direction at the current position x = X + u."""
    x = ufl.SpatialCoordinate(problem.mesh) + problem.u
    radius = ufl.sqrt(x[0] ** 2 + x[1] ** 2 + 1e-30)
    e_theta = ufl.as_vector([-x[1] / radius, x[0] / radius, 0])
    return ufl.dot(e_theta, stress * e_theta)


class BeadObservables:
    """Global quantities of the bead's state, compiled once and evaluated after every step."""

    def __init__(self, problem, cell_tags, facet_tags):
        mesh = problem.mesh
        self.problem = problem
        x = ufl.SpatialCoordinate(mesh) + problem.u
        ds_outer = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags,
                               subdomain_id=BEAD_FACET_TAGS["outer"])
        dx_shell = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags,
                               subdomain_id=BEAD_CELL_TAGS["shell"],
                               metadata={"quadrature_degree": 4})
        self.hoop_effective = hoop_stress(problem, problem.effective_stress())
        self.hoop_total = hoop_stress(problem, problem.total_stress())
        self._outer_length = problem.assemble_scalar(1.0 * ds_outer)
        self._shell_area = problem.assemble_scalar(1.0 * dx_shell)
        dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": 4})
        self._area = problem.assemble_scalar(1.0 * dx)
        self._forms = {
            "volume": fem.form(ufl.det(problem.deformation_gradient) * dx),
            "outer_radius": fem.form(ufl.sqrt(ufl.dot(x, x)) * ds_outer),
            "shell_hoop_effective_stress": fem.form(self.hoop_effective * dx_shell),
            "shell_hoop_total_stress": fem.form(self.hoop_total * dx_shell),
        }
        self._scale = {"volume": 1.0, "outer_radius": self._outer_length,
                       "shell_hoop_effective_stress": self._shell_area,
                       "shell_hoop_total_stress": self._shell_area}
        self._shell_cells = cell_tags.find(BEAD_CELL_TAGS["shell"])
        self._shell_cells = self._shell_cells[
            self._shell_cells < mesh.topology.index_map(2).size_local]
        self._max_hoop = problem.expression_at_quadrature_points(self.hoop_effective, 4)
        self._jacobian = problem.expression_at_quadrature_points(
            ufl.det(problem.deformation_gradient), 4)

    def mean(self, name: str) -> float:
        """Mean over the outer surface (radius) or over the shell's reference area (stresses).

        ``volume`` is the total ∫ J dΩ₀ instead.
        """
        value = self.problem.mesh.comm.allreduce(fem.assemble_scalar(self._forms[name]), MPI.SUM)
        return value / self._scale[name]

    def max_shell_hoop_effective_stress(self) -> float:
        """Largest hoop effective stress at the shell's quadrature points [MPa]."""
        values = self._max_hoop.eval(self.problem.mesh, self._shell_cells)
        local = float(values.max()) if values.size else -np.inf
        return self.problem.mesh.comm.allreduce(local, op=MPI.MAX)

    def min_jacobian(self) -> float:
        """Smallest J at the quadrature points."""
        return self.problem.min_over_cells(self._jacobian)

    def columns(self) -> dict:
        """History columns: name → function of the step record."""
        p = self.problem
        return {
            "time": lambda r: r.time,
            "dt": lambda r: r.dt,
            "newton_iterations": lambda r: r.iterations,
            "attempts": lambda r: r.attempts,
            "boundary_chemical_potential": lambda r: float(p.boundary_chemical_potential.value),
            "outer_radius": lambda r: self.mean("outer_radius"),
            "swelling_area": lambda r: self.mean("volume") - self._area,
            "fluid_uptake": lambda r: p.fluid_uptake,
            "min_jacobian": lambda r: self.min_jacobian(),
            "shell_hoop_effective_stress": lambda r: self.mean("shell_hoop_effective_stress"),
            "shell_hoop_total_stress": lambda r: self.mean("shell_hoop_total_stress"),
            "max_shell_hoop_effective_stress": lambda r: self.max_shell_hoop_effective_stress(),
        }


@dataclasses.dataclass
class BeadResult:
    """What a bead run produced."""

    history: list[dict]
    files: list[pathlib.Path]
    wall_time: float
    problem: SwellingProblem


@dataclasses.dataclass(slots=True, frozen=True)
class _InitialRecord:
    index: int = -1
    time: float = 0.0
    dt: float = 0.0
    iterations: int = 0
    reason: str = "initial"
    attempts: int = 0


def run_bead_study(study: BeadStudy, comm=MPI.COMM_WORLD, *, progress: bool = True,
                   petsc_options: dict | None = None) -> BeadResult:
    """Run the bead to swelling equilibrium (or ``study.time.end_time``), writing as it goes."""
    start = _time.perf_counter()
    out = pathlib.Path(study.output.directory)
    if comm.rank == 0:
        out.mkdir(parents=True, exist_ok=True)
    problem, cell_tags, facet_tags = create_bead_problem(study, comm, petsc_options)
    num_dofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs
    logger.info("bead: %d cells, %d dofs, mu0 = %.6g MPa, on %d rank(s)",
                problem.mesh.topology.index_map(2).size_global, num_dofs,
                problem.initial_chemical_potential, comm.size)
    observables = BeadObservables(problem, cell_tags, facet_tags)
    history = HistoryWriter(out / "history.csv", comm, observables.columns())
    observers = [history]
    files = [history.path]
    vtx = None
    if study.output.vtx:
        vtx = SwellingVTXOutput(problem, out, extra_scalars={
            "hoop_effective_stress": observables.hoop_effective,
            "hoop_total_stress": observables.hoop_total})
        observers.append(vtx)
        files += [out / "displacement.bp", out / "chemical_potential.bp", out / "stress.bp"]
    pictures = _PictureTaker(problem, observables, out, study.output.picture_times)
    if study.output.pictures:
        observers.append(pictures)
    history(_InitialRecord())
    if vtx is not None:
        vtx.write(0.0)
    load = linear_ramp(problem.initial_chemical_potential,
                       study.environment.bath_chemical_potential, study.loading.ramp_time)
    try:
        run_time_loop(problem, load, study.time, observers, progress=progress,
                      stop_times=study.output.picture_times if study.output.pictures else ())
    finally:
        history.close()
        if vtx is not None:
            vtx.close()
    if study.output.pictures:
        pictures.take(history.rows[-1]["time"])
        files += pictures.files
        if comm.rank == 0:
            files.append(plot_bead_history(history.rows, out / "bead_history.png"))
    wall = _time.perf_counter() - start
    logger.info("bead run finished in %.1f s; results in %s", wall, out)
    return BeadResult(history.rows, files, wall, problem)


class _PictureTaker:
    """Renders the deformed bead coloured by μ and by hoop stress at the requested times."""

    def __init__(self, problem, observables, directory, times):
        self.problem, self.observables, self.directory = problem, observables, directory
        self.pending = sorted(times)
        self.files: list[pathlib.Path] = []

    def __call__(self, record) -> None:
        if self.pending and record.time >= self.pending[0] * (1 - 1e-9):
            while self.pending and record.time >= self.pending[0] * (1 - 1e-9):
                self.pending.pop(0)
            self.take(record.time)

    def take(self, time: float) -> None:
        from dolfinx_xfem.plotting import gather_deformed_grid, render_field

        p = self.problem
        grid = gather_deformed_grid(p.mesh, p.u, {
            "chemical_potential": p.mu, "hoop_effective_stress": self.observables.hoop_effective})
        if grid is None:
            return
        tag = f"t{time:09.4f}".replace(".", "p")
        self.files.append(render_field(
            grid, "chemical_potential", self.directory / f"bead_chemical_potential_{tag}.png",
            title=f"chemical potential, t = {time:.3g} s", unit="mu [MPa]", cmap="viridis"))
        self.files.append(render_field(
            grid, "hoop_effective_stress", self.directory / f"bead_hoop_stress_{tag}.png",
            title=f"hoop effective stress, t = {time:.3g} s", unit="MPa",
            cmap="coolwarm"))


def plot_bead_history(rows, filename) -> pathlib.Path:
    """Outer radius and shell hoop stresses against time."""
    from dolfinx_xfem.plotting import plot_history

    return plot_history(rows, "time", [
        ("outer radius [mm]", [("outer_radius", "mean outer radius")]),
        ("shell hoop stress [MPa]", [
            ("shell_hoop_effective_stress", "effective, shell mean"),
            ("max_shell_hoop_effective_stress", "effective, shell max"),
            ("shell_hoop_total_stress", "total, shell mean")]),
    ], filename)
