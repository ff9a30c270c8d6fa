"""The sweep runner: ``dolfinx-xfem sweep FILE`` runs cases at once, resumes, reports failures.

The cases are a coarse bead without cracks for 0.5–2 s (a few seconds each), so that the runner
is what is tested: its results are compared with single runs of the same studies, which on one
rank must agree to the last bit (asserted to 1e-12 of each column's largest value).
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead import BeadStudy, OutputOptions, bead_study_to_toml
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.output import read_csv
from dolfinx_xfem.sweep import load_sweep
from dolfinx_xfem.time_stepping import TimeStepping

import csv
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

MODULI = [2.0, 3.0, 4.0]


def _write_base(folder: pathlib.Path, end_time: float = 0.5) -> pathlib.Path:
    study = BeadStudy(
        geometry=BeadGeometry(surface_size=0.04, interior_size=0.08),
        time=TimeStepping(end_time=end_time, initial_step=0.05, max_step=0.1,
                          equilibrium_tolerance=0.0),
        output=OutputOptions(directory="unused", vtx=False, pictures=False, picture_times=[],
                             checkpoint_every=4))
    path = folder / "base.toml"
    path.write_text(bead_study_to_toml(study), encoding="utf-8")
    return path


def _write_sweep(folder: pathlib.Path, body: str, name: str = "sweep.toml") -> pathlib.Path:
    path = folder / name
    path.write_text(body, encoding="utf-8")
    return path


def _grid_sweep(folder, directory="results", workers=2, moduli=MODULI):
    return _write_sweep(folder, f"""
[sweep]
name = "shell modulus"
base = "base.toml"
directory = "{directory}"
workers = {workers}

[grid]
"materials.shell.shear_modulus" = {moduli}
""")


def _sweep(folder, *arguments, **kwargs):
    return subprocess.run([sys.executable, "-m", "dolfinx_xfem", "sweep", *map(str, arguments)],
                          cwd=folder, capture_output=True, text=True, timeout=600, **kwargs)


def _summary(path: pathlib.Path) -> list[dict]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _history(folder: pathlib.Path) -> np.ndarray:
    with open(folder / "history.csv", newline="") as f:
        return np.array([[float(v) for v in row] for row in list(csv.reader(f))[1:]])


def _provenance(folder: pathlib.Path) -> dict:
    return json.loads((folder / "provenance.json").read_text(encoding="utf-8"))


def _assert_same_history(a: pathlib.Path, b: pathlib.Path) -> None:
    history_a, history_b = _history(a), _history(b)
    assert history_a.shape == history_b.shape
    scale = np.maximum(np.abs(history_a).max(axis=0), 1e-300)
    assert np.all(np.abs(history_a - history_b).max(axis=0) <= 1e-12 * scale)


def _interval(folder: pathlib.Path) -> tuple[float, float]:
    """When the sweep started and ended the case's process (its case.json)."""
    record = json.loads((folder / "case.json").read_text(encoding="utf-8"))
    return record["started"], record["ended"]


def test_cases_run_at_once_and_equal_single_runs(tmp_path):
    _write_base(tmp_path)
    _grid_sweep(tmp_path)
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 0, result.stderr
    rows = _summary(tmp_path / "results" / "sweep.summary.csv")
    assert [r["case"] for r in rows] == [f"shear_modulus={m:g}" for m in MODULI]
    assert all(r["status"] == "completed" and r["end_time [s]"] == "0.5" for r in rows)
    intervals = [_interval(tmp_path / "results" / r["case"]) for r in rows]
    starts, ends = zip(*intervals, strict=True)
    assert sorted(starts)[1] < min(ends)  # two ran at the same time
    # a single run of the same study, outside the sweep
    case = tmp_path / "results" / rows[1]["case"]
    single = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "run", str(case / "case.toml"),
                             "--output", str(tmp_path / "single"), "--no-progress", "--quiet"],
                            capture_output=True, text=True, timeout=600)
    assert single.returncode == 0, single.stderr
    _assert_same_history(case, tmp_path / "single")
    # the summary's numbers are the run's: the final fluid uptake and the stiffer, the less
    uptake = [float(r["fluid_uptake [mm²]"]) for r in rows]
    assert uptake[1] == read_csv(tmp_path / "single" / "history.csv")[-1]["fluid_uptake"]
    assert uptake[0] > uptake[1] > uptake[2]
    # run again: nothing to do, nothing rerun
    again = _sweep(tmp_path, "sweep.toml")
    assert again.returncode == 0, again.stderr
    assert "0 to run" in again.stderr
    assert [_interval(tmp_path / "results" / r["case"]) for r in rows] == intervals


