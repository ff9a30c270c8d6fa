"""A time loop is never silent: one log line per step without any logging set up.

Under pytest stderr is not a terminal, so there is no progress bar: the loop's steps must be
reported once each on stderr; with ``progress=False`` it is quiet; after
``dolfinx_xfem.configure_logging()`` the lines appear once, not twice.
"""

import dolfinx_xfem as dx

import logging

import pytest
from gel_square import gel_square

LOGGER = logging.getLogger("dolfinx_xfem")


@pytest.fixture(scope="module")
def problem():
    return gel_square([[0.3, -0.1], [0.5, 0.45]], n=6)


@pytest.fixture
def restore_logging():
    """Logging as in a fresh script (earlier tests may have configured it), then restored."""
    level, handlers = LOGGER.level, list(LOGGER.handlers)
    for h in handlers:
        LOGGER.removeHandler(h)
    LOGGER.setLevel(logging.NOTSET)
    yield
    for h in list(LOGGER.handlers):
        LOGGER.removeHandler(h)
    for h in handlers:
        LOGGER.addHandler(h)
    LOGGER.setLevel(level)


@pytest.mark.parametrize("mode", ["default", "quiet", "configured"])
def test_steps_are_reported(mode, problem, capsys, restore_logging):
    if mode == "configured":
        dx.configure_logging()
    problem.reset()
    mu0 = problem.initial_chemical_potential
    records = dx.run_time_loop(
        problem, dx.linear_ramp(mu0, 0.9 * mu0, 0.1),
        dx.TimeStepping(end_time=0.1, initial_step=0.05, max_step=0.05),
        progress=mode != "quiet")
    lines = [line for line in capsys.readouterr().err.splitlines()
             if "time_stepping: step " in line]
    assert len(records) >= 2
    assert len(lines) == (0 if mode == "quiet" else len(records)), lines


def test_configure_logging_changes_the_level(restore_logging):
    dx.configure_logging(level=logging.WARNING)
    dx.configure_logging(level=logging.DEBUG)
    assert LOGGER.level == logging.DEBUG
    assert sum(getattr(h, "_dolfinx_xfem", False) for h in LOGGER.handlers) == 1
