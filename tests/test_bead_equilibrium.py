"""The paper's three-layer bead at swelling equilibrium against an axisymmetric 1D reference.

At equilibrium μ = μ_ex = 0 everywhere, so the bead is a nonlinear-elastic disk (plane strain)
loaded by the osmotic pressure π(J); the two point supports do no work on the axisymmetric
solution. In reference polar coordinates the deformation is r(R), F = diag(r', r/R, 1),
J = r' r / R, σ = σ_e(F) − π(J) I (eqs. 15, 12, from the numpy laws of ``reference_laws``),
P = J σ F⁻ᵀ, and the radial equilibrium dP_RR/dR + (P_RR − P_ΘΘ)/R = 0 holds on
0 < R < 0.5 with r(0) = 0, P_RR(0.5) = 0, and r, P_RR continuous where G jumps (R = 0.2, 0.45).
The reference solves this by shooting on λ0 = r'(0) (the state is homogeneous near R = 0) with
the ODE in the unknowns (r, λ_R = r'); it uses nothing of dolfinx_xfem.

The FE bead (``run_bead_study``) is run to equilibrium on three meshes refined by 2 with a
fixed surface/interior size ratio. The straight-sided (P1-geometry) mesh approximates the
circular boundary and material interfaces with an O(h²) error, which dominates: the observed
errors fall by ≈ 3.8-3.9 per halving. The tests assert (a) a fall by at least 3 per halving,
(b) that the Richardson extrapolation of the two finest meshes agrees with the reference to
well within the finest mesh's error, and (c) absolute bounds of 1.5-2 × the error observed on
the finest mesh (the margin covers gmsh versions meshing slightly differently).
"""

from dolfinx_xfem.bead import BeadStudy, OutputOptions, run_bead_study
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.time_stepping import TimeStepping

import dataclasses
import functools

import numpy as np
import pytest
import ufl
from dolfinx import geometry
from mpi4py import MPI
from reference_laws import N_S0, effective_stress, osmotic_pressure
from scipy.integrate import quad, solve_ivp
from scipy.optimize import brentq

R_CORE, R_INNER, R_OUTER = 0.2, 0.45, 0.5  # mm, paper Figure 1
G_CORE, G_MIDDLE, G_SHELL = 0.05, 1.5, 4.0  # MPa, the BeadStudy() defaults
PROBE_RADII = (0.1, 0.3, 0.475)  # one in each layer
MESHES = ((0.04, 0.08), (0.02, 0.04), (0.01, 0.02))  # (surface_size, interior_size) [mm]
STEP = 1e-20  # complex-step size for the derivatives of P_RR


# -- the axisymmetric reference --------------------------------------------------------------
def principal_stresses(stretch_r, stretch_t, G):
    """(σ_e,rr, σ_e,θθ, π) for F = diag(λ_R, λ_Θ, 1) (principal frame: F Fᵀ is diagonal)."""
    sigma = effective_stress(np.diag([stretch_r, stretch_t, 1.0]), G)
    return sigma[0, 0], sigma[1, 1], osmotic_pressure(stretch_r * stretch_t)


def piola(stretch_r, stretch_t, G):
    """(P_RR, P_ΘΘ) of P = J σ F⁻ᵀ, σ = σ_e − π I: P_RR = λ_Θ σ_rr, P_ΘΘ = λ_R σ_θθ."""
    s_rr, s_tt, pi = principal_stresses(stretch_r, stretch_t, G)
    return stretch_t * (s_rr - pi), stretch_r * (s_tt - pi)


def radial_ode(R, y, G):  # noqa: N803
    """d/dR of (r, λ_R): r' = λ_R, and λ_R' from dP_RR/dR = −(P_RR − P_ΘΘ)/R by the chain rule."""
    r, stretch_r = y
    stretch_t = r / R
    p_rr, p_tt = piola(stretch_r, stretch_t, G)
    dp_dr = piola(complex(stretch_r, STEP), stretch_t, G)[0].imag / STEP
    dp_dt = piola(stretch_r, complex(stretch_t, STEP), G)[0].imag / STEP
    dstretch_t = (stretch_r - stretch_t) / R
    return [stretch_r, (-(p_rr.real - p_tt.real) / R - dp_dt * dstretch_t) / dp_dr]


