"""Linear 1D consolidation of a confined gel column (Terzaghi), derived independently.

The constitutive laws (paper eqs. 15 and 12, as written in docs/model.md) are
re-implemented in numpy (tests/reference_laws.py) and linearised by central finite differences
for uniaxial strain F = diag(1, 1 + ε, 1): about the stress-free state, the total stress is
σ_yy = H_a ε − (μ − μ₀) and the mass balance gives ε_t = c_v ε_yy with c_v = k H_a.
"""

import dolfinx_xfem as dx

import numpy as np
from reference_laws import effective_stress, osmotic_pressure
from scipy.optimize import brentq


# -- independent numpy model (paper eqs. 15 and 12, tests/reference_laws.py) ------------------
def uniaxial_laws(material: dx.Material, environment: dx.Environment):
    """σ_e,yy(ε) and π(ε) for F = diag(1, 1 + ε, 1)."""
    def sigma_yy(eps: float) -> float:
        F = np.diag([1.0, 1.0 + eps, 1.0])  # noqa: N806
        return effective_stress(F, material.shear_modulus, material.solid_fraction)[1, 1]

    def pi(eps: float) -> float:
        return osmotic_pressure(1.0 + eps, c_fc0=material.fixed_charge_density,
                                c_ex=environment.external_concentration,
                                n_s0=material.solid_fraction, RT=environment.RT)

    return sigma_yy, pi


def linearised_column(material: dx.Material, environment: dx.Environment,
                      step: float = 1e-6) -> tuple[float, float, float]:
    """μ₀ = −π(1), aggregate modulus H_a and consolidation coefficient c_v, by central FD."""
    sigma_yy, pi = uniaxial_laws(material, environment)
    d_sigma = (sigma_yy(step) - sigma_yy(-step)) / (2 * step)
    d_pi = (pi(step) - pi(-step)) / (2 * step)  # dπ/dJ, since J = 1 + ε
    aggregate_modulus = d_sigma - d_pi
    return -pi(0.0), aggregate_modulus, material.permeability * aggregate_modulus


def equilibrium_strain(material: dx.Material, environment: dx.Environment, mu: float) -> float:
    """Uniform strain of the column in equilibrium with the bath μ: σ_e,yy(ε) = μ + π(ε)."""
    sigma_yy, pi = uniaxial_laws(material, environment)
    upper = 0.5
    while sigma_yy(upper) - mu - pi(upper) < 0:
        upper *= 2
    return brentq(lambda e: sigma_yy(e) - mu - pi(e), 0.0, upper, xtol=1e-14, rtol=1e-14)


def series_top_displacement(t, delta: float, aggregate_modulus: float, c_v: float,
                            height: float, terms: int = 400,
                            biot: float | None = None) -> np.ndarray:
    """u_top(t) = (δ L / H_a)(1 − Σ_m c_m exp(−λ_m² c_v t / L²)) of a column drained at the top.

    Drained means the excess potential vanishes at the top (Terzaghi): λ_m = (2m + 1)π/2 and
    c_m = 2/λ_m². With a finite exchange −k ∂u/∂y = C_L u at the top (a Robin condition, Biot
    number Bi = C_L L / k), λ_m tan λ_m = Bi and c_m = 2 sin²λ_m / (λ_m (λ_m + sin λ_m cos λ_m)).
    """
    if biot is None:
        M = (2 * np.arange(terms) + 1) * np.pi / 2  # noqa: N806
        weights = 2.0 / M**2
    else:
        M = np.array([brentq(lambda x: x * np.tan(x) - biot, m * np.pi + 1e-12,  # noqa: N806
                             m * np.pi + np.pi / 2 - 1e-12, xtol=1e-15)
                      for m in range(terms)])
        weights = 2 * np.sin(M) ** 2 / (M * (M + np.sin(M) * np.cos(M)))
    decay = np.exp(-np.outer(np.atleast_1d(t), M**2) * c_v / height**2)
    return delta * height / aggregate_modulus * (1.0 - decay @ weights)
