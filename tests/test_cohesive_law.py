"""The cohesive law (paper eq. 14) as implemented: curve, secant, energy, tangent, contact."""

from dolfinx_xfem.physics.cohesive import CohesiveLaw

import numpy as np
import pytest
import ufl
from scipy.integrate import quad

LAW = CohesiveLaw(initial_opening=1e-5)
TAU, G_C = 0.52, 0.01  # the material's strength and toughness


def t_n(u, kappa=0.0):
    return float(LAW.normal_traction(ufl.as_ufl(float(u)), ufl.as_ufl(float(kappa)), TAU, G_C))


def test_loading_curve_is_eq_14():
    tau, G = TAU, G_C
    for u in np.linspace(LAW.initial_opening, 10 * G / tau, 25):
        # On loading κ* = u: t = τ exp(−(u − κ₀) τ / G'), G' = G − τ κ₀ / 2 (→ eq. 14 as κ₀ → 0)
        expected = tau * np.exp(-(u - LAW.initial_opening) * tau
                                / LAW.softening_toughness(tau, G))
        assert t_n(u, kappa=u) == pytest.approx(expected, rel=1e-13)
        assert t_n(u, kappa=0.0) == pytest.approx(expected, rel=1e-13)  # virgin loading
        # The shift by κ₀ moves the curve from eq. 14 by O(τ κ₀ / G) per unit of u τ / G.
        shift = 2 * (1 + u * tau / G) * tau * LAW.initial_opening / G
        assert expected == pytest.approx(tau * np.exp(-u * tau / G), rel=shift)
    assert t_n(LAW.initial_opening) == pytest.approx(tau, rel=1e-14)


def test_work_of_separation_is_fracture_toughness():
    G, tau = G_C, TAU
    k0 = LAW.initial_opening
    work = quad(lambda u: t_n(u, kappa=u), 0.0, k0)[0] + quad(
        lambda u: t_n(u, kappa=u), k0, 60 * G / tau, limit=200)[0]
    assert work == pytest.approx(G, rel=1e-10)


def test_unloading_and_reloading_follow_the_secant_and_store_no_energy():
    kappa = 0.8 * G_C / TAU
    peak = t_n(kappa, kappa)
    for u in np.linspace(0.0, kappa, 11):
        assert t_n(u, kappa) == pytest.approx(peak * u / kappa, rel=1e-13, abs=1e-16)
    # A closed loop 0 → κ → 0 on the secant: the work done unloading is returned on reloading.
    unload = quad(lambda u: t_n(u, kappa), 0.0, kappa)[0]
    assert unload == pytest.approx(0.5 * peak * kappa, rel=1e-12)
    # Beyond κ the law is back on the loading curve (history does not change the envelope).
    beyond = 1.2 * kappa
    assert t_n(beyond, kappa) == pytest.approx(t_n(beyond, beyond), rel=1e-14)


def test_contact_penalty_and_history_update():
    k, delta = LAW.contact_stiffness, LAW.contact_smoothing
    assert t_n(-1e-4, 0.003) == pytest.approx(k * (-1e-4 + delta / 2), rel=1e-14)
    assert t_n(-0.5 * delta, 0.003) == pytest.approx(-k * delta / 8, rel=1e-14)
    # C¹ where the penalty sets in (u = −δ) and at contact (u = 0, no cohesion left at κ ≫ G_c/τ)
    h = 1e-3 * delta
    for u in (-delta, 0.0):
        left, mid, right = t_n(u - h, 1.0), t_n(u, 1.0), t_n(u + h, 1.0)
        assert abs(right - left) <= 2.01 * k * h  # continuous: no jump beyond the slope k
        assert (mid - left) / h == pytest.approx((right - mid) / h, rel=1e-2, abs=1e-3 * k)
    assert float(LAW.updated_history(ufl.as_ufl(0.002), ufl.as_ufl(0.001))) == 0.002
    assert float(LAW.updated_history(ufl.as_ufl(0.0005), ufl.as_ufl(0.001))) == 0.001


@pytest.mark.parametrize("u, kappa", [(5e-6, 0.0), (0.004, 0.0), (0.004, 0.01), (0.02, 0.01),
                                      (-1e-4, 0.01)])
def test_consistent_tangent(u, kappa):
    """dt_n/du_n from ufl.diff (what Newton's Jacobian uses) equals a finite difference."""
    opening = ufl.variable(ufl.as_ufl(u))
    tangent = float(ufl.diff(LAW.normal_traction(opening, ufl.as_ufl(kappa), TAU, G_C), opening))
    h = 1e-9 * max(abs(u), 1e-6)
    fd = (t_n(u + h, kappa) - t_n(u - h, kappa)) / (2 * h)
    assert tangent == pytest.approx(fd, rel=1e-5)


def test_traction_vector_and_shear_decay():
    n = ufl.as_vector([0.6, 0.8])
    s = np.array([0.8, -0.6])
    jump = ufl.as_vector(list(0.003 * np.array([0.6, 0.8]) + 0.001 * s))
    t = LAW.traction(jump, n, ufl.as_ufl(0.0), TAU, G_C)
    tn, ts = t_n(0.003), LAW.shear_stiffness * t_n(0.003, 0.003) / TAU * 0.001
    for k in range(2):
        assert float(t[k]) == pytest.approx(tn * [0.6, 0.8][k] + ts * s[k], rel=1e-12)


def test_bad_parameters():
    with pytest.raises(ValueError, match=r"CohesiveLaw.contact_stiffness"):
        CohesiveLaw(contact_stiffness=-1.0)
    with pytest.raises(ValueError, match=r"initial_opening .* must be far below"):
        CohesiveLaw(initial_opening=1.0).check(TAU, G_C)
    with pytest.raises(ValueError, match=r"ultimate_strength > 0"):
        LAW.check(0.0, G_C)


def test_viscous_regularisation_resists_the_rate_only():
    from dolfinx_xfem.materials import ParameterError

    law = CohesiveLaw(viscosity=0.2)
    jump, previous = ufl.as_vector([0.3, -0.1]), ufl.as_vector([0.1, 0.1])
    value = law.viscous_traction(jump, previous, 0.5)
    np.testing.assert_allclose([float(value[i]) for i in range(2)], [0.08, -0.08], rtol=1e-15)
    assert float(law.viscous_traction(jump, jump, 0.5)[0]) == 0.0
    with pytest.raises(ParameterError, match="viscosity"):
        CohesiveLaw(viscosity=-1.0)
