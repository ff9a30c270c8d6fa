"""The reproduction report in the docs is the one the committed record of the studies gives.

``records/`` holds the text results of the last run of the shipped studies (records/README.md);
``docs/reproduction/report.md`` quotes their numbers. Regenerating the report from the record
must give that page, word for word: a page edited by hand, or a record changed without its
page, fails here. What docs/studies.md reads off the record is asserted on it here too.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.reproduction import read_study, read_variants, write_report

import math
import pathlib

import numpy as np

ROOT = pathlib.Path(__file__).parents[1]
RECORD = ROOT / "records"
PAPER = sorted((ROOT / "studies" / "paper").glob("fig*.toml"))
SENSITIVITY = sorted((ROOT / "studies" / "sensitivity").glob("*.toml"))


def test_the_reproduction_report_is_that_of_the_record(tmp_path, monkeypatch):
    assert (RECORD / "results" / "paper").is_dir(), "records/ holds no run of the studies"
    monkeypatch.chdir(RECORD)  # the sweeps' folders are relative to where they ran
    report = write_report(PAPER, output=tmp_path, sensitivity=SENSITIVITY)
    assert report.read_text(encoding="utf-8") == (
        ROOT / "docs" / "reproduction" / "report.md").read_text(encoding="utf-8")


def _by_name(studies: dict[str, list]) -> dict[str, dict]:
    """Case name → observables, over the paper's studies (a case shared by studies once)."""
    observed = {case.name: case.observables for cases in studies.values() for case in cases}
    assert None not in observed.values(), "a case has not run"
    return observed


def _studies() -> dict[str, dict]:
    return _by_name({path.stem: read_study(path) for path in PAPER})


def _under(sweep_stem: str, point: str) -> dict[str, dict]:
    """The paper's cases under one point (``ramp_time=0.5``) of a sensitivity sweep."""
    variants = read_variants(PAPER, ROOT / "studies" / "sensitivity" / f"{sweep_stem}.toml")
    return _by_name(variants[point])


def test_with_bath_fluid_in_the_cracks_no_crack_grows_or_nucleates(monkeypatch):
    """docs/studies.md: under π_d = 0 every case runs to 6 s, no crack propagates or nucleates."""
    monkeypatch.chdir(RECORD)
    cases = _under("crack_fluid", "osmotic_pressure=0")
    assert len(cases) == 12
    for name, observed in cases.items():
        assert observed["outcome"] == "completed" and observed["end_time"] == 6.0, name
        assert math.isnan(observed["propagation_onset"]), name
        assert observed["nucleations"] == 0 and observed["initial_crack_growth"] == 0, name


def test_the_ramp_moves_the_onsets_but_not_the_counts(monkeypatch):
    """docs/studies.md: the same nucleation counts under 0.5, 1 and 2 s ramps, every onset of
    propagation and nucleation earlier with the shorter ramp and later with the longer, by about
    half the change of the ramp's length."""
    monkeypatch.chdir(RECORD)
    ramps = [_under("ramp_time", "ramp_time=0.5"), _studies(), _under("ramp_time", "ramp_time=2")]
    assert all(len(r) == 12 for r in ramps)
    for name in ramps[1]:
        runs = [r[name] for r in ramps]
        if all(o["outcome"] == "completed" for o in runs):
            assert len({o["nucleations"] for o in runs}) == 1, name
        for key in ("propagation_onset", "first_nucleation"):
            times = [o[key] for o in runs]
            if not any(map(math.isnan, times)):
                # "about half the change of the ramp's length": within half of it again
                for shift, change in ((times[1] - times[0], 0.5), (times[2] - times[1], 1.0)):
                    assert 0.25 * change < shift < 0.75 * change, (name, key, times)


def test_the_spacing_rule_sets_the_counts_not_the_onsets(monkeypatch):
    """docs/studies.md: with 20, 30 and 40 elements between cracks, the runs of a case that reach
    their end nucleate no fewer cracks the closer cracks may lie, while the onsets of
    propagation and of the first nucleation stay the same."""
    monkeypatch.chdir(RECORD)
    rules = [_under("spacing", "spacing_elements=20"), _studies(),
             _under("spacing", "spacing_elements=40")]
    assert all(len(r) == 12 for r in rules)
    for name in rules[1]:
        runs = [r[name] for r in rules]
        completed = [o for o in runs if o["outcome"] == "completed"]
        counts = [o["nucleations"] for o in completed]
        assert counts == sorted(counts, reverse=True), (name, counts)
        for key in ("propagation_onset", "first_nucleation") if len(completed) > 1 else ():
            times = np.array([o[key] for o in completed])
            assert np.allclose(times, times[0], rtol=1e-9, equal_nan=True), (name, key, times)
