r"""The gel's physics as models that a problem sums: the bulk gel and its fluid-filled cracks.

A :class:`~dolfinx_xfem.swelling.SwellingProblem` is composed of a :class:`SwellingModel` (the
bulk: paper eqs. 7, 12, 15, 16) and, optionally, a :class:`CrackModel` (the cohesive faces and
the fluid in the cracks, the enhanced local pressure model: eqs. 9, 10, 11, 14). Each model
gives UFL residual terms and named quantities (integrands); the problem sums the terms into one
form, compiles it once, and evaluates the quantities after every step. The laws themselves are
plain UFL functions in :mod:`dolfinx_xfem.physics`.

On the cracks (``docs/model.md``, "Crack laws"), per reference length on Γ₀, multiplied by Δt
in the mass rows like the bulk's:

.. math::
    R_\Gamma = \int_{\Gamma_0} [[v]]\cdot P N
        + \Delta t \sum_\pm \eta^\pm q_{out}^\pm
        + \eta_d (w - w_n) + \Delta t \frac{k_d}{\lambda_t} \partial_{s_0}\mu_d
          \partial_{s_0}\eta_d - \Delta t\, \eta_d \sum_\pm q_{out}^\pm
        + \Delta t\, c\, h^2\, \partial_N \mu_d\, \partial_N \eta_d \, d\Gamma_0,
    \qquad q_{out}^\pm = \lambda_t c (\mu^\pm - \mu_d),

with the traction of eq. 9 (crack fluid pressure p_d = μ_d + π_d and the cohesive law of the
cell's material), the channel's cubic law (eqs. 10, 11) with the fluid stored in the opening w,
and the exchange with the faces: continuity μ^± = μ_d by a penalty c = α k/h (default) or a
finite leak-off coefficient C_L. The fluid that leaves a face enters the channel, so the fluid
in the gel and the cracks changes only by what crosses the boundary.

μ_d is a P1 field of the cells that hold the crack, but only its trace on Γ₀ enters the laws:
a strip of n cut cells has n + 2 nodes and the crack n + 1 crossings of their edges, so one
nodal mode (more where the crack runs through vertices or along an edge) vanishes on the crack
and no equation controls it. A crack with a mouth has it held there; an interior crack would
leave the Jacobian singular. The last term, the normal-gradient stabilisation of trace finite
elements (Burman, Hansbo, Larson & Massing 2018), controls it: it vanishes for every μ_d that
is linear along the crack and constant across it, and for η_d = 1 (so the fluid balance is
kept), and it scales like the exchange term (h the parent cell's size) **[choice]**.
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem.materials import check_fields
from dolfinx_xfem.physics import crack_faces, hydrogel
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.physics.crack_flow import channel_residual

import dataclasses
import math

import ufl

__all__ = ["CrackFluid", "CrackModel", "GelFields", "SwellingModel"]


@dataclasses.dataclass(frozen=True)
class GelFields:
    """The gel's fields as UFL expressions (of the state, the last state, or the test functions).

    On an enriched space these are the standard fields, which the XFEM forms see as the total
    fields on each piece (and, restricted, on each face of a crack).
    """

    displacement: object
    chemical_potential: object
    crack_potential: object = None
    """μ_d, a field on the cracks only (None without a crack model)."""


class SwellingModel:
    """The bulk gel: momentum and mass balance with Neo-Hookean skeleton and Donnan pressure.

    Args:
        material_fields: cell-wise (DG0) Functions ``shear_modulus``, ``solid_fraction``,
            ``permeability``, ``fixed_charge_density``.
        environment: the bath and the constants of eq. 12.
    """

    def __init__(self, material_fields: dict, environment):
        self.material_fields, self.environment = material_fields, environment

    def osmotic_pressure(self, u):
        """π(J) (eq. 12), a UFL expression."""
        m = self.material_fields
        J = ufl.det(hydrogel.deformation_gradient(u))
        return hydrogel.osmotic_pressure(J, m["fixed_charge_density"], m["solid_fraction"],
                                         self.environment.external_concentration,
                                         self.environment.RT)

    def effective_stress(self, u):
        """σ_e (eq. 15), a 3×3 UFL expression."""
        m = self.material_fields
        return hydrogel.effective_stress(hydrogel.deformation_gradient(u), m["shear_modulus"],
                                         m["solid_fraction"])

    def total_stress(self, u, mu):
        """σ_tot (eq. 16), a 3×3 UFL expression."""
        return hydrogel.total_stress(self.effective_stress(u), mu, self.osmotic_pressure(u))

    def fluid_fraction(self, u):
        """J − n_s0, the fluid left per reference volume; the law needs it positive."""
        return ufl.det(hydrogel.deformation_gradient(u)) - self.material_fields["solid_fraction"]

    def residual(self, state: GelFields, previous: GelFields, test: GelFields, dt, dx):
        """The bulk residual (backward Euler, the mass balance × Δt)."""
        m = self.material_fields
        return hydrogel.swelling_residual(
            state.displacement, state.chemical_potential, previous.displacement,
            test.displacement, test.chemical_potential, dt, dx=dx,
            shear_modulus=m["shear_modulus"], solid_fraction=m["solid_fraction"],
            permeability=m["permeability"], charge_density=m["fixed_charge_density"],
            external_concentration=self.environment.external_concentration,
            RT=self.environment.RT)

    def quantities(self, state: GelFields, dx) -> dict:
        """Named quantities (rank-0 forms): ``gel_volume`` ∫_Ω₀ J dΩ₀ [mm²]."""
        return {"gel_volume": ufl.det(hydrogel.deformation_gradient(state.displacement)) * dx}


@dataclasses.dataclass(slots=True, frozen=True)
class CrackFluid:
    """The fluid in the cracks and its exchange with the faces."""

    fluid_viscosity: float = 1.0e-9
    """μ_visc of the cubic law [MPa·s]."""
    osmotic_pressure: float | None = None
    """π_d, so that p_d = μ_d + π_d [MPa]. None (default **[choice]**): the faces' own,
    ½(π(J⁺) + π(J⁻)) — a crack is born holding the gel's pore fluid, so the faces' skeleton
    carries t_d = σ_e·n and a fresh segment opens when σ_e·n reaches τ_ult; a number: a fluid
    of that osmotic pressure (0: bath fluid without fixed charge)."""
    leak_off: float | None = None
    """C_L [mm/(MPa·s)]: q^± = C_L (μ_d − μ^±); None: continuity μ^± = μ_d (default)."""
    continuity_penalty: float = 50.0
    """α of the continuity penalty c = α k/h (k of the face's material, h its cell size)."""
    held_at_bath: bool = False
    """Hold μ_d at the bath value along the whole crack (a crack that conducts without loss),
    instead of solving the channel."""

    def __post_init__(self):
        check_fields(self, {"fluid_viscosity": {"low": 0.0},
                            "continuity_penalty": {"low": 0.0}})
        if self.osmotic_pressure is not None and not math.isfinite(self.osmotic_pressure):
            raise ValueError(f"CrackFluid.osmotic_pressure must be finite or None, got "
                             f"{self.osmotic_pressure}")
        if self.leak_off is not None and not self.leak_off > 0:
            raise ValueError(f"CrackFluid.leak_off must be positive or None, got {self.leak_off}")


@dataclasses.dataclass(frozen=True)
class CrackModel:
    """Fluid-filled cracks (ELP): cohesive faces, the crack channel, exchange with the faces.

    The cohesive strength τ_ult and toughness G_c are those of the material of the cell that
    holds each crack segment (:class:`~dolfinx_xfem.materials.Material`).
    """

    cohesive_law: CohesiveLaw | None = None
    """The faces' cohesive law, or None for faces that carry only the fluid pressure."""
    fluid: CrackFluid = CrackFluid()
    """The crack fluid and its exchange with the faces."""
    quadrature_degree: int = 4
    """Gauss degree on the crack segments (and of the cohesive history's points)."""
    initial_largest_opening: float = 0.0
    """κ the cracks start with [mm]: 0 for fresh cohesive cracks (they hold up to τ_ult), or
    far beyond G_c/τ_ult for pre-existing cracks that carry no cohesion but resist closing."""

    def __post_init__(self):
        if not self.initial_largest_opening >= 0:
            raise ValueError(f"initial_largest_opening must be >= 0, got "
                             f"{self.initial_largest_opening}")
        if not (isinstance(self.quadrature_degree, int) and self.quadrature_degree >= 1):
            raise ValueError(f"CrackModel.quadrature_degree must be an integer >= 1, got "
                             f"{self.quadrature_degree}")

    def terms(self, state: GelFields, previous: GelFields, test: GelFields, dt, *, mesh,
              material_fields: dict, largest_opening, crack_osmotic_pressure, dGamma):
        """The crack residual, the named quantities and the updated cohesive history.

        Args:
            state: the fields now.
            previous: the fields at the last accepted step.
            test: the test functions.
            dt: the time step.
            mesh: the mesh.
            material_fields: cell-wise material Functions (``permeability``,
                ``ultimate_strength``, ``fracture_toughness``).
            largest_opening: κ, the history Function (read on the cracks).
            crack_osmotic_pressure: π_d on the crack, a UFL expression (a Constant, or the
                faces' mean osmotic pressure).
            dGamma: the crack measure.

        Returns:
            ``(residual, quantities, opening, updated_history)``: the crack terms on dΓ, the
            named quantities (rank-0 forms on dΓ), the normal opening u_n on the crack and the
            UFL expression of κ after a converged step, max(κ, u_n).
        """
        u, mu, mu_d = state.displacement, state.chemical_potential, state.crack_potential
        v, eta, eta_d = test.displacement, test.chemical_potential, test.crack_potential
        N = xfem.crack_normal(mesh)
        fluid = self.fluid
        mu_d, eta_d = mu_d("+"), eta_d("+")  # crack fields: the same on both faces
        # F on the crack is the mean of the faces'.
        F = hydrogel.plane_strain_deformation_gradient(xfem.avg(ufl.grad(u)))
        F_n = hydrogel.plane_strain_deformation_gradient(
            xfem.avg(ufl.grad(previous.displacement)))
        jump_u = xfem.jump(u)
        kappa = largest_opening("+")
        strength = material_fields["ultimate_strength"]("+")
        toughness = material_fields["fracture_toughness"]("+")
        traction = crack_faces.face_traction(F, N, jump_u, mu_d + crack_osmotic_pressure,
                                             self.cohesive_law, kappa, strength, toughness)
        if self.cohesive_law is not None and self.cohesive_law.viscosity > 0:
            traction += self.cohesive_law.viscous_traction(
                jump_u, xfem.jump(previous.displacement), dt)
        stretch = crack_faces.crack_stretch(F, N)
        h = xfem.parent_cell_size(mesh)("+")  # DG0, the same on both faces
        if fluid.leak_off is None:
            # the parent cell's permeability and size
            coefficient = fluid.continuity_penalty * material_fields["permeability"]("+") / h
        else:
            coefficient = fluid.leak_off
        out = [-crack_faces.exchange_flux(mu(side), mu_d, coefficient, stretch)
               for side in ("+", "-")]
        momentum = ufl.dot(traction, xfem.jump(v)) * dGamma
        exchange = dt * sum(eta(side) * q for side, q in zip("+-", out, strict=True)) * dGamma
        opening = crack_faces.normal_opening(jump_u, F, N)
        stored = crack_faces.stored_fluid(jump_u, F, N)
        channel = channel_residual(
            stored, crack_faces.stored_fluid(xfem.jump(previous.displacement), F_n, N),
            opening, mu_d, eta_d, N, dt, fluid.fluid_viscosity, dGamma, stretch=stretch,
            leak_off=-sum(out))
        # μ_d's nodal modes that vanish on the crack (module docstring)
        stabilisation = (dt * coefficient * h**2 * ufl.dot(ufl.grad(mu_d), N)
                         * ufl.dot(ufl.grad(eta_d), N) * dGamma)
        quantities = {
            "crack_fluid_volume": stored * dGamma,
            "opening_area": ufl.dot(jump_u, N) * dGamma,
            "crack_length": ufl.as_ufl(1.0) * dGamma,
            "opening": opening * dGamma,
            "leak_off": sum(out) * dGamma,
        }
        law = self.cohesive_law or CohesiveLaw()
        return (momentum + exchange + channel + stabilisation, quantities, opening,
                law.updated_history(opening, kappa))
