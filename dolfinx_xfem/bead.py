"""The paper's study: a surface-cross-linked bead swelling in a bath (paper §2, Figure 1).

A disk of core, middle and shell; the centre fixed, the point (R_core, 0) fixed in y; the
chemical potential on the outer surface ramps from the stress-free value μ₀ = −π(J = 1) to the
bath value μ_ex over ``loading.ramp_time`` and is then held until swelling equilibrium.
With ``[[cracks.initial]]`` in the study, the bead has radial XFEM cracks from the surface that
hold fluid (the paper's initial crack: 45°, through the shell). :func:`run_bead_study` writes
VTX fields and a CSV history as it goes, and pictures at chosen times and at the end.
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.bead_pictures import (
    plot_crack_pattern,
    render_cracked_bead,
    strength_marks,
    view_box,
)
from dolfinx_xfem.fracture import (
    CrackEventWriter,
    CrackLengthWriter,
    GelCrackGrowth,
    GrowthOptions,
)
from dolfinx_xfem.materials import Environment, Material, ParameterError, check_fields
from dolfinx_xfem.meshes import BEAD_CELL_TAGS, BEAD_FACET_TAGS, BeadGeometry, create_bead_mesh
from dolfinx_xfem.models import CrackFluid, CrackModel
from dolfinx_xfem.output import CsvRows, HistoryWriter, SwellingVTXOutput, part_file
from dolfinx_xfem.parameters import dataclass_from_table, read_toml, to_toml
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.swelling import SwellingProblem, locate_point_constraints
from dolfinx_xfem.time_stepping import TimeStepping, linear_ramp, run_time_loop
from dolfinx_xfem.xfem.parallel import collective_errors

import dataclasses
import logging
import pathlib
import time as _time
from collections.abc import Callable

import numpy as np
import ufl

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["BeadCrack", "BeadCracks", "BeadObservables", "BeadResult", "BeadStudy",
           "Discretisation", "Loading", "OutputOptions", "bead_study_from_table",
           "bead_study_to_toml", "CrackProfileWriter", "create_bead_growth",
           "create_bead_problem", "load_bead_study", "radial_crack", "resume_bead_study",
           "run_bead_study", "shortened_study"]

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
    """Finite-element choices (docs/model.md: P2 displacement, P1 chemical potential)."""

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
    """Write VTX (ParaView) files of the fields (see vtx_every)."""
    vtx_every: int = 20
    """Write VTX every this many accepted steps; 0: at the picture times and the end only."""
    checkpoint_every: int = 20
    """Write checkpoint.h5 every this many accepted steps (and at the end); 0: at the end only."""
    pictures: bool = True
    """Render PNG pictures and the history plot."""
    picture_times: list[float] = dataclasses.field(default_factory=lambda: [1.0])
    """Times [s] at which to render pictures (the first step at or after each), besides the end."""

    def __post_init__(self):
        if not isinstance(self.directory, str) or not self.directory.strip():
            raise ParameterError(f"OutputOptions.directory must name a folder, got "
                                 f"{self.directory!r}")
        check_fields(self, {"vtx_every": {"low": 0, "low_open": False},
                            "checkpoint_every": {"low": 0, "low_open": False}})
        for i, t in enumerate(self.picture_times):
            if (not isinstance(t, int | float) or isinstance(t, bool) or not t >= 0.0
                    or t == float("inf")):
                raise ParameterError(f"OutputOptions.picture_times[{i}] = {t!r} must be a finite "
                                     "time >= 0 [s]")


@dataclasses.dataclass(slots=True, frozen=True)
class BeadCrack:
    """A radial XFEM crack from the outer surface inwards (the mesh does not follow it)."""

    angle_degrees: float = 45.0
    """Polar angle of the crack, counter-clockwise from the x axis [degrees]."""
    length: float = 0.05
    """Radial length from the outer surface [mm] (the tip moves to the far edge of its cell)."""

    def __post_init__(self):
        check_fields(self, {"angle_degrees": {}, "length": {"low": 0.0}})


@dataclasses.dataclass(slots=True, frozen=True)
class BeadCracks:
    """The bead's cracks and their physics (docs/model.md, "Crack laws")."""

    initial: list[BeadCrack] = dataclasses.field(default_factory=list)
    """The cracks at t = 0 (none: the gel without cracks)."""
    pre_softened: bool = True
    """Initial cracks carry no cohesion, only contact (κ ≫ G_c/τ_ult); false: fresh cohesive."""
    cohesive: bool = True
    """Faces follow their material's cohesive law (eq. 14); false: only the fluid pressure."""
    contact_stiffness: float = 1.0e4
    """Penalty stiffness against interpenetration of the faces [MPa/mm]."""
    shear_stiffness: float = 1.0
    """d_s, shear stiffness of the unopened crack [MPa/mm]."""
    initial_opening: float = 1.0e-5
    """κ₀, opening at which a fresh crack transmits τ_ult [mm]."""
    contact_smoothing: float = 1.0e-6
    """δ_c, interpenetration over which the contact penalty sets in [mm]."""
    viscosity: float = 0.0
    """η of the faces' viscous regularisation η d[[u]]/dt [MPa·s/mm]; 0: none."""
    fluid_viscosity: float = 1.0e-9
    """μ_visc of the crack channel's cubic law [MPa·s]."""
    osmotic_pressure: float | str = "faces"
    """π_d in p_d = μ_d + π_d: "faces" (the pore fluid, ½(π⁺ + π⁻)) or a number [MPa]."""
    # a number is reached over the loading ramp from the pore fluid's π(J = 1) (bead_load)
    leak_off: float = 0.0
    """C_L of the faces [mm/(MPa·s)]; 0: continuity μ^± = μ_d."""
    continuity_penalty: float = 50.0
    """α of the continuity penalty α k/h."""
    held_at_bath: bool = False
    """Hold μ_d at the bath value along the whole crack instead of solving the channel."""
    quadrature_degree: int = 4
    """Gauss degree on the crack segments."""

    def __post_init__(self):
        check_fields(self, {"leak_off": {"low": 0.0, "low_open": False},
                            "quadrature_degree": {"low": 1, "low_open": False}})
        if isinstance(self.osmotic_pressure, str) and self.osmotic_pressure != "faces":
            raise ParameterError(f"cracks.osmotic_pressure must be \"faces\" or a number, got "
                                 f"{self.osmotic_pressure!r}")
        CrackFluid(self.fluid_viscosity, self._crack_fluid_osmotic_pressure, None,
                   self.continuity_penalty)
        CohesiveLaw(self.shear_stiffness, self.contact_stiffness, self.initial_opening,
                    self.contact_smoothing, self.viscosity)

    @property
    def _crack_fluid_osmotic_pressure(self) -> float | None:
        return None if self.osmotic_pressure == "faces" else float(self.osmotic_pressure)

    def crack_model(self, materials) -> CrackModel:
        """The crack model; a pre-softened κ lies 100 × G_c/τ_ult beyond every material's."""
        law = (CohesiveLaw(self.shear_stiffness, self.contact_stiffness, self.initial_opening,
                           self.contact_smoothing, self.viscosity) if self.cohesive else None)
        fluid = CrackFluid(self.fluid_viscosity, self._crack_fluid_osmotic_pressure,
                           self.leak_off if self.leak_off > 0 else None,
                           self.continuity_penalty, self.held_at_bath)
        softened = 100 * max(m.fracture_toughness / m.ultimate_strength for m in materials)
        return CrackModel(law, fluid, self.quadrature_degree,
                          softened if self.pre_softened else 0.0)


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
    cracks: BeadCracks = BeadCracks()
    growth: GrowthOptions = GrowthOptions()

    def __post_init__(self):
        g = self.geometry
        for key in ("nucleation_materials", "arrest_materials"):
            unknown = sorted(set(getattr(self.growth, key)) - set(BEAD_CELL_TAGS))
            if unknown:
                raise ParameterError(f"growth.{key}: no material {unknown} in the bead; it has "
                                     f"{sorted(BEAD_CELL_TAGS)}")
        for crack in self.cracks.initial:
            if not crack.length < g.outer_radius - g.core_radius:
                raise ParameterError(f"cracks.initial: length {crack.length} mm must be less "
                                     f"than outer_radius - core_radius = "
                                     f"{g.outer_radius - g.core_radius} mm")
        if set(self.materials) != set(BEAD_CELL_TAGS):
            raise ParameterError(f"BeadStudy.materials needs exactly the regions "
                                 f"{sorted(BEAD_CELL_TAGS)}, got {sorted(self.materials)}")
        from dolfinx_xfem.materials import check_common_stress_free_state

        check_common_stress_free_state(self.materials, self.environment)