def test_killed_sweep_resumes_and_skips_finished_cases(tmp_path):
    _write_base(tmp_path, end_time=2.0)
    _grid_sweep(tmp_path, workers=1, moduli=[2.0, 3.0])
    first, second = (tmp_path / "results" / f"shear_modulus={m}" for m in (2, 3))
    process = subprocess.Popen([sys.executable, "-m", "dolfinx_xfem", "sweep", "sweep.toml",
                                "--quiet"], cwd=tmp_path, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    try:  # kill the sweep and its case once the second case has written a checkpoint
        while not (second / "checkpoint.h5").exists():
            assert process.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    assert _provenance(first)["outcome"] == "completed"
    assert _provenance(second)["outcome"] == "running"
    started = _provenance(first)["started"]
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 0, result.stderr
    assert "1 to run" in result.stderr
    assert _provenance(first)["started"] == started and len(_provenance(first)["segments"]) == 1
    assert len(_provenance(second)["segments"]) == 2  # resumed from its checkpoint
    assert [r["status"] for r in _summary(tmp_path / "results" / "sweep.summary.csv")] == [
        "completed", "completed"]
    # as an uninterrupted sweep
    _grid_sweep(tmp_path, directory="whole", moduli=[3.0])
    assert _sweep(tmp_path, "sweep.toml").returncode == 0
    _assert_same_history(second, tmp_path / "whole" / "shear_modulus=3")


def test_sweep_on_a_dask_cluster_gives_the_same_results(tmp_path):
    distributed = pytest.importorskip("distributed", reason="the cluster extra (dask)")
    _write_base(tmp_path)
    _grid_sweep(tmp_path, moduli=[2.0, 4.0])
    assert _sweep(tmp_path, "sweep.toml").returncode == 0
    _grid_sweep(tmp_path, directory="on_dask", moduli=[2.0, 4.0])
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                                  protocol="tcp", dashboard_address=None) as cluster:
        result = _sweep(tmp_path, "sweep.toml", "--scheduler", cluster.scheduler_address)
    assert result.returncode == 0, result.stderr
    assert "scheduler tcp://" in result.stderr
    local, remote = (_summary(tmp_path / d / "sweep.summary.csv") for d in ("results", "on_dask"))
    assert [r["case"] for r in remote] == [r["case"] for r in local]
    for a, b in zip(local, remote, strict=True):
        _assert_same_history(tmp_path / "results" / a["case"], tmp_path / "on_dask" / b["case"])


def test_a_failing_case_is_reported_and_the_others_run(tmp_path):
    _write_base(tmp_path)
    _write_sweep(tmp_path, """
[sweep]
name = "one fails"
base = "base.toml"
directory = "results"

[[cases]]
name = "fails"
"loading.ramp_time" = 0.0
"time.initial_step" = 0.5
"time.max_step" = 0.5
"time.max_rejections" = 1

[[cases]]
name = "fine"
""")
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 1
    assert "1 of 2 cases failed: results/fails" in result.stderr
    assert "1 steps rejected in a row" in result.stderr  # the case's own reason
    rows = {r["case"]: r for r in _summary(tmp_path / "results" / "sweep.summary.csv")}
    assert rows["fails"]["status"] == "failed" and rows["fails"]["exit_code"] == "1"
    assert rows["fine"]["status"] == "completed"
    assert "1 steps rejected in a row" in (tmp_path / "results" / "fails" / "case.log"
                                               ).read_text()
    again = _sweep(tmp_path, "sweep.toml")  # a failed case is finished: not run again
    assert again.returncode == 1 and "0 to run" in again.stderr
    retried = _sweep(tmp_path, "sweep.toml", "--retry-failed")
    assert retried.returncode == 1 and "1 to run" in retried.stderr
    assert "[2/2] results/fails: failed" in retried.stderr  # counted once, when it ends again


