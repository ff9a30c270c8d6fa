"""The command line: a user's mistake is one message naming the file or key, exit code 2; a run
that fails is one message, exit code 1; nothing of a previous run is overwritten silently.

The cases are in :func:`cases` so that tests/test_cli_mpi.py runs the same ones on 2 ranks.
"""

from dolfinx_xfem import bead
from dolfinx_xfem.bead import BeadStudy, OutputOptions, bead_study_to_toml
from dolfinx_xfem.cli import main
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.time_stepping import TimeStepping

import dataclasses
import json
import logging
import os
import pathlib
import re

import pytest


@pytest.fixture(autouse=True)
def fresh_logging():
    """Each main() logs to this test's captured stderr (its handler is made once per process)."""
    logger = logging.getLogger("dolfinx_xfem")
    level = logger.level
    yield
    for handler in [h for h in logger.handlers if getattr(h, "_dolfinx_xfem", False)]:
        logger.removeHandler(handler)
    logger.setLevel(level)


def small_study(directory: str = "out") -> BeadStudy:
    """A run of two steps on the coarsest bead (about a second)."""
    return dataclasses.replace(
        BeadStudy(), geometry=BeadGeometry(surface_size=0.04, interior_size=0.08),
        time=TimeStepping(end_time=0.04, initial_step=0.02, max_step=0.02,
                          equilibrium_tolerance=0.0),
        output=OutputOptions(directory=directory, vtx=False, pictures=False, picture_times=[]))


def edited(text: str, old: str, new: str, after: str = "") -> str:
    """``text`` with the first ``old`` after ``after`` replaced by ``new``."""
    start = text.index(after) if after else 0
    i = text.index(old, start)
    return text[:i] + new + text[i + len(old):]


def cases(root: pathlib.Path) -> dict[str, tuple[list[str], int, str, str | None]]:
    """Files for every probe of issue 10 in ``root``: name → (argv, exit code, message regex,
    what to deny: None, "read" (the study) or "write" (the output folder))."""
    root.mkdir(parents=True, exist_ok=True)
    text = bead_study_to_toml(small_study(str(root / "out")))

    def study(name: str, content: str | bytes) -> str:
        path = root / name
        path.write_bytes(content if isinstance(content, bytes) else content.encode())
        return str(path)

    good = study("good.toml", text)
    (root / "folder.toml").mkdir(exist_ok=True)
    (root / "a_file").write_text("not a folder")
    previous = root / "previous"
    previous.mkdir(exist_ok=True)
    (previous / "history.csv").write_text("time\n0\n")
    (root / "locked").mkdir(exist_ok=True)
    existing = study("existing.toml", "# my edited study\n")
    failing = edited(edited(text, "max_rejections = 20", "max_rejections = 1"),
                     "error_tolerance = 0.002", "error_tolerance = 1e-09")
    q = re.escape
    return {
        "missing": (["run", str(root / "nope.toml")], 2,
                    rf"study file {q(str(root / 'nope.toml'))} does not exist", None),
        "directory": (["run", str(root / "folder.toml")], 2,
                      rf"study file {q(str(root / 'folder.toml'))} is a folder, not a file", None),
        "unreadable": (["run", good], 2,
                       rf"study file {q(good)} cannot be read: Permission denied", "read"),
        "not_utf8": (["run", study("latin1.toml", text.replace("Δt", "dt").encode()
                                   .replace(b"[geometry]", b"# \xe9\n[geometry]"))], 2,
                     rf"study file {q(str(root / 'latin1.toml'))} is not UTF-8 text: byte 0xe9 "
                     r"on line 1", None),
        "not_toml": (["run", study("broken.toml", text.replace("[geometry]", "[geometry"))], 2,
                     rf"study file {q(str(root / 'broken.toml'))} is not valid TOML", None),
        "nan_picture_time": (
            ["run", study("nan.toml", text.replace("picture_times = []", "picture_times = [nan]"))],
            2, r"nan\.toml: \[output\] OutputOptions\.picture_times\[0\] = nan must be a finite "
               r"time >= 0", None),
        "negative_picture_time": (
            ["run", study("neg.toml", text.replace("picture_times = []",
                                                   "picture_times = [1.0, -2]"))],
            2, r"OutputOptions\.picture_times\[1\] = -2\.0 must be a finite time >= 0", None),
        "charge_mismatch": (
            ["run", study("charge.toml", edited(text, "fixed_charge_density = 0.000332",
                                                "fixed_charge_density = 0.0001",
                                                after="[materials.core]"))],
            2, r"charge\.toml: a stress-free start needs the same .*fixed_charge_density.*; got "
               r"materials\.core\.fixed_charge_density = 0\.0001 \(mu0 = -0\.0385572 MPa\), "
               r"materials\.middle\.fixed_charge_density = 0\.000332", None),
        "mesh_too_fine": (
            ["run", study("fine.toml", text.replace("surface_size = 0.04",
                                                    "surface_size = 1e-05"))],
            2, r"fine\.toml: geometry\.surface_size = 1e-05 mm and geometry\.interior_size = "
               r"0\.08 mm give about 3\.4\de\+09 cells, more than the limit of 1000000 cells "
               r"\(dolfinx_xfem\.meshes\.MAX_BEAD_CELLS", None),
        "max_cells": (["run", good, "--max-cells", "100"], 2,
                      r"give about 779 cells, more than the limit of 100 cells", None),
        "output_is_a_file": (["run", good, "--output", str(root / "a_file")], 2,
                             rf"run folder {q(str(root / 'a_file'))} is a file, not a folder",
                             None),
        "output_below_a_file": (["run", good, "--output", str(root / "a_file" / "out")], 2,
                                rf"cannot create run folder {q(str(root / 'a_file' / 'out'))}: "
                                "Not a directory", None),
        "output_unwritable": (["run", good, "--output", str(root / "locked")], 2,
                              rf"run folder {q(str(root / 'locked'))} is not writable: "
                              "Permission denied", "write"),
        "results_exist": (["run", good, "--output", str(previous)], 2,
                          rf"run folder {q(str(previous))} already holds results \(history\.csv"
                          r"\); pass --overwrite to replace them, or choose another output "
                          "folder", None),
        "run_fails": (["run", study("failing.toml", failing), "--output", str(root / "failing"),
                       "--no-progress", "--quiet"], 1,
                      r"dolfinx-xfem: run failed: 1 steps rejected in a row at t = 0\.0 s.*time "
                      r"error .*\(the results so far are in .*failing\)", None),
        "template_exists": (["template", existing], 2,
                            rf"{q(existing)} exists: pass --overwrite to replace it", None),
        "template_into_a_folder": (["template", str(root)], 2,
                                   rf"{q(str(root))} is a folder: name the study file", None),
    }


