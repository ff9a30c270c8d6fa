"""Bulk equations of the swelling hydrogel (paper §4.2, §4.3, §4.6) in UFL.

Plane strain, total Lagrangian in the reference configuration Ω₀. The laws accept UFL
expressions (fields, ``Constant`` objects, cell-wise ``Function`` objects) or plain floats, so
the same code gives the weak form and reference values such as π(J = 1).
"""

from __future__ import annotations

import ufl

__all__ = [
    "darcy_permeability",
    "deformation_gradient",
    "effective_stress",
    "first_piola_kirchhoff",
    "fixed_charge_density",
    "osmotic_pressure",
    "plane_strain_deformation_gradient",
    "swelling_residual",
    "total_stress",
]


def deformation_gradient(u):
    """3×3 deformation gradient F = I + ∇₀u of a 2D displacement, plane strain (F₃₃ = 1)."""
    return plane_strain_deformation_gradient(ufl.grad(u))


def plane_strain_deformation_gradient(grad_u):
    """3×3 F = I + ∇₀u from a 2×2 displacement gradient (F₃₃ = 1), e.g. a mean on a crack."""
    return ufl.as_matrix([
        [1 + grad_u[0, 0], grad_u[0, 1], 0],
        [grad_u[1, 0], 1 + grad_u[1, 1], 0],
        [0, 0, 1],
    ])


def effective_stress(F, shear_modulus, solid_fraction):
    r"""Cauchy effective stress of the compressible Neo-Hookean skeleton (paper eq. 15).

    .. math::
        \sigma_e = -\frac{1}{6}\frac{\ln J}{J} G \left(-1 + \frac{3(J + n_{s0})}{n_{s0} - J}
        + \frac{3 J n_{s0} \ln J}{(n_{s0} - J)^2}\right) I + \frac{G}{J}(F F^T - J^{2/3} I)

    It vanishes at F = I and blows up as J → n_s0 (no fluid left).
    """
    G, n = shear_modulus, solid_fraction
    J = ufl.det(F)
    lnJ = ufl.ln(J)
    identity = ufl.Identity(3)
    volumetric = -(1 / 6) * lnJ / J * G * (
        -1 + 3 * (J + n) / (n - J) + 3 * lnJ * J * n / (n - J) ** 2
    )
    return volumetric * identity + G / J * (F * F.T - J ** (2 / 3) * identity)


def fixed_charge_density(J, reference_density, solid_fraction):
    r"""Fixed charge density carried by the solid and diluted by the fluid taken up.

    .. math:: c_{fc}(J) = c_{fc0} \frac{1 - n_{s0}}{J - n_{s0}}

    This is the choice of docs/model.md; the paper (eq. 12) gives no formula.
    """
    return reference_density * (1 - solid_fraction) / (J - solid_fraction)


def osmotic_pressure(J, reference_charge_density, solid_fraction, external_concentration, RT):  # noqa: N803
    r"""Donnan osmotic pressure of a 1:1 salt with drained ions (paper eq. 12).

    .. math:: \pi(J) = RT\left(\sqrt{c_{fc}(J)^2 + 4 c_{ex}^2} - 2 c_{ex}\right)
    """
    c_fc = fixed_charge_density(J, reference_charge_density, solid_fraction)
    c_ex = external_concentration
    return RT * (ufl.sqrt(c_fc**2 + 4 * c_ex**2) - 2 * c_ex)


def total_stress(effective, chemical_potential, osmotic):
    r"""Total Cauchy stress (paper eq. 16): :math:`\sigma_{tot} = \sigma_e - (\mu + \pi) I`."""
    return effective - (chemical_potential + osmotic) * ufl.Identity(3)


def first_piola_kirchhoff(F, cauchy):
    r"""First Piola–Kirchhoff stress :math:`P = J \sigma F^{-T}`, in-plane 2×2 block."""
    P = ufl.det(F) * cauchy * ufl.inv(F).T
    return ufl.as_matrix([[P[0, 0], P[0, 1]], [P[1, 0], P[1, 1]]])


def darcy_permeability(F, permeability):
    r"""Permeability pulled back to Ω₀ (paper eq. 7): :math:`K = J F^{-1} k F^{-T}`, 2×2 block."""
    Finv = ufl.inv(F)
    K = ufl.det(F) * permeability * Finv * Finv.T
    return ufl.as_matrix([[K[0, 0], K[0, 1]], [K[1, 0], K[1, 1]]])


def swelling_residual(u, mu, u_n, v, eta, dt, *, shear_modulus, solid_fraction, permeability,
                      charge_density, external_concentration, RT, dx):  # noqa: N803
    r"""Weak residual of momentum and mass balance, backward Euler in time.

    .. math::
        R = \int_{\Omega_0} P : \nabla_0 v \,d\Omega_0
          + \int_{\Omega_0} \eta\,(J - J_n) + \Delta t\, \nabla_0\eta \cdot K \nabla_0\mu
            \,d\Omega_0

    Momentum ∇₀·P = 0 and mass balance J̇ + ∇₀·Q = 0 with Q = −K∇₀μ (paper eq. 7); the mass
    balance is multiplied by Δt so that both rows stay well scaled as Δt varies. Boundaries
    without a Dirichlet condition are traction-free and impermeable.
    """
    F = deformation_gradient(u)
    J = ufl.det(F)
    J_n = ufl.det(deformation_gradient(u_n))
    sigma_e = effective_stress(F, shear_modulus, solid_fraction)
    pi = osmotic_pressure(J, charge_density, solid_fraction, external_concentration, RT)
    P = first_piola_kirchhoff(F, total_stress(sigma_e, mu, pi))
    K = darcy_permeability(F, permeability)
    momentum = ufl.inner(P, ufl.grad(v)) * dx
    mass = (eta * (J - J_n) + dt * ufl.inner(ufl.grad(eta), K * ufl.grad(mu))) * dx
    return momentum + mass