_SECTIONS = {"geometry": BeadGeometry, "environment": Environment, "loading": Loading,
             "time": TimeStepping, "discretisation": Discretisation, "output": OutputOptions,
             "cracks": BeadCracks, "growth": GrowthOptions}


def shortened_study(study: BeadStudy, end_time: float, directory: str) -> BeadStudy:
    """The study run to ``end_time`` into ``directory``, with the picture times within it."""
    return dataclasses.replace(
        study, time=dataclasses.replace(study.time, end_time=end_time),
        output=dataclasses.replace(study.output, directory=directory, picture_times=[
            t for t in study.output.picture_times if t <= end_time]))


def load_bead_study(path: str | pathlib.Path) -> BeadStudy:
    """Read a :class:`BeadStudy` from a TOML file that gives every parameter.

    Raises:
        ParameterError: naming the missing, unknown or invalid key.
    """
    return bead_study_from_table(read_toml(path), str(path))


def bead_study_from_table(table: dict, where: str = "study") -> BeadStudy:
    """A :class:`BeadStudy` from a parsed TOML table that gives every parameter.

    Args:
        table: the study's tables (as :func:`tomllib.loads` gives them).
        where: what the table is (a file name), for messages.

    Raises:
        ParameterError: naming the missing, unknown or invalid key.
    """
    known = set(_SECTIONS) | {"materials"}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ParameterError(f"{where}: unknown TOML table(s) {unknown}; allowed {sorted(known)}")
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