def denied(monkeypatch, what: str, argv: list[str]) -> None:
    """Deny reading the study or writing the output folder (as root, chmod would not)."""
    from dolfinx_xfem import run_folder

    if what == "read":
        target = pathlib.Path(argv[1])
        read_bytes = pathlib.Path.read_bytes

        def read(self):
            if self == target:
                raise PermissionError(13, "Permission denied", str(self))
            return read_bytes(self)

        monkeypatch.setattr(pathlib.Path, "read_bytes", read)
    elif what == "write":
        target = argv[argv.index("--output") + 1]
        mkstemp = run_folder.tempfile.mkstemp

        def make(*args, dir=None, **kwargs):
            if str(dir) == target:
                raise PermissionError(13, "Permission denied", str(dir))
            return mkstemp(*args, dir=dir, **kwargs)

        monkeypatch.setattr(run_folder.tempfile, "mkstemp", make)


CASE_NAMES = ["missing", "directory", "unreadable", "not_utf8", "not_toml", "nan_picture_time",
              "negative_picture_time", "charge_mismatch", "mesh_too_fine", "max_cells",
              "output_is_a_file", "output_below_a_file", "output_unwritable", "results_exist",
              "run_fails", "template_exists", "template_into_a_folder"]


@pytest.mark.parametrize("name", CASE_NAMES)
def test_every_mistake_is_one_message(tmp_path, capsys, monkeypatch, name):
    argv, code, message, deny = cases(tmp_path)[name]
    if deny:
        denied(monkeypatch, deny, argv)
    assert main(argv) == code
    err = capsys.readouterr().err
    print(err)
    lines = [line for line in err.splitlines() if line.startswith("dolfinx-xfem: ")]
    assert len(lines) == 1, err
    assert re.search(message, lines[0]), lines[0]
    assert "Traceback" not in err


def test_the_case_list_is_complete(tmp_path):
    assert sorted(cases(tmp_path)) == sorted(CASE_NAMES)


def test_template_writes_and_overwrites_only_when_asked(tmp_path, capsys):
    path = tmp_path / "s.toml"
    assert main(["template", str(path)]) == 0
    assert bead.load_bead_study(path) == BeadStudy()
    path.write_text("# edited\n")
    assert main(["template", str(path)]) == 2
    assert path.read_text() == "# edited\n"
    assert main(["template", str(path), "--overwrite"]) == 0
    assert bead.load_bead_study(path) == BeadStudy()


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads any file")
def test_an_unreadable_study_file(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(bead_study_to_toml(small_study()))
    path.chmod(0)
    assert main(["run", str(path)]) == 2
    assert f"study file {path} cannot be read: Permission denied" in capsys.readouterr().err


def test_a_rerun_is_refused_and_overwrite_replaces_the_previous_run(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(bead_study_to_toml(small_study(str(tmp_path / "out"))))
    out = tmp_path / "out"
    run = ["run", str(path), "--no-progress", "--quiet"]
    assert main(run) == 0, capsys.readouterr().err
    assert (out / "study.toml").read_text() == path.read_text()
    record = json.loads((out / "provenance.json").read_text())
    assert record["outcome"] == "completed" and record["ended"] >= record["started"]
    history = (out / "history.csv").read_text()
    (out / "bead_hoop_stress_t0005p0000.png").write_text("a picture of the first run")
    (out / "notes.txt").write_text("mine")
    capsys.readouterr()
    assert main(run) == 2
    assert "already holds results" in capsys.readouterr().err
    assert (out / "history.csv").read_text() == history
    assert main([*run, "--overwrite"]) == 0
    assert not (out / "bead_hoop_stress_t0005p0000.png").exists()  # no picture of the old run
    assert (out / "notes.txt").read_text() == "mine"
    assert json.loads((out / "provenance.json").read_text())["started"] >= record["ended"]


@pytest.mark.skipif(not hasattr(bead, "resume_bead_study"), reason="resume not written yet")
def test_resume_refuses_a_folder_that_is_not_a_run(tmp_path, capsys):
    assert main(["run", "--resume", str(tmp_path)]) == 2
    assert f"{tmp_path} is not a run folder" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "message"), [
    (["run"], "give either STUDY or --resume FOLDER"),
    (["run", "s.toml", "--resume", "out"], "give either STUDY or --resume FOLDER"),
    (["run", "--resume", "out", "--overwrite"], "no --output or --overwrite"),
    (["run", "s.toml", "--max-cells", "0"], "must be a positive integer"),
])
def test_usage_errors(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(argv)
    assert exit_.value.code == 2
    assert message in capsys.readouterr().err
