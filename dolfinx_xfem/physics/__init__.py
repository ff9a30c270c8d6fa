"""Physics of the swelling gel written in UFL: constitutive laws and weak forms."""

from dolfinx_xfem.physics.hydrogel import (
    darcy_permeability,
    deformation_gradient,
    effective_stress,
    first_piola_kirchhoff,
    fixed_charge_density,
    osmotic_pressure,
    swelling_residual,
    total_stress,
)

__all__ = [
    "darcy_permeability",
    "deformation_gradient",
    "effective_stress",
    "first_piola_kirchhoff",
    "fixed_charge_density",
    "osmotic_pressure",
    "swelling_residual",
    "total_stress",
]
