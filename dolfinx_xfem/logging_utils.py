"""Logging that speaks once per MPI job: records from ranks other than 0 are dropped.

:func:`configure_logging` sends the package's records to stderr on rank 0. Without it a time
loop still reports its steps (:func:`step_lines`), so that a script is never silent.
"""

from __future__ import annotations

import contextlib
import logging

__all__ = ["RankZeroFilter", "configure_logging", "step_lines"]

LOGGER = logging.getLogger("dolfinx_xfem")


class RankZeroFilter(logging.Filter):
    """Let records through on MPI rank 0 only."""

    def __init__(self, comm):
        super().__init__()
        self._rank = comm.rank

    def filter(self, record: logging.LogRecord) -> bool:
        """True on rank 0."""
        return self._rank == 0


def _stderr_handler(comm) -> logging.Handler:
    handler = logging.StreamHandler()
    handler._dolfinx_xfem = True
    handler.addFilter(RankZeroFilter(comm))
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s: %(message)s", "%H:%M:%S"))
    return handler


def configure_logging(comm=None, level: int = logging.INFO) -> None:
    """Send the package's log records of ``level`` and above to stderr, on rank 0 only.

    Calling it again changes the level (one handler is kept). ``comm`` defaults to
    ``MPI.COMM_WORLD``.
    """
    if comm is None:
        from mpi4py import MPI

        comm = MPI.COMM_WORLD
    if not any(getattr(h, "_dolfinx_xfem", False) for h in LOGGER.handlers):
        LOGGER.addHandler(_stderr_handler(comm))
    LOGGER.setLevel(level)


def _shown(level: int) -> bool:
    """Whether the package's records of ``level`` reach a handler that lets them through."""
    if not LOGGER.isEnabledFor(level):
        return False
    logger = LOGGER
    while logger is not None:
        if any(level >= h.level for h in logger.handlers):
            return True
        logger = logger.parent if logger.propagate else None
    return False


@contextlib.contextmanager
def step_lines(comm):
    """Within the block, the package's INFO lines (one per time step) go to stderr on rank 0.

    Nothing changes if logging already shows them (:func:`configure_logging`, or the user's
    own configuration); otherwise a handler is added for the block, and the records do not
    also go to the user's handlers, which were not showing them.
    """
    if _shown(logging.INFO):
        yield
        return
    handler, level, propagate = _stderr_handler(comm), LOGGER.level, LOGGER.propagate
    LOGGER.addHandler(handler)
    LOGGER.setLevel(logging.INFO)
    LOGGER.propagate = False
    try:
        yield
    finally:
        LOGGER.removeHandler(handler)
        LOGGER.setLevel(level)
        LOGGER.propagate = propagate
