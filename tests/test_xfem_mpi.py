"""XFEM on 1 and 2 MPI ranks gives the same solution (the plate with an inclined edge crack)."""

import subprocess
import sys

import numpy as np
import pytest
from mpi_scripts import HERE, mpiexec, run_json


@pytest.mark.mpi
def test_xfem_plate_same_on_1_and_2_ranks():
    serial, parallel = run_json("xfem_plate_script.py", 1), run_json("xfem_plate_script.py", 2)
    print(f"1 rank: {serial}\n2 ranks: {parallel}")
    assert serial["xfem_cells"] == parallel["xfem_cells"] > 10
    assert parallel["energy"] == pytest.approx(serial["energy"], rel=1e-10)
    np.testing.assert_allclose(parallel["opening"], serial["opening"], rtol=1e-10)
    np.testing.assert_allclose(parallel["norms"], serial["norms"], rtol=1e-10)


@pytest.mark.mpi
@pytest.mark.parametrize("module", [
    "test_xfem_nonlinear.py", "test_xfem_forms.py", "test_xfem_interface.py",
    # slow: the cohesive law's history across ranks is in the default suite through
    # test_cracked_bead_mpi.py
    pytest.param("test_cohesive_strip.py", marks=pytest.mark.slow),
    "test_xfem_averaging.py", "test_compressed_layout.py"])
def test_xfem_test_modules_on_2_ranks(module):
    """The XFEM test modules on COMM_WORLD, under `mpiexec -n 2 python -m pytest <module>`."""
    result = subprocess.run([*mpiexec(2), sys.executable, "-m", "pytest", "-q", "-p",
                             "no:cacheprovider", "-m", "not mpi", str(HERE / module)],
                            capture_output=True, text=True, timeout=600, cwd=HERE)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.mpi
def test_tips_and_enriched_nodes_do_not_depend_on_the_partition():
    serial = np.array(run_json("xfem_tips_script.py", 1))
    for ranks in (2, 3):
        parallel = np.array(run_json("xfem_tips_script.py", ranks))
        np.testing.assert_array_equal(parallel[:, :2], serial[:, :2])  # nodes, XFEM cells
        np.testing.assert_allclose(parallel[:, 2], serial[:, 2], atol=1e-14)  # farthest node
