"""The crack faces' kinematics (Nanson's formula on the faces' mean F), evaluated in UFL.

For a mean F with J > 0 the normal, the stretch and the stored fluid are the textbook
F⁻ᵀN/|F⁻ᵀN|, J|F⁻ᵀN| and [[u]]·J F⁻ᵀN. The mean of two faces that have turned far apart
can have J ≤ 0 although each face's J is positive (a wide-open wedge); the normal must stay
the one of the faces' mean tangent there and must not flip sign (docs/design.md, "A crack's
normal on a wide wedge").
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.physics import crack_faces

import numpy as np
import pytest
import ufl

N = np.array([0.6, -0.8])


def plane_strain(F2):
    """A UFL 3×3 plane-strain F from a 2×2 array."""
    return ufl.as_matrix([[F2[0, 0], F2[0, 1], 0.0], [F2[1, 0], F2[1, 1], 0.0],
                          [0.0, 0.0, 1.0]])


def value(expr):
    """The value of a constant UFL expression (scalar or 2-vector)."""
    if len(expr.ufl_shape) == 0:
        return float(expr((0.0, 0.0)))
    return np.array([float(expr[i]((0.0, 0.0))) for i in range(expr.ufl_shape[0])])


def rotation(angle):
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nanson_where_the_mean_has_positive_jacobian(seed):
    rng = np.random.default_rng(seed)
    F2 = np.eye(2) + 0.3 * rng.standard_normal((2, 2))
    assert np.linalg.det(F2) > 0
    F, Nu = plane_strain(F2), ufl.as_vector(N)
    m = np.linalg.inv(F2).T @ N
    J = np.linalg.det(F2)
    jump = rng.standard_normal(2)
    assert np.allclose(value(crack_faces.current_normal(F, Nu)), m / np.linalg.norm(m))
    assert np.isclose(value(crack_faces.crack_stretch(F, Nu)), J * np.linalg.norm(m))
    assert np.isclose(value(crack_faces.stored_fluid(ufl.as_vector(jump), F, Nu)),
                      jump @ (J * m))
    p = 0.37
    assert np.allclose(value(crack_faces.face_traction(F, Nu, ufl.as_vector(jump), p)),
                       -J * p * m)


def test_the_normal_of_a_wide_wedge_does_not_flip():
    """A mean F through det F = 0 (A + sI with A of rank one): n and λ_t are continuous.

    Measured on the coarse bead at t = 4.9663 s: the faces' tangents turned by −40° and +70°,
    det F⁺ = 0.74, det F⁻ = 2.60, det of their mean 0; F⁻ᵀN/|F⁻ᵀN| flips sign there.
    """
    T = np.array([N[1], -N[0]])
    A = np.outer([1.0, 0.5], [1.0, 2.0])  # det A = 0, A T ≠ 0
    normals, stretches, jacobians = [], [], []
    for step in (-2e-3, -1e-3, 1e-3, 2e-3):
        F2 = A + step * np.eye(2)
        jacobians.append(np.linalg.det(F2))
        F, Nu = plane_strain(F2), ufl.as_vector(N)
        n = value(crack_faces.current_normal(F, Nu))
        tangent = F2 @ T  # the faces' mean tangent, turned by +90° is the normal
        expected = np.array([-tangent[1], tangent[0]]) / np.linalg.norm(tangent)
        assert np.allclose(n, expected)
        assert np.isclose(value(crack_faces.crack_stretch(F, Nu)), np.linalg.norm(tangent))
        normals.append(n)
        stretches.append(np.linalg.norm(tangent))
    assert jacobians[1] < 0 < jacobians[2]  # the mean F is inverted on one side
    normals = np.array(normals)
    # no sign flip through det F = 0: neighbouring normals stay close
    assert np.all(np.sum(normals[1:] * normals[:-1], axis=1) > 0.999)
    assert min(stretches) > 0.1
