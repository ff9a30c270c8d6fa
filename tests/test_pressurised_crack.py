"""A pressurised crack in a confined gel column: leak-off and opening against Terzaghi.

The column 0 < x < w, 0 < y < 2L is confined laterally (u_x = 0 on the sides), held at both
ends (u_y = 0) and impermeable outside. An XFEM crack across it at y = y_c (not on a mesh line)
splits it into two columns of lengths L₁ = y_c and L₂ = 2L − y_c. At t = 0 the crack is
pressurised: its fluid pressure p_d = μ_d + π_d jumps by P (through π_d) while its chemical
potential μ_d stays at the initial μ₀ along the whole crack (held: a crack fed by a reservoir).

Each half is then Terzaghi's problem (tests/consolidation.py): a face loaded by P and drained at
the original chemical potential. Undrained at first, the gel carries P as excess chemical
potential and expels its fluid into the crack; each face recedes by
(P L_i / H_a)(1 − Σ_m 2/M² exp(−M² c_v t / L_i²)). So the opening is the sum over the halves,
and the fluid that the exchange law lets through the faces is what the gel loses. This tests
the crack traction with the fluid pressure (eq. 9), the enriched μ and the face exchange with
the continuity penalty, against an analytic solution. With a finite leak-off coefficient C_L
instead, the faces drain through q = C_L (μ^± − μ_d): each half is the same column with a Robin
condition at the face (Biot number C_L L_i / k), whose series is in tests/consolidation.py.
"""

import dolfinx_xfem as dx
from dolfinx_xfem import CrackFluid, CrackModel, xfem

import numpy as np
import pytest
from consolidation import linearised_column, series_top_displacement

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

WIDTH, HEIGHT = 0.02, 2.0
CRACK_Y = 1.0037
MATERIAL = dx.Material(shear_modulus=1.0)
ENVIRONMENT = dx.Environment()


def cracked_column(ny: int, leak_off: float | None = None) -> dx.SwellingProblem:
    mesh = dolfinx.mesh.create_rectangle(MPI.COMM_WORLD, [[0.0, 0.0], [WIDTH, HEIGHT]], [2, ny])
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    cell_tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    ends = dolfinx.mesh.locate_entities_boundary(
        mesh, 1, lambda x: np.isclose(x[1], 0.0) | np.isclose(x[1], HEIGHT))
    sides = dolfinx.mesh.locate_entities_boundary(
        mesh, 1, lambda x: np.isclose(x[0], 0.0) | np.isclose(x[0], WIDTH))
    crack = xfem.Crack([[-0.01, CRACK_Y], [WIDTH + 0.01, CRACK_Y]], name="crack")
    return dx.SwellingProblem(
        mesh, cell_tags, {1: MATERIAL}, ENVIRONMENT, np.zeros(0, dtype=np.int32),
        [dx.DisplacementConstraint(0, 1, sides), dx.DisplacementConstraint(1, 1, ends)],
        crack_model=CrackModel(fluid=CrackFluid(osmotic_pressure=0.0, held_at_bath=True,
                                                leak_off=leak_off)),  # π_d set below
        cracks=[crack])


@pytest.mark.parametrize("biot", [None, 2.0])
def test_pressurised_crack_leaks_off_as_terzaghi(biot):
    mu0, aggregate_modulus, c_v = linearised_column(MATERIAL, ENVIRONMENT)
    k = MATERIAL.permeability
    # Bi = C_L L / k for the mean half length L = 1
    problem = cracked_column(ny=200, leak_off=None if biot is None else biot * k / 1.0)
    assert problem.initial_chemical_potential == pytest.approx(mu0, rel=1e-12)
    pressure = 1e-3 * abs(mu0)
    problem.crack_osmotic_pressure.value = -mu0 + pressure  # p_d = μ₀ + π_d = P
    gel0 = problem.gel_fluid_volume()
    lengths = (CRACK_Y, HEIGHT - CRACK_Y)
    time_scale = max(lengths) ** 2 / c_v
    # Geometric steps growing by 2 %, as in the column test (backward-Euler lag a few 1e-3).
    t, dt, rows = 0.0, 1e-5 * time_scale, []
    end = 0.7 * time_scale if biot is None else 2.0 * time_scale  # to U ≈ 0.85 and 0.9
    while t < end:
        result = problem.solve_step(dt)
        assert result.accepted, result.reason
        problem.accept()
        t += dt
        rows.append((t, problem.mean_opening(), problem.crack_fluid_volume(),
                     gel0 - problem.gel_fluid_volume(), dt * problem.leak_off_rate()))
        dt *= 1.02
    times, opening, crack_volume, expelled, leaked = np.array(rows).T

    series = sum(series_top_displacement(
        times, pressure, aggregate_modulus, c_v, L,
        biot=None if biot is None else biot * L / 1.0) for L in lengths)
    final = pressure * sum(lengths) / aggregate_modulus
    errors = []
    for target in np.arange(0.1, 0.85, 0.1):
        i = int(np.argmin(np.abs(series / final - target)))
        errors.append(opening[i] / series[i] - 1)
        print(f"Bi = {biot}: U = {series[i] / final:.3f}  t = {times[i]:8.4f} s  opening "
              f"{opening[i]:.6e}  series {series[i]:.6e}  rel. error {errors[-1]:+.2e}")
    # Fluid: what the exchange law let through the faces (Σ Δt ∫ q dΓ, backward Euler) is what
    # the gel lost. (In this closed box the gel and the crack together keep their area by
    # kinematics, so the crack's volume alone would say nothing about the exchange.)
    balance = np.max(np.abs(np.cumsum(leaked) - expelled)) / np.max(expelled)
    print(f"{len(rows)} steps; max |Σ leak-off − fluid expelled| / fluid expelled = "
          f"{balance:.1e}; crack volume / (opening × w) − 1 = "
          f"{crack_volume[-1] / (opening[-1] * WIDTH) - 1:.1e}")
    assert np.max(np.abs(errors)) < 0.02
    assert balance < 1e-6
    # λ_t = 1 up to the small lateral strain of the discrete solution (u_x = 0 only on the sides)
    np.testing.assert_allclose(crack_volume, opening * WIDTH, rtol=1e-6)
