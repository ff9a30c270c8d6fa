"""A run killed with SIGKILL and resumed from its checkpoint ends as the uninterrupted run.

The checkpoint holds the state to the last bit, the time loop's state included. On one rank
the resumed run therefore repeats the uninterrupted one exactly (compared to the last bit).
On 2 ranks two uninterrupted runs differ themselves (measured: up to 1e-12 of a history
column; MUMPS schedules its parallel factorisation dynamically, so its sums come in another
order), and a run resumed on another number of ranks sums in another order anyway: there the
comparison is to 1e-12 relative, of each column's scale, where the scale is that of the
numbers the column is computed from:

* stresses and potentials [MPa]: at least |μ₀| (0.35 MPa), the size of μ and π that the total
  stress and the boundary potential are made of;
* the swelling area ∫ J dΩ₀ − A: its largest value plus the bead's area A = π R²;
* the fluid uptake, the sum over the steps of the held mass rows' residual: the same. With
  η = 1 the mass rows sum to ∫(J − J_n) dΩ₀ (+ the cracks' change), so the held rows equal that
  less the free rows' residual, which Newton leaves at a size set by ∫ J φ_i dΩ₀ in every row:
  the uptake is resolved as the swelling area is (measured, the cracked run resumed from 2
  ranks on 1: 6.7e-15 mm² on one machine, 2.9e-14 mm² on another, 1.03e-12 of the uptake's own
  largest value);
* dt, the controller's output, and t, the sum of the dt: dt_next = dt · 0.9 √(tol / e) with
  e = |μ − μ_pred| / scale ≈ tol, so a relative change δ of μ changes e by δ / tol and dt by
  δ / (2 tol): these are compared to 1e-12 / (2 × error_tolerance).
"""

import csv
import json
import shutil
import subprocess
import sys

import h5py
import numpy as np
import pytest
from mpi_scripts import HERE, mpiexec, run_json

TOLERANCE = 1e-12
DT_TOLERANCE = TOLERANCE / (2 * 2e-3)  # the studies' error_tolerance is 2e-3


def _run(ranks, *arguments):
    return subprocess.run([*mpiexec(ranks), sys.executable, str(HERE / "resume_script.py"),
                           *arguments], capture_output=True, text=True, timeout=600, cwd=HERE)


def _history(folder):
    with open(folder / "history.csv") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(v) for v in r] for r in rows[1:]])


def _events(folder):
    """Rows of events.csv: time, crack, kind, then numbers."""
    with open(folder / "events.csv") as f:
        rows = list(csv.reader(f))[1:]
    return [[float(r[0]), *r[1:]] for r in rows]


def _final_state(folder):
    with h5py.File(folder / "checkpoint.h5", "r") as f:
        return f["functions/state"][()]


def _assert_same_run(a, b, exact: bool, tolerance: float = TOLERANCE):
    """The histories and final states of two runs: equal, or to ``tolerance`` (module doc).

    Across partitions the Newton iterations are not compared: modified Newton's choice to keep
    or assemble the Jacobian compares a residual ratio with a threshold, and round-off of
    another partition flips it where the ratio is close to it (measured on the growing bead:
    steps with two iterations more or fewer); the steps' results are compared.
    """
    header_a, history_a = _history(a)
    header_b, history_b = _history(b)
    assert header_a == header_b
    assert history_a.shape == history_b.shape
    state_a, state_b = _final_state(a), _final_state(b)
    if exact:
        assert np.array_equal(history_a, history_b)
        assert np.array_equal(state_a, state_b)
        return
    names = np.array([column.split(" [")[0] for column in header_a])
    units = np.array([column.split(" [")[-1] if " [" in column else "" for column in header_a])
    iterations = names == "newton_iterations"
    scale = np.maximum(np.abs(history_a), 1e-300).max(axis=0)
    mu0 = abs(history_a[0, names == "boundary_chemical_potential"][0])
    scale[units == "MPa]"] = np.maximum(scale[units == "MPa]"], mu0)
    scale[np.isin(names, ["swelling_area", "fluid_uptake"])] += np.pi * 0.5**2
    bound = np.where(np.isin(names, ["dt", "time"]), tolerance / (2 * 2e-3), tolerance) * scale
    bound[iterations] = np.inf
    worst = np.max(np.abs(history_a - history_b), axis=0) / bound
    assert np.all(worst <= 1), dict(zip(names[worst > 1], worst[worst > 1], strict=True))
    assert np.max(np.abs(state_a - state_b)) <= tolerance * np.max(np.abs(state_a))


