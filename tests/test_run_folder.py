"""The run folder: nothing of a previous run overwritten silently, and a provenance record."""

from dolfinx_xfem import run_folder
from dolfinx_xfem.run_folder import RunFolder, RunFolderError

import json
import os
import pathlib
import subprocess
import sys

import pytest
from mpi4py import MPI

COMM = MPI.COMM_SELF
ROOT = pathlib.Path(__file__).parents[1]
STUDY = "[geometry]\nouter_radius = 0.5\n"


def record(folder):
    return json.loads((folder / "provenance.json").read_text())


def test_a_new_folder_gets_the_study_and_a_provenance_record(tmp_path):
    folder = RunFolder.create(tmp_path / "a" / "b", COMM, study_text=STUDY)
    assert folder.path == tmp_path / "a" / "b" and folder.segment == 0
    assert folder.study_path.read_text() == STUDY
    r = record(folder.path)
    assert r["outcome"] == "running" and r["ended"] is None
    for name in ("dolfinx_xfem", "dolfinx", "petsc4py", "mpi4py", "python", "petsc", "mpi"):
        assert r["versions"][name], name
    (segment,) = r["segments"]
    assert segment["command_line"] == sys.argv and segment["ranks"] == 1
    assert segment["host"] and segment["started"].endswith("+00:00")  # ISO 8601, UTC
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True)
    commit = (segment["source_commit"] or "").split("+")[0]
    assert commit == (head.stdout.strip() if head.returncode == 0 else "")  # None: not in git
    assert r["started"] == segment["started"]
    folder.finish("completed", "all well")
    r = record(folder.path)
    assert r["outcome"] == "completed" and r["message"] == "all well" and r["ended"]
    assert r["segments"][0]["outcome"] == "completed"
    assert not [p for p in folder.path.iterdir() if p.name.endswith(".tmp")]


def test_finish_knows_three_outcomes(tmp_path):
    folder = RunFolder.create(tmp_path, COMM, study_text=STUDY)
    with pytest.raises(ValueError, match="outcome must be one of"):
        folder.finish("done")


@pytest.mark.parametrize("name", ["provenance.json", "history.csv", "events.csv", "u.bp",
                                  "bead_t0001.png", "checkpoint.h5", "checkpoint_3.h5"])
def test_a_folder_with_results_is_refused(tmp_path, name):
    (tmp_path / name).write_text("old")
    with pytest.raises(RunFolderError, match=rf"run folder {tmp_path} already holds results "
                                             rf"\({name}\); pass --overwrite"):
        RunFolder.create(tmp_path, COMM, study_text=STUDY)
    assert (tmp_path / name).read_text() == "old"


def test_overwrite_removes_the_previous_run_and_nothing_else(tmp_path):
    first = RunFolder.create(tmp_path, COMM, study_text="old = 1\n")
    first.finish("failed", "it broke")
    (tmp_path / "history.csv").write_text("t\n0\n")
    (tmp_path / "stress.bp").mkdir()
    (tmp_path / "stress.bp" / "md.idx").write_text("x")
    (tmp_path / "bead_hoop_stress_t0001p0000.png").write_text("old picture")
    (tmp_path / "checkpoint").mkdir()
    (tmp_path / "notes.txt").write_text("mine")
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "data.csv").write_text("mine too")  # only the top level is a run's
    folder = RunFolder.create(tmp_path, COMM, study_text=STUDY, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        "mine", "notes.txt", "provenance.json", "study.toml"]
    assert folder.study_path.read_text() == STUDY
    assert record(tmp_path)["outcome"] == "running"
    assert (tmp_path / "mine" / "data.csv").exists()


def test_files_no_run_wrote_are_never_removed(tmp_path):
    (tmp_path / "holiday.png").write_text("a user's picture")
    with pytest.raises(RunFolderError, match=r"holds files that no run wrote \(holiday.png"):
        RunFolder.create(tmp_path, COMM, study_text=STUDY, overwrite=True)
    assert (tmp_path / "holiday.png").exists()


