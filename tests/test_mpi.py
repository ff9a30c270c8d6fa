"""The bead on 1 and 2 MPI ranks gives the same history."""

import pathlib
import subprocess
import sys

import numpy as np
import pytest

HERE = pathlib.Path(__file__).parent
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


def run_bead(ranks: int, directory: pathlib.Path) -> np.ndarray:
    command = [str(MPIEXEC) if MPIEXEC.exists() else "mpiexec", "-n", str(ranks),
               sys.executable, str(HERE / "bead_history_script.py"), str(directory)]
    subprocess.run(command, check=True, timeout=600, capture_output=True)
    return np.load(directory / "history.npy")


@pytest.mark.mpi
def test_bead_outer_radius_history_is_the_same_on_1_and_2_ranks(tmp_path):
    serial = run_bead(1, tmp_path / "np1")
    parallel = run_bead(2, tmp_path / "np2")
    assert serial.shape == parallel.shape and serial.shape[0] > 5
    # The step sizes are the controller's output, dt_next = dt · 0.9 √(tol / e), with
    # e = |μ − μ_pred| / scale ≈ tol: a relative difference δ of μ between the partitions
    # (MUMPS sums in another order; δ ≈ 1e-13) changes dt by δ / (2 tol), and t, their sum, as
    # much. Measured: 4.8e-13 of t. Bound: δ = 1e-12, tol = 2e-3 (the study's error_tolerance).
    np.testing.assert_allclose(parallel[:, 0], serial[:, 0], rtol=1e-12 / (2 * 2e-3), atol=0)
    difference = np.max(np.abs(parallel[:, 1] - serial[:, 1]))
    print(f"{serial.shape[0]} steps, max |R_out(2 ranks) - R_out(1 rank)| = {difference:.2e} mm")
    assert difference < 1e-8
    assert serial[-1, 1] > serial[0, 1] + 1e-3  # it did swell
    np.testing.assert_allclose(parallel[:, 2], serial[:, 2], rtol=1e-8, atol=1e-10)
    for name in ("bead_history.png", "displacement.bp", "history.csv"):
        assert (tmp_path / "np2" / name).exists()
