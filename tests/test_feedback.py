"""A time loop is never silent: one log line per step without any logging set up.

The loop runs in a subprocess whose stderr is a pipe (not a terminal, so no progress bar):
its steps must be reported once each on stderr; with ``progress=False`` it is quiet; with
``dolfinx_xfem.configure_logging()`` the lines appear once, not twice.
"""

import pathlib
import subprocess
import sys

import pytest

HERE = pathlib.Path(__file__).parent
SCRIPT = """
import sys
import dolfinx_xfem as dx
from gel_square import gel_square
mode = sys.argv[1]
if mode == "configured":
    dx.configure_logging()
problem = gel_square([[0.3, -0.1], [0.5, 0.45]], n=6)
mu0 = problem.initial_chemical_potential
records = dx.run_time_loop(problem, dx.linear_ramp(mu0, 0.9 * mu0, 0.1),
                           dx.TimeStepping(end_time=0.1, initial_step=0.05, max_step=0.05),
                           progress=mode != "quiet")
print(len(records))
"""


@pytest.mark.parametrize("mode", ["default", "quiet", "configured"])
def test_steps_are_reported(mode, tmp_path):
    script = tmp_path / "loop.py"
    script.write_text(SCRIPT)
    result = subprocess.run([sys.executable, str(script), mode], capture_output=True, text=True,
                            timeout=300, env={"PYTHONPATH": str(HERE), "PATH": ""})
    assert result.returncode == 0, result.stderr
    steps = int(result.stdout.split()[-1])
    lines = [line for line in result.stderr.splitlines() if "time_stepping: step " in line]
    assert len(lines) == (0 if mode == "quiet" else steps), result.stderr
    assert steps >= 2


def test_configure_logging_changes_the_level():
    import dolfinx_xfem as dx

    import logging

    logger = logging.getLogger("dolfinx_xfem")
    level, handlers = logger.level, list(logger.handlers)
    try:
        dx.configure_logging(level=logging.WARNING)
        dx.configure_logging(level=logging.DEBUG)
        assert logger.level == logging.DEBUG
        assert sum(getattr(h, "_dolfinx_xfem", False) for h in logger.handlers) == 1
    finally:
        logger.setLevel(level)
        for h in logger.handlers[len(handlers):]:
            logger.removeHandler(h)
