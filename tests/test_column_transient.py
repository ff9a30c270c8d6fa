"""Transient swelling of a laterally confined gel column (1D consolidation) against theory.

The column 0 < x < w, 0 < y < L is confined laterally (u_x = 0 at x = 0 and x = w), fixed at the
bottom (u_y = 0 at y = 0), impermeable at the bottom and the sides, and drained at the
traction-free top y = L, where μ is the bath value. In this geometry the total stress σ_yy is
uniform and, with a traction-free top, zero at all times.

The reference solution is derived here, independently of the library: the constitutive laws
(paper eqs. 15 and 12, as written in docs/model.md) are re-implemented in numpy and
linearised by central finite differences for uniaxial strain F = diag(1, 1 + ε, 1).

Linearisation about the stress-free state (μ₀ = −π(1)): σ_yy = 0 gives
μ − μ₀ = (dσ_e,yy/dε − dπ/dJ) ε = H_a ε, and the mass balance J̇ = ∇₀·(K∇₀μ), with J = 1 + ε
and K → k = k_int / μ_visc, gives ε_t = c_v ε_yy with c_v = k H_a. A step δ of the top
chemical potential sets ε = δ / H_a at y = L, ε_y = 0 at y = 0, and ε = 0 at t = 0; with
M = (2m + 1)π/2 the separated solution is
ε = (δ/H_a)(1 − Σ_m (2 sin M / M) cos(M y / L) exp(−M² c_v t / L²)), whose integral over y is
the top displacement u_top(t) = (δ L / H_a)(1 − Σ_m (2 / M²) exp(−M² c_v t / L²)).
"""

from __future__ import annotations

import dolfinx_xfem as dx

import time

import numpy as np
import pytest
import ufl
from consolidation import (
    equilibrium_strain,
    linearised_column,
    series_top_displacement,
    uniaxial_laws,
)

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

HEIGHT = 1.0  # L [mm]
WIDTH = 0.02  # w [mm]
MATERIAL = dx.Material(shear_modulus=1.0)
ENVIRONMENT = dx.Environment()


# -- the FE column -------------------------------------------------------------------------------
class Column:
    """The confined column as a :class:`SwellingProblem`, with its top displacement."""

    def __init__(self, ny: int, nx: int = 2, material: dx.Material = MATERIAL,
                 environment: dx.Environment = ENVIRONMENT):
        mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [WIDTH, HEIGHT]],
                                             [nx, ny])
        cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
        cell_tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
        mesh.topology.create_connectivity(1, 2)
        top = dolfinx.mesh.locate_entities_boundary(
            mesh, 1, lambda x: np.isclose(x[1], HEIGHT))
        bottom = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 0.0))
        sides = dolfinx.mesh.locate_entities_boundary(
            mesh, 1, lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], WIDTH))
        constraints = [dx.DisplacementConstraint(0, 1, sides),
                       dx.DisplacementConstraint(1, 1, bottom)]
        self.problem = dx.SwellingProblem(mesh, cell_tags, {1: material}, environment, top,
                                          constraints)
        top = np.sort(top).astype(np.int32)
        facet_tags = dolfinx.mesh.meshtags(mesh, 1, top, np.ones_like(top))
        ds_top = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags, subdomain_id=1)
        self._top_form = dolfinx.fem.form(self.problem.u[1] * ds_top)
        self._comm = mesh.comm

    def top_displacement(self) -> float:
        """Mean of u_y over the top face."""
        local = dolfinx.fem.assemble_scalar(self._top_form)
        return self._comm.allreduce(local, op=MPI.SUM) / WIDTH


def _run_history(column: Column, load, stepping: dx.TimeStepping):
    """run_time_loop with an observer; returns (records, times, top displacements) incl. t = 0."""
    times, tops = [0.0], [column.top_displacement()]

    def observe(record: dx.StepRecord) -> None:
        times.append(record.time)
        tops.append(column.top_displacement())

    records = dx.run_time_loop(column.problem, load, stepping, observers=[observe],
                               progress=False)
    return records, np.array(times), np.array(tops)


def _crossing_time(times: np.ndarray, values: np.ndarray, level: float) -> float:
    """First time at which the (rising) history reaches ``level``, linear interpolation."""
    i = int(np.argmax(values >= level))
    if values[i] < level or i == 0:
        raise AssertionError(f"history never crosses {level:g} (max {values.max():g})")
    t0, t1, v0, v1 = times[i - 1], times[i], values[i - 1], values[i]
    return float(t0 + (level - v0) * (t1 - t0) / (v1 - v0))


def _rates(values: list[float]) -> tuple[np.ndarray, np.ndarray]:
    """Successive differences and observed rates p = log2(|d_i| / |d_i+1|) of halvings."""
    diffs = np.diff(values)
    return diffs, np.log2(np.abs(diffs[:-1]) / np.abs(diffs[1:]))