def create_bead_problem(study: BeadStudy, comm=MPI.COMM_WORLD,
                        petsc_options: dict | None = None):
    """Mesh the bead and set up its swelling problem, with the study's cracks if it has any.

    Args:
        study: the bead study.
        comm: communicator of the mesh.
        petsc_options: SNES/KSP options added to the defaults.

    Returns:
        ``(problem, cell_tags, facet_tags)``.
    """
    mesh, cell_tags, facet_tags = create_bead_mesh(study.geometry, comm)
    materials = {BEAD_CELL_TAGS[name]: m for name, m in study.materials.items()}
    supports = (locate_point_constraints(mesh, (0.0, 0.0), (0, 1))
                + locate_point_constraints(mesh, (study.geometry.core_radius, 0.0), (1,)))
    d = study.discretisation
    options = {"displacement_degree": d.displacement_degree,
               "chemical_potential_degree": d.chemical_potential_degree,
               "quadrature_degree": d.quadrature_degree, "petsc_options": petsc_options,
               "petsc_options_prefix": "bead_"}
    if study.growth.enabled:
        # Re-solves after growth start far from their solution: a backtracking line search
        # keeps Newton from overshooting in the crack channel's rows (measured on the baseline:
        # with full steps the initial crack's run through the middle layer fails earlier).
        options["petsc_options"] = {"snes_linesearch_type": "bt", **(petsc_options or {})}
        # Where bt stagnates after a fresh segment (measured at 4.26 s on the coarse baseline:
        # every retry down to dt = 1e-6 s failed), the secant search converges from the same
        # guess: a failed solve is tried once more with it (docs/design.md, "Newton after
        # growth").
        options["fallback_linesearch"] = "l2"
    cracks = study.cracks
    if cracks.initial or study.growth.enabled:
        options["crack_model"] = cracks.crack_model(study.materials.values())
        options["cracks"] = [radial_crack(mesh, study.geometry, c, name=f"crack {i}")
                             for i, c in enumerate(cracks.initial)]
    problem = SwellingProblem(mesh, cell_tags, materials, study.environment,
                              facet_tags.find(BEAD_FACET_TAGS["outer"]), supports, **options)
    return problem, cell_tags, facet_tags


def create_bead_growth(study: BeadStudy, problem, cell_tags, facet_tags) -> GelCrackGrowth:
    """Growth and nucleation of the bead's cracks (``study.growth``).

    Lengths come from the surface element size h: l_a = 3 h unless given, the spacing is
    ``spacing_elements`` × h. Nucleation sites are the midpoints of the outer surface's facets
    of the materials in ``growth.nucleation_materials``; the cells of the materials in
    ``growth.arrest_materials`` are barriers to growth.
    """
    options, h = study.growth, study.geometry.surface_size
    criterion = xfem.GrowthCriterion(
        averaging_length=options.averaging_length or 3.0 * h, cutoff=options.cutoff,
        kink_limit_degrees=options.kink_limit_degrees, vertex_margin=options.vertex_margin,
        arrest_distance=options.arrest_distance, spacing=options.spacing_elements * h)
    candidates = None
    mesh = problem.mesh
    material = np.full(mesh.topology.index_map(2).size_local
                       + mesh.topology.index_map(2).num_ghosts, -1)
    material[cell_tags.indices] = cell_tags.values
    if options.nucleation and options.nucleation_materials:
        facets = facet_tags.find(BEAD_FACET_TAGS["outer"])
        mesh.topology.create_connectivity(1, 2)
        f_to_c = mesh.topology.connectivity(1, 2)
        allowed = [BEAD_CELL_TAGS[name] for name in options.nucleation_materials]
        facets = np.array([f for f in facets if material[f_to_c.links(f)[0]] in allowed],
                          dtype=np.int32)
        candidates = xfem.boundary_candidates(mesh, facets)
    barriers = np.flatnonzero(np.isin(material, [BEAD_CELL_TAGS[name]
                                                 for name in options.arrest_materials]))
    return GelCrackGrowth(problem, criterion, candidates=candidates,
                          max_rounds=options.max_rounds, watch_ratio=options.watch_ratio,
                          capped_step=options.capped_step, barrier_cells=barriers)


