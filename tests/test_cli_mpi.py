"""Every mistake of tests/test_cli.py under ``mpiexec -n 2``: the same exit code on both ranks,
the message on rank 0 only, and no job that hangs (each launch within 60 s)."""

import re
import subprocess
import sys
import time

import pytest
from mpi_scripts import HERE, mpiexec, run_json
from test_cli import CASE_NAMES, cases

pytestmark = pytest.mark.mpi


@pytest.fixture(scope="module")
def outcomes(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli_mpi")
    start = time.perf_counter()
    result = run_json("cli_script.py", 2, "cases", str(root), timeout=60)
    print(f"\n{len(result)} cases on 2 ranks in {time.perf_counter() - start:.1f} s")
    return root, result


@pytest.mark.parametrize("name", CASE_NAMES)
def test_every_mistake_on_two_ranks(outcomes, name):
    root, result = outcomes
    _, code, message, _ = cases(root)[name]
    (rank0, rank1) = result[name]
    assert rank0["code"] == rank1["code"] == code, result[name]
    lines = [line for line in rank0["stderr"].splitlines() if line.startswith("dolfinx-xfem: ")]
    assert len(lines) == 1 and re.search(message, lines[0]), rank0["stderr"]
    assert "(on rank" not in lines[0]  # every rank saw it
    assert "dolfinx-xfem: " not in rank1["stderr"]  # rank 0 alone prints


def test_the_exit_code_is_the_jobs(tmp_path):
    """The command itself: mpiexec returns 2, the message is printed once."""
    start = time.perf_counter()
    result = subprocess.run([*mpiexec(2), sys.executable, "-m", "dolfinx_xfem", "run",
                             str(tmp_path)], capture_output=True, text=True, timeout=60)
    print(f"\n{time.perf_counter() - start:.1f} s: {result.stderr.strip()}")
    assert result.returncode == 2
    assert result.stderr.count(f"study file {tmp_path} is a folder, not a file") == 1


def test_an_error_on_one_rank_ends_the_job(tmp_path):
    """Rank 1 fails while rank 0 waits for it in a collective call: rank 1 aborts the job."""
    start = time.perf_counter()
    result = subprocess.run([*mpiexec(2), sys.executable, str(HERE / "cli_script.py"), "alone",
                             str(tmp_path)], capture_output=True, text=True, timeout=60)
    seconds = time.perf_counter() - start
    print(f"\nexit {result.returncode} after {seconds:.1f} s")
    assert result.returncode != 0
    assert re.search(r"dolfinx-xfem: error: refused on rank 1 only \(rank 1: the other ranks did "
                     r"not answer within 3 s; aborting the job\)", result.stderr), result.stderr
