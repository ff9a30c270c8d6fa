"""Run a test script under ``mpiexec -n RANKS`` and read the JSON line it prints last."""

import json
import pathlib
import subprocess
import sys

HERE = pathlib.Path(__file__).parent
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


def mpiexec(ranks: int) -> list[str]:
    """The launcher's command for ``ranks`` processes (the venv's mpiexec if it has one)."""
    return [str(MPIEXEC) if MPIEXEC.exists() else "mpiexec", "-n", str(ranks)]


def run_json(script: str | pathlib.Path, ranks: int, *arguments, timeout: float = 600):
    """The JSON value on the last line of the script's standard output (rank 0's).

    Raises:
        AssertionError: with the end of the script's standard error, if it fails.
    """
    result = subprocess.run([*mpiexec(ranks), sys.executable, str(HERE / script), *arguments],
                            capture_output=True, text=True, timeout=timeout, cwd=HERE)
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(result.stdout.strip().splitlines()[-1])
