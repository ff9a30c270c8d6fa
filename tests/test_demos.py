"""The demos run (serial, and the XFEM plate under MPI) and write their pictures."""

import pathlib
import subprocess
import sys

import pytest

DEMOS = pathlib.Path(__file__).parents[1] / "demos"
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


@pytest.mark.parametrize("ranks", [1, 2])
def test_xfem_plate_demo(tmp_path, ranks):
    command = [sys.executable, str(DEMOS / "demo_xfem_plate.py")]
    if ranks > 1:
        command = [str(MPIEXEC), "-n", str(ranks), *command]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "strain energy" in result.stdout
    assert (tmp_path / "results" / "plate" / "plate_split.bp").exists()
    for name in ("plate_opened.png", "crack_path.png"):
        assert (tmp_path / "results" / "plate" / name).stat().st_size > 10_000