def bead_load(problem, study: BeadStudy) -> Callable[[float], float]:
    """The load of the time loop: the bath's μ on the surface, ramped over ``loading.ramp_time``.

    A crack fluid of its own π_d (``cracks.osmotic_pressure``, a number) is ramped with it,
    from the pore fluid's π(J = 1) = −μ₀ at t = 0 to π_d at the ramp's end: the load sets
    ``problem.crack_osmotic_pressure`` at every time it is asked for. A crack that is there at
    t = 0 holds the gel's pore fluid, as with the default π_d, and takes the bath's fluid as the
    bath reaches the surface. Switched on at once, π_d = 0 would suck the initial crack shut at
    t = 0 by π(1) ≈ 0.35 MPa, a jump whose time error does not fall with Δt (measured on the
    paper's bead: 0.0076 at Δt = 0.01 s, 0.015 at 1.5e-6 s, against the bound 0.004).
    """
    mu0, ramp = problem.initial_chemical_potential, study.loading.ramp_time
    boundary = linear_ramp(mu0, study.environment.bath_chemical_potential, ramp)
    if problem.crack_osmotic_pressure is None:
        return boundary
    crack_fluid = linear_ramp(-mu0, float(study.cracks.osmotic_pressure), ramp)

    def load(t: float) -> float:
        problem.crack_osmotic_pressure.value = crack_fluid(t)
        return boundary(t)

    load.hold_time = boundary.hold_time
    return load


def radial_crack(mesh, geometry: BeadGeometry, crack: BeadCrack,
                 name: str = "initial") -> xfem.Crack:
    """The XFEM crack of a radial crack: from outside the bead in to r = R − length.

    The tip moves forward to the far edge of its cell (XFEM tips lie on element edges); on the
    polygonal mesh of a circle r = R − length that is a move of about h²/(8 r).
    """
    theta = np.radians(crack.angle_degrees)
    direction = np.array([np.cos(theta), np.sin(theta)])
    outside = geometry.outer_radius + 2 * geometry.surface_size
    tip = geometry.outer_radius - crack.length
    snapped, _ = xfem.snap_tips_to_edges(mesh, xfem.Crack([outside * direction, tip * direction],
                                                          name=name))
    return snapped


def hoop_stress(problem, stress):
    """σ_θθ = e_θ·σ e_θ, with e_θ the hoop direction at the current position x = X + u."""
    x = ufl.SpatialCoordinate(problem.mesh) + problem.u
    radius = ufl.sqrt(x[0] ** 2 + x[1] ** 2 + 1e-30)
    e_theta = ufl.as_vector([-x[1] / radius, x[0] / radius, 0])
    return ufl.dot(e_theta, stress * e_theta)


HISTORY_UNITS = {
    "time": "s", "dt": "s", "newton_iterations": "-", "attempts": "-",
    "boundary_chemical_potential": "MPa", "outer_radius": "mm", "swelling_area": "mm²",
    "fluid_uptake": "mm²", "min_fluid_fraction": "-", "shell_hoop_effective_stress": "MPa",
    "shell_hoop_total_stress": "MPa", "max_shell_hoop_effective_stress": "MPa",
    "middle_hoop_effective_stress": "MPa",
    "crack_length": "mm", "mean_opening": "mm", "crack_fluid_volume": "mm²",
    "leak_off_rate": "mm²/s"}
"""The units of the history's columns (areas and volumes per mm of thickness)."""


class BeadObservables:
    """Global quantities of the bead's state, compiled once and evaluated after every step.

    With cracks, the integrals see each side's total field on the cut cells; the mean outer
    radius (a surface integral over cells that cracks reach) and the largest shell hoop stress
    are then left out of the history.
    """

    def __init__(self, problem, cell_tags, facet_tags):
        mesh = problem.mesh
        self.problem = problem
        self.cracked = problem.crack_model is not None
        x = ufl.SpatialCoordinate(mesh) + problem.u
        ds_outer = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags,
                               subdomain_id=BEAD_FACET_TAGS["outer"])
        dx_shell = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags,
                               subdomain_id=BEAD_CELL_TAGS["shell"],
                               metadata={"quadrature_degree": 4})
        dx_middle = ufl.Measure("dx", domain=mesh, subdomain_data=cell_tags,
                                subdomain_id=BEAD_CELL_TAGS["middle"],
                                metadata={"quadrature_degree": 4})
        self.hoop_effective = hoop_stress(problem, problem.effective_stress())
        self.hoop_total = hoop_stress(problem, problem.total_stress())
        self._outer_length = problem.assemble_scalar(1.0 * ds_outer)
        self._shell_area = problem.assemble_scalar(1.0 * dx_shell)
        middle_area = problem.assemble_scalar(1.0 * dx_middle)
        dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": 4})
        self._area = problem.assemble_scalar(1.0 * dx)
        problem.add_quantity("shell_hoop_effective_stress", self.hoop_effective * dx_shell)
        problem.add_quantity("shell_hoop_total_stress", self.hoop_total * dx_shell)
        problem.add_quantity("middle_hoop_effective_stress", self.hoop_effective * dx_middle)
        if not self.cracked:
            problem.add_quantity("outer_radius", ufl.sqrt(ufl.dot(x, x)) * ds_outer)
        self._scale = {"gel_volume": 1.0, "outer_radius": self._outer_length,
                       "shell_hoop_effective_stress": self._shell_area,
                       "shell_hoop_total_stress": self._shell_area,
                       "middle_hoop_effective_stress": middle_area}
        self._shell_cells = cell_tags.find(BEAD_CELL_TAGS["shell"])
        self._shell_cells = self._shell_cells[
            self._shell_cells < mesh.topology.index_map(2).size_local]
        self._max_hoop = problem.expression_at_quadrature_points(self.hoop_effective, 4)

    def mean(self, name: str) -> float:
        """Mean over the outer surface (radius) or over the layer's reference area (stresses).

        ``gel_volume`` is the total ∫ J dΩ₀ instead.
        """
        return self.problem.quantity(name) / self._scale[name]

    def max_shell_hoop_effective_stress(self) -> float:
        """Largest hoop effective stress at the shell's quadrature points [MPa]."""
        values = self._max_hoop.eval(self.problem.mesh, self._shell_cells)
        local = float(values.max()) if values.size else -np.inf
        return self.problem.mesh.comm.allreduce(local, op=MPI.MAX)

    def columns(self) -> dict:
        """History columns: name → function of the step record."""
        p = self.problem
        columns = {
            "time": lambda r: r.time,
            "dt": lambda r: r.dt,
            "newton_iterations": lambda r: r.iterations,
            "attempts": lambda r: r.attempts,
            "boundary_chemical_potential": lambda r: float(p.boundary_chemical_potential.value),
            "outer_radius": lambda r: self.mean("outer_radius"),
            "swelling_area": lambda r: self.mean("gel_volume") - self._area,
            "fluid_uptake": lambda r: p.fluid_uptake,
            "min_fluid_fraction": lambda r: p.min_fluid_fraction(),
            "shell_hoop_effective_stress": lambda r: self.mean("shell_hoop_effective_stress"),
            "shell_hoop_total_stress": lambda r: self.mean("shell_hoop_total_stress"),
            "max_shell_hoop_effective_stress": lambda r: self.max_shell_hoop_effective_stress(),
            "middle_hoop_effective_stress": lambda r: self.mean("middle_hoop_effective_stress"),
        }
        if self.cracked:
            del columns["outer_radius"], columns["max_shell_hoop_effective_stress"]
            columns.update({
                "crack_length": lambda r: p.crack_length(),
                "mean_opening": lambda r: p.mean_opening(),
                "crack_fluid_volume": lambda r: p.crack_fluid_volume(),
                "leak_off_rate": lambda r: p.leak_off_rate(),
            })
        return columns


