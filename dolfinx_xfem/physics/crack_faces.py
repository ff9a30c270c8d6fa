r"""The crack faces in the swelling gel: traction with the crack fluid pressure, fluid exchange.

Everything here is per unit length of the crack in the reference configuration Γ₀, with N the
reference normal (towards Ω⁺) and F the deformation gradient on the crack (the mean of the two
faces'). In plane strain, Nanson's formula gives the current normal and the stretch of the crack:

.. math:: n = \frac{F^{-T} N}{|F^{-T} N|}, \qquad
          \lambda_t = \frac{d\Gamma}{d\Gamma_0} = J\,|F^{-T} N| .

Traction continuity (paper eq. 9): on each face

.. math:: P N = J|F^{-T}N|\, t_d - J\, p_d\, F^{-T} N, \qquad p_d = \mu_d + \pi_d,

with t_d the cohesive traction (:mod:`dolfinx_xfem.physics.cohesive`) of the opening [[u]] in
the current normal, and π_d the osmotic pressure of the fluid in the crack (0 **[choice]**: bath
fluid without fixed charge, ``docs/model.md``). In the weak form the crack adds
∫_Γ₀ [[v]]·(P N) dΓ₀ to the momentum residual.
"""

import ufl

__all__ = ["crack_stretch", "current_normal", "exchange_flux", "face_traction",
           "normal_opening", "plane_inverse_transpose", "stored_fluid"]


def plane_inverse_transpose(F):
    """F⁻ᵀ of a plane-strain 3×3 F, its in-plane 2×2 block (F₃₃ = 1, so the blocks separate)."""
    return ufl.inv(ufl.as_matrix([[F[0, 0], F[0, 1]], [F[1, 0], F[1, 1]]])).T


def current_normal(F, N):
    """The crack normal in the current configuration, n = F⁻ᵀN / ‖F⁻ᵀN‖ (2-vector)."""
    m = plane_inverse_transpose(F) * N
    return m / ufl.sqrt(ufl.dot(m, m))


def crack_stretch(F, N):
    """λ_t = J|F⁻ᵀN| = dΓ/dΓ₀, the stretch of the crack line (plane strain)."""
    m = plane_inverse_transpose(F) * N
    return ufl.det(F) * ufl.sqrt(ufl.dot(m, m))


def normal_opening(jump, F, N):
    """u_n = [[u]]·n, the opening of the crack in its current normal [mm]."""
    return ufl.dot(jump, current_normal(F, N))


def stored_fluid(jump, F, N):
    """Fluid held in the crack per reference length, [[u]]·(J F⁻ᵀN) = u_n λ_t [mm²/mm]."""
    return ufl.dot(jump, ufl.det(F) * plane_inverse_transpose(F) * N)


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
    m = plane_inverse_transpose(F) * N
    J = ufl.det(F)
    traction = -J * crack_pressure * m
    if cohesive_law is not None:
        n = m / ufl.sqrt(ufl.dot(m, m))
        traction += J * ufl.sqrt(ufl.dot(m, m)) * cohesive_law.traction(jump, n, history,
                                                                        strength, toughness)
    return traction


def exchange_flux(face_potential, crack_potential, coefficient, stretch):
    r"""Fluid flux from the crack into one face, per reference length [mm/s].

    .. math:: q^\pm = \lambda_t\, c\, (\mu_d - \mu^\pm)

    With a finite leak-off coefficient c = C_L this is the ELP model's pressure-jump law; the
    default continuity μ^± = μ_d is the same term with a penalty c that scales with k/h
    (``docs/model.md``, "Crack laws").
    """
    return stretch * coefficient * (crack_potential - face_potential)
