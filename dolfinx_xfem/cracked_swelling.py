r"""The swelling gel with cracks that hold fluid: the enhanced local pressure (ELP) model.

:class:`CrackedSwellingProblem` is a :class:`~dolfinx_xfem.swelling.SwellingProblem` on a
Heaviside-enriched space (:mod:`dolfinx_xfem.xfem`): the displacement u and the chemical
potential μ jump across the cracks, and every crack carries its own chemical potential μ_d
(the ELP, a P1 crack field). On the cracks (../shared/MODEL.md, "Crack laws"):

* traction continuity with the crack fluid pressure p_d = μ_d + π_d and the cohesive law
  (paper eqs. 9, 14; :mod:`dolfinx_xfem.physics.crack_faces`);
* the channel mass balance with the cubic law (eqs. 10, 11;
  :mod:`dolfinx_xfem.physics.crack_flow`), with the fluid stored in the opening;
* exchange with the faces: continuity μ^± = μ_d by a penalty c = α k/h (default), or a finite
  leak-off coefficient C_L;
* μ_d = μ_ex where a crack meets the bath (its mouth); a crack that ends on a wall that is
  not in contact with the bath is sealed there.

The residual, per reference length on Γ₀ and multiplied by Δt in the mass rows like the bulk's:

.. math::
    R = R_{bulk} + \int_{\Gamma_0} [[v]]\cdot P N
        + \Delta t \sum_\pm \eta^\pm q_{out}^\pm
        + \eta_d (w - w_n) + \Delta t \frac{k_d}{\lambda_t} \partial_{s_0}\mu_d
          \partial_{s_0}\eta_d - \Delta t\, \eta_d \sum_\pm q_{out}^\pm \, d\Gamma_0,
    \qquad q_{out}^\pm = \lambda_t c (\mu^\pm - \mu_d),

so the fluid that leaves a face enters the channel and the fluid in the gel and the cracks
changes only by what crosses the boundary (tested to round-off). The cohesive history κ is
updated only by :meth:`CrackedSwellingProblem.accept`.
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.materials import check_fields
from dolfinx_xfem.physics import crack_faces, hydrogel
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.physics.crack_flow import channel_residual
from dolfinx_xfem.swelling import SwellingProblem

import dataclasses
from collections.abc import Sequence

import numpy as np
import ufl
from petsc4py import PETSc

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["CrackFluid", "CrackedSwellingProblem"]

DISPLACEMENT, CHEMICAL_POTENTIAL, CRACK_POTENTIAL = 0, 1, 2
"""Field numbers in the enriched space (the enriched copies of u and μ follow)."""


@dataclasses.dataclass(slots=True, frozen=True)
class CrackFluid:
    """The fluid in the cracks and its exchange with the faces."""

    fluid_viscosity: float = 1.0e-9
    """μ_visc of the cubic law [MPa·s]."""
    osmotic_pressure: float = 0.0
    """π_d, so that p_d = μ_d + π_d [MPa]; 0: bath fluid, no fixed charge **[choice]**."""
    leak_off: float | None = None
    """C_L [mm/(MPa·s)]: q^± = C_L (μ_d − μ^±); None: continuity μ^± = μ_d (default)."""
    continuity_penalty: float = 50.0
    """α of the continuity penalty c = α k/h (k of the face's material, h its cell size)."""
    held_at_bath: bool = False
    """Hold μ_d at the bath value along the whole crack (a crack that conducts without loss),
    instead of solving the channel."""

    def __post_init__(self):
        check_fields(self, {"fluid_viscosity": {"low": 0.0},
                            "osmotic_pressure": {},
                            "continuity_penalty": {"low": 0.0}})
        if self.leak_off is not None and not self.leak_off > 0:
            raise ValueError(f"CrackFluid.leak_off must be positive or None, got {self.leak_off}")


class CrackedSwellingProblem(SwellingProblem):
    """Swelling hydrogel with fluid-filled cohesive cracks (ELP model), plane strain.

    Args:
        mesh, cell_tags, materials, environment, chemical_potential_facets,
        displacement_constraints: as for :class:`~dolfinx_xfem.swelling.SwellingProblem`; the
            bath facets may be empty if the cracks drain the gel.
        cracks: the cracks (:class:`~dolfinx_xfem.xfem.Crack`), fixed in this problem.
        cohesive_law: the law of the crack faces, or None for faces that carry only the fluid
            pressure (no cohesion, no contact).
        crack_fluid: the crack fluid and its exchange with the faces.
        interface_quadrature_degree: Gauss degree on the crack segments (and of κ's points).
        initial_largest_opening: κ the cracks start with [mm]: 0 for fresh cohesive cracks
            (they hold up to τ_ult), or far beyond G_c/τ_ult for pre-existing cracks that carry
            no cohesion but still resist closing by contact.
        Other keywords: as for :class:`~dolfinx_xfem.swelling.SwellingProblem`.
    """

    _needs_bath = False

    def __init__(self, mesh, cell_tags, materials, environment, chemical_potential_facets,
                 displacement_constraints, *, cracks: Sequence[xfem.Crack],
                 cohesive_law: CohesiveLaw | None = None,
                 crack_fluid: CrackFluid | None = None, interface_quadrature_degree: int = 4,
                 initial_largest_opening: float = 0.0, **kwargs):
        if not cracks:
            raise ValueError("CrackedSwellingProblem needs at least one crack; use "
                             "SwellingProblem for a gel without cracks")
        self.cracks = list(cracks)
        self.cohesive_law = cohesive_law
        self.crack_fluid = crack_fluid or CrackFluid()
        self._interface_degree = interface_quadrature_degree
        if not initial_largest_opening >= 0:
            raise ValueError(f"initial_largest_opening must be >= 0, got "
                             f"{initial_largest_opening}")
        self.initial_largest_opening = float(initial_largest_opening)
        kwargs.setdefault("petsc_options_prefix", "cracked_swelling_")
        super().__init__(mesh, cell_tags, materials, environment, chemical_potential_facets,
                         displacement_constraints, **kwargs)

    # -- the enriched space and the crack state ---------------------------------------------------
    def _create_space(self, elements):
        self.space = xfem.create_enriched_functionspace(
            self.mesh, elements + [elements[CHEMICAL_POTENTIAL]],
            enriched=[DISPLACEMENT, CHEMICAL_POTENTIAL], crack_fields=[CRACK_POTENTIAL])
        self.cut = xfem.compute_cut(self.mesh, self.cracks)
        self.enrichment = xfem.Enrichment(self.space, self.cut)
        self.opening_history = xfem.InterfaceHistory(self.enrichment, self._interface_degree,
                                                     name="largest_opening",
                                                     initial=self.initial_largest_opening)
        self.crack_osmotic_pressure = fem.Constant(
            self.mesh, PETSc.ScalarType(self.crack_fluid.osmotic_pressure))
        """π_d [MPa], a Constant: set its ``value`` to change the crack fluid."""
        self.dGamma = xfem.crack_measure(
            self.mesh, metadata={"quadrature_degree": self._interface_degree})
        """The crack measure of the interface terms (degree of the cohesive history)."""
        return self.space.function_space

    def _standard_fields(self, function):
        return self.space.split(function)[0]

    def _create_bcs(self, mu_facets, constraints) -> list:
        """The plain gel's conditions, and those of the crack state (mouths, held jumps)."""
        self._constraints = list(constraints)
        plain = super()._create_bcs(mu_facets, constraints)
        self._num_plain_bcs = len(plain)
        return plain + self._crack_state_bcs() + list(self.enrichment.bcs)

    def _crack_state_bcs(self) -> list:
        """Conditions that depend on the cracks, but not the enrichment's own zero ones."""
        W = self.W
        mu_facets = self.chemical_potential_facets
        bcs = []
        # The bath holds μ itself on its facets: no jump of μ there either.
        mu_jump = self.space.enriched_subspace(CHEMICAL_POTENTIAL)
        bath_jump_dofs = fem.locate_dofs_topological(W.sub(mu_jump), 1, mu_facets)
        bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), bath_jump_dofs, W.sub(mu_jump)))
        # A constraint fixes the total displacement, so its jump too.
        u_jump = self.space.enriched_subspace(DISPLACEMENT)
        for c in self._constraints:
            dofs = fem.locate_dofs_topological(W.sub(u_jump).sub(c.component), c.dim,
                                               np.asarray(c.entities, dtype=np.int32))
            bcs.append(fem.dirichletbc(PETSc.ScalarType(0.0), dofs,
                                       W.sub(u_jump).sub(c.component)))
        if self.crack_fluid.held_at_bath:
            held = self._crack_potential_dofs()
        else:
            held = self.enrichment.mouth_dofs(CRACK_POTENTIAL, mu_facets)
        bcs.append(fem.dirichletbc(self.boundary_chemical_potential, held,
                                   W.sub(CRACK_POTENTIAL)))
        self._held_crack_dofs = held
        return bcs

    def _crack_potential_dofs(self) -> np.ndarray:
        """The μ_d dofs on the cracks (those the enrichment does not fix to zero)."""
        inactive = np.concatenate([bc.dof_indices()[0] for bc in self.enrichment.bcs])
        _, crack_dofs = self.space.collapsed(CRACK_POTENTIAL)
        return np.setdiff1d(crack_dofs, inactive).astype(np.int32)

    # -- the crack terms -----------------------------------------------------------------------
    def _crack_terms(self):
        """The crack terms of the residual (module docstring) and named crack integrands.

        Returns the momentum, face-exchange and channel terms on dΓ, and the integrands on dΓ
        of the crack quantities (fluid volume, opening, leak-off, …).
        """
        (u, mu, mu_d), _ = self.space.split(self.w)
        (u_n, _, _), _ = self.space.split(self.w_n)
        (v, eta, eta_d), _ = self.space.split(ufl.TestFunction(self.W))
        N = xfem.crack_normal(self.mesh)
        fluid = self.crack_fluid
        mu_d, eta_d = mu_d("+"), eta_d("+")  # crack fields: the same on both faces
        # F on the crack is the mean of the faces'.
        F = hydrogel.plane_strain_deformation_gradient(xfem.avg(ufl.grad(u)))
        F_n = hydrogel.plane_strain_deformation_gradient(xfem.avg(ufl.grad(u_n)))
        jump_u = xfem.jump(u)
        kappa = self.opening_history.function("+")
        traction = crack_faces.face_traction(F, N, jump_u, mu_d + self.crack_osmotic_pressure,
                                             self.cohesive_law, kappa)
        stretch = crack_faces.crack_stretch(F, N)
        if fluid.leak_off is None:
            # the parent cell's permeability and size (DG0, the same on both faces)
            coefficient = (fluid.continuity_penalty * self.material_fields["permeability"]("+")
                           / xfem.parent_cell_size(self.mesh)("+"))
        else:
            coefficient = fluid.leak_off
        out = [-crack_faces.exchange_flux(mu(side), mu_d, coefficient, stretch)
               for side in ("+", "-")]
        dt, dGamma = self.dt, self.dGamma
        momentum = ufl.dot(traction, xfem.jump(v)) * dGamma
        exchange = dt * sum(eta(side) * q for side, q in zip("+-", out, strict=True)) * dGamma
        opening = crack_faces.normal_opening(jump_u, F, N)
        stored = crack_faces.stored_fluid(jump_u, F, N)
        channel = channel_residual(stored, crack_faces.stored_fluid(xfem.jump(u_n), F_n, N),
                                   opening, mu_d, eta_d, N, dt, fluid.fluid_viscosity, dGamma,
                                   stretch=stretch, leak_off=-sum(out))
        quantities = {"crack_fluid_volume": stored, "opening_area": ufl.dot(jump_u, N),
                      "crack_length": fem.Constant(self.mesh, 1.0), "opening": opening,
                      "leak_off": sum(out)}
        return momentum + exchange + channel, quantities

    def _create_solver(self) -> None:
        """Compile the forms once, and a SNES problem with the pruned Jacobian matrix."""
        crack_residual, quantities = self._crack_terms()
        self.crack_residual = crack_residual
        self.residual = self.residual + crack_residual
        self.jacobian = ufl.derivative(self.residual, self.w)
        histories = [self.opening_history]
        compiled_F = xfem.compile_form(self.residual, self.space, histories=histories)
        compiled_J = xfem.compile_form(self.jacobian, self.space, histories=histories)
        u = self._standard_fields(self.w)[DISPLACEMENT]
        self._quantities = {name: xfem.compile_form(expr * self.dGamma, self.space,
                                                    histories=histories)
                            for name, expr in quantities.items()}
        self._quantities["gel_volume"] = xfem.compile_form(
            ufl.det(hydrogel.deformation_gradient(u)) * self.dx, self.space)
        enrichment_bcs = {id(bc) for bc in self.enrichment.bcs}
        self.problem = xfem.NonlinearProblem(
            compiled_F, self.w, self.enrichment, J=compiled_J,
            bcs=[bc for bc in self.bcs if id(bc) not in enrichment_bcs],
            petsc_options_prefix=self._petsc_options_prefix, petsc_options=self._petsc_options)
        self.snes = self.problem.solver
        self.snes.setConvergenceHistory(reset=True)  # one history per solve
        self._create_quantity_forms()

    def _create_quantity_forms(self) -> None:
        self._quantity_forms = {name: xfem.create_form(compiled, self.enrichment)
                                for name, compiled in self._quantities.items()}

    def update_cracks(self, cracks: Sequence[xfem.Crack],
                      new_largest_opening: float | None = None) -> None:
        """Move to new cracks (grown, nucleated): cut, enrichment, conditions, forms, matrix.

        The state is kept: u and μ are the same fields (newly enriched dofs start at 0), μ_d
        on crack nodes that are new takes the mean of the faces' μ there, and the cohesive
        history of unchanged segments is kept; new points start at ``new_largest_opening``
        (default: 0, a fresh cohesive crack). Nothing is compiled.
        """
        if not cracks:
            raise ValueError("update_cracks needs at least one crack")
        self.cracks = list(cracks)
        self.cut = xfem.compute_cut(self.mesh, self.cracks)
        self.enrichment = xfem.Enrichment(self.space, self.cut)
        self.opening_history.initial = 0.0 if new_largest_opening is None else float(
            new_largest_opening)
        self.opening_history.update(self.enrichment)
        crack_bcs = self._crack_state_bcs()
        self.bcs = self.bcs[:self._num_plain_bcs] + crack_bcs + list(self.enrichment.bcs)
        self.problem.update(self.enrichment, self.bcs[:self._num_plain_bcs] + crack_bcs,
                            crack_field_values=self._faces_mean_chemical_potential)
        # the last accepted state moves with the current one
        for bc in self.enrichment.bcs:
            bc.set(self.w_n.x.array)
        on_crack = self._crack_potential_dofs()
        self.w_n.x.array[on_crack] = np.where(self.w_n.x.array[on_crack] == 0.0,
                                              self.w.x.array[on_crack],
                                              self.w_n.x.array[on_crack])
        self.w_n.x.scatter_forward()
        self._create_quantity_forms()

    def _faces_mean_chemical_potential(self, dofs: np.ndarray) -> np.ndarray:
        """⟨μ⟩ = μ̂ + (½ − H(x_i)) μ̃ at the nodes of the given μ_d dofs (same P1 nodes)."""
        space = self.space
        V, crack_map = space.collapsed(CRACK_POTENTIAL)
        _, std = space.collapsed(CHEMICAL_POTENTIAL)
        _, enr = space.collapsed(space.enriched_subspace(CHEMICAL_POTENTIAL))
        position = np.full(len(self.w.x.array), -1, dtype=np.int64)
        position[crack_map] = np.arange(len(crack_map))
        nodes = position[dofs]
        slot = space.enriched.index(CHEMICAL_POTENTIAL)
        H = self.enrichment._node_side[slot][nodes]
        active = self.enrichment.active[slot][nodes]
        w = self.w.x.array
        return w[std[nodes]] + np.where(active, 0.5 - H, 0.0) * w[enr[nodes]]

    # -- state -----------------------------------------------------------------------------------
    def reset(self) -> None:
        """Stress-free start (u = 0, μ = μ₀), no jumps, μ_d = μ₀ on the cracks, κ initial."""
        super().reset()
        on_crack = self._crack_potential_dofs()
        for f in (self.w, self.w_n):
            f.x.array[on_crack] = self.initial_chemical_potential
            f.x.scatter_forward()
        self.opening_history.values[:] = self.initial_largest_opening
        self.opening_history.sync()

    def accept(self) -> None:
        """Accept the step and update the cohesive history κ = max(κ, u_n) (eq. 14)."""
        super().accept()
        self.opening_history.values[:] = np.maximum(self.opening_history.values,
                                                    self.normal_opening_at_points())
        self.opening_history.sync()

    def normal_opening_at_points(self) -> np.ndarray:
        """(segments, points) u_n = [[u]]·n at the Gauss points of the owned crack segments."""
        h = self.opening_history
        jump = h.evaluate_jump(self.w, DISPLACEMENT)
        grad = h.evaluate_average_gradient(self.w, DISPLACEMENT)
        F = np.eye(2) + grad
        m = np.einsum("spji,sj->spi", np.linalg.inv(F), h.normals())  # F⁻ᵀN
        n = m / np.linalg.norm(m, axis=2)[:, :, None]
        return np.einsum("spi,spi->sp", jump, n)

    def _mass_dofs_held(self) -> np.ndarray:
        """μ on the bath facets and μ_d where it is held (mouths, or the whole crack)."""
        return np.concatenate([super()._mass_dofs_held(), self._held_crack_dofs])

    def crack_profile(self) -> dict[str, np.ndarray]:
        """Values at the Gauss points of all crack segments (gathered on every rank).

        Returns:
            ``points`` (n, 2) reference positions, ``crack`` (n,) index of the crack,
            ``opening`` u_n [mm], ``crack_potential`` μ_d [MPa] and ``largest_opening`` κ [mm].
        """
        h = self.opening_history
        cut = self.enrichment.cut
        owned = cut.segment_cell < self.mesh.topology.index_map(2).size_local
        local = {
            "points": h.quadrature_points().reshape(-1, 2),
            "crack": np.repeat(cut.segment_crack[owned], len(h.points)).astype(float),
            "opening": self.normal_opening_at_points().ravel(),
            "crack_potential": h.evaluate(self.w, CRACK_POTENTIAL)[:, :, 0].ravel(),
            "largest_opening": h.values.ravel(),
        }
        gathered = self.mesh.comm.allgather(local)
        return {name: np.concatenate([g[name] for g in gathered]) for name in local}

    def min_fluid_fraction(self) -> float:
        """The minimum of J − n_s0 at the quadrature points of the cells away from the cracks.

        The cut cells are not checked (the Expression sees the standard fields only there).
        """
        num_owned = self.mesh.topology.index_map(2).size_local
        plain = np.setdiff1d(np.arange(num_owned, dtype=np.int32), self.enrichment.xfem_cells)
        values = self._fluid_fraction.eval(self.mesh, plain)
        local = float(np.min(values)) if values.size else np.inf
        return self.mesh.comm.allreduce(local, op=MPI.MIN)

    # -- quantities on the cracks -----------------------------------------------------------------
    def _assemble(self, name: str) -> float:
        """Global value of one of the named crack quantities."""
        return self.mesh.comm.allreduce(fem.assemble_scalar(self._quantity_forms[name]),
                                        op=MPI.SUM)

    def crack_fluid_volume(self) -> float:
        """∫_Γ₀ [[u]]·(J F⁻ᵀN) dΓ₀: the fluid held in the cracks [mm² per mm of thickness]."""
        return self._assemble("crack_fluid_volume")

    def crack_opening_area(self) -> float:
        """∫_Γ₀ [[u]]·N dΓ₀: the area the crack faces have opened, to first order [mm²]."""
        return self._assemble("opening_area")

    def crack_length(self) -> float:
        """∫_Γ₀ dΓ₀, the reference length of all cracks [mm]."""
        return self._assemble("crack_length")

    def mean_opening(self) -> float:
        """∫ u_n dΓ₀ / ∫ dΓ₀ over all cracks [mm]."""
        return self._assemble("opening") / self.crack_length()

    def leak_off_rate(self) -> float:
        """∫_Γ₀ (q⁺ + q⁻) dΓ₀: the fluid flowing from the gel into the cracks [mm²/s]."""
        return self._assemble("leak_off")

    def gel_fluid_volume(self) -> float:
        """∫_Ω₀ J dΩ₀, the current volume of the gel (solid and fluid) [mm²]."""
        return self._assemble("gel_volume")