@dataclasses.dataclass
class BeadResult:
    """What a bead run produced."""

    history: list[dict]
    files: list[pathlib.Path]
    wall_time: float
    problem: SwellingProblem
    growth: GelCrackGrowth | None = None
    """The crack growth (its ``events``), if the study let cracks grow."""


@dataclasses.dataclass(slots=True, frozen=True)
class _InitialRecord:
    index: int = -1
    time: float = 0.0
    dt: float = 0.0
    iterations: int = 0
    reason: str = "initial"
    attempts: int = 0


def run_bead_study(study: BeadStudy, comm=MPI.COMM_WORLD, *, progress: bool = True,
                   petsc_options: dict | None = None, observers=(), overwrite: bool = False,
                   study_text: str | None = None) -> BeadResult:
    """Run the bead to swelling equilibrium (or ``study.time.end_time``), writing as it goes.

    Writes into ``output.directory`` (:class:`~dolfinx_xfem.run_folder.RunFolder`: a folder
    that holds another run's results is refused unless ``overwrite``) ``study.toml``,
    ``provenance.json``, ``history.csv`` (a row per step), VTX files every
    ``output.vtx_every`` steps, at the picture times and at the end (``displacement.bp``,
    ``chemical_potential.bp``, ``stress.bp``; with cracks ``cracked_bead.bp`` on the split
    mesh, a new file for each crack state), pictures at ``output.picture_times`` and at the end,
    ``checkpoint.h5`` every ``output.checkpoint_every`` steps and at the end (for
    :func:`resume_bead_study`) and, with cracks, ``profiles.csv`` (opening, μ_d and κ along the
    cracks at those times) and ``crack_lengths.csv``; with growth ``events.csv``.

    Args:
        study: the study.
        comm: the communicator.
        progress: show a progress bar.
        petsc_options: SNES/KSP options added to the defaults.
        observers: further callables of the step record (after the study's own).
        overwrite: replace the results of an earlier run in the folder.
        study_text: the study file's text for ``study.toml`` (default: the study as TOML).
    """
    from dolfinx_xfem.run_folder import RunFolder

    folder = RunFolder.create(study.output.directory, comm, overwrite=overwrite,
                              study_text=study_text or bead_study_to_toml(study))
    return _run(study, comm, folder, progress, petsc_options, observers, resume=False)


