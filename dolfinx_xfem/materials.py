"""Material and environment parameters of the swelling hydrogel (paper Table 1), with units.

Units throughout the package: mm, N, s, MPa (= N/mm²), mmol; concentrations in mmol/mm³,
permeabilities in mm⁴/(N·s), time in s.
"""

from __future__ import annotations

import dataclasses
import math

__all__ = ["Environment", "Material", "ParameterError", "check_common_stress_free_state",
           "stress_free_chemical_potential"]


class ParameterError(ValueError):
    """A physical or numerical parameter is missing or outside its allowed range."""


def _check(name: str, value: float, *, low: float | None = None, high: float | None = None,
           low_open: bool = True, high_open: bool = True) -> None:
    """Raise ParameterError unless ``low < value < high`` (bounds open or closed as asked)."""
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise ParameterError(f"{name} must be a finite number, got {value!r}")
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if too_low or too_high:
        lo = "-inf" if low is None else f"{low:g}"
        hi = "inf" if high is None else f"{high:g}"
        brackets = ("(" if low_open else "[", ")" if high_open else "]")
        raise ParameterError(
            f"{name} = {value!r} is outside the allowed range {brackets[0]}{lo}, {hi}{brackets[1]}"
        )


def check_fields(obj, ranges: dict[str, dict]) -> None:
    """Check every dataclass field named in ``ranges`` (used by ``__post_init__``)."""
    for field, bounds in ranges.items():
        _check(f"{type(obj).__name__}.{field}", getattr(obj, field), **bounds)


@dataclasses.dataclass(slots=True, frozen=True)
class Material:
    """One region of the gel (core, middle or shell of the bead).

    Defaults are the paper's Table 1 values for the shell.
    """

    shear_modulus: float = 4.0
    """G, shear modulus of the porous skeleton [MPa] (eq. 15)."""
    porosity: float = 0.83
    """φ, initial fluid volume fraction [-]; the solid fraction is n_s0 = 1 − φ."""
    intrinsic_permeability: float = 1.0e-11
    """k_int [mm²]; the Darcy permeability is k = k_int / fluid_viscosity."""
    fluid_viscosity: float = 1.0e-9
    """μ_visc, viscosity of the interstitial fluid [MPa·s]."""
    fixed_charge_density: float = 332e-6
    """c_fc0, fixed charge density in the reference state [mmol/mm³] (eq. 12)."""
    ultimate_strength: float = 0.52
    """τ_ult, tensile strength for crack growth and nucleation [MPa] (eq. 14)."""
    fracture_toughness: float = 0.01
    """G_c, energy released per unit crack area [N/mm] (eq. 14)."""

    def __post_init__(self):
        check_fields(self, {
            "shear_modulus": {"low": 0.0},
            "porosity": {"low": 0.0, "high": 1.0},
            "intrinsic_permeability": {"low": 0.0},
            "fluid_viscosity": {"low": 0.0},
            "fixed_charge_density": {"low": 0.0, "low_open": False},
            "ultimate_strength": {"low": 0.0},
            "fracture_toughness": {"low": 0.0},
        })

    @property
    def solid_fraction(self) -> float:
        """n_s0 = 1 − φ, the initial solid volume fraction [-]."""
        return 1.0 - self.porosity

    @property
    def permeability(self) -> float:
        """Darcy permeability k = k_int / μ_visc [mm⁴/(N·s)]."""
        return self.intrinsic_permeability / self.fluid_viscosity


@dataclasses.dataclass(slots=True, frozen=True)
class Environment:
    """The bath and the thermodynamic constants of Donnan equilibrium (eq. 12)."""

    temperature: float = 293.0
    """T, absolute temperature [K]."""
    external_concentration: float = 154e-6
    """c_ex, salt concentration of the bath [mmol/mm³]."""
    gas_constant: float = 8.3145
    """R [N·mm/(mmol·K)] (numerically equal to J/(mol·K))."""
    bath_chemical_potential: float = 0.0
    """μ_ex, chemical potential of the bath fluid [MPa]."""

    def __post_init__(self):
        check_fields(self, {
            "temperature": {"low": 0.0},
            "external_concentration": {"low": 0.0, "low_open": False},
            "gas_constant": {"low": 0.0},
            "bath_chemical_potential": {},
        })

    @property
    def RT(self) -> float:  # noqa: N802  (the paper's symbol)
        """R·T [N·mm/mmol]; R·T times a concentration is a pressure in MPa."""
        return self.gas_constant * self.temperature


def stress_free_chemical_potential(material: Material, environment: Environment) -> float:
    """μ₀ = −π(J = 1) [MPa]: with u = 0 and μ = μ₀ the gel is stress free (eq. 12 at J = 1).

    At J = 1 the fixed charge density is c_fc0, so μ₀ depends on the material only through it.
    """
    c, c_ex = material.fixed_charge_density, environment.external_concentration
    return -environment.RT * (math.sqrt(c * c + 4 * c_ex * c_ex) - 2 * c_ex)


def check_common_stress_free_state(materials: dict[str, Material], environment: Environment,
                                   where: str = "materials") -> float:
    """The one μ₀ of all materials; a stress-free start needs the same in every material.

    Args:
        materials: the materials by name.
        environment: the bath.
        where: dotted name of the materials' table, for messages.

    Returns:
        μ₀ [MPa], rounded to 14 decimals as :class:`~dolfinx_xfem.swelling.SwellingProblem`
        compares it.

    Raises:
        ParameterError: naming every material's ``fixed_charge_density`` and μ₀ when they
            differ.
    """
    values = {name: round(stress_free_chemical_potential(m, environment), 14)
              for name, m in materials.items()}
    if len(set(values.values())) > 1:
        given = ", ".join(f"{where}.{name}.fixed_charge_density = "
                          f"{materials[name].fixed_charge_density:g} (mu0 = {mu:.6g} MPa)"
                          for name, mu in values.items())
        raise ParameterError(f"a stress-free start needs the same osmotic pressure pi(J = 1), "
                             f"that is the same fixed_charge_density, in every material; got "
                             f"{given}")
    return next(iter(values.values()))
