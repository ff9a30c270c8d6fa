"""A crack fluid of its own π_d in the bead (``cracks.osmotic_pressure``, a number).

Its π_d is reached over the loading ramp from the pore fluid's π(J = 1) = −μ₀ (bead.bead_load),
so that the initial crack is not sucked shut at t = 0 by π(1) ≈ 0.35 MPa, a jump no time step
resolves: switched on at once, the paper's bead with π_d = 0 failed its first step (time
error 0.015 at Δt = 1.5e-6 s against the bound 0.004) and this coarse bead got through it only
at Δt = 1.07e-6 s, after 13 rejections.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead import bead_load, create_bead_problem, load_bead_study, run_bead_study

import dataclasses
import pathlib

import pytest

BASELINE = pathlib.Path(__file__).parents[1] / "studies" / "baseline.toml"


def _study(tmp_path, osmotic_pressure, end_time=0.02):
    study = load_bead_study(BASELINE)
    return dataclasses.replace(
        study, geometry=dataclasses.replace(study.geometry, surface_size=0.02,
                                            interior_size=0.08),
        cracks=dataclasses.replace(study.cracks, osmotic_pressure=osmotic_pressure),
        growth=dataclasses.replace(study.growth, enabled=False),
        time=dataclasses.replace(study.time, end_time=end_time),
        output=dataclasses.replace(study.output, directory=str(tmp_path / "run"),
                                   pictures=False))


def test_the_crack_fluid_is_ramped_with_the_bath(tmp_path):
    study = _study(tmp_path, 0.1)
    problem = create_bead_problem(study)[0]
    load, mu0, ramp = bead_load(problem, study), problem.initial_chemical_potential, 1.0
    assert study.loading.ramp_time == ramp
    pi_d = problem.crack_osmotic_pressure
    for t, fraction in ((0.0, 0.0), (0.25, 0.25), (ramp, 1.0), (3.0, 1.0)):
        assert load(t) == pytest.approx(mu0 * (1 - fraction), abs=1e-15)
        assert float(pi_d.value) == pytest.approx(-mu0 + fraction * (0.1 + mu0), abs=1e-15)
    # at t = 0 the crack fluid's pressure μ₀ + π_d is 0: the crack is born holding pore fluid
    load(0.0)
    assert mu0 + float(pi_d.value) == pytest.approx(0.0, abs=1e-15)


def test_bath_fluid_in_the_initial_crack_does_not_cut_the_first_step_down(tmp_path):
    study = _study(tmp_path, 0.0)
    result = run_bead_study(study, progress=False)
    first = result.history[1]
    print(f"first step: dt = {first['dt']:.3g} s in {first['attempts']} attempts")
    assert first["dt"] == pytest.approx(study.time.initial_step)  # 1.07e-6 s before the ramp
    assert first["attempts"] == 1
    assert result.history[-1]["time"] == pytest.approx(study.time.end_time)
