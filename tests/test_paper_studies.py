"""The paper's studies (§3) reproduced: the acceptance of issue 13, on the studies' results.

Slow: the twelve cases of ``studies/paper`` at the paper's mesh take about an hour on 2 cores.
The test runs them (``dolfinx-xfem sweep studies/paper/*.toml``) into a temporary folder, or
reads the results of an earlier run from ``$DOLFINX_XFEM_STUDIES`` (the folder the sweep was
run from: it holds ``results/paper``). The assertions are the paper's statements as the issue
states them:

* G_shell = 2.0 MPa: the initial crack does not propagate;
* the onset of propagation is later at G_shell 3.0 than at 3.5, and at 3.5 than at 4.5;
  later for a higher τ_ult of the middle layer;
* the initial crack's growth at G_shell = 4.5 is at most 0.7 × the smaller of 3.0 and 3.5;
* its growth over τ_middle lies within ±15 % of the mean;
* nucleations within ±1 of 7 / 5 / 0 (τ_shell 0.48 / 0.52 / 0.54), 9 / 5 / 0 (G_shell 4.5 /
  4.0 / 3.0) and 7 / 5 / 0 (G_middle 1.0 / 1.5 / 1.7), every zero exact;
* in the cascade the initial crack propagates before the first nucleation.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead_results import run_observables

import os
import pathlib
import subprocess
import sys

import pytest

ROOT = pathlib.Path(__file__).parents[1]
SWEEPS = sorted((ROOT / "studies" / "paper").glob("fig*.toml"))


@pytest.fixture(scope="module")
def cases(tmp_path_factory) -> dict:
    """Case name → observables of its run."""
    where = os.environ.get("DOLFINX_XFEM_STUDIES")
    folder = pathlib.Path(where) if where else tmp_path_factory.mktemp("studies")
    if not where:
        subprocess.run([sys.executable, "-m", "dolfinx_xfem", "sweep", *map(str, SWEEPS),
                        "--no-progress"], cwd=folder, timeout=4 * 3600, check=False)
    results = folder / "results" / "paper"
    observed = {}
    for case in sorted(p for p in results.iterdir() if (p / "history.csv").exists()):
        observed[case.name] = run_observables(case)
        o = observed[case.name]
        print(f"{case.name:16s} {o['outcome']:10s} t = {o['end_time']:.3g} s, onset "
              f"{o['propagation_onset']:.4g} s, growth {o['initial_crack_growth']:.4g} mm, "
              f"{o['nucleations']} nucleations")
    return observed


def _finished(cases, *names):
    for name in names:
        assert cases[name]["outcome"] == "completed", (name, cases[name]["end_time"])


@pytest.mark.slow
def test_no_growth_in_the_soft_shell(cases):
    _finished(cases, "G_shell=2")
    assert cases["G_shell=2"]["propagation_onset"] != cases["G_shell=2"]["propagation_onset"]


@pytest.mark.slow
def test_a_stiffer_shell_cracks_earlier_and_less_far(cases):
    onset = {g: cases[g]["propagation_onset"] for g in ("G_shell=3", "G_shell=3.5",
                                                        "G_shell=4.5")}
    assert onset["G_shell=3"] > onset["G_shell=3.5"] > onset["G_shell=4.5"], onset
    _finished(cases, "G_shell=3", "G_shell=3.5", "G_shell=4.5")
    growth = {g: cases[g]["initial_crack_growth"] for g in onset}
    assert growth["G_shell=4.5"] <= 0.7 * min(growth["G_shell=3"], growth["G_shell=3.5"]), growth


@pytest.mark.slow
def test_the_middle_strength_delays_growth_but_not_its_length(cases):
    names = ["tau_middle=0.3", "baseline", "tau_middle=0.5", "tau_middle=0.6"]
    onset = [cases[n]["propagation_onset"] for n in names]
    assert onset == sorted(onset) and len(set(onset)) == len(onset), onset
    _finished(cases, *names)
    growth = [cases[n]["initial_crack_growth"] for n in names]
    mean = sum(growth) / len(growth)
    assert all(abs(g / mean - 1) <= 0.15 for g in growth), growth


@pytest.mark.slow
@pytest.mark.parametrize(("names", "counts"), [
    (["tau_shell=0.48", "baseline", "tau_shell=0.54"], [7, 5, 0]),
    (["G_shell=4.5", "baseline", "G_shell=3"], [9, 5, 0]),
    (["G_middle=1", "baseline", "G_middle=1.7"], [7, 5, 0])])
def test_nucleation_counts(cases, names, counts):
    _finished(cases, *names)
    ours = [cases[n]["nucleations"] for n in names]
    for got, paper in zip(ours, counts, strict=True):
        assert got == paper if paper == 0 else abs(got - paper) <= 1, (names, ours, counts)


@pytest.mark.slow
def test_the_cascade_starts_with_propagation(cases):
    baseline = cases["baseline"]
    assert baseline["propagation_onset"] < baseline["first_nucleation"], baseline