def shoot(stretch0, layers, R0=1e-6):  # noqa: N803
    """Integrate outwards from r = λ0 R0, λ_R = λ0; returns (P_RR at the surface, solutions)."""
    y = np.array([stretch0 * R0, stretch0])
    solutions = []
    for k, (inner, outer, G) in enumerate(layers):
        if k > 0:  # r continuous; the new λ_R makes P_RR continuous across the jump in G
            stretch_t = y[0] / inner
            traction = piola(y[1], stretch_t, layers[k - 1][2])[0]

            def mismatch(stretch_r, stretch_t=stretch_t, traction=traction, G=G):
                return piola(stretch_r, stretch_t, G)[0] - traction

            high = y[1]
            while mismatch(high) < 0:
                high *= 1.5
            y = np.array([y[0], brentq(mismatch, N_S0 / stretch_t * (1 + 1e-9), high,
                                       xtol=1e-15, rtol=1e-15)])
        sol = solve_ivp(radial_ode, (max(inner, R0), outer), y, args=(G,), method="DOP853",
                        rtol=1e-12, atol=1e-14, dense_output=True)
        assert sol.success, sol.message
        solutions.append(sol)
        y = sol.y[:, -1]
    return piola(y[1], y[0] / layers[-1][1], layers[-1][2])[0], solutions


@dataclasses.dataclass
class Reference:
    layers: tuple
    stretch0: float
    solutions: list

    def layer(self, R):  # noqa: N803
        return next(k for k, (a, b, _) in enumerate(self.layers) if a <= R <= b)

    def state(self, R):  # noqa: N803
        """(r, λ_R, λ_Θ) at reference radius R (in the layer holding R)."""
        r, stretch_r = self.solutions[self.layer(R)].sol(R)
        return r, stretch_r, r / R

    def hoop_effective_stress(self, R):  # noqa: N803
        _, stretch_r, stretch_t = self.state(R)
        return principal_stresses(stretch_r, stretch_t, self.layers[self.layer(R)][2])[1]

    def mean_jacobian(self, inner, outer):
        """∫ J R dR / ∫ R dR = (r(b)² − r(a)²) / (b² − a²), since J R = r r'."""
        r_in = self.state(inner)[0] if inner > 0 else 0.0
        return (self.state(outer)[0] ** 2 - r_in**2) / (outer**2 - inner**2)


def solve_reference(layers) -> Reference:
    stretch0 = brentq(lambda s: shoot(s, layers)[0], 1.0, 1.5, xtol=1e-14, rtol=1e-14)
    return Reference(layers, stretch0, shoot(stretch0, layers)[1])


@functools.cache
def bead_reference() -> Reference:
    return solve_reference(((0.0, R_CORE, G_CORE), (R_CORE, R_INNER, G_MIDDLE),
                            (R_INNER, R_OUTER, G_SHELL)))


def free_swelling_stretch(G):
    """λ with σ_e,xx(diag(λ, λ, 1)) = π(λ²): a homogeneous disk, traction-free."""
    return brentq(lambda s: effective_stress(np.diag([s, s, 1.0]), G)[0, 0]
                  - osmotic_pressure(s**2), 1.0 + 1e-12, 10.0, xtol=1e-15, rtol=1e-15)


