"""Cracks that grow and nucleate in the swelling bead (the paper's baseline, coarse mesh).

The baseline of Table 1 (G_shell 4.0, τ_shell 0.52, G_middle 1.5, τ_middle 0.4 MPa) with the
initial crack at 45° through the shell, surface elements of 0.02 mm and l_a = 0.03 mm (3 × the
paper's surface element, the default at 0.01 mm), run to t = 4.1 s, where the initial crack has
grown and a crack has nucleated. Checked:

* the update itself: u and μ at 80 points unchanged (1e-14) and the fluid in the gel and the
  cracks unchanged (1e-10 of the fluid taken up) at every change of the cracks, and the fluid
  balance of the whole run (the change of fluid in gel and cracks equals the inflow) no worse
  across the events than without them;
* the initial crack grows radially inward (within 10°), by one element per event, and every
  inserted segment opens beyond κ₀ (its cohesive spring breaks) within 5 steps;
* decisions are the same on 1 and 2 ranks (``bead_growth_script.py``);
* bad growth input gets an error that names it.
"""

import dolfinx_xfem as dx
from dolfinx_xfem.bead import (
    BeadCrack,
    BeadCracks,
    BeadStudy,
    bead_study_to_toml,
    create_bead_growth,
    create_bead_problem,
    load_bead_study,
)
from dolfinx_xfem.fracture import GrowthOptions
from dolfinx_xfem.materials import ParameterError
from dolfinx_xfem.meshes import BeadGeometry

import dataclasses
import math

import numpy as np
import pytest
from mpi4py import MPI
from mpi_scripts import run_json
from test_crack_update import total_fields

END_TIME = 4.1
STUDY = dataclasses.replace(
    BeadStudy(), geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
    cracks=BeadCracks(initial=[BeadCrack(45.0, 0.05)]),
    growth=GrowthOptions(enabled=True, averaging_length=0.03),
    time=dx.TimeStepping(end_time=END_TIME, max_step=0.2, equilibrium_tolerance=0.0))


def run_growth(study=STUDY, comm=MPI.COMM_WORLD, observers=lambda problem: [],
               on_update=None):
    """The bead with growth through the time loop; ``on_update(problem, when)`` is called
    "before" and "after" every change of the cracks."""
    problem, cell_tags, facet_tags = create_bead_problem(study, comm)
    growth = create_bead_growth(study, problem, cell_tags, facet_tags)
    if on_update is not None:
        update = problem.update_cracks

        def wrapped(cracks, **keywords):
            on_update(problem, "before")
            update(cracks, **keywords)
            on_update(problem, "after")

        problem.update_cracks = wrapped
    load = dx.linear_ramp(problem.initial_chemical_potential, 0.0, study.loading.ramp_time)
    dx.run_time_loop(problem, load, study.time, observers(problem), progress=False,
                     crack_growth=growth)
    return problem, growth


@pytest.fixture(scope="module")
def baseline():
    rng = np.random.default_rng(3)
    radius, angle = 0.5 * np.sqrt(rng.uniform(0, 1, 80)), rng.uniform(0, 2 * np.pi, 80)
    points = np.column_stack([radius * np.cos(angle), radius * np.sin(angle)])
    data = {"updates": [], "steps": []}

    def on_update(problem, when):
        fluid = problem.gel_fluid_volume() + problem.crack_fluid_volume()
        data["updates"].append((when, total_fields(problem, points), fluid))

    def observers(problem):
        gel0 = problem.gel_fluid_volume()

        def observe(record):
            data["steps"].append((record.time, problem.gel_fluid_volume() - gel0
                                  + problem.crack_fluid_volume(), problem.fluid_uptake,
                                  problem.crack_profile()))

        return [observe]

    problem, growth = run_growth(STUDY, MPI.COMM_SELF, observers, on_update)
    return problem, growth, data


pytestmark = pytest.mark.skipif(MPI.COMM_WORLD.size > 1, reason="serial runs")


def test_the_initial_crack_grows_inward_and_a_crack_nucleates(baseline):
    problem, growth, _ = baseline
    for time, event in growth.events:
        print(f"t = {time:.4f} s: {event}")
    kinds = [(e.crack, e.kind) for _, e in growth.events]
    assert kinds[0] == ("crack 0", "propagate")
    assert ("crack 1", "nucleate") in kinds
    crack = next(c for c in problem.cut.cracks if c.name == "crack 0")
    start = np.array(growth.events[0][1].position)
    step = crack.points[-1] - start
    inward = -start / np.linalg.norm(start)
    angle = math.degrees(math.acos(step @ inward / np.linalg.norm(step)))
    print(f"crack 0: tip {start} -> {crack.points[-1]}, {angle:.2f} deg from radial")
    assert angle < 10.0
    for _, event in growth.events:
        if event.kind == "propagate":
            assert np.linalg.norm(np.subtract(event.new_tip, event.position)) <= 0.02 * 1.5
            assert event.traction >= event.strength


