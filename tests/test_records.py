"""The reproduction report in the docs is the one the committed record of the studies gives.

``records/`` holds the text results of the last run of the shipped studies (records/README.md);
``docs/reproduction/report.md`` quotes their numbers. Regenerating the report from the record
must give that page, word for word: a page edited by hand, or a record changed without its
page, fails here. What docs/studies.md reads off the record is asserted on it here too.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.reproduction import findings, read_study, read_variants, write_report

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


def _three(sweep_stem: str, low: str, high: str) -> dict[str, list[dict]]:
    """Case name → its observables under the point ``low``, the studies' choice and ``high``."""
    choices = [_under(sweep_stem, low), _studies(), _under(sweep_stem, high)]
    assert all(len(c) == 12 for c in choices)
    return {name: [c[name] for c in choices] for name in choices[1]}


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
    for name, runs in _three("ramp_time", "ramp_time=0.5", "ramp_time=2").items():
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
    for name, runs in _three("spacing", "spacing_elements=20", "spacing_elements=40").items():
        completed = [o for o in runs if o["outcome"] == "completed"]
        counts = [o["nucleations"] for o in completed]
        assert counts == sorted(counts, reverse=True), (name, counts)
        for key in ("propagation_onset", "first_nucleation") if len(completed) > 1 else ():
            times = np.array([o[key] for o in completed])
            assert np.allclose(times, times[0], rtol=1e-9, equal_nan=True), (name, key, times)


def _onset_or_never(observed: dict) -> float:
    """The onset of propagation; inf for a run that reached its end without one, nan (not
    known) for a run that stopped early without one."""
    onset = observed["propagation_onset"]
    if math.isnan(onset) and observed["outcome"] == "completed":
        return math.inf
    return onset


def test_a_longer_averaging_length_delays_propagation_and_nucleates_no_fewer(monkeypatch):
    """docs/studies.md: under l_a = 2h, 3h, 4h every case's initial crack propagates later the
    longer l_a (a run that reaches its end without propagating counts as never), and the runs
    of a case that reach their end nucleate no fewer cracks the longer l_a."""
    monkeypatch.chdir(RECORD)
    lengths = _three("averaging_length", "averaging_length=0.02", "averaging_length=0.04")
    for name, runs in lengths.items():
        onsets = [_onset_or_never(o) for o in runs]
        known = [t for t in onsets if not math.isnan(t)]
        # strictly later, but "never" may repeat
        later = [a < b or b == math.inf for a, b in zip(known[:-1], known[1:], strict=True)]
        assert all(later), (name, onsets)
        counts = [o["nucleations"] for o in runs if o["outcome"] == "completed"]
        assert counts == sorted(counts), (name, counts)
    first = [o["first_nucleation"] for o in lengths["tau_middle=0.6"]]
    assert first == sorted(first) and len(set(first)) == 3, first
    short = [runs[0] for runs in lengths.values() if runs[0]["outcome"] == "completed"]
    assert (len(short), sum(o["nucleations"] == 0 for o in short)) == (11, 8)


def test_the_finer_mesh_delays_propagation_a_little_and_nucleates_no_fewer(monkeypatch):
    """docs/studies.md: at 0.0075 mm at the surface (l_a kept at 0.03 mm) every initial crack
    that propagates does so later than at 0.01 mm, the first nucleations move by less than
    0.1 s, and the runs that reach their end on both meshes nucleate no fewer cracks on the
    finer one (the spacing rule counts elements)."""
    monkeypatch.chdir(RECORD)
    coarse = _studies()
    fine = _under("mesh", "surface_size=0.0075, averaging_length=0.03")
    assert len(fine) == 12
    for name, observed in coarse.items():
        pair = [observed, fine[name]]
        onsets = [o["propagation_onset"] for o in pair]
        assert math.isnan(onsets[0]) == math.isnan(onsets[1]), (name, onsets)
        assert math.isnan(onsets[0]) or onsets[0] < onsets[1], (name, onsets)
        first = [o["first_nucleation"] for o in pair]
        assert math.isnan(first[0]) == math.isnan(first[1]), (name, first)
        assert math.isnan(first[0]) or abs(first[1] - first[0]) < 0.1, (name, first)
        if all(o["outcome"] == "completed" for o in pair):
            assert pair[1]["nucleations"] >= pair[0]["nucleations"], name


def test_four_of_the_papers_statements_hold_under_every_choice(monkeypatch):
    """README and docs/studies.md: of the 21 statements, 4 hold under all nine choices (the
    studies' and the eight others): G_shell = 2.0 gives no propagation, Fig. 4's two, and
    G_shell = 3: 0 nucleations; every other nucleation count fails under at least one."""
    monkeypatch.chdir(RECORD)
    verdicts = {(f.figure, f.statement): [f.agrees] for f in
                findings({path.stem: read_study(path) for path in PAPER})}
    for sweep in SENSITIVITY:
        for variant in read_variants(PAPER, sweep).values():
            judged = {(f.figure, f.statement): f.agrees for f in findings(variant)}
            for key, column in verdicts.items():
                column.append(judged.get(key))  # a statement left out is not judged
    assert len(verdicts) == 21 and {len(v) for v in verdicts.values()} == {9}
    holding = sorted(key for key, v in verdicts.items() if all(a is True for a in v))
    assert [figure for figure, _ in holding] == ["Fig. 2", "Fig. 4", "Fig. 4", "Fig. 6"]
    assert "G_shell = 2.0" in holding[0][1] and holding[3][1] == "G_shell = 3: 0 nucleations"
    # every other count fails under some choice
    unrefuted = [statement for (_, statement), v in verdicts.items()
                 if statement.endswith(" nucleations") and False not in v]
    assert unrefuted == ["G_shell = 3: 0 nucleations"], unrefuted