BAD_SWEEPS = {
    "no [sweep]": ("[grid]\n'time.end_time' = [1.0]\n", "missing table [sweep]"),
    "unknown key": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\ncores=2\n",
                    "unknown key(s) ['sweep.cores']"),
    "missing key": ("[sweep]\nname='a'\nbase='base.toml'\n", "missing key(s) ['sweep.directory']"),
    "no base": ("[sweep]\nname='a'\nbase='nowhere.toml'\ndirectory='r'\n",
                "base study"),
    "grid of a value": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\n"
                        "[grid]\n'time.end_time' = 1.0\n", "grid.time.end_time must be a "
                        "non-empty list"),
    "unknown study key": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\n"
                          "[grid]\n'materials.shell.shear_modulu' = [1.0]\n",
                          "the base study has no key materials.shell.shear_modulu"),
    "invalid value": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\n"
                      "[grid]\n'materials.shell.shear_modulus' = [1.0, -1.0]\n",
                      "case 'shear_modulus=-1'"),
    "same name twice": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\n"
                        "[grid]\n'time.end_time' = [1.0, 1.0]\n", "two cases have the name"),
    "output folder": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\n"
                      "[[cases]]\n'output.directory' = 'x'\n", "cannot set output.directory"),
    "no ranks": ("[sweep]\nname='a'\nbase='base.toml'\ndirectory='r'\nranks=0\n",
                 "sweep.ranks must be at least 1"),
    "not TOML": ("[sweep\n", "is not valid TOML"),
}


@pytest.mark.parametrize("kind", sorted(BAD_SWEEPS))
def test_bad_sweep_files_are_refused_with_one_message(tmp_path, kind):
    body, message = BAD_SWEEPS[kind]
    _write_base(tmp_path)
    _write_sweep(tmp_path, body)
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert not (tmp_path / "r").exists()  # nothing was made


def test_a_folder_of_another_case_is_refused(tmp_path):
    _write_base(tmp_path)
    _grid_sweep(tmp_path, moduli=[2.0])
    folder = tmp_path / "results" / "shear_modulus=2"
    folder.mkdir(parents=True)
    (folder / "case.toml").write_text("# another study\n")
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 2 and "holds another study" in result.stderr
    assert (folder / "case.toml").read_text() == "# another study\n"


def test_a_folder_whose_study_differs_only_in_its_comments_is_the_case(tmp_path):
    """A folder written by a version whose fields' docstrings (the study's comments) differ."""
    _write_base(tmp_path)
    _grid_sweep(tmp_path, moduli=[2.0])
    case = load_sweep(tmp_path / "sweep.toml").cases[0]
    folder = tmp_path / "results" / "shear_modulus=2"
    folder.mkdir(parents=True)
    text = re.sub(r"#.*", "# said otherwise", case.study_text)
    assert text != case.study_text
    (folder / "case.toml").write_text(text)
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 0, result.stderr
    assert (folder / "case.toml").read_text() == text  # kept as it was


@pytest.mark.mpi
def test_a_case_runs_on_two_ranks(tmp_path):
    _write_base(tmp_path)
    _write_sweep(tmp_path, """
[sweep]
name = "two ranks"
base = "base.toml"
directory = "results"
ranks = 2
""")
    result = _sweep(tmp_path, "sweep.toml")
    assert result.returncode == 0, result.stderr
    record = _provenance(tmp_path / "results" / "base")
    assert record["outcome"] == "completed" and record["segments"][0]["ranks"] == 2


