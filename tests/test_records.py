"""The reproduction report in the docs is the one the committed record of the studies gives.

``records/`` holds the text results of the last run of the shipped studies (records/README.md);
``docs/reproduction/report.md`` quotes their numbers. Regenerating the report from the record
must give that page, word for word: a page edited by hand, or a record changed without its
page, fails here. What docs/studies.md reads off the record is asserted on it here too.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead_results import run_observables
from dolfinx_xfem.reproduction import write_report
from dolfinx_xfem.sweep import load_sweep

import math
import pathlib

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


def test_with_bath_fluid_in_the_cracks_no_crack_grows_or_nucleates(monkeypatch):
    """docs/studies.md: under π_d = 0 every case runs to 6 s, no crack propagates or nucleates."""
    monkeypatch.chdir(RECORD)
    sweep = load_sweep(ROOT / "studies" / "sensitivity" / "crack_fluid.toml")
    assert len(sweep.cases) == 12
    for case in sweep.cases:
        observed = run_observables(sweep.folder(case))
        assert observed["outcome"] == "completed" and observed["end_time"] == 6.0, case.name
        assert math.isnan(observed["propagation_onset"]), case.name
        assert observed["nucleations"] == 0 and observed["initial_crack_growth"] == 0, case.name
