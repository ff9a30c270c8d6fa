r"""The crack faces in the swelling gel: traction with the crack fluid pressure, fluid exchange.

Everything here is per unit length of the crack in the reference configuration Γ₀, with N the
reference normal (towards Ω⁺) and F the deformation gradient on the crack (the mean of the two
faces'). In plane strain, Nanson's formula gives the current normal and the stretch of the crack:

.. math:: n = \frac{F^{-T} N}{|F^{-T} N|}, \qquad
          \lambda_t = \frac{d\Gamma}{d\Gamma_0} = J\,|F^{-T} N| .

Both are computed from Nanson's area vector a = J F⁻ᵀN = cof(F) N (:func:`area_normal`), in
plane strain the current tangent F T turned by 90° (T = N turned by −90°): n = a/‖a‖ and
λ_t = ‖a‖. For J > 0 that is the formula above; but F here is the mean of the faces' gradients,
and where the two faces have turned far from each other (a wide-open wedge near a tip) the
mean can lose its rank although each face's J is positive: J F⁻ᵀN stays the normal of the
faces' mean tangent through J = 0, while F⁻ᵀN/‖F⁻ᵀN‖ would flip sign there and u_n with it
(measured on the coarse bead at t = 4.9663 s, docs/design.md, "A crack's normal on a wide
wedge").

Traction continuity (paper eq. 9): on each face

.. math:: P N = J|F^{-T}N|\, t_d - J\, p_d\, F^{-T} N, \qquad p_d = \mu_d + \pi_d,

with t_d the cohesive traction (:mod:`dolfinx_xfem.physics.cohesive`) of the opening [[u]] in
the current normal, and π_d the osmotic pressure of the fluid in the crack (0 **[choice]**: bath
fluid without fixed charge, ``docs/model.md``). In the weak form the crack adds
∫_Γ₀ [[v]]·(P N) dΓ₀ to the momentum residual.
"""

import ufl

__all__ = ["area_normal", "crack_stretch", "current_normal", "exchange_flux", "face_traction",
           "normal_opening", "plane_inverse_transpose", "stored_fluid"]


def plane_inverse_transpose(F):
    """F⁻ᵀ of a plane-strain 3×3 F, its in-plane 2×2 block (F₃₃ = 1, so the blocks separate)."""
    return ufl.inv(ufl.as_matrix([[F[0, 0], F[0, 1]], [F[1, 0], F[1, 1]]])).T


def area_normal(F, N):
    """Nanson's a = J F⁻ᵀN = cof(F) N of a plane-strain 3×3 F (2-vector), linear in F.

    In plane strain cof(F) N is the current image F T of the tangent T = (N₁, −N₀), turned by
    +90°: it needs no inverse and does not change sign with J (module docstring).
    """
    return ufl.as_vector([F[1, 1] * N[0] - F[1, 0] * N[1], -F[0, 1] * N[0] + F[0, 0] * N[1]])


def current_normal(F, N):
    """The crack normal in the current configuration, n = a/‖a‖ with a = J F⁻ᵀN (2-vector).

    The normal of the current tangent F T; for J > 0 it is F⁻ᵀN/‖F⁻ᵀN‖.
    """
    a = area_normal(F, N)
    return a / ufl.sqrt(ufl.dot(a, a))


def crack_stretch(F, N):
    """λ_t = ‖J F⁻ᵀN‖ = ‖F T‖ = dΓ/dΓ₀, the stretch of the crack line (plane strain)."""
    a = area_normal(F, N)
    return ufl.sqrt(ufl.dot(a, a))


def normal_opening(jump, F, N):
    """u_n = [[u]]·n, the opening of the crack in its current normal [mm]."""
    return ufl.dot(jump, current_normal(F, N))


def stored_fluid(jump, F, N):
    """Fluid held in the crack per reference length, [[u]]·(J F⁻ᵀN) = u_n λ_t [mm²/mm]."""
    return ufl.dot(jump, area_normal(F, N))


def face_traction(F, N, jump, crack_pressure, cohesive_law=None, history=None, strength=None,
                  toughness=None):
    r"""P N on the crack faces (paper eq. 9), per reference length [N/mm²].

    Args:
        F: deformation gradient on the crack (3×3, plane strain).
        N: reference crack normal, towards Ω⁺.
        jump: the displacement jump [[u]] = u⁺ − u⁻.
        crack_pressure: p_d = μ_d + π_d [MPa].
        cohesive_law: a :class:`~dolfinx_xfem.physics.cohesive.CohesiveLaw`, or None for faces
            that carry the fluid pressure only.
        history: κ, the largest normal opening so far (needed with a cohesive law).
        strength: τ_ult of the crack's material (needed with a cohesive law).
        toughness: G_c of the crack's material (needed with a cohesive law).
    """
    a = area_normal(F, N)  # J F⁻ᵀN
    traction = -crack_pressure * a
    if cohesive_law is not None:
        stretch = ufl.sqrt(ufl.dot(a, a))  # J|F⁻ᵀN|
        traction += stretch * cohesive_law.traction(jump, a / stretch, history, strength,
                                                    toughness)
    return traction


def exchange_flux(face_potential, crack_potential, coefficient, stretch):
    r"""Fluid flux from the crack into one face, per reference length [mm/s].

    .. math:: q^\pm = \lambda_t\, c\, (\mu_d - \mu^\pm)

    With a finite leak-off coefficient c = C_L this is the ELP model's pressure-jump law; the
    default continuity μ^± = μ_d is the same term with a penalty c that scales with k/h
    (``docs/model.md``, "Crack laws").
    """
    return stretch * coefficient * (crack_potential - face_potential)
