"""The cracked gel (ELP model) on 1 and 2 MPI ranks gives the same crack history.

The bead with its initial crack (which opens; the crack lies on one rank), and a square whose
crack crosses the partition (held shut by the crack fluid's suction).
"""


import numpy as np
import pytest
from mpi_scripts import run_json


def run(ranks: int, script: str = "cracked_bead_script.py") -> dict:
    return run_json(script, ranks)


@pytest.mark.slow  # 140 s; tests/test_restart.py compares the cracked bead on 2 ranks with
@pytest.mark.mpi   # the same run resumed on 1 rank to 1e-12 in the default suite
def test_cracked_bead_same_on_1_and_2_ranks():
    serial, parallel = run(1), run(2)
    a, b = np.array(serial["rows"]), np.array(parallel["rows"])
    print(f"\n1 rank, last step: {a[-1]}\n2 ranks, last step: {b[-1]}\n"
          f"max rel. difference per column: {np.max(np.abs(b - a) / np.abs(a).max(axis=0), 0)}")
    assert serial["points"] == parallel["points"]
    assert a.shape == b.shape, "the runs took different steps"
    assert a[-1, 1] > 0, "the crack must be open by the end"
    scale = np.abs(a[:, 1:]).max(axis=0)
    assert np.all(np.abs(b[:, 1:] - a[:, 1:]) <= 1e-8 * scale)


@pytest.mark.mpi
def test_crack_across_the_partition_same_on_1_and_2_ranks():
    serial, parallel = run(1, "cracked_square_script.py"), run(2, "cracked_square_script.py")
    assert min(parallel["segments_per_rank"]) > 0, "the crack must cross the partition"
    a, b = np.array(serial["rows"]), np.array(parallel["rows"])
    assert a.shape == b.shape, "the runs took different steps"
    scale = np.abs(a[:, 1:]).max(axis=0)
    print(f"\nsegments per rank {parallel['segments_per_rank']}; last step {a[-1]}; max rel. "
          f"difference per column: {np.max(np.abs(b - a) / np.abs(a).max(axis=0), 0)}")
    assert np.all(np.abs(b[:, 1:] - a[:, 1:]) <= 1e-8 * scale)