def test_a_users_own_study_file_in_the_folder(tmp_path):
    (tmp_path / "study.toml").write_text(STUDY)  # the same study: kept, the run goes on
    RunFolder.create(tmp_path, COMM, study_text=STUDY)
    other = tmp_path / "other"
    other.mkdir()
    (other / "study.toml").write_text("something else")
    with pytest.raises(RunFolderError, match=r"holds a study.toml that is not this run's study"):
        RunFolder.create(other, COMM, study_text=STUDY, overwrite=True)
    assert (other / "study.toml").read_text() == "something else"


def test_a_file_is_not_a_folder(tmp_path):
    (tmp_path / "f").write_text("x")
    with pytest.raises(RunFolderError, match=rf"run folder {tmp_path / 'f'} is a file"):
        RunFolder.create(tmp_path / "f", COMM, study_text=STUDY)
    with pytest.raises(RunFolderError, match=rf"cannot create run folder {tmp_path / 'f'}/sub: "
                                             "Not a directory"):
        RunFolder.create(tmp_path / "f" / "sub", COMM, study_text=STUDY)


def test_an_unwritable_folder_is_named(tmp_path, monkeypatch):
    def denied(*args, dir=None, **kwargs):
        raise PermissionError(13, "Permission denied", str(dir))

    monkeypatch.setattr(run_folder.tempfile, "mkstemp", denied)  # root may write anywhere
    with pytest.raises(RunFolderError, match=rf"run folder {tmp_path} is not writable: "
                                             "Permission denied"):
        RunFolder.create(tmp_path, COMM, study_text=STUDY)


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into a read-only folder")
def test_a_read_only_folder_is_refused(tmp_path):
    tmp_path.chmod(0o500)
    try:
        with pytest.raises(RunFolderError, match="is not writable"):
            RunFolder.create(tmp_path, COMM, study_text=STUDY)
    finally:
        tmp_path.chmod(0o700)


def test_a_killed_write_leaves_the_old_record(tmp_path, monkeypatch):
    folder = RunFolder.create(tmp_path, COMM, study_text=STUDY)
    before = (tmp_path / "provenance.json").read_text()

    def killed(*args):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_folder.os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        folder.finish("completed")
    assert (tmp_path / "provenance.json").read_text() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["provenance.json", "study.toml"]


def test_reopen_appends_a_segment(tmp_path):
    RunFolder.create(tmp_path, COMM, study_text=STUDY).finish("interrupted")
    folder = RunFolder.reopen(tmp_path, COMM)
    assert folder.segment == 1 and folder.study_path.read_text() == STUDY
    r = record(tmp_path)
    assert r["outcome"] == "running" and len(r["segments"]) == 2
    assert r["segments"][1]["previous_outcome"] == "interrupted"
    folder.finish("completed")
    r = record(tmp_path)
    assert [s["outcome"] for s in r["segments"]] == ["interrupted", "completed"]


def test_reopen_needs_a_run_folder(tmp_path):
    with pytest.raises(RunFolderError, match=rf"run folder {tmp_path / 'no'} does not exist"):
        RunFolder.reopen(tmp_path / "no", COMM)
    with pytest.raises(RunFolderError, match=rf"{tmp_path} is not a run folder: it has no "
                                             "provenance.json"):
        RunFolder.reopen(tmp_path, COMM)
    (tmp_path / "provenance.json").write_text("{broken")
    with pytest.raises(RunFolderError, match="is not a provenance record"):
        RunFolder.reopen(tmp_path, COMM)
    other = tmp_path / "other"
    RunFolder.create(other, COMM, study_text=STUDY)
    (other / "study.toml").unlink()
    with pytest.raises(RunFolderError, match=rf"run folder {other} has no study.toml"):
        RunFolder.reopen(other, COMM)