def _kill_and_resume(tmp_path, kind, kill_at, ranks, resume_ranks, tolerance=TOLERANCE):
    whole, killed = tmp_path / "whole", tmp_path / "killed"
    run_json("resume_script.py", ranks, "run", kind, str(whole))
    if kill_at is None:  # after the first change of the cracks, and a checkpoint later
        times = _history(whole)[1][1:, 0]
        first_event = _events(whole)[0][0]
        kill_at = int(np.searchsorted(times, first_event)) + 6
    result = _run(ranks, "run", kind, str(killed), str(kill_at))
    assert result.returncode != 0  # killed
    assert len(_history(killed)[1]) == kill_at + 2  # the initial row and steps 0..kill_at
    run_json("resume_script.py", resume_ranks, "resume", str(killed))
    _assert_same_run(whole, killed, exact=ranks == resume_ranks == 1, tolerance=tolerance)
    return whole, killed


@pytest.mark.mpi
@pytest.mark.parametrize(("kind", "kill_at", "ranks", "resume_ranks"), [
    ("plain", 17, 1, 1), ("plain", 17, 2, 1), ("cracked", 9, 2, 1)])
def test_killed_run_resumes_to_the_uninterrupted_result(tmp_path, kind, kill_at, ranks,
                                                        resume_ranks):
    _, killed = _kill_and_resume(tmp_path, kind, kill_at, ranks, resume_ranks)
    assert any(killed.glob("*.part2.bp"))  # the VTX output goes on in new files


# Resumed on 2 ranks, Newton stops one iteration earlier or later in a few steps of the
# growing run (measured: 3 of 80 steps, their residuals about at snes_rtol = 1e-10), and the
# states then differ by Newton's last correction: up to the conductivity contrast of the crack
# channel over the gel (10⁴–10⁵, docs/design.md) times snes_rtol. The comparison is to that
# bound, 1e-6 (measured: 1.7e-9 of the final state, 5e-8 of the leak-off rate), with the same
# events (kind, crack, time, place).
GROWING_ACROSS_PARTITIONS = 1e4 * 1e-10


@pytest.mark.slow
@pytest.mark.mpi
@pytest.mark.parametrize("resume_ranks", [1, 2])
def test_killed_growing_run_resumes_to_the_uninterrupted_result(tmp_path, resume_ranks):
    """Killed after the cracks first grew (6 steps on, past a checkpoint), resumed."""
    tolerance = TOLERANCE if resume_ranks == 1 else GROWING_ACROSS_PARTITIONS
    whole, killed = _kill_and_resume(tmp_path, "growing", None, 1, resume_ranks, tolerance)
    events_whole, events_killed = _events(whole), _events(killed)
    assert [e[1:3] for e in events_whole] == [e[1:3] for e in events_killed]  # crack, kind
    numbers = [[float(v) for i, v in enumerate(e) if i not in (1, 2)] for e in events_whole]
    numbers_killed = [[float(v) for i, v in enumerate(e) if i not in (1, 2)]
                      for e in events_killed]
    assert np.allclose(numbers, numbers_killed, rtol=tolerance, atol=0.0)


