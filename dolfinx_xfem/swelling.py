"""The swelling gel as a dolfinx problem: mixed space, material fields, boundary conditions, SNES.

:class:`SwellingProblem` owns the unknowns w = (u, μ) (P2 displacement, P1 chemical potential by
default), the state w_n of the last accepted step, and a SNES Newton solver with MUMPS. One call
of :meth:`SwellingProblem.solve_step` attempts one backward-Euler step; the caller accepts or
rejects it (see :mod:`dolfinx_xfem.time_stepping`).
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import collapse, import_dolfinx
from dolfinx_xfem.materials import Environment, Material, ParameterError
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

    @property
    def accepted(self) -> bool:
        """Newton converged and no point lost all its fluid (J > n_s0 everywhere)."""
        return self.converged and self.min_fluid_fraction > 0.0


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
    """Swelling hydrogel: momentum and mass balance (paper eqs. 7, 15, 16, 12), plane strain.

    Args:
        mesh: a 2D dolfinx mesh (triangles), coordinates in mm.
        cell_tags: cell MeshTags; every cell's tag must be a key of ``materials``.
        materials: material of each cell tag.
        environment: bath and thermodynamic constants.
        chemical_potential_facets: boundary facets (local indices) in contact with the bath, where
            μ = :attr:`boundary_chemical_potential` (a ``Constant`` the time loop sets).
        displacement_constraints: components of u fixed to zero (point supports, rollers).
        displacement_degree: Lagrange degree of u (default 2).
        chemical_potential_degree: Lagrange degree of μ (default 1).
        quadrature_degree: quadrature degree of the nonlinear forms.
        petsc_options: SNES/KSP options, added to :func:`default_petsc_options`.
        petsc_options_prefix: PETSc prefix of the solver.
    """

    _needs_bath = True
    """A gel without cracks needs a boundary in contact with the bath."""

    def __init__(self, mesh, cell_tags, materials: Mapping[int, Material],
                 environment: Environment, chemical_potential_facets: np.ndarray,
                 displacement_constraints: Sequence[DisplacementConstraint], *,
                 displacement_degree: int = 2, chemical_potential_degree: int = 1,
                 quadrature_degree: int = 4, petsc_options: dict | None = None,
                 petsc_options_prefix: str = "swelling_"):
        if mesh.topology.dim != 2 or mesh.geometry.dim != 2:
            raise ValueError("SwellingProblem needs a 2D mesh with 2D coordinates (plane strain)")
        if displacement_degree < 1 or chemical_potential_degree < 1:
            raise ValueError("displacement_degree and chemical_potential_degree must be >= 1")
        self.mesh = mesh
        self.environment = environment
        self.materials = dict(materials)
        self._check_cell_tags(cell_tags)

        self.W = self._create_space([
            basix.ufl.element("Lagrange", mesh.basix_cell(), displacement_degree, shape=(2,)),
            basix.ufl.element("Lagrange", mesh.basix_cell(), chemical_potential_degree),
        ])
        self.w = fem.Function(self.W, name="state")
        self.w_n = fem.Function(self.W, name="previous_state")
        self.dt = fem.Constant(mesh, PETSc.ScalarType(1.0))

        self.material_fields = self._create_material_fields(cell_tags)
        mf = self.material_fields
        self.initial_chemical_potential = self._stress_free_chemical_potential()
        self.boundary_chemical_potential = fem.Constant(
            mesh, PETSc.ScalarType(self.initial_chemical_potential))

        self.dx = ufl.Measure("dx", domain=mesh, metadata={"quadrature_degree": quadrature_degree})
        u, mu = self._standard_fields(self.w)[:2]
        u_n = self._standard_fields(self.w_n)[0]
        v, eta = self._standard_fields(ufl.TestFunction(self.W))[:2]
        self.u, self.mu = u, mu
        RT = environment.RT  # noqa: N806
        c_ex = environment.external_concentration
        self._law_args = {"shear_modulus": mf["shear_modulus"],
                          "solid_fraction": mf["solid_fraction"],
                          "permeability": mf["permeability"],
                          "charge_density": mf["fixed_charge_density"],
                          "external_concentration": c_ex, "RT": RT}
        self.residual = hydrogel.swelling_residual(u, mu, u_n, v, eta, self.dt, dx=self.dx,
                                                   **self._law_args)
        self.jacobian = ufl.derivative(self.residual, self.w)

        self.chemical_potential_facets = np.asarray(chemical_potential_facets, dtype=np.int32)
        self.bcs = self._create_bcs(chemical_potential_facets, displacement_constraints)
        self._petsc_options = default_petsc_options()
        self._petsc_options.update(petsc_options or {})
        self._petsc_options_prefix = petsc_options_prefix
        self._create_solver()

        self._fluid_fraction = self.expression_at_quadrature_points(
            ufl.det(self.deformation_gradient) - mf["solid_fraction"], quadrature_degree)
        _, mu_dofs = collapse(self.W.sub(1))
        owned = self.W.dofmap.index_map.size_local * self.W.dofmap.index_map_bs
        self._owned_mu_dofs = mu_dofs[mu_dofs < owned]
        self.reset()

    # -- set-up helpers (a cracked problem overrides the first three) -------------------------
    def _create_space(self, elements) -> fem.FunctionSpace:
        """The mixed space of the fields (u, μ)."""
        return fem.functionspace(self.mesh, basix.ufl.mixed_element(elements))

    def _standard_fields(self, function) -> tuple:
        """The UFL fields (u, μ, …) of a Function or Argument of :attr:`W`."""
        return ufl.split(function)

    def _solver_forms(self) -> tuple:
        """Residual and Jacobian handed to SNES (UFL forms, or compiled Forms)."""
        return self.residual, self.jacobian

    def _create_solver(self) -> None:
        residual, jacobian = self._solver_forms()
        self.problem = fem_petsc.NonlinearProblem(
            residual, self.w, bcs=self.bcs, J=jacobian,
            petsc_options_prefix=self._petsc_options_prefix, petsc_options=self._petsc_options)
        self.snes = self.problem.solver
        self.snes.setConvergenceHistory(reset=True)  # one history per solve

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
        W_u, W_mu = self.W.sub(0), self.W.sub(1)
        self.mesh.topology.create_connectivity(1, 2)
        mu_dofs = fem.locate_dofs_topological(W_mu, 1, np.asarray(mu_facets, dtype=np.int32))
        if self.mesh.comm.allreduce(len(mu_dofs), op=MPI.SUM) == 0 and self._needs_bath:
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

    # -- fields derived from the state ---------------------------------------------------------
    @property
    def deformation_gradient(self):
        """F (3×3, plane strain) of the current state, a UFL expression."""
        return hydrogel.deformation_gradient(self.u)

    def osmotic_pressure(self):
        """π(J) of the current state (eq. 12), a UFL expression."""
        a = self._law_args
        return hydrogel.osmotic_pressure(ufl.det(self.deformation_gradient), a["charge_density"],
                                         a["solid_fraction"], a["external_concentration"], a["RT"])

    def effective_stress(self):
        """σ_e of the current state (eq. 15), a 3×3 UFL expression."""
        a = self._law_args
        return hydrogel.effective_stress(self.deformation_gradient, a["shear_modulus"],
                                         a["solid_fraction"])

    def total_stress(self):
        """σ_tot of the current state (eq. 16), a 3×3 UFL expression."""
        return hydrogel.total_stress(self.effective_stress(), self.mu, self.osmotic_pressure())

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
        """Dofs of mass-balance rows whose unknown is held (μ on the bath facets)."""
        return self.bcs[0].dof_indices()[0]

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
        """The minimum over quadrature points of J − n_s0 in the current state."""
        return self.min_over_cells(self._fluid_fraction)

    def assemble_scalar(self, form) -> float:
        """Global value of a scalar UFL form (summed over ranks)."""
        return self.mesh.comm.allreduce(fem.assemble_scalar(fem.form(form)), op=MPI.SUM)

    def chemical_potential_values(self) -> np.ndarray:
        """A copy of the owned nodal values of μ."""
        return self.w.x.array[self._owned_mu_dofs].copy()

    def max_chemical_potential_distance(self, value: float) -> float:
        """Max |μ − value| over the μ nodes of the mesh (global)."""
        mu = self.w.x.array[self._owned_mu_dofs]
        local = float(np.max(np.abs(mu - value))) if mu.size else 0.0
        return self.mesh.comm.allreduce(local, op=MPI.MAX)

    # -- time stepping -------------------------------------------------------------------------
    def reset(self) -> None:
        """Stress-free initial state: u = 0, μ = μ₀ = −π(J = 1), no fluid taken up."""
        self.fluid_uptake = 0.0
        """Fluid that entered through the held boundaries over the accepted steps [mm²]."""
        for f in (self.w, self.w_n):
            f.x.array[:] = 0.0
            f.sub(1).interpolate(lambda x: np.full(x.shape[1], self.initial_chemical_potential))
            f.x.scatter_forward()

    def solve_step(self, dt: float) -> StepResult:
        """Attempt one backward-Euler step of size ``dt`` from the last accepted state.

        The boundary chemical potential must already hold its value at the new time. The state
        is left at the Newton result; call :meth:`accept` or :meth:`reject` next.
        """
        if not dt > 0:
            raise ValueError(f"time step must be positive, got {dt}")
        self.dt.value = dt
        self.w.x.array[:] = self.w_n.x.array
        self.problem.solve()
        reason = self.snes.getConvergedReason()
        iterations = self.snes.getIterationNumber()
        history = np.array(self.snes.getConvergenceHistory()[0][: iterations + 1])
        converged = reason > 0 and np.all(np.isfinite(self.w.x.array))
        margin = self.min_fluid_fraction() if converged else -np.inf
        return StepResult(bool(converged), int(iterations), snes_reason_name(reason),
                          float(margin), history)

    def accept(self) -> None:
        """Make the current state the last accepted one; add its inflow to the uptake."""
        self.fluid_uptake += self.step_inflow()
        self.w_n.x.array[:] = self.w.x.array

    def reject(self) -> None:
        """Go back to the last accepted state."""
        self.w.x.array[:] = self.w_n.x.array
