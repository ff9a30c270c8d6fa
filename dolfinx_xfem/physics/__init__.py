"""Physics of the swelling gel written in UFL: bulk laws, the cohesive law, crack-channel flow."""

from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.physics.crack_faces import (
    crack_stretch,
    current_normal,
    exchange_flux,
    face_traction,
    normal_opening,
    stored_fluid,
)
from dolfinx_xfem.physics.crack_flow import (
    channel_conductivity,
    channel_flux,
    channel_residual,
    tangential_derivative,
)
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
    "CohesiveLaw",
    "channel_conductivity",
    "channel_flux",
    "channel_residual",
    "crack_stretch",
    "current_normal",
    "darcy_permeability",
    "deformation_gradient",
    "effective_stress",
    "exchange_flux",
    "face_traction",
    "first_piola_kirchhoff",
    "fixed_charge_density",
    "normal_opening",
    "osmotic_pressure",
    "stored_fluid",
    "swelling_residual",
    "tangential_derivative",
    "total_stress",
]
