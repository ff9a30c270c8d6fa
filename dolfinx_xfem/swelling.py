"""The swelling gel as a dolfinx problem: fields, material fields, boundary conditions, SNES.

:class:`SwellingProblem` owns the unknowns w = (u, μ) (P2 displacement, P1 chemical potential by
default; with cracks also their enriched copies and the crack potential μ_d), the state w_n of
the last accepted step, and a SNES Newton solver with MUMPS; its residual is the sum of its
models' terms (:mod:`dolfinx_xfem.models`). One call
of :meth:`SwellingProblem.solve_step` attempts one backward-Euler step; the caller accepts or
rejects it (see :mod:`dolfinx_xfem.time_stepping`).
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import collapse, import_dolfinx
from dolfinx_xfem.materials import Environment, Material, ParameterError
from dolfinx_xfem.models import CrackModel, GelFields, SwellingModel
from dolfinx_xfem.physics import hydrogel

import dataclasses
import logging
from collections.abc import Mapping, Sequence

import basix
import basix.ufl
import numpy as np
import ufl
from petsc4py import PETSc

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = [
    "DisplacementConstraint",
    "StepResult",
    "SwellingProblem",
    "locate_point_constraints",
]

logger = logging.getLogger(__name__)

DISPLACEMENT, CHEMICAL_POTENTIAL, CRACK_POTENTIAL = 0, 1, 2
"""Field numbers of the gel's space (with cracks, the enriched copies of u and μ follow)."""

_REASONS = {getattr(PETSc.SNES.ConvergedReason, name): name
            for name in dir(PETSc.SNES.ConvergedReason) if not name.startswith("_")}


def snes_reason_name(reason: int) -> str:
    """PETSc's name of a SNES converged reason (e.g. CONVERGED_FNORM_RELATIVE)."""
    return _REASONS.get(reason, str(reason))


@dataclasses.dataclass(frozen=True)
class DisplacementConstraint:
    """Fix one displacement component to zero on mesh entities (vertices, facets) of one dim."""

    component: int
    dim: int
    entities: np.ndarray


def locate_point_constraints(mesh, point: Sequence[float], components: Sequence[int],
                             tol: float = 1e-10) -> list[DisplacementConstraint]:
    """Constraints that fix ``components`` of u at the mesh vertex at ``point``.

    Raises:
        ValueError: if no vertex of the mesh (on any rank) lies within ``tol`` of the point.
    """
    x0 = np.zeros(3)
    x0[: len(point)] = point
    vertices = dolfinx.mesh.locate_entities(
        mesh, 0, lambda x: np.linalg.norm(x - x0[:, None], axis=0) < tol)
    num_owned = vertices[vertices < mesh.topology.index_map(0).size_local].size
    if mesh.comm.allreduce(num_owned, op=MPI.SUM) != 1:
        raise ValueError(f"point support at {tuple(point)}: the mesh must have exactly one "
                         "vertex there (embed the point in the mesh)")
    return [DisplacementConstraint(c, 0, vertices) for c in components]


@dataclasses.dataclass(frozen=True)
class StepResult:
    """Outcome of one attempted time step."""

    converged: bool
    iterations: int
    reason: str
    min_fluid_fraction: float
    """min over quadrature points of J − n_s0, the fluid left per reference volume."""
    residual_history: np.ndarray
    jacobians: int | None = None
    """Jacobians assembled; fewer than ``iterations`` with modified Newton (None: as many)."""

    @property
    def accepted(self) -> bool:
        """Newton converged and no point lost all its fluid (J > n_s0 everywhere)."""
        return self.converged and self.min_fluid_fraction > 0.0


JACOBIAN_REUSE_CONTRACTION = 0.1
"""Modified Newton's default: reuse the Jacobian after an iteration that gained a digit."""


def default_petsc_options() -> dict:
    """Newton with full steps and a direct MUMPS solve; tolerances suit the MPa·mm scales."""
    return {
        "snes_type": "newtonls",
        "snes_linesearch_type": "basic",
        "snes_rtol": 1e-10,
        "snes_atol": 1e-11,
        "snes_stol": 0.0,
        "snes_max_it": 20,
        "ksp_type": "preonly",
        "pc_type": "lu",
        "pc_factor_mat_solver_type": "mumps",
    }


