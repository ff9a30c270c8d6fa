r"""The cohesive law of the crack faces (paper eq. 14), in UFL.

Extrinsic exponential softening in the normal direction, with the largest normal opening so far
κ as history:

.. math:: t_n = \tau_{ult} \exp\left(-\frac{(\kappa^* - \kappa_0)\,\tau_{ult}}{G_c'}\right)
          \frac{u_n}{\kappa^*}, \qquad \kappa^* = \max(\kappa, u_n, \kappa_0),
          \qquad G_c' = G_c - \tfrac12 \tau_{ult} \kappa_0 .

On loading (u_n = κ* ≥ κ₀) this is eq. 14, shifted by κ₀; unloading and reloading follow the
secant to the origin **[choice]**. κ₀ (``initial_opening``) makes the law start finite: a
freshly inserted crack is stiff (τ_ult/κ₀) rather than rigid, up to the opening κ₀ where it
transmits τ_ult; G_c' is chosen so that ∫₀^∞ t_n du_n = G_c exactly. Closing (u_n < 0) is
resisted by a penalty (``contact_stiffness`` k_c) **[choice]** that sets in smoothly over the
first ``contact_smoothing`` δ_c of interpenetration, t_n = −k_c u_n²/(2δ_c) for −δ_c ≤ u_n < 0
and k_c (u_n + δ_c/2) beyond: the traction is continuous at contact, and so is its slope where
no cohesion is left, which keeps Newton from cycling between open and closed points of such a
crack (a fresh crack's slope still jumps there, from 0 to τ_ult/κ₀). Shear is resisted by
t_s = d_s exp(−(κ* − κ₀) τ_ult / G_c') u_s (Wells & Sluys) **[choice]**. An optional viscous
term η d[[u]]/dt regularises unstable growth (:meth:`CohesiveLaw.viscous_traction`).

The strength τ_ult and the toughness G_c are the material's
(:class:`~dolfinx_xfem.materials.Material`): every method takes them as arguments, floats or
UFL expressions such as cell-wise fields, so that each crack segment carries the law of the
material that holds it. The law's own parameters are numerical.
"""

from dolfinx_xfem.materials import ParameterError, check_fields

import dataclasses

import ufl

__all__ = ["CohesiveLaw"]


@dataclasses.dataclass(slots=True, frozen=True)
class CohesiveLaw:
    """The numerical parameters of the cohesive crack faces.

    The strength and the toughness are the material's, given to each method.
    """

    shear_stiffness: float = 1.0
    """d_s, shear stiffness of the unopened crack [MPa/mm]."""
    contact_stiffness: float = 1.0e3
    """Penalty stiffness against interpenetration [MPa/mm]."""
    initial_opening: float = 1.0e-5
    """κ₀, opening at which a fresh crack transmits τ_ult [mm]; ≪ G_c/τ_ult."""
    contact_smoothing: float = 1.0e-6
    """δ_c, interpenetration over which the contact penalty sets in [mm]."""
    viscosity: float = 0.0
    """η of a viscous regularisation t_v = η d[[u]]/dt [MPa·s/mm]; 0: none."""

    def __post_init__(self):
        check_fields(self, {"shear_stiffness": {"low": 0.0, "low_open": False},
                            "contact_stiffness": {"low": 0.0},
                            "initial_opening": {"low": 0.0},
                            "contact_smoothing": {"low": 0.0},
                            "viscosity": {"low": 0.0, "low_open": False}})

    def check(self, strength: float, toughness: float, where: str = "material") -> None:
        """Raise ParameterError unless κ₀ is far below G_c/τ_ult for this strength."""
        if not (strength > 0 and toughness > 0):
            raise ParameterError(f"{where}: the cohesive law needs ultimate_strength > 0 and "
                                 f"fracture_toughness > 0, got {strength}, {toughness}")
        if self.initial_opening * strength >= toughness:
            raise ParameterError(
                f"{where}: CohesiveLaw.initial_opening = {self.initial_opening} mm must be far "
                f"below G_c/τ_ult = {toughness / strength} mm")

    def softening_toughness(self, strength, toughness):
        """G_c' = G_c − ½ τ_ult κ₀, the toughness of the exponential branch [N/mm]."""
        return toughness - 0.5 * strength * self.initial_opening

    def effective_history(self, opening, kappa):
        """κ* = max(κ, u_n, κ₀): the largest opening, counting the current one."""
        return ufl.max_value(ufl.max_value(kappa, opening), self.initial_opening)

    def envelope(self, kappa_star, strength, toughness):
        """The loading curve t(κ*) of eq. 14, shifted by κ₀ [MPa]."""
        return strength * ufl.exp(-(kappa_star - self.initial_opening) * strength
                                  / self.softening_toughness(strength, toughness))

    def normal_traction(self, opening, kappa, strength, toughness):
        """t_n for the normal opening u_n = [[u]]·n and history κ [MPa]."""
        kappa_star = self.effective_history(opening, kappa)
        cohesive = self.envelope(kappa_star, strength, toughness) * opening / kappa_star
        k, delta = self.contact_stiffness, self.contact_smoothing
        contact = ufl.conditional(ufl.ge(opening, -delta), -k * opening**2 / (2 * delta),
                                  k * (opening + delta / 2))
        return ufl.conditional(ufl.ge(opening, 0.0), cohesive, contact)

    def shear_traction(self, slip, opening, kappa, strength, toughness):
        """t_s for the tangential jump u_s = [[u]]·s [MPa]."""
        kappa_star = self.effective_history(opening, kappa)
        decay = self.envelope(kappa_star, strength, toughness) / strength
        return self.shear_stiffness * decay * slip

    def traction(self, jump, normal, kappa, strength, toughness):
        """The traction vector t = t_n n + t_s s on the crack (2D, s = n rotated by −90°)."""
        tangent = ufl.as_vector([normal[1], -normal[0]])
        opening, slip = ufl.dot(jump, normal), ufl.dot(jump, tangent)
        return (self.normal_traction(opening, kappa, strength, toughness) * normal
                + self.shear_traction(slip, opening, kappa, strength, toughness) * tangent)

    def viscous_traction(self, jump, previous_jump, dt):
        """t_v = η ([[u]] − [[u]]_n)/Δt, backward Euler of η d[[u]]/dt [MPa].

        A regularisation **[choice]** (Gao & Bower 2004; the viscosity of Abaqus' cohesive
        elements): where a crack runs unstably no quasi-static equilibrium lies near the last
        one, and the faces' rate resists the jump so that a smaller Δt makes the step easier.
        At the gel's swelling rates (openings of µm/s) it carries η × 1e-3 MPa, nothing.
        """
        return self.viscosity / dt * (jump - previous_jump)

    def updated_history(self, opening, kappa):
        """The history after a converged step: max(κ, u_n)."""
        return ufl.max_value(kappa, opening)