def resume_bead_study(directory: str | pathlib.Path, comm=MPI.COMM_WORLD, *,
                      progress: bool = True, petsc_options: dict | None = None,
                      observers=()) -> BeadResult:
    """Continue a run of :func:`run_bead_study` from its last checkpoint, in its folder.

    The study is the folder's ``study.toml``; the run may have stopped anywhere (killed,
    failed, finished: a finished run goes on to ``end_time`` if that was raised in the study
    file). The CSV files are cut back to the checkpoint's time and continue from there; VTX
    output goes to new files (``displacement.part2.bp``, ...: a VTX file cannot be
    appended to). The number of ranks may differ from the run's.

    Raises:
        RunFolderError: if the folder is not a run's folder.
        CheckpointError: if it has no checkpoint, or one of another study.
    """
    from dolfinx_xfem.run_folder import RunFolder

    folder = RunFolder.reopen(directory, comm)
    try:
        study = load_bead_study(folder.study_path)
    except ValueError as err:
        folder.finish("failed", f"{folder.study_path}: {err}")
        raise
    study = dataclasses.replace(study, output=dataclasses.replace(
        study.output, directory=str(folder.path)))
    return _run(study, comm, folder, progress, petsc_options, observers, resume=True)


CHECKPOINT = "checkpoint.h5"


def _run(study, comm, folder, progress, petsc_options, observers, resume: bool) -> BeadResult:
    from dolfinx_xfem.restart import read_run_checkpoint
    from dolfinx_xfem.time_stepping import TimeSteppingError

    start = _time.perf_counter()
    out = folder.path
    try:
        problem, cell_tags, facet_tags = create_bead_problem(study, comm, petsc_options)
        cracked = problem.crack_model is not None
        growth = (create_bead_growth(study, problem, cell_tags, facet_tags)
                  if study.growth.enabled else None)
        loop_state, extra = None, {}
        if resume:
            if not (out / CHECKPOINT).exists():
                raise xfem.CheckpointError(f"{out} has no {CHECKPOINT}: the run stopped before "
                                           "its first checkpoint; start it again")
            loop_state, extra = read_run_checkpoint(out / CHECKPOINT, problem, growth)
            logger.info("resuming %s at t = %.6g s (step %d) on %d rank(s)", out,
                        loop_state.time, loop_state.steps, comm.size)
        until = loop_state.time if resume else None
        num_dofs = problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs
        logger.info("bead: %d cells, %d dofs, %d crack(s), mu0 = %.6g MPa, on %d rank(s)",
                    problem.mesh.topology.index_map(2).size_global, num_dofs,
                    len(problem.cracks) if cracked else 0, problem.initial_chemical_potential,
                    comm.size)
        observables = BeadObservables(problem, cell_tags, facet_tags)
        history = HistoryWriter(out / "history.csv", comm, observables.columns(), until=until,
                                units=HISTORY_UNITS)
        writers = [history]
        files = [folder.study_path, folder.provenance_path, history.path]
        part = extra.get("part", 0) + 1 if resume else 1
        vtx = None
        if study.output.vtx and cracked:
            vtx = _SplitVTX(problem, part_file(out / "cracked_bead.bp", part))
            files.append(vtx.filename)
        elif study.output.vtx:
            vtx = SwellingVTXOutput(problem, out, extra_scalars={
                "hoop_effective_stress": observables.hoop_effective,
                "hoop_total_stress": observables.hoop_total}, part=part)
            files += vtx.files
        if vtx is not None:
            every_vtx = _Every(vtx, study.output.vtx_every, study.output.picture_times)
            writers.append(every_vtx)
        pictures = _PictureTaker(problem, observables, out, study.output.picture_times, study,
                                 after=until)
        if study.output.pictures:
            writers.append(pictures)
        if cracked:
            profiles = CrackProfileWriter(problem, out / "profiles.csv",
                                          study.output.picture_times, until=until)
            lengths = CrackLengthWriter(problem, out / "crack_lengths.csv", until=until)
            writers += [profiles, lengths]
            files += [profiles.path, lengths.path]
        if growth is not None:
            # on resume the checkpoint's events stamped after it are written again
            events = CrackEventWriter(out / "events.csv", comm, until=until,
                                      restored=growth.events if resume else ())
            growth.event_listeners.append(events)
            files.append(events.path)
        load = bead_load(problem, study)
        load(until or 0.0)  # π_d of the start (the boundary value is that of the state)
        if not resume:
            history(_InitialRecord())
        if vtx is not None:
            vtx.write(until or 0.0)
        checkpoints = _Checkpoints(out / CHECKPOINT, problem, growth, study.output.checkpoint_every,
                                   {"part": part})
        try:
            run_time_loop(problem, load, study.time, [*writers, *observers], progress=progress,
                          stop_times=study.output.picture_times, crack_growth=growth,
                          start=loop_state, checkpoint=checkpoints)
            if vtx is not None and every_vtx.last != history.rows[-1]["time"]:
                vtx.write(history.rows[-1]["time"])
        except TimeSteppingError:
            checkpoints.final()  # the last accepted state, to resume with other settings
            raise
        finally:
            history.close()
            if vtx is not None:
                vtx.close()
        checkpoints.final()
        files.append(out / CHECKPOINT)
        end_time = history.rows[-1]["time"]
        if study.output.pictures:
            pictures.take(end_time)
            files += pictures.files
            if cracked:
                g = study.geometry
                pattern = plot_crack_pattern(
                    problem.cut.cracks, out / "crack_pattern.png", outer_radius=g.outer_radius,
                    radii=(g.core_radius, g.inner_radius), comm=comm,
                    title=f"cracks at t = {end_time:.3g} s")
                files += [pattern] if pattern is not None else []
            with collective_errors(comm):
                if comm.rank == 0:
                    files.append(plot_bead_history(
                        history.rows, out / "bead_history.png", cracked,
                        strength=study.materials["shell"].ultimate_strength))
    except KeyboardInterrupt:
        folder.finish("interrupted", "KeyboardInterrupt")
        raise
    except TimeSteppingError as err:
        folder.finish("failed", str(err))
        raise
    except Exception as err:
        folder.finish("failed", f"{type(err).__name__}: {err}")
        raise
    wall = _time.perf_counter() - start
    folder.finish("completed", f"t = {end_time:.6g} s after {wall:.1f} s")
    logger.info("bead run finished in %.1f s; results in %s", wall, out)
    return BeadResult(history.rows, files, wall, problem, growth)