class SwellingProblem:
    """Swelling hydrogel (paper eqs. 7, 12, 15, 16), plane strain, with or without cracks.

    The problem is composed of the bulk gel (:class:`~dolfinx_xfem.models.SwellingModel`) and,
    with a ``crack_model``, fluid-filled cracks (:class:`~dolfinx_xfem.models.CrackModel`): then
    u and μ are Heaviside-enriched (:mod:`dolfinx_xfem.xfem`), every crack carries its own
    chemical potential μ_d, and :meth:`update_cracks` moves the problem to new cracks without
    compiling anything. Without a crack model it is the plain gel on the plain mixed space.

    Args:
        mesh: a 2D dolfinx mesh (triangles), coordinates in mm.
        cell_tags: cell MeshTags; every cell's tag must be a key of ``materials``.
        materials: material of each cell tag.
        environment: bath and thermodynamic constants.
        chemical_potential_facets: boundary facets (local indices) in contact with the bath, where
            μ = :attr:`boundary_chemical_potential` (a ``Constant`` the time loop sets). May be
            empty with a crack model (cracks that drain the gel).
        displacement_constraints: components of u fixed to zero (point supports, rollers).
        crack_model: the cracks' physics, or None for a gel without cracks.
        cracks: the initial cracks (:class:`~dolfinx_xfem.xfem.Crack`); needs a crack model.
        displacement_degree: Lagrange degree of u (default 2).
        chemical_potential_degree: Lagrange degree of μ (default 1).
        quadrature_degree: quadrature degree of the nonlinear bulk forms.
        petsc_options: SNES/KSP options, added to :func:`default_petsc_options`.
        petsc_options_prefix: PETSc prefix of the solver.
        jacobian_reuse: modified Newton: keep the Jacobian and its factorisation while each
            iteration reduces the residual by at least this factor
            (:class:`~dolfinx_xfem.xfem.newton.JacobianReuse`); 0 gives full Newton. The
            tolerances are the same either way.
        fallback_linesearch: when Newton fails (a divergence reason, not a PETSc error), the
            step is tried once more from the same initial guess with this SNES line search and
            up to ``fallback_max_it`` iterations, same tolerances (:meth:`solve_step`); None
            (default): no second try. Growth runs of the bead use ``"l2"``.
        fallback_max_it: the second try's ``snes_max_it``.
    """

    def __init__(self, mesh, cell_tags, materials: Mapping[int, Material],
                 environment: Environment, chemical_potential_facets: np.ndarray,
                 displacement_constraints: Sequence[DisplacementConstraint], *,
                 crack_model: CrackModel | None = None, cracks: Sequence[xfem.Crack] = (),
                 displacement_degree: int = 2, chemical_potential_degree: int = 1,
                 quadrature_degree: int = 4, petsc_options: dict | None = None,
                 petsc_options_prefix: str = "swelling_",
                 jacobian_reuse: float = JACOBIAN_REUSE_CONTRACTION,
                 fallback_linesearch: str | None = None, fallback_max_it: int = 50):
        if mesh.topology.dim != 2 or mesh.geometry.dim != 2:
            raise ValueError("SwellingProblem needs a 2D mesh with 2D coordinates (plane strain)")
        if displacement_degree < 1 or chemical_potential_degree < 1:
            raise ValueError("displacement_degree and chemical_potential_degree must be >= 1")
        if cracks and crack_model is None:
            raise ValueError("cracks need a crack_model (dolfinx_xfem.CrackModel)")
        self.mesh = mesh
        self.environment = environment
        self.materials = dict(materials)
        self.crack_model = crack_model
        self._check_cell_tags(cell_tags)
        self._quadrature_degree = quadrature_degree
        self.crack_state_listeners: list = []
        """Called with the new enrichment after :meth:`update_cracks` (e.g. output writers)."""
        elements = [
            basix.ufl.element("Lagrange", mesh.basix_cell(), displacement_degree, shape=(2,)),
            basix.ufl.element("Lagrange", mesh.basix_cell(), chemical_potential_degree)]
        if crack_model is None:
            self.space = None
            self.W = fem.functionspace(mesh, basix.ufl.mixed_element(elements))
        else:
            self.space = xfem.create_enriched_functionspace(
                mesh, elements + [elements[CHEMICAL_POTENTIAL]],
                enriched=[DISPLACEMENT, CHEMICAL_POTENTIAL], crack_fields=[CRACK_POTENTIAL])
            """The enriched space (:mod:`dolfinx_xfem.xfem`); None without a crack model."""
            self.W = self.space.function_space
        self.w = fem.Function(self.W, name="state")
        self.w_n = fem.Function(self.W, name="previous_state")
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1.0))

        self.material_fields = self._create_material_fields(cell_tags)
        self.initial_chemical_potential = self._stress_free_chemical_potential()
        self.boundary_chemical_potential = fem.Constant(
            mesh, PETSc.ScalarType(self.initial_chemical_potential))
        self.dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": quadrature_degree})
        state, previous, test = (self._fields(f) for f in (
            self.w, self.w_n, ufl.TestFunction(self.W)))
        self.u, self.mu = state.displacement, state.chemical_potential
        self.bulk = SwellingModel(self.material_fields, environment)
        """The bulk gel's model."""
        residual = self.bulk.residual(state, previous, test, self.dt, self.dx)
        quantities = self.bulk.quantities(state, self.dx)

        self.chemical_potential_facets = np.asarray(chemical_potential_facets, dtype=np.int32)
        self._constraints = list(displacement_constraints)
        self._plain_bcs = self._create_bcs(self.chemical_potential_facets, self._constraints)
        self._petsc_options = default_petsc_options()
        self._petsc_options.update(petsc_options or {})
        self._petsc_options_prefix = petsc_options_prefix
        self.jacobian_reuse = xfem.JacobianReuse(jacobian_reuse)
        """Modified Newton's rule and its counts of the last solve (assemblies, reuses)."""
        self.fallback_linesearch = fallback_linesearch
        """Line search of the second try of a failed Newton solve (None: no second try)."""
        self.fallback_max_it = int(fallback_max_it)
        self._fluid_fraction = self.expression_at_quadrature_points(
            self.bulk.fluid_fraction(self.u), quadrature_degree)
        if crack_model is None:
            self.crack_osmotic_pressure = None  # no cracks, no crack fluid
            self.residual = residual
            self.jacobian = ufl.derivative(residual, self.w)
            self.bcs = self._plain_bcs
            self.problem = fem_petsc.NonlinearProblem(
                self.residual, self.w, bcs=self.bcs, J=self.jacobian,
                petsc_options_prefix=petsc_options_prefix, petsc_options=self._petsc_options)
            self.jacobian_reuse.install(self.problem.solver)
            self._quantity_forms = {name: fem.form(f) for name, f in quantities.items()}
        else:
            self._set_up_cracks(crack_model, list(cracks), residual, quantities, state,
                                previous, test)
        self.snes = self.problem.solver
        self.snes.setConvergenceHistory(reset=True)  # one history per solve
        _, mu_dofs = collapse(self.W.sub(CHEMICAL_POTENTIAL))
        owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        self._owned_mu_dofs = mu_dofs[mu_dofs < owned]
        self.reset()

    # -- set-up -------------------------------------------------------------------------------
    def _fields(self, function) -> GelFields:
        """The UFL fields of a Function or Argument of :attr:`W`."""
        if self.space is None:
            return GelFields(*ufl.split(function))
        return GelFields(*self.space.split(function)[0])

    def _set_up_cracks(self, model, cracks, residual, quantities, state, previous, test):
        """The crack state, the crack terms, the compiled forms and the XFEM SNES problem."""
        mesh = self.mesh
        law = model.cohesive_law
        if law is not None:
            for tag, material in self.materials.items():
                law.check(material.ultimate_strength, material.fracture_toughness,
                          f"material {tag}")
        self.cracks = cracks
        self.cut = xfem.compute_cut(mesh, cracks)
        # a crack along the boundary, or a part cut off without displacement support: refused
        xfem.check_cut(mesh, self.cut, xfem.held_points(self.space.collapsed(DISPLACEMENT)[0],
                                                        self._constraints))
        self.enrichment = xfem.Enrichment(self.space, self.cut)
        self.opening_history = xfem.InterfaceHistory(
            self.enrichment, model.quadrature_degree, name="largest_opening",
            initial=model.initial_largest_opening)
        """κ, the largest normal opening at the crack's Gauss points (eq. 14)."""
        if model.fluid.osmotic_pressure is None:
            faces = self.bulk.osmotic_pressure(state.displacement)
            self.crack_osmotic_pressure = None
            pi_d = 0.5 * (faces("+") + faces("-"))
        else:
            self.crack_osmotic_pressure = fem.Constant(
                mesh, PETSc.ScalarType(model.fluid.osmotic_pressure))
            """π_d [MPa] of a crack fluid of given osmotic pressure, a Constant: set its
            ``value`` to change it (None when the cracks hold the faces' pore fluid)."""
            pi_d = self.crack_osmotic_pressure
        self.dGamma = xfem.crack_measure(
            mesh, metadata={"quadrature_degree": model.quadrature_degree})
        """The crack measure of the crack terms."""
        crack_residual, crack_quantities, opening, updated_history = model.terms(
            state, previous, test, self.dt, mesh=mesh, material_fields=self.material_fields,
            largest_opening=self.opening_history.function,
            crack_osmotic_pressure=pi_d, dGamma=self.dGamma)
        self.residual = residual + crack_residual
        self.jacobian = ufl.derivative(self.residual, self.w)
        histories = [self.opening_history]
        compiled_F = xfem.compile_form(self.residual, self.space, histories=histories)
        compiled_J = xfem.compile_form(self.jacobian, self.space, histories=histories)
        self._compiled_quantities = {
            name: xfem.compile_form(f, self.space, histories=histories)
            for name, f in {**quantities, **crack_quantities}.items()}
        degree = model.quadrature_degree
        self._history_update = xfem.QuadratureEvaluator(
            updated_history, self.space, where="crack", quadrature_degree=degree,
            histories=histories)
        x = ufl.SpatialCoordinate(mesh)
        self._profile = xfem.QuadratureEvaluator(
            ufl.as_vector([x[0], x[1], opening, state.crack_potential("+"),
                           self.opening_history.function("+")]),
            self.space, where="crack", quadrature_degree=degree, histories=histories)
        self._piece_fluid_fraction = xfem.QuadratureEvaluator(
            self.bulk.fluid_fraction(state.displacement), self.space, where="pieces",
            quadrature_degree=self._quadrature_degree)
        self.bcs = self._crack_state_bcs()
        self.problem = xfem.NonlinearProblem(
            compiled_F, self.w, self.enrichment, J=compiled_J, bcs=self.bcs,
            petsc_options_prefix=self._petsc_options_prefix, petsc_options=self._petsc_options,
            jacobian_reuse=self.jacobian_reuse)
        self.bcs = self.problem.bcs
        self._create_quantity_forms()

    def _create_quantity_forms(self) -> None:
        """The named quantities' Forms on the current crack state (compiled once)."""
        self._quantity_forms = {name: xfem.create_form(c, self.enrichment)
                                for name, c in self._compiled_quantities.items()}

    def _check_cell_tags(self, cell_tags) -> None:
        num_owned = self.mesh.topology.index_map(2).size_local
        tagged = np.zeros(num_owned, dtype=bool)
        local = cell_tags.indices < num_owned
        tagged[cell_tags.indices[local]] = np.isin(cell_tags.values[local],
                                                   list(self.materials))
        missing = self.mesh.comm.allreduce(int(num_owned - tagged.sum()), op=MPI.SUM)
        if missing:
            present = sorted(set(self.mesh.comm.allreduce(
                sorted(set(cell_tags.values.tolist())), op=MPI.SUM)))
            raise ValueError(f"{missing} cells have no material: cell tags present {present}, "
                             f"materials given for tags {sorted(self.materials)}")

    def _create_material_fields(self, cell_tags) -> dict[str, fem.Function]:
        """Cell-wise (DG0) material parameters, for the bulk and the cracks."""
        Q = fem.functionspace(self.mesh, ("DG", 0))
        props = {
            "shear_modulus": lambda m: m.shear_modulus,
            "solid_fraction": lambda m: m.solid_fraction,
            "permeability": lambda m: m.permeability,
            "fixed_charge_density": lambda m: m.fixed_charge_density,
            "ultimate_strength": lambda m: m.ultimate_strength,
            "fracture_toughness": lambda m: m.fracture_toughness,
        }
        fields = {}
        for name, prop in props.items():
            f = fem.Function(Q, name=name)
            for tag, material in self.materials.items():
                cells = cell_tags.find(tag)
                f.x.array[Q.dofmap.list[cells].ravel()] = prop(material)
            f.x.scatter_forward()
            fields[name] = f
        return fields

    def _stress_free_chemical_potential(self) -> float:
        """μ₀ = −π(J = 1): with u = 0 and μ = μ₀ the total stress vanishes (paper §2)."""
        env = self.environment
        values = {round(-float(hydrogel.osmotic_pressure(
            1.0, m.fixed_charge_density, m.solid_fraction, env.external_concentration, env.RT)),
            14) for m in self.materials.values()}
        if len(values) != 1:
            raise ParameterError("a stress-free start needs the same osmotic pressure π(J=1) in "
                                 f"every material; got μ₀ = {sorted(values)} MPa")
        return values.pop()

    def _create_bcs(self, mu_facets, constraints) -> list:
        """μ held on the bath facets, and the displacement constraints."""
        W_u, W_mu = self.W.sub(DISPLACEMENT), self.W.sub(CHEMICAL_POTENTIAL)
        self.mesh.topology.create_connectivity(1, 2)
        mu_dofs = fem.locate_dofs_topological(W_mu, 1, np.asarray(mu_facets, dtype=np.int32))
        if (self.mesh.comm.allreduce(len(mu_dofs), op=MPI.SUM) == 0
                and self.crack_model is None):
            raise ValueError("chemical_potential_facets is empty: the gel needs a boundary in "
                             "contact with the bath")
        bcs = [fem.dirichletbc(self.boundary_chemical_potential, mu_dofs, W_mu)]
        for c in constraints:
            if c.component not in (0, 1):
                raise ValueError(f"displacement component must be 0 or 1, got {c.component}")
            self.mesh.topology.create_connectivity(c.dim, 2)
            dofs = fem.locate_dofs_topological(W_u.sub(c.component), c.dim,
                                               np.asarray(c.entities, dtype=np.int32))
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs, W_u.sub(c.component)))
        return bcs

    def _crack_state_bcs(self) -> list:
        """The plain gel's conditions and those of the cracks (not the enrichment's zeros)."""
        W = self.W
        bcs = list(self._plain_bcs)
        # The bath holds μ itself on its facets: no jump of μ there either.
        mu_jump = self.space.enriched_subspace(CHEMICAL_POTENTIAL)
        bath_jump_dofs = fem.locate_dofs_topological(W.sub(mu_jump), 1,
                                                     self.chemical_potential_facets)
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), bath_jump_dofs, W.sub(mu_jump)))
        # A constraint fixes the total displacement, so its jump too.
        u_jump = self.space.enriched_subspace(DISPLACEMENT)
        for c in self._constraints:
            dofs = fem.locate_dofs_topological(W.sub(u_jump).sub(c.component), c.dim,
                                               np.asarray(c.entities, dtype=np.int32))
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs,
                                       W.sub(u_jump).sub(c.component)))
        # A crack whose mouth meets the bath is open to it there (or along the whole crack).
        if self.crack_model.fluid.held_at_bath:
            held = self._crack_potential_dofs()
        else:
            held = self.enrichment.mouth_dofs(CRACK_POTENTIAL, self.chemical_potential_facets)
        bcs.append(fem.dirichletbc(self.boundary_chemical_potential, held,
                                   W.sub(CRACK_POTENTIAL)))
        self._held_crack_dofs = held
        return bcs

    def _crack_potential_dofs(self) -> np.ndarray:
        """The μ_d dofs on the cracks (those the enrichment does not fix to zero)."""
        inactive = np.concatenate([bc.dof_indices()[0] for bc in self.enrichment.bcs])
        _, crack_dofs = self.space.collapsed(CRACK_POTENTIAL)
        return np.setdiff1d(crack_dofs, inactive).astype(np.int32)

    # -- changing cracks ---------------------------------------------------------------------
    def update_cracks(self, cracks: Sequence[xfem.Crack],
                      new_largest_opening: float | None = None) -> None:
        """Move to new cracks (grown, nucleated): cut, enrichment, conditions, forms, matrix.

        The state is kept: u and μ are the same fields (newly enriched dofs start at 0), μ_d
        on new crack nodes takes the mean of the faces' μ there, and the cohesive history of
        unchanged segments is kept; new points start at ``new_largest_opening`` (default 0,
        a fresh cohesive crack). Nothing is compiled. Listeners in
        :attr:`crack_state_listeners` (output writers) are told of the new enrichment. Timed
        as ``~Gel: update cracks``.
        """
        if self.crack_model is None:
            raise ValueError("update_cracks needs a problem with a crack_model")
        with dolfinx.common.Timer("~Gel: update cracks"):
            self._update_cracks(cracks, new_largest_opening)

    def _update_cracks(self, cracks, new_largest_opening) -> None:
        old_dofs = self._crack_potential_dofs()
        old_x, old_values = self._dof_coordinates(old_dofs), self.w.x.array[old_dofs].copy()
        cut = xfem.compute_cut(self.mesh, list(cracks))
        # refused before the state changes (see _set_up_cracks)
        xfem.check_cut(self.mesh, cut, xfem.held_points(self.space.collapsed(DISPLACEMENT)[0],
                                                        self._constraints))
        self.cracks, self.cut = list(cracks), cut
        self.enrichment = xfem.Enrichment(self.space, self.cut)
        self.opening_history.initial = (0.0 if new_largest_opening is None
                                        else float(new_largest_opening))
        self.opening_history.update(self.enrichment)
        self.problem.update(self.enrichment, self._crack_state_bcs(),
                            crack_field_values=lambda dofs: self._new_crack_potential(
                                dofs, old_x, old_values))
        self.bcs = self.problem.bcs
        # The last accepted state moves with the current one.
        for bc in self.enrichment.bcs:
            bc.set(self.w_n.x.array)
        on_crack = self._crack_potential_dofs()
        freed = on_crack[self.w_n.x.array[on_crack] == 0.0]
        self.w_n.x.array[freed] = self.w.x.array[freed]
        self.w_n.x.scatter_forward()
        self._create_quantity_forms()
        for listener in self.crack_state_listeners:
            listener(self.enrichment)

    def _crack_potential_nodes(self, dofs: np.ndarray) -> np.ndarray:
        """The nodes of μ_d's collapsed space of μ_d dofs in the mixed space's numbering."""
        _, crack_map = self.space.collapsed(CRACK_POTENTIAL)
        position = np.full(len(self.w.x.array), -1, dtype=np.int64)
        position[crack_map] = np.arange(len(crack_map))
        return position[dofs]

    def _dof_coordinates(self, dofs: np.ndarray) -> np.ndarray:
        """Coordinates of μ_d dofs (mixed-space numbering)."""
        V_d, _ = self.space.collapsed(CRACK_POTENTIAL)
        return V_d.tabulate_dof_coordinates()[self._crack_potential_nodes(dofs), :2]

    def _new_crack_potential(self, dofs: np.ndarray, old_x: np.ndarray,
                             old_values: np.ndarray) -> np.ndarray:
        """μ_d where a crack reaches new nodes: that of the crack's nearest old node.

        μ_d has no memory (no time derivative of its own), so this is only Newton's starting
        point: continuing the channel's μ_d keeps its gradient small where the new segment
        opens (the cubic law's conductivity makes a jump there a large flux). Nodes of a new
        crack, farther than two cells from the old ones, start at the faces' mean μ.

        Args:
            dofs: the μ_d dofs the new cracks free.
            old_x: positions of the μ_d dofs on the old cracks.
            old_values: μ_d there.
        """
        values = self._faces_mean_chemical_potential(dofs)
        if len(old_x) and len(dofs):
            x = self._dof_coordinates(dofs)
            distance = np.linalg.norm(x[:, None] - old_x[None], axis=2)
            nearest = np.argmin(distance, axis=1)
            h = float(np.max(self.cut.cell_size)) if len(self.cut.cell_size) else 0.0
            near = distance[np.arange(len(dofs)), nearest] <= 2 * h
            values[near] = old_values[nearest[near]]
        return values

    def _faces_mean_chemical_potential(self, dofs: np.ndarray) -> np.ndarray:
        """⟨μ⟩ = μ̂ + (½ − H(x_i)) μ̃ at the nodes of the given μ_d dofs (the same P1 nodes)."""
        space = self.space
        V_d, crack_map = space.collapsed(CRACK_POTENTIAL)
        V_mu, std = space.collapsed(CHEMICAL_POTENTIAL)
        _, enr = space.collapsed(space.enriched_subspace(CHEMICAL_POTENTIAL))
        # the same P1 node in μ's numbering, through the cells' dof lists
        node_of = np.empty(len(crack_map), dtype=np.int64)
        node_of[V_d.dofmap.list.ravel()] = V_mu.dofmap.list.ravel()
        nodes = node_of[self._crack_potential_nodes(dofs)]
        slot = space.enriched.index(CHEMICAL_POTENTIAL)
        H = self.enrichment.node_side[slot][nodes]
        active = self.enrichment.active[slot][nodes]
        w = self.w.x.array
        return w[std[nodes]] + np.where(active, 0.5 - H, 0.0) * w[enr[nodes]]

    # -- fields derived from the state ---------------------------------------------------------
    @property
    def deformation_gradient(self):
        """F (3×3, plane strain) of the current state, a UFL expression."""
        return hydrogel.deformation_gradient(self.u)

    def osmotic_pressure(self):
        """π(J) of the current state (eq. 12), a UFL expression."""
        return self.bulk.osmotic_pressure(self.u)

    def effective_stress(self):
        """σ_e of the current state (eq. 15), a 3×3 UFL expression."""
        return self.bulk.effective_stress(self.u)

    def total_stress(self):
        """σ_tot of the current state (eq. 16), a 3×3 UFL expression."""
        return self.bulk.total_stress(self.u, self.mu)

    def expression_at_quadrature_points(self, expr, degree: int) -> fem.Expression:
        """A dolfinx Expression of ``expr`` at the quadrature points of the given degree."""
        points, _ = basix.make_quadrature(self.mesh.basix_cell(), degree)
        return fem.Expression(expr, points)

    def min_over_cells(self, expression: fem.Expression) -> float:
        """Global minimum of an Expression over the owned cells."""
        num_owned = self.mesh.topology.index_map(2).size_local
        values = expression.eval(self.mesh, np.arange(num_owned, dtype=np.int32))
        local = float(np.min(values)) if values.size else np.inf
        return self.mesh.comm.allreduce(local, op=MPI.MIN)

    def _mass_dofs_held(self) -> np.ndarray:
        """Dofs of mass-balance rows whose unknown is held: μ on the bath, μ_d where held."""
        dofs = self._plain_bcs[0].dof_indices()[0]
        if self.crack_model is None:
            return dofs
        return np.concatenate([dofs, self._held_crack_dofs])

    def step_inflow(self) -> float:
        """Fluid that entered the gel through the held boundaries in the step just solved [mm²].

        The consistent boundary flux: the residual of the mass rows at the held dofs (tested
        with η = 1 there), so that with a converged step
        ∫(J − J_n) dΩ₀ (+ the change of fluid in cracks) equals it to the solver's tolerance.
        """
        b = fem.assemble_vector(self.problem.F)
        b.scatter_reverse(dolfinx.la.InsertMode.add)
        owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        dofs = self._mass_dofs_held()
        return self.mesh.comm.allreduce(float(np.sum(b.array[dofs[dofs < owned]])), op=MPI.SUM)

    def min_fluid_fraction(self) -> float:
        """The minimum of J − n_s0 at the quadrature points, on the pieces of cut cells too."""
        num_owned = self.mesh.topology.index_map(2).size_local
        cells = np.arange(num_owned, dtype=np.int32)
        if self.crack_model is not None:
            cells = np.setdiff1d(cells, self.enrichment.xfem_cells)
        values = self._fluid_fraction.eval(self.mesh, cells)
        local = float(np.min(values)) if values.size else np.inf
        minimum = self.mesh.comm.allreduce(local, op=MPI.MIN)
        if self.crack_model is not None:
            minimum = min(minimum, self._piece_fluid_fraction.minimum(self.enrichment))
        return minimum

    def assemble_scalar(self, form) -> float:
        """Global value of a scalar UFL form (summed over ranks)."""
        return self.mesh.comm.allreduce(fem.assemble_scalar(fem.form(form)), op=MPI.SUM)

    def add_quantity(self, name: str, form: ufl.Form) -> None:
        """Register a named quantity, a rank-0 UFL form of the state (compiled once).

        With cracks its bulk integrals see the total fields on the pieces of cut cells, and it
        follows :meth:`update_cracks`; facet integrals must stay away from the cracks.
        """
        if name in self._quantity_forms:
            raise ValueError(f"quantity {name!r} exists already")
        if self.crack_model is None:
            self._quantity_forms[name] = fem.form(form)
            return
        self._compiled_quantities[name] = xfem.compile_form(form, self.space,
                                                            histories=[self.opening_history])
        self._quantity_forms[name] = xfem.create_form(self._compiled_quantities[name],
                                                      self.enrichment)

    def quantity(self, name: str) -> float:
        """Global value of a named quantity of the models (see :attr:`quantity_names`)."""
        if name not in self._quantity_forms:
            raise KeyError(f"no quantity {name!r}; the models give {self.quantity_names}")
        return self.mesh.comm.allreduce(fem.assemble_scalar(self._quantity_forms[name]),
                                        op=MPI.SUM)

    @property
    def quantity_names(self) -> list[str]:
        """Names of the quantities (:meth:`quantity`), the models' and those added.

        The bulk gives ``gel_volume``; cracks ``crack_fluid_volume``, ``opening_area``,
        ``crack_length``, ``opening`` and ``leak_off``.
        """
        return sorted(self._quantity_forms)

    def chemical_potential_values(self) -> np.ndarray:
        """A copy of the owned nodal values of μ."""
        return self.w.x.array[self._owned_mu_dofs].copy()

    def max_chemical_potential_distance(self, value: float) -> float:
        """Max abs(μ − value) over the μ nodes of the mesh (global)."""
        mu = self.w.x.array[self._owned_mu_dofs]
        local = float(np.max(np.abs(mu - value))) if mu.size else 0.0
        return self.mesh.comm.allreduce(local, op=MPI.MAX)

    # -- quantities on the cracks -------------------------------------------------------------
    def crack_fluid_volume(self) -> float:
        """∫_Γ₀ [[u]]·(J F⁻ᵀN) dΓ₀: the fluid held in the cracks [mm² per mm of thickness]."""
        return self.quantity("crack_fluid_volume")

    def crack_opening_area(self) -> float:
        """∫_Γ₀ [[u]]·N dΓ₀: the area the crack faces have opened, to first order [mm²]."""
        return self.quantity("opening_area")

    def crack_length(self) -> float:
        """∫_Γ₀ dΓ₀, the reference length of all cracks [mm]."""
        return self.quantity("crack_length")

    def mean_opening(self) -> float:
        """∫ u_n dΓ₀ / ∫ dΓ₀ over all cracks [mm] (0 without cracks)."""
        length = self.crack_length()
        return self.quantity("opening") / length if length > 0 else 0.0

    def leak_off_rate(self) -> float:
        """∫_Γ₀ (q⁺ + q⁻) dΓ₀: the fluid flowing from the gel into the cracks [mm²/s]."""
        return self.quantity("leak_off")

    def gel_fluid_volume(self) -> float:
        """∫_Ω₀ J dΩ₀, the current volume of the gel (solid and fluid) [mm²]."""
        return self.quantity("gel_volume")

    def crack_profile(self) -> dict[str, np.ndarray]:
        """Values at the Gauss points of all crack segments, crack by crack, mouth to tip.

        The points of each crack are ordered by their distance along it from its mouth (the
        end that is not a tip; the first point if both ends are tips or both are mouths),
        measured from where the crack enters the mesh.
        Gathered on every rank (collective).

        Returns:
            ``crack`` (n,) index of the crack, ``arc_length`` (n,) distance along it from the
            mouth [mm], ``points`` (n, 2) reference positions, ``opening`` u_n [mm],
            ``crack_potential`` μ_d [MPa] and ``largest_opening`` κ [mm].
        """
        values = self._profile.evaluate(self.enrichment)  # (segments, points, 5)
        num_points = values.shape[1]
        local = {
            "points": values[:, :, :2].reshape(-1, 2),
            "crack": np.repeat(self.enrichment.interface_crack, num_points).astype(float),
            "opening": values[:, :, 2].ravel(),
            "crack_potential": values[:, :, 3].ravel(),
            "largest_opening": values[:, :, 4].ravel(),
        }
        gathered = self.mesh.comm.allgather(local)
        profile = {name: np.concatenate([g[name] for g in gathered]) for name in local}
        cut = self.enrichment.cut
        arc = np.zeros(len(profile["crack"]))
        for c, crack in enumerate(cut.cracks):
            on = profile["crack"] == c
            along = crack.arc_length(profile["points"][on])
            # where the crack is in the mesh: from the ends of its segments, over all ranks
            ends = crack.arc_length(cut.segments[cut.segment_crack == c].reshape(-1, 2))
            first = self.mesh.comm.allreduce(float(ends.min(initial=np.inf)), op=MPI.MIN)
            last = self.mesh.comm.allreduce(float(ends.max(initial=-np.inf)), op=MPI.MAX)
            tips = cut.tip_points[cut.tip_crack == c]
            is_tip = [bool(len(tips)) and np.min(np.linalg.norm(tips - end, axis=1))
                      <= cut.tolerance for end in (crack.points[0], crack.points[-1])]
            # the mouth is the last point if only the first is a tip
            arc[on] = last - along if is_tip == [True, False] else along - first
        order = np.lexsort((arc, profile["crack"]))
        return {"crack": profile["crack"][order], "arc_length": arc[order],
                **{name: profile[name][order] for name in local if name != "crack"}}

    # -- time stepping -------------------------------------------------------------------------
    def reset(self) -> None:
        """Stress-free initial state: u = 0, μ = μ₀ = −π(J = 1), no fluid taken up.

        With cracks: no jumps, μ_d = μ₀ on the cracks, κ at its initial value.
        """
        self.fluid_uptake = 0.0
        """Fluid that entered through the held boundaries over the accepted steps [mm²]."""
        for f in (self.w, self.w_n):
            f.x.array[:] = 0.0
            f.sub(CHEMICAL_POTENTIAL).interpolate(
                lambda x: np.full(x.shape[1], self.initial_chemical_potential))
            if self.crack_model is not None:
                f.x.array[self._crack_potential_dofs()] = self.initial_chemical_potential
            f.x.scatter_forward()
        if self.crack_model is not None:
            self.opening_history.values[:] = self.crack_model.initial_largest_opening
            self.opening_history.sync()

    def solve_step(self, dt: float, guess: str = "accepted") -> StepResult:
        """Attempt one backward-Euler step of size ``dt`` from the last accepted state.

        The boundary chemical potential must already hold its value at the new time. The state
        is left at the Newton result; call :meth:`accept` or :meth:`reject` next.

        Args:
            dt: the step.
            guess: Newton's initial guess: "accepted", the last accepted state, or "current",
                the state as it is (e.g. the solution of the same step before the cracks grew,
                carried to the new cracks by :meth:`update_cracks`); the step itself is the
                same.
        """
        if not dt > 0:
            raise ValueError(f"time step must be positive, got {dt}")
        if guess not in ("accepted", "current"):
            raise ValueError(f"guess must be 'accepted' or 'current', got {guess!r}")
        self.dt.value = dt
        if guess == "accepted":
            self.w.x.array[:] = self.w_n.x.array
        start = self.w.x.array.copy() if self.fallback_linesearch is not None else None
        result = self._newton(dt)
        linesearch = self.snes.getLineSearch()
        first = linesearch.getType()
        if (result.reason.startswith("DIVERGED") and self.fallback_linesearch is not None
                and self.fallback_linesearch != first):
            # A second try from the same guess with another line search and more iterations:
            # the same equations and tolerances (docs/design.md, "Newton after growth").
            self.w.x.array[:] = start
            rtol, atol, stol, max_it = self.snes.getTolerances()
            linesearch.setType(self.fallback_linesearch)
            self.snes.setTolerances(max_it=max(max_it, self.fallback_max_it))
            try:
                second = self._newton(dt)
            finally:
                linesearch.setType(first)
                self.snes.setTolerances(rtol, atol, stol, max_it)
            logger.info("Newton failed (dt = %.3g s, %s line search: %s after %d its); with "
                        "the %s line search: %s after %d its", dt, first, result.reason,
                        result.iterations, self.fallback_linesearch, second.reason,
                        second.iterations)
            result = dataclasses.replace(second, iterations=result.iterations
                                         + second.iterations)
        return result

    def _newton(self, dt: float) -> StepResult:
        """One Newton solve from the current state (:meth:`solve_step`)."""
        try:
            self.problem.solve()
        except PETSc.Error as err:  # e.g. a failed factorisation: a failed step, not an escape
            logger.info("PETSc error in the step (dt = %.3g s): %s", dt, err)
            self.w.x.array[:] = self.w_n.x.array
            iterations = self.snes.getIterationNumber()
            return StepResult(False, int(iterations), f"PETSC_ERROR {err.ierr}", -np.inf,
                              np.zeros(0))
        reason = self.snes.getConvergedReason()
        iterations = self.snes.getIterationNumber()
        history = np.array(self.snes.getConvergenceHistory()[0][: iterations + 1])
        # A non-finite value may appear on some ranks only: all ranks must agree.
        finite = self.mesh.comm.allreduce(bool(np.all(np.isfinite(self.w.x.array))),
                                          op=MPI.LAND)
        converged = reason > 0 and finite
        margin = self.min_fluid_fraction() if converged else -np.inf
        return StepResult(bool(converged), int(iterations), snes_reason_name(reason),
                          float(margin), history, self.jacobian_reuse.assemblies)

    def accept(self) -> None:
        """Make the current state the last accepted one; add its inflow to the uptake.

        With cracks, the cohesive history becomes κ = max(κ, u_n) (eq. 14).
        """
        self.fluid_uptake += self.step_inflow()
        self.w_n.x.array[:] = self.w.x.array
        if self.crack_model is not None:
            self.opening_history.values[:] = self._history_update.evaluate(self.enrichment)
            self.opening_history.sync()

    def reject(self) -> None:
        """Go back to the last accepted state."""
        self.w.x.array[:] = self.w_n.x.array

    def save_state(self) -> dict:
        """A copy of everything a step changes (for :meth:`restore_state`; same crack state)."""
        state = {"w": self.w.x.array.copy(), "w_n": self.w_n.x.array.copy(),
                 "fluid_uptake": self.fluid_uptake}
        if self.crack_model is not None:
            state["largest_opening"] = self.opening_history.values.copy()
        return state

    def restore_state(self, state: dict) -> None:
        """Go back to a state of :meth:`save_state` (the cracks must not have changed since)."""
        self.w.x.array[:] = state["w"]
        self.w_n.x.array[:] = state["w_n"]
        self.fluid_uptake = state["fluid_uptake"]
        if self.crack_model is not None:
            self.opening_history.values[:] = state["largest_opening"]
            self.opening_history.sync()

    @property
    def owned_chemical_potential_dofs(self) -> np.ndarray:
        """The owned dofs of μ in :attr:`W` (the order of :meth:`chemical_potential_values`)."""
        return self._owned_mu_dofs