def test_reference_solves_the_radial_problem():
    # A uniform disk swells homogeneously: the shooting must return the free-swelling stretch.
    uniform = solve_reference(((0.0, R_CORE, 4.0), (R_CORE, R_INNER, 4.0), (R_INNER, R_OUTER, 4.0)))
    for R in (0.05, 0.3, 0.5):
        _, stretch_r, stretch_t = uniform.state(R)
        assert stretch_r == pytest.approx(free_swelling_stretch(4.0), rel=1e-11)
        assert stretch_t == pytest.approx(free_swelling_stretch(4.0), rel=1e-11)
    ref = bead_reference()
    # The soft core swells homogeneously too (uniform material under a uniform pressure).
    assert ref.state(0.19)[1] == pytest.approx(ref.stretch0, rel=1e-10)
    assert ref.state(0.19)[2] == pytest.approx(ref.stretch0, rel=1e-10)
    # A posteriori: the radial equilibrium residual by finite differences of P_RR along R, which
    # does not use the chain rule of radial_ode; traction-free surface; continuous traction.
    for k, (a, b, G) in enumerate(ref.layers):
        R = np.linspace(max(a, 0.01), b, 2001)
        r, stretch_r = ref.solutions[k].sol(R)
        p_rr, p_tt = np.array([piola(s, t, G) for s, t in zip(stretch_r, r / R, strict=True)]).T
        residual = np.gradient(p_rr, R, edge_order=2) + (p_rr - p_tt) / R
        assert np.max(np.abs(residual[2:-2])) < 1e-5 * np.max(np.abs(p_tt)), k
    assert abs(piola(*ref.state(R_OUTER)[1:], G_SHELL)[0]) < 1e-12
    for R, G_in, G_out in ((R_CORE, G_CORE, G_MIDDLE), (R_INNER, G_MIDDLE, G_SHELL)):
        k = ref.layer(R)
        r_in, s_in = ref.solutions[k].sol(R)
        r_out, s_out = ref.solutions[k + 1].sol(R)
        assert r_in == pytest.approx(r_out, rel=1e-14)
        assert piola(s_in, r_in / R, G_in)[0] == pytest.approx(
            piola(s_out, r_out / R, G_out)[0], rel=1e-10, abs=1e-12)


# -- the FE bead ------------------------------------------------------------------------------
def run_fe_bead(surface_size, interior_size, directory):
    # Only the end state matters: no time-error control, large steps, a tight stop at
    # equilibrium (max|μ| <= 1e-8 |μ₀|; the late steps change the observables by < 1e-9).
    study = BeadStudy(
        geometry=BeadGeometry(surface_size=surface_size, interior_size=interior_size),
        time=TimeStepping(end_time=1e6, initial_step=0.05, max_step=1e5, growth=2.0,
                          equilibrium_tolerance=1e-8, error_tolerance=0.0),
        output=OutputOptions(directory=str(directory), vtx=False, pictures=False))
    assert [m.shear_modulus for m in study.materials.values()] == [G_CORE, G_MIDDLE, G_SHELL]
    result = run_bead_study(study, progress=False)
    problem = result.problem
    history = result.history
    assert history[-1]["time"] < study.time.end_time, "no swelling equilibrium"
    assert history[-1]["boundary_chemical_potential"] == 0.0
    assert problem.max_chemical_potential_distance(0.0) <= 1e-8 * abs(
        problem.initial_chemical_potential)
    mesh = problem.mesh

    # Hoop stretch r/R = |X + u(X)| / R at 8 angles on each probe circle.
    u = problem.w.sub(0).collapse()
    tree = geometry.bb_tree(mesh, mesh.topology.dim)
    theta = (np.arange(8) + 0.5) * np.pi / 4
    hoop_stretch, spread = {}, {}
    for R in PROBE_RADII:
        points = np.zeros((theta.size, 3))
        points[:, 0], points[:, 1] = R * np.cos(theta), R * np.sin(theta)
        colliding = geometry.compute_colliding_cells(
            mesh, geometry.compute_collisions_points(tree, points), points)
        cells = np.array([colliding.links(i)[0] for i in range(theta.size)], dtype=np.int32)
        stretch = np.linalg.norm(points[:, :2] + u.eval(points, cells), axis=1) / R
        hoop_stretch[R], spread[R] = float(stretch.mean()), float(np.ptp(stretch))

    # Mean J over each layer (its deformed area over its reference area), layers told apart by G.
    G = problem.material_fields["shear_modulus"]
    J = ufl.det(problem.deformation_gradient)
    mean_jacobian = {}
    for value in (G_CORE, G_MIDDLE, G_SHELL):
        indicator = ufl.conditional(ufl.lt(abs(G - value), 1e-9), 1.0, 0.0)
        area = problem.assemble_scalar(indicator * problem.dx)
        mean_jacobian[value] = problem.assemble_scalar(indicator * J * problem.dx) / area

    return {
        "stretch": history[-1]["outer_radius"] / history[0]["outer_radius"],
        "shell_hoop": history[-1]["shell_hoop_effective_stress"],
        **{f"hoop_stretch({R})": hoop_stretch[R] for R in PROBE_RADII},
        **{f"J_mean(G={g})": mean_jacobian[g] for g in mean_jacobian},
        "_spread": max(spread.values()), "_steps": len(history) - 1,
        "_cells": mesh.topology.index_map(2).size_global, "_initial_radius":
            history[0]["outer_radius"],
    }


