"""What the README says the design map shows, checked on the design map's results.

Slow, and run on results only: the 15 swelling and 60 fracture cases of
``studies/design_map`` take hours on 2 cores. Run them first (``dolfinx-xfem sweep
studies/paper/*.toml studies/design_map/*.toml``) and point ``$DOLFINX_XFEM_STUDIES`` at the
folder the sweeps ran from; without it the tests are skipped. A design whose fracture run
stopped early is left out of the statement on nucleation counts (its count is the one up to
the stop), and counts as not known to be safe; its onset, if it came before the stop, is its
onset.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.design_map import design_points

import itertools
import math
import os
import pathlib

import pytest

ROOT = pathlib.Path(__file__).parents[1]
SWEEPS = ROOT / "studies" / "design_map"
MIN_RADIUS_GAIN = 0.04  # [mm], the README's threshold


@pytest.fixture(scope="module")
def designs() -> dict:
    """(G_shell, τ_shell, G_middle) → the design's point."""
    where = os.environ.get("DOLFINX_XFEM_STUDIES")
    if not where:
        pytest.skip("set DOLFINX_XFEM_STUDIES to the folder the design map's sweeps ran from")
    here = os.getcwd()
    os.chdir(where)  # the sweeps' folders are relative to it
    try:
        points = design_points(SWEEPS / "swelling.toml", SWEEPS / "fracture.toml")
    finally:
        os.chdir(here)
    missing = [p for p in points if p.outcome == "not run" or math.isnan(p.radius_gain)]
    assert not missing, f"{len(missing)} designs have not run"
    return {(p.shell_modulus, p.shell_strength, p.middle_modulus): p for p in points}


def _axes(designs):
    return [sorted({key[i] for key in designs}) for i in range(3)]


@pytest.mark.slow
def test_the_designs_that_swell_without_cracking_are_those_of_the_softest_shell(designs):
    safe = {key for key, p in designs.items()
            if p.cracked is False and p.radius_gain >= MIN_RADIUS_GAIN}
    softest = min(key[0] for key in designs)
    assert safe == {key for key in designs if key[0] == softest}


@pytest.mark.slow
def test_the_intact_bead_swells_less_with_a_stiffer_shell_or_middle_layer(designs):
    shells, strengths, middles = _axes(designs)
    for tau, g_middle in itertools.product(strengths, middles):
        gains = [designs[g, tau, g_middle].radius_gain for g in shells]
        assert gains == sorted(gains, reverse=True), (tau, g_middle, gains)
    for g, tau in itertools.product(shells, strengths):
        gains = [designs[g, tau, m].radius_gain for m in middles]
        assert gains == sorted(gains, reverse=True), (g, tau, gains)


@pytest.mark.slow
def test_a_stiffer_shell_brings_the_onset_earlier(designs):
    shells, strengths, middles = _axes(designs)
    for tau, g_middle in itertools.product(strengths, middles):
        onset = [designs[g, tau, g_middle].onset for g in shells[1:]]
        assert onset == sorted(onset, reverse=True) and len(set(onset)) == len(onset), (
            tau, g_middle, onset)


@pytest.mark.slow
def test_a_stronger_shell_or_stiffer_middle_layer_nucleates_no_more_cracks(designs):
    shells, strengths, middles = _axes(designs)

    def counts(keys):
        return [designs[k].nucleations for k in keys if designs[k].finished]

    for g, g_middle in itertools.product(shells, middles):
        n = counts([(g, tau, g_middle) for tau in strengths])
        assert n == sorted(n, reverse=True), (g, g_middle, n)
    for g, tau in itertools.product(shells, strengths):
        n = counts([(g, tau, m) for m in middles])
        assert n == sorted(n, reverse=True), (g, tau, n)
