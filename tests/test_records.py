"""The reproduction report in the docs is the one the committed record of the studies gives.

``records/`` holds the text results of the last run of the shipped studies (records/README.md);
``docs/reproduction/report.md`` quotes their numbers. Regenerating the report from the record
must give that page, word for word: a page edited by hand, or a record changed without its
page, fails here.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.reproduction import write_report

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
