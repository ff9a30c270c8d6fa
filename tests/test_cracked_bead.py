"""The swelling bead with the paper's initial crack (45°, through the shell), by XFEM.

* Against plain dolfinx on a mesh where the crack is a slit (tests/test_slit_bead_mesh.py):
  a crack without cohesion whose fluid is the bath's (μ_d = μ_ex along it, p_d = μ_ex = 0 after
  a sudden immersion), so its faces are bath surface: on the slit mesh they are simply part of
  the bath boundary (μ = μ_ex, traction-free). The crack's opening area ∫[[u]]·N and its opening
  near the mouth and half-way must agree within a few percent; the difference comes from the
  crack tip, which XFEM without tip enrichment resolves less well (tests/test_xfem_conforming).
* Fluid mass over a transient with the full ELP model (channel flow, mouth open to the bath):
  the change of fluid in the gel and in the crack equals the inflow through the bath and the
  mouth, step by step.
"""

import dolfinx_xfem as dx
from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, create_bead_problem
from dolfinx_xfem.meshes import (
    BEAD_CELL_TAGS,
    BEAD_FACET_TAGS,
    SLIT_FACET_TAG,
    BeadGeometry,
    RadialSlit,
    create_bead_mesh,
)

import dataclasses

import numpy as np
import pytest
import ufl

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402

SLIT = RadialSlit(angle_degrees=45.0, length=0.05)
STUDY = BeadStudy(geometry=BeadGeometry(surface_size=0.02, interior_size=0.08))
DIRECTION = np.array([np.cos(np.pi / 4), np.sin(np.pi / 4)])
NORMAL = np.array([-DIRECTION[1], DIRECTION[0]])
PROBE_RADII = (0.4995, 0.475)


def time_steps(end: float = 2.0, first: float = 0.01, growth: float = 1.3) -> list[float]:
    steps, t = [], 0.0
    while t < end - 1e-12:
        steps.append(min(first * growth ** len(steps), end - t))
        t += steps[-1]
    return steps


def evaluate(function, points: np.ndarray) -> np.ndarray:
    """Values of a Function at points (serial)."""
    mesh = function.function_space.mesh
    points3 = np.zeros((len(points), 3))
    points3[:, :2] = points
    tree = dolfinx.geometry.bb_tree(mesh, 2)
    candidates = dolfinx.geometry.compute_collisions_points(tree, points3)
    cells = dolfinx.geometry.compute_colliding_cells(mesh, candidates, points3)
    return np.array([function.eval(p, cells.links(i)[:1])
                     for i, p in enumerate(points3)])


CRACK = BeadCrack(SLIT.angle_degrees, SLIT.length)  # the XFEM crack where the slit is


def solve_xfem(study, steps):
    study = dataclasses.replace(study, cracks=BeadCracks(initial=[CRACK], cohesive=False,
                                                         held_at_bath=True,
                                                         osmotic_pressure=0.0))
    problem, _, _ = create_bead_problem(study, MPI.COMM_SELF)
    problem.boundary_chemical_potential.value = study.environment.bath_chemical_potential
    for dt in steps:
        result = problem.solve_step(dt)
        assert result.accepted, result.reason
        problem.accept()
    area = problem.crack_opening_area()
    jump_u = problem.w.sub(problem.space.enriched_subspace(0)).collapse()
    # [[u]] = u⁺ − u⁻ with Ω⁺ on the left of the crack, which runs inwards (towards −DIRECTION)
    openings = evaluate(jump_u, np.outer(PROBE_RADII, DIRECTION)) @ -NORMAL
    return area, openings


def solve_slit(study, steps):
    geometry = study.geometry
    mesh, cell_tags, facet_tags = create_bead_mesh(geometry, MPI.COMM_SELF, slit=SLIT)
    bath = np.concatenate([facet_tags.find(BEAD_FACET_TAGS["outer"]),
                           facet_tags.find(SLIT_FACET_TAG)])
    supports = (dx.locate_point_constraints(mesh, (0.0, 0.0), (0, 1))
                + dx.locate_point_constraints(mesh, (geometry.core_radius, 0.0), (1,)))
    materials = {BEAD_CELL_TAGS[name]: m for name, m in study.materials.items()}
    problem = dx.SwellingProblem(mesh, cell_tags, materials, study.environment, bath, supports,
                                 petsc_options_prefix="slit_")
    problem.boundary_chemical_potential.value = study.environment.bath_chemical_potential
    for dt in steps:
        result = problem.solve_step(dt)
        assert result.accepted, result.reason
        problem.accept()
    ds = ufl.Measure("ds", domain=mesh, subdomain_data=facet_tags, subdomain_id=SLIT_FACET_TAG)
    n = ufl.FacetNormal(mesh)
    area = -problem.assemble_scalar(ufl.dot(problem.u, n) * ds)
    u = problem.w.sub(0).collapse()
    offset = 1e-5 * NORMAL
    probes = np.outer(PROBE_RADII, DIRECTION)
    openings = (evaluate(u, probes + offset) - evaluate(u, probes - offset)) @ NORMAL
    return area, openings


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial comparison")
def test_cohesionless_crack_opens_as_on_the_slit_mesh():
    steps = time_steps()
    differences = []
    print(f"\nt = {sum(steps):.2f} s after immersion, {len(steps)} steps")
    for h in (0.02, 0.01):
        study = dataclasses.replace(STUDY, geometry=BeadGeometry(surface_size=h,
                                                                  interior_size=0.08))
        area_x, open_x = solve_xfem(study, steps)
        area_s, open_s = solve_slit(study, steps)
        assert area_s > 0 and np.all(open_s > 0)
        differences.append(np.array([area_x / area_s - 1, *(open_x / open_s - 1)]))
        print(f"h = {h}: opening area XFEM {area_x:.6e} slit {area_s:.6e}; openings at r = "
              f"{PROBE_RADII}: XFEM {open_x} slit {open_s}; rel. diff {differences[-1]}")
    coarse, fine = np.abs(differences)
    print(f"rates of the differences under h/2: {np.log2(coarse / fine)}")
    assert np.all(fine < 0.05)
    assert np.all(fine < coarse)


@pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial")
def test_fluid_mass_is_conserved_with_crack_channel():
    study = dataclasses.replace(STUDY, cracks=BeadCracks(initial=[CRACK], cohesive=False))
    problem, _, _ = create_bead_problem(study, MPI.COMM_SELF)
    start = problem.gel_fluid_volume()
    rows = []

    def observe(record):
        gel, crack = problem.gel_fluid_volume() - start, problem.crack_fluid_volume()
        rows.append((record.time, gel + crack, problem.fluid_uptake, problem.mean_opening()))

    stepping = dx.TimeStepping(end_time=2.0, initial_step=0.05, max_step=0.05,
                               equilibrium_tolerance=0.0, error_tolerance=0.0)
    dx.run_time_loop(problem, dx.linear_ramp(problem.initial_chemical_potential, 0.0, 1.0),
                     stepping, [observe], progress=False)
    times, stored, uptake, opening = np.array(rows).T
    balance = np.max(np.abs(stored - uptake)) / np.max(np.abs(uptake))
    print(f"\n{len(rows)} steps to t = {times[-1]:.2f} s: fluid taken up {uptake[-1]:.6e} mm², "
          f"crack holds {problem.crack_fluid_volume():.3e} mm², mean opening {opening[-1]:.3e} "
          f"mm; max |Δgel + crack − uptake| / uptake = {balance:.1e}")
    assert opening[-1] > 0, "the crack never opened: the channel was not exercised"
    assert balance < 1e-6