def reference_values(ref: Reference) -> dict:
    shell_area = (R_OUTER**2 - R_INNER**2) / 2
    hoop = quad(lambda R: ref.hoop_effective_stress(R) * R, R_INNER, R_OUTER,
                epsabs=1e-14, epsrel=1e-12)[0] / shell_area
    return {
        "stretch": ref.state(R_OUTER)[0] / R_OUTER,
        "shell_hoop": hoop,
        **{f"hoop_stretch({R})": ref.state(R)[2] for R in PROBE_RADII},
        f"J_mean(G={G_CORE})": ref.mean_jacobian(0.0, R_CORE),
        f"J_mean(G={G_MIDDLE})": ref.mean_jacobian(R_CORE, R_INNER),
        f"J_mean(G={G_SHELL})": ref.mean_jacobian(R_INNER, R_OUTER),
    }


# Relative-error bounds on the finest mesh (0.01/0.02): 1.5-2 × the observed errors
# (stretch 1.76e-5, shell hoop 1.99e-4, hoop stretches 1.18e-5 / 3.61e-5 / 2.05e-5,
# J means 2.39e-5 / 1.33e-5 / 1.63e-5, with the gmsh of the venv).
FINE_BOUNDS = {"stretch": 3e-5, "shell_hoop": 3e-4,
               "hoop_stretch(0.1)": 2e-5, "hoop_stretch(0.3)": 6e-5,
               "hoop_stretch(0.475)": 4e-5, f"J_mean(G={G_CORE})": 4e-5,
               f"J_mean(G={G_MIDDLE})": 2.5e-5, f"J_mean(G={G_SHELL})": 3e-5}


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial point evaluation")
def test_bead_equilibrium_matches_axisymmetric_reference(tmp_path):
    ref = bead_reference()
    expected = reference_values(ref)
    print(f"\nreference: lambda0 = r'(0) = {ref.stretch0:.10f}")
    for name, value in expected.items():
        print(f"  {name:22s} {value:.10f}")
    runs = []
    for k, (surface, interior) in enumerate(MESHES):
        fe = run_fe_bead(surface, interior, tmp_path / f"mesh{k}")
        runs.append(fe)
        print(f"mesh {surface}/{interior}: {fe['_cells']} cells, {fe['_steps']} steps, "
              f"outer_radius(0) = {fe['_initial_radius']:.8f}, angular spread of r/R "
              f"{fe['_spread']:.1e}")
        for name, value in expected.items():
            print(f"  {name:22s} {fe[name]:.10f}  rel. error {abs(fe[name] / value - 1):.2e}")
    for name, value in expected.items():
        errors = [abs(fe[name] / value - 1) for fe in runs]
        # O(h²) from the polygonal boundary and interfaces: at least a factor 3 per halving.
        for coarse, fine in zip(errors, errors[1:], strict=False):
            assert fine < coarse / 3, (name, errors)
        # The two finest meshes, extrapolated to h → 0, land on the reference.
        extrapolated = runs[-1][name] + (runs[-1][name] - runs[-2][name]) / 3
        print(f"  {name:22s} Richardson {extrapolated:.10f}  rel. error "
              f"{abs(extrapolated / value - 1):.1e}")
        assert abs(extrapolated / value - 1) < 0.25 * errors[-1], (name, extrapolated, value)
        assert errors[-1] < FINE_BOUNDS[name], (name, errors)
    # Axisymmetry of the FE solution (the point supports do no work).
    assert runs[-1]["_spread"] < 1e-6
