"""Checkpoints do not depend on the partition: written on m ranks, read on n, the same data."""

import pytest
from mpi_scripts import run_json

# A dof's value is written once and read back: only the interpolation of the exact data differs
# between partitions (round-off of a few ulp of values of order 1).
TOLERANCE = 1e-13


@pytest.mark.mpi
@pytest.mark.parametrize(("writers", "readers"), [(1, 1), (1, 2), (2, 1), (2, 3)])
def test_checkpoint_is_partition_independent(tmp_path, writers, readers):
    path = tmp_path / "checkpoint.h5"
    assert run_json("checkpoint_script.py", writers, "write", str(path)) == {"written": str(path)}
    result = run_json("checkpoint_script.py", readers, "read", str(path))
    assert result["state"] <= TOLERANCE
    assert result["history"] <= TOLERANCE
    assert result["cracks"]
    assert result["time"] == 0.1 + 0.2 and result["steps"] == 7