# -- tests ---------------------------------------------------------------------------------------
def test_linear_column_matches_series_solution():
    start = time.perf_counter()
    mu0, aggregate_modulus, c_v = linearised_column(MATERIAL, ENVIRONMENT)
    column = Column(ny=100)
    problem = column.problem
    assert problem.initial_chemical_potential == pytest.approx(mu0, rel=1e-12)
    delta = 1e-3 * abs(mu0)
    consolidation_time = HEIGHT**2 / c_v
    # Geometric steps from Δt = 1e-5 L²/c_v, growing by 2 % per step: Δt/t stays ~2 %, so the
    # backward-Euler lag is a few 1e-3 at every degree of consolidation (halving the growth
    # halves it; the mesh error at ny = 100 is ~1e-4, see the report of this test).
    stepping = dx.TimeStepping(end_time=1.0 * consolidation_time,
                               initial_step=1e-5 * consolidation_time,
                               min_step=1e-9 * consolidation_time,
                               max_step=consolidation_time, growth=1.02, easy_iterations=20,
                               equilibrium_tolerance=0.0)
    records, times, tops = _run_history(column, dx.linear_ramp(mu0, mu0 + delta, 0.0), stepping)
    assert all(r.attempts == 1 for r in records)

    series = series_top_displacement(times, delta, aggregate_modulus, c_v, HEIGHT)
    final = delta * HEIGHT / aggregate_modulus
    degree = series / final
    print(f"\nH_a = {aggregate_modulus:.6g} MPa, c_v = {c_v:.6g} mm²/s, "
          f"L²/c_v = {consolidation_time:.6g} s, {len(records)} steps")
    errors = []
    for target in np.arange(0.1, 0.95, 0.1):
        i = int(np.argmin(np.abs(degree - target)))
        error = (tops[i] - series[i]) / series[i]
        errors.append(error)
        print(f"U = {degree[i]:.3f}  t = {times[i]:9.4f} s  T = {times[i] / consolidation_time:.5f}"
              f"  u_FE = {tops[i]:.6e}  u_series = {series[i]:.6e}  rel. error = {error:+.3e}")
    print(f"runtime {time.perf_counter() - start:.1f} s")
    assert np.max(np.abs(errors)) < 0.02


def test_large_load_half_swelling_time_converges():
    start = time.perf_counter()
    mu_bath = ENVIRONMENT.bath_chemical_potential

    # Run to equilibrium with adaptive steps: the final state is uniform (u_y = ε y, μ = μ_ex),
    # which every mesh represents exactly, so its top displacement is the final value of all
    # runs below; it must be the independent numpy equilibrium.
    column = Column(ny=64)
    mu0 = column.problem.initial_chemical_potential
    stepping = dx.TimeStepping(end_time=1e4, initial_step=1e-3, max_step=50.0,
                               equilibrium_tolerance=1e-6)
    _, times, tops = _run_history(column, dx.linear_ramp(mu0, mu_bath, 0.0), stepping)
    assert times[-1] < stepping.end_time, "no equilibrium reached"
    final = tops[-1]
    eps_final = equilibrium_strain(MATERIAL, ENVIRONMENT, mu_bath)
    expected = eps_final * HEIGHT
    # Left-over μ − μ_ex strains the column by (μ − μ_ex) / H_t, H_t = d(σ_e,yy − π)/dε at
    # the equilibrium, so |final − expected| <= L max|μ − μ_ex| / H_t (factor 2: nonlinearity).
    sigma_yy, pi = uniaxial_laws(MATERIAL, ENVIRONMENT)
    h = 1e-6
    tangent = (sigma_yy(eps_final + h) - pi(eps_final + h)
               - sigma_yy(eps_final - h) + pi(eps_final - h)) / (2 * h)
    distance = column.problem.max_chemical_potential_distance(mu_bath)
    print(f"\nfinal top displacement {final:.10f} mm (numpy equilibrium {expected:.10f} mm), "
          f"reached at t = {times[-1]:.4g} s with max|mu - mu_ex| = {distance:.3g} MPa")
    assert abs(final - expected) <= 2 * HEIGHT * distance / tangent
    t_half_estimate = _crossing_time(times, tops, 0.5 * final)

    def t_half(ny: int, steps_to_half: int) -> float:
        """t_half with fixed Δt = t_half_estimate / steps_to_half (backward Euler)."""
        col = Column(ny=ny)
        problem = col.problem
        dt = t_half_estimate / steps_to_half
        problem.boundary_chemical_potential.value = mu_bath  # step load at t = 0+
        t, history_t, history_u = 0.0, [0.0], [col.top_displacement()]
        while history_u[-1] < 0.5 * final:
            if t > 4 * t_half_estimate:
                raise AssertionError(f"ny = {ny}, dt = {dt:g}: no half swelling by t = {t:g}")
            result = problem.solve_step(dt)
            assert result.accepted, f"ny = {ny}, dt = {dt:g}, t = {t:g}: {result}"
            problem.accept()
            t += dt
            history_t.append(t)
            history_u.append(col.top_displacement())
        return _crossing_time(np.array(history_t), np.array(history_u), 0.5 * final)

    steps = [10, 20, 40, 80]
    t_dt = [t_half(64, n) for n in steps]
    d_dt, p_dt = _rates(t_dt)
    meshes = [8, 16, 32, 64]
    t_h = [t_half(ny, 160) for ny in meshes]
    d_h, p_h = _rates(t_h)

    print(f"t_half estimate (adaptive run) {t_half_estimate:.6f} s")
    print("Δt refinement (ny = 64): " + ", ".join(
        f"dt = {t_half_estimate / n:.5f} s: t_half = {v:.6f} s" for n, v in zip(steps, t_dt,
                                                                                 strict=True)))
    print(f"  differences {d_dt}, rates {p_dt}")
    print("h refinement (dt = t_half/160): " + ", ".join(
        f"ny = {ny}: t_half = {v:.6f} s" for ny, v in zip(meshes, t_h, strict=True)))
    print(f"  differences {d_h}, rates {p_h}")
    print(f"runtime {time.perf_counter() - start:.1f} s")
    assert np.all(np.abs(d_dt[1:]) < np.abs(d_dt[:-1]))
    assert np.all(p_dt > 0.5)
    assert np.all(np.abs(d_h[1:]) < np.abs(d_h[:-1]))
    assert np.all(p_h > 0.5)