def test_sweeps_sharing_a_folder_run_a_common_case_once(tmp_path):
    _write_base(tmp_path)
    _write_sweep(tmp_path, """
[sweep]
name = "first"
base = "base.toml"
directory = "results"

[[cases]]
name = "baseline"

[[cases]]
name = "soft shell"
"materials.shell.shear_modulus" = 2.0
""", "first.toml")
    _write_sweep(tmp_path, """
[sweep]
name = "second"
base = "base.toml"
directory = "results"

[[cases]]
name = "baseline"

[[cases]]
name = "weak middle"
"materials.middle.ultimate_strength" = 0.3
""", "second.toml")
    # a case of another name and directory, but the study of "soft shell": a link to it
    _write_sweep(tmp_path, """
[sweep]
name = "elsewhere"
base = "base.toml"
directory = "other"

[[cases]]
name = "reference"

[grid]
"materials.shell.shear_modulus" = [2.0]
""", "elsewhere.toml")
    result = _sweep(tmp_path, "first.toml", "second.toml", "elsewhere.toml")
    assert result.returncode == 0, result.stderr
    assert "3 cases, 3 to run" in result.stderr
    first, second = (_summary(tmp_path / "results" / f"{n}.summary.csv")
                     for n in ("first", "second"))
    assert [r["case"] for r in first] == ["baseline", "soft_shell"]
    assert [r["case"] for r in second] == ["baseline", "weak_middle"]
    assert first[0]["fluid_uptake [mm²]"] == second[0]["fluid_uptake [mm²]"]
    assert len(_provenance(tmp_path / "results" / "baseline")["segments"]) == 1
    link = tmp_path / "other" / "reference,shear_modulus=2"
    assert link.is_symlink() and link.resolve() == (tmp_path / "results" / "soft_shell").resolve()
    elsewhere = _summary(tmp_path / "other" / "elsewhere.summary.csv")
    assert [r["case"] for r in elsewhere] == ["reference,shear_modulus=2"]
    assert elsewhere[0]["fluid_uptake [mm²]"] == first[1]["fluid_uptake [mm²]"] != ""
    again = _sweep(tmp_path, "elsewhere.toml", "first.toml")
    assert again.returncode == 0 and "2 cases, 0 to run" in again.stderr, again.stderr
    (tmp_path / "results" / "soft_shell").rename(tmp_path / "results" / "moved")
    dangling = _sweep(tmp_path, "elsewhere.toml")
    assert dangling.returncode == 2 and "does not exist: remove the link" in dangling.stderr
    # the same name for another study is refused, before anything runs
    _write_sweep(tmp_path, """
[sweep]
name = "third"
base = "base.toml"
directory = "results"

[[cases]]
name = "baseline"
"time.end_time" = 0.4
""", "third.toml")
    refused = _sweep(tmp_path, "first.toml", "third.toml")
    assert refused.returncode == 2 and "different studies" in refused.stderr


def test_a_case_left_running_by_a_killed_sweep_is_left_to_it(tmp_path):
    _write_base(tmp_path, end_time=30.0)  # it runs on well after the next sweep starts (~1 s)
    _grid_sweep(tmp_path, workers=1, moduli=[2.0])
    case = tmp_path / "results" / "shear_modulus=2"
    process = subprocess.Popen([sys.executable, "-m", "dolfinx_xfem", "sweep", "sweep.toml",
                                "--quiet"], cwd=tmp_path, stdout=subprocess.DEVNULL,
                               stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while not (case / "history.csv").exists():  # the case runs
        assert process.poll() is None and time.monotonic() < deadline
        time.sleep(0.02)
    process.kill()  # the sweep alone: its case goes on, holding case.lock
    process.wait()
    busy = _sweep(tmp_path, "sweep.toml")
    assert busy.returncode == 1 and "is being run by another process" in busy.stderr
    while _provenance(case)["outcome"] == "running":  # the orphan finishes the case
        assert time.monotonic() < deadline
        time.sleep(0.1)
    time.sleep(1.0)  # and exits
    again = _sweep(tmp_path, "sweep.toml")
    assert again.returncode == 0 and "0 to run" in again.stderr, again.stderr
    assert _provenance(case)["outcome"] == "completed"
    assert len(_provenance(case)["segments"]) == 1  # run once, by the orphan