def _at_one_of(time: float, times) -> bool:
    """Is ``time`` one of ``times`` (to 1e-9 relative: the steps land on them)?"""
    return any(abs(time - t) <= 1e-9 * max(1.0, t) for t in times)


class _Every:
    """Calls ``write(time)`` of an output every ``every`` steps and at the given times."""

    def __init__(self, output, every: int, times):
        self.output, self.every, self.times = output, every, sorted(times)
        self.last = None
        """The time last written."""

    def __call__(self, record) -> None:
        if _at_one_of(record.time, self.times) or (
                self.every > 0 and (record.index + 1) % self.every == 0):
            self.output.write(record.time)
            self.last = record.time


class _Checkpoints:
    """Writes the run's checkpoint every ``every`` accepted steps (0: only at the end)."""

    def __init__(self, path, problem, growth, every: int, extra: dict):
        self.path, self.problem, self.growth = path, problem, growth
        self.every, self.extra = every, extra
        self.state, self.written = None, True

    def __call__(self, state) -> None:
        self.state, self.written = state, False
        if self.every > 0 and state.steps % self.every == 0:
            self.final()

    def final(self) -> None:
        """The checkpoint of the last accepted step (unless it has been written)."""
        from dolfinx_xfem.restart import write_run_checkpoint

        if not self.written:
            with dolfinx.common.Timer("~Bead: checkpoint"):
                write_run_checkpoint(self.path, self.problem, self.state, self.growth,
                                     self.extra)
            self.written = True


class _SplitVTX:
    """VTX output of a cracked bead on the split mesh; a new file for each crack state."""

    def __init__(self, problem, filename: pathlib.Path):
        self.problem, self.filename, self.states = problem, filename, 0
        self._open(problem.enrichment)
        problem.crack_state_listeners.append(self._new_state)

    def _open(self, enrichment) -> None:
        name = self.filename if self.states == 0 else self.filename.with_name(
            f"{self.filename.stem}_{self.states}.bp")
        self.writer = xfem.SplitVTXWriter(enrichment, self.problem.w,
                                          {"displacement": 0, "chemical_potential": 1}, name)

    def _new_state(self, enrichment) -> None:
        self.writer.close()
        self.states += 1
        self._open(enrichment)

    def __call__(self, record) -> None:
        self.write(record.time)

    def write(self, time: float) -> None:
        """Write the current state."""
        self.writer.write(time)

    def close(self) -> None:
        """Close the file."""
        self.writer.close()


class CrackProfileWriter:
    """Opening, μ_d and κ at the cracks' Gauss points at chosen times, in a CSV file.

    Rows: time, crack, x, y, reference radius, opening u_n [mm], μ_d [MPa], κ [mm], distance
    along the crack from its mouth [mm], crack by crack from the mouth to the tip; written on
    rank 0 as they are computed. :attr:`profiles` keeps them by time.
    """

    def __init__(self, problem, path: pathlib.Path, times, until: float | None = None):
        self.problem, self.path, self.times = problem, pathlib.Path(path), sorted(times)
        self.profiles: dict[float, dict] = {}
        """The profiles written by this run (since the resume)."""
        self._csv = CsvRows(self.path, problem.mesh.comm, [
            "time [s]", "crack", "x [mm]", "y [mm]", "radius [mm]", "opening [mm]",
            "crack_potential [MPa]", "largest_opening [mm]", "distance_from_mouth [mm]"],
            until=until)

    def __call__(self, record) -> None:
        """Write the profile if the step ends at one of the times."""
        if not _at_one_of(record.time, self.times):
            return
        profile = self.problem.crack_profile()  # crack by crack, mouth to tip
        profile["radius"] = np.linalg.norm(profile["points"], axis=1)
        self.profiles[record.time] = profile
        self._csv.append(
            [record.time, int(c), x, y, r, u, mu, k, s]
            for c, (x, y), r, u, mu, k, s in zip(
                profile["crack"], profile["points"], profile["radius"], profile["opening"],
                profile["crack_potential"], profile["largest_opening"], profile["arc_length"],
                strict=True))