@pytest.mark.mpi
def test_a_resumed_run_solves_on_the_layout_of_the_uninterrupted_one(tmp_path):
    """The solver's layout of the checkpoint's step was made for earlier cracks: resumed on it.

    The layout (the unknowns, hence the matrix and the direct solver's ordering and round-off)
    is kept while the cracks grow inside it, so at the checkpoint (step 80, t = 4.17 s) it is
    that of the nucleation at 3.9 s, and the cracks have grown twice since; a problem moved to
    the checkpoint's cracks makes another (measured: 76 and 88 cells, 11637 and 11709
    unknowns), and a resume on it differed from step 80 on (1e-11 of the state, a Newton
    iteration more in one step). The run is copied at step 82 (as a kill would leave it) and
    goes on to 4.19 s. A checkpoint without the layout (written before layouts were stored)
    still resumes, on the layout of its cracks, with a warning.
    """
    whole, killed, old = tmp_path / "whole", tmp_path / "killed", tmp_path / "old"
    run_json("resume_script.py", 1, "run", "regrowing", str(whole), "82", str(killed))
    assert len(_history(killed)[1]) == 84
    layout = run_json("resume_script.py", 1, "layout", str(killed))
    assert not layout["same"], layout  # else this case would not test the layout
    shutil.copytree(killed, old)
    run_json("resume_script.py", 1, "resume", str(killed))
    _assert_same_run(whole, killed, exact=True)
    with h5py.File(old / "checkpoint.h5", "r+") as f:
        del f["cells"]
    result = _run(1, "resume", str(old))
    assert result.returncode == 0, result.stderr[-3000:]
    assert "has no solver layout" in result.stderr
    _assert_same_run(whole, old, exact=False, tolerance=GROWING_ACROSS_PARTITIONS)


def test_a_checkpoint_of_another_mesh_is_refused(tmp_path):
    folder = tmp_path / "run"
    run_json("resume_script.py", 1, "run", "plain", str(folder))
    study = (folder / "study.toml").read_text()
    assert "surface_size = 0.04" in study
    (folder / "study.toml").write_text(study.replace("surface_size = 0.04",
                                                     "surface_size = 0.035"))
    result = _run(1, "resume", str(folder))
    assert result.returncode != 0
    assert "was written on another mesh" in result.stderr
    assert json.loads((folder / "provenance.json").read_text())["outcome"] == "failed"


def test_a_resumed_events_file_keeps_the_checkpoints_events_stamped_after_it(tmp_path):
    """An event carries the time of the attempt that found it; when that re-solve fails, its
    cracks are kept and the step is accepted at a smaller Δt, earlier than the event (the paper
    bead at τ_ult = 0.3 MPa: 4 propagations at 1.87887 s in step 44 at 1.87835 s, and 9 of the
    failed step at 1.878354 s in its final checkpoint at 1.878346 s). A resume from that
    checkpoint cut them from events.csv although the checkpoint's crack holds their segments;
    now they are written again from the checkpoint's events, once."""
    from dolfinx_xfem import xfem
    from dolfinx_xfem.fracture import CrackEventWriter

    from mpi4py import MPI

    def event(x):
        return xfem.CrackEvent("propagate", "crack 0", (x, 0.0), (x + 1.0, 0.0), 0.4, 0.3)

    # step accepted at 1.5 after a failed attempt at 2.0 whose event (x = 1) was kept
    events = [(1.0, event(0.0)), (2.0, event(1.0)), (1.5, event(2.0))]
    path = tmp_path / "events.csv"
    writer = CrackEventWriter(path, MPI.COMM_WORLD)
    for time, e in events:
        writer(time, e)
    CrackEventWriter(path, MPI.COMM_WORLD, until=1.5)  # without the checkpoint's events
    assert [float(r[3]) for r in _events(tmp_path)] == [0.0, 2.0]
    writer = CrackEventWriter(path, MPI.COMM_WORLD, until=1.5, restored=events)
    assert [float(r[3]) for r in _events(tmp_path)] == [0.0, 2.0, 1.0]
    # a second resume from the same checkpoint writes nothing twice
    CrackEventWriter(path, MPI.COMM_WORLD, until=1.5, restored=events)
    assert [float(r[3]) for r in _events(tmp_path)] == [0.0, 2.0, 1.0]
    writer(1.75, event(3.0))  # the resumed run goes on appending
    assert [r[0] for r in _events(tmp_path)] == [1.0, 1.5, 2.0, 1.75]
