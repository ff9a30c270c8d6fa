"""Fuzz: any crack polyline given to the gel ends in a documented refusal or a converged step.

Polylines of two to four points, each coordinate anywhere in and around the unit square or on a
mesh line (k/8) shifted by 0, 1e-14, 1e-9, 1e-7 or 2e-7 (so that ends land on vertices and
edges, segments run along edges, just inside or outside the on-edge tolerance, along the bath
boundary or outside the mesh). Each is given to a running gel problem with ``update_cracks``
(the problem is built once; nothing is compiled per example): it must either be refused with
one of the documented ValueErrors, leaving the problem as it was, or give a state on which the
time loop (the bath μ raised by 0.02 MPa at once) reaches t = 2 ms: Δt = 2 ms, halved after a
failed step as in any run (a crack open to the bath takes up fluid fast at first). The cracks
are fresh and cohesive: a pre-softened crack (contact only) can leave a flap between a shallow
crack and the boundary held at its root alone, where Newton stalls for reasons of mechanics,
not of geometry.
More examples: DOLFINX_XFEM_FUZZ_EXAMPLES=200 (random, not derandomized).
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem

import os
import re

import pytest
from gel_square import gel_square
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

N = 8
FUZZ_EXAMPLES = int(os.environ.get("DOLFINX_XFEM_FUZZ_EXAMPLES", "0"))
SETTINGS = settings(max_examples=FUZZ_EXAMPLES or 40, deadline=None,
                    derandomize=not FUZZ_EXAMPLES,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])
DOCUMENTED = [
    r"crack 'fuzz' does not enter the mesh",
    r"crack 'fuzz' crosses the cell at \(.*\) twice",
    r"crack 'fuzz' runs along the boundary of the mesh",
    r"crack 'fuzz' cuts off a part of the body",
    r"crack 'fuzz': segment\(s\) .* have zero length",
]

STEPPING = dx.TimeStepping(end_time=2e-3, initial_step=2e-3, min_step=1e-5, max_step=2e-3,
                           error_tolerance=0.0, equilibrium_tolerance=0.0)

coordinate = st.one_of(
    st.floats(-0.2, 1.2),
    st.builds(lambda k, shift: k / N + shift, st.integers(-1, N + 1),
              st.sampled_from([0.0, 1e-14, -1e-14, 1e-9, -1e-9, 1e-7, -1e-7, 2e-7, -2e-7])))
polyline = st.lists(st.tuples(coordinate, coordinate), min_size=2, max_size=4, unique=True)


@pytest.fixture(scope="module")
def gel():
    return gel_square([[0.3, 0.47], [0.62, 0.55]], n=N, name="fuzz")


@SETTINGS
@given(points=polyline)
def test_a_crack_polyline_is_refused_as_documented_or_the_step_converges(gel, points):
    before = gel.cut
    try:
        gel.update_cracks([xfem.Crack(points, name="fuzz")])
    except ValueError as err:
        assert any(re.search(pattern, str(err)) for pattern in DOCUMENTED), str(err)
        assert gel.cut is before  # refused before anything changed
        return
    gel.reset()
    mu0 = gel.initial_chemical_potential
    steps = dx.run_time_loop(gel, dx.linear_ramp(mu0, mu0 + 0.02, 0.0), STEPPING, progress=False)
    assert sum(step.dt for step in steps) == pytest.approx(STEPPING.end_time)
