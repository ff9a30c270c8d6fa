"""Independent numpy implementations of paper eqs. 12 and 15, for the tests.

Written from docs/model.md without using dolfinx_xfem, so that a test comparing the
library against them can fail if the library's UFL is wrong.
"""

import numpy as np

RT_PAPER = 8.3145 * 293.0  # N·mm/mmol
C_FC0 = 332e-6  # mmol/mm³
C_EX = 154e-6  # mmol/mm³
N_S0 = 1.0 - 0.83


def effective_stress(F, G, n_s0=N_S0):
    """Cauchy effective stress of eq. 15 for a 3×3 numpy deformation gradient."""
    J = np.linalg.det(F)
    lnJ = np.log(J)
    vol = -(1.0 / 6.0) * lnJ / J * G * (
        -1.0 + 3.0 * (J + n_s0) / (n_s0 - J) + 3.0 * lnJ * J * n_s0 / (n_s0 - J) ** 2)
    return vol * np.eye(3) + G / J * (F @ F.T - J ** (2.0 / 3.0) * np.eye(3))


def osmotic_pressure(J, c_fc0=C_FC0, c_ex=C_EX, n_s0=N_S0, RT=RT_PAPER):  # noqa: N803
    """Donnan osmotic pressure of eq. 12 with c_fc = c_fc0 (1 − n_s0)/(J − n_s0)."""
    c_fc = c_fc0 * (1.0 - n_s0) / (J - n_s0)
    return RT * (np.sqrt(c_fc**2 + 4.0 * c_ex**2) - 2.0 * c_ex)
