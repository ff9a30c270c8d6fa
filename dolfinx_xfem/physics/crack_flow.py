r"""Fluid in the cracks: the cubic law along the crack channel (paper eqs. 10, 11), in UFL.

Per unit crack length, the mass balance of the fluid in a crack of normal opening u_n is

.. math:: \frac{\partial u_n}{\partial t} + \frac{\partial q_d}{\partial s} + q_{leak} = 0,
          \qquad q_d = -\frac{u_n^3}{12\,\mu_{visc}} \frac{\partial \mu_d}{\partial s},

with μ_d the crack chemical potential (the enhanced local pressure) and s the arc length. The
paper's eq. 11 gives the conductivity k_d = u_n³/(12 μ_visc); the flux is the cubic law, as in
Abaqus gap flow and OpenGeoSys (docs/model.md). Closed parts of a crack (u_n ≤ 0) carry
no flow.
"""

import ufl

__all__ = ["channel_conductivity", "channel_flux", "channel_residual", "tangential_derivative"]


def tangential_derivative(f, normal):
    """∂f/∂s along the crack, s = n rotated by −90° (the crack's direction)."""
    tangent = ufl.as_vector([normal[1], -normal[0]])
    return ufl.dot(ufl.grad(f), tangent)


def channel_conductivity(opening, fluid_viscosity):
    """k_d = max(u_n, 0)³ / (12 μ_visc) [mm⁴/(N·s)] (paper eq. 11)."""
    open_part = ufl.max_value(opening, 0.0)
    return open_part**3 / (12.0 * fluid_viscosity)


def channel_flux(opening, crack_potential, normal, fluid_viscosity):
    """q_d = −k_d ∂μ_d/∂s, the fluid flux along the crack per unit thickness [mm²/s]."""
    return -channel_conductivity(opening, fluid_viscosity) * tangential_derivative(
        crack_potential, normal)


def channel_residual(storage, storage_previous, opening, crack_potential, test, normal, dt,
                     fluid_viscosity, ds, stretch=1.0, leak_off=None):
    r"""Weak form of the crack-channel mass balance per reference length, backward Euler, × Δt.

    .. math:: \int_{\Gamma_0} \eta\,(w - w^{prev}) + \Delta t\, \frac{k_d}{\lambda_t}\,
              \partial_{s_0}\mu_d\, \partial_{s_0}\eta + \Delta t\, \eta\, q_{leak}
              \, d\Gamma_0

    The balance of eq. 10 written along the reference crack: w = u_n λ_t is the fluid stored per
    reference length, ∂/∂s = (1/λ_t) ∂/∂s₀ with λ_t the stretch of the crack line, and q_leak
    the fluid leaving through both faces per reference length. With λ_t = 1 and w = u_n it is
    eq. 10 on a crack that does not stretch.

    Args:
        storage: w now.
        storage_previous: w at the last accepted step.
        opening: u_n now (sets the conductivity k_d, eq. 11).
        crack_potential: μ_d (a crack field).
        test: the test function of μ_d.
        normal: the reference crack normal (``ufl.FacetNormal`` in an interface form).
        dt: the time step.
        fluid_viscosity: μ_visc [MPa·s].
        ds: the interface measure.
        stretch: λ_t.
        leak_off: q_leak = q⁺ + q⁻, or None.
    """
    k_d = channel_conductivity(opening, fluid_viscosity)
    form = (test * (storage - storage_previous)
            + dt * k_d / stretch * tangential_derivative(crack_potential, normal)
            * tangential_derivative(test, normal)) * ds
    if leak_off is not None:
        form += dt * test * leak_off * ds
    return form