class _PictureTaker:
    """Renders the deformed bead coloured by μ and by hoop stress at the requested times.

    With cracks the bead is drawn on the split mesh (cracks open): coloured by μ, close-ups of
    the initial cracks, and the whole bead coloured by the hoop effective stress with the
    shell's strength marked (:func:`~dolfinx_xfem.bead_pictures.render_cracked_bead`).
    """

    def __init__(self, problem, observables, directory, times, study, after=None):
        self.problem, self.observables, self.directory = problem, observables, directory
        self.study = study
        self.pending = sorted(t for t in times if after is None or t > after * (1 + 1e-9))
        self.files: list[pathlib.Path] = []

    def __call__(self, record) -> None:
        if self.pending and record.time >= self.pending[0] * (1 - 1e-9):
            while self.pending and record.time >= self.pending[0] * (1 - 1e-9):
                self.pending.pop(0)
            self.take(record.time)

    def take(self, time: float) -> None:
        """Render the pictures of ``time`` (collective; errors are raised on every rank).

        Every picture looks at the same box (±1.25 outer radii), so the swelling shows; μ is
        coloured over its range at this time (the close-ups over the range they show); the
        hoop stress over 0 … 1.5 τ_ult of the shell, fixed so that it compares with the
        strength at every time.
        """
        from dolfinx_xfem.plotting import plot_deformed_field

        p, geometry = self.problem, self.study.geometry
        tag = f"t{time:09.4f}".replace(".", "p")
        box = view_box(geometry.outer_radius)
        strength = self.study.materials["shell"].ultimate_strength
        hoop_clim = (0.0, 1.5 * strength)
        pictures = []
        if p.crack_model is None:
            pictures.append(plot_deformed_field(
                p.mesh, p.u, p.mu, self.directory / f"bead_chemical_potential_{tag}.png",
                title=f"chemical potential, t = {time:.4g} s", label="μ [MPa]", box=box))
            pictures.append(plot_deformed_field(
                p.mesh, p.u, self.observables.hoop_effective,
                self.directory / f"bead_hoop_stress_{tag}.png",
                title=f"hoop effective stress, t = {time:.4g} s (colours fixed)",
                label="hoop effective stress [MPa]", box=box, clim=hoop_clim,
                decorate=strength_marks(strength, geometry.outer_radius,
                                        quantity="hoop effective stress", outline=False)))
        else:
            pictures.append(xfem.plot_field(
                p.enrichment, p.w, self.directory / f"bead_chemical_potential_{tag}.png",
                field=1, title=f"chemical potential, t = {time:.4g} s", label="μ [MPa]",
                box=box))
            # Each initial crack close up around its mouth, true scale (the opening is real).
            for k, crack in enumerate(p.cracks[: len(self.study.cracks.initial)]):
                x, y = 0.48 * crack.points[0] / np.linalg.norm(crack.points[0])
                try:
                    pictures.append(xfem.plot_field(
                        p.enrichment, p.w, self.directory / f"crack{k}_mu_{tag}.png", field=1,
                        title=f"{crack.name}, chemical potential, t = {time:.4g} s",
                        label="μ [MPa]", box=(x - 0.06, x + 0.06, y - 0.06, y + 0.06),
                        clim="view"))
                except xfem.EmptyViewError as err:  # a crack that gapes far open
                    logger.warning("no close-up of %s at t = %.4g s: %s", crack.name, time, err)
            pictures.append(render_cracked_bead(
                p, self.directory / f"bead_hoop_stress_{tag}.png", time=time,
                stress_expression=self.observables.hoop_effective, strength=strength,
                outer_radius=geometry.outer_radius, clim=hoop_clim,
                title="cracked bead, hoop effective stress (colours fixed)"))
        self.files += [pic if isinstance(pic, pathlib.Path) else pic.path
                       for pic in pictures if pic is not None]


def plot_bead_history(rows, filename, cracked: bool = False,
                      strength: float | None = None) -> pathlib.Path:
    """Outer radius (with cracks: opening, fluid taken up, fluid in the cracks) and stresses.

    Every curve of a different magnitude has its own panel; ``strength`` (the shell's τ_ult)
    is drawn as a line on the stress panel.
    """
    from dolfinx_xfem.plotting import plot_history

    lines = [] if strength is None else [(strength, f"shell strength τ_ult = {strength:.3g} MPa")]
    stresses = ("shell hoop stress [MPa]", [
        ("shell_hoop_effective_stress", "effective, shell mean"),
        ("shell_hoop_total_stress", "total, shell mean")], lines)
    if cracked:
        return plot_history(rows, "time", [
            ("mean opening [mm]", [("mean_opening", "cracks")]),
            ("fluid taken up [mm²]", [("fluid_uptake", "by the bead")]),
            ("fluid in the cracks [mm²]", [("crack_fluid_volume", "held in the cracks")]),
            stresses], filename)
    stresses[1].insert(1, ("max_shell_hoop_effective_stress", "effective, shell max"))
    return plot_history(rows, "time", [
        ("outer radius [mm]", [("outer_radius", "mean outer radius")]), stresses], filename)