def test_the_update_changes_neither_fields_nor_fluid(baseline):
    problem, growth, data = baseline
    updates = data["updates"]
    assert len(updates) >= 2 * 3
    uptake = max(abs(u) for _, _, u, _ in data["steps"])
    for (w0, fields0, fluid0), (w1, fields1, fluid1) in zip(updates[::2], updates[1::2],
                                                            strict=True):
        assert (w0, w1) == ("before", "after")
        for before, after in zip(fields0, fields1, strict=True):
            assert np.max(np.abs(after - before)) <= 1e-14 * np.max(np.abs(before))
        print(f"fluid in gel and cracks: change {fluid1 - fluid0:.2e} mm² (uptake {uptake:.3e})")
        assert abs(fluid1 - fluid0) <= 1e-10 * uptake


def test_fluid_balance_holds_across_events(baseline):
    _, growth, data = baseline
    times, stored, uptake = (np.array([s[k] for s in data["steps"]]) for k in range(3))
    imbalance = np.abs(stored - uptake) / np.max(np.abs(uptake))
    first_event = min(t for t, _ in growth.events)
    before, after = imbalance[times < first_event], imbalance[times >= first_event]
    print(f"max |Δ(gel + cracks) − inflow| / uptake: before the events {before.max():.2e}, "
          f"from the first on {after.max():.2e}")
    assert after.max() < 1e-6  # as tests/test_cracked_bead.py's bound without growth
    assert after.max() <= 10 * max(before.max(), 1e-12)


def test_every_inserted_segment_opens(baseline):
    problem, growth, data = baseline
    kappa0 = STUDY.cracks.initial_opening
    times = np.array([s[0] for s in data["steps"]])
    for time, event in growth.events:
        if event.kind == "arrest":
            continue
        a, b = np.array(event.position), np.array(event.new_tip)
        after = np.nonzero(times >= time - 1e-12)[0][:5]
        if len(after) < 5:
            continue  # too close to the end of the run to tell
        opened = False
        for k in after:
            p = data["steps"][k][3]
            t = np.clip((p["points"] - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)
            near = np.linalg.norm(p["points"] - (a + t[:, None] * (b - a)), axis=1) < 1e-9
            inside = near & (t > 0) & (t < 1)
            assert inside.any()
            if np.all(p["largest_opening"][inside] > kappa0):
                opened = True
                break
        print(f"{event.crack} {event.kind} at t = {time:.4f} s: opened beyond κ₀ within "
              f"{k - after[0] + 1} step(s)")
        assert opened


@pytest.mark.mpi
def test_growth_decisions_same_on_1_and_2_ranks():
    serial, parallel = (run_json("bead_growth_script.py", ranks, timeout=900)
                        for ranks in (1, 2))
    print(f"1 rank: {serial}\n2 ranks: {parallel}")
    assert len(serial) >= 1
    assert [e[:2] for e in parallel] == [e[:2] for e in serial]
    np.testing.assert_allclose([e[2:] for e in parallel], [e[2:] for e in serial], rtol=0,
                               atol=1e-9)


def test_bad_growth_input_is_refused(tmp_path):
    with pytest.raises(ValueError, match="kink_limit_degrees"):
        GrowthOptions(kink_limit_degrees=100.0)
    with pytest.raises(ValueError, match="max_rounds"):
        GrowthOptions(max_rounds=0)
    with pytest.raises(ParameterError, match="nucleation_materials"):
        dataclasses.replace(STUDY, growth=GrowthOptions(enabled=True,
                                                        nucleation_materials=["crust"]))
    with pytest.raises(ParameterError, match="arrest_materials: no material"):
        dataclasses.replace(STUDY, growth=GrowthOptions(enabled=True,
                                                        arrest_materials=["mantle"]))
    study = dataclasses.replace(STUDY, growth=GrowthOptions(enabled=True, spacing_elements=0.5))
    problem, cell_tags, facet_tags = create_bead_problem(study, MPI.COMM_SELF)
    with pytest.raises(ValueError, match="spacing"):
        create_bead_growth(study, problem, cell_tags, facet_tags)
    with pytest.raises((ValueError, ParameterError), match="ultimate_strength"):
        dx.Material(ultimate_strength=0.0)
    path = tmp_path / "study.toml"
    text = bead_study_to_toml(STUDY)
    assert "watch_ratio = 0.9" in text
    path.write_text(text.replace("watch_ratio = 0.9", "watch_ratio = -1.0"))
    with pytest.raises(ParameterError, match="watch_ratio"):
        load_bead_study(path)
