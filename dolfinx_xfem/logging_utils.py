"""Logging that speaks once per MPI job: records from ranks other than 0 are dropped."""

from __future__ import annotations

import logging

__all__ = ["RankZeroFilter", "configure_logging"]


class RankZeroFilter(logging.Filter):
    """Let records through on MPI rank 0 only."""

    def __init__(self, comm):
        super().__init__()
        self._rank = comm.rank

    def filter(self, record: logging.LogRecord) -> bool:
        """True on rank 0."""
        return self._rank == 0


def configure_logging(comm, level: int = logging.INFO) -> None:
    """Send the package's log records to stderr on rank 0 (for scripts and the CLI)."""
    logger = logging.getLogger("dolfinx_xfem")
    if any(getattr(h, "_dolfinx_xfem", False) for h in logger.handlers):
        return
    handler = logging.StreamHandler()
    handler._dolfinx_xfem = True
    handler.addFilter(RankZeroFilter(comm))
    handler.setFormatter(logging.Formatter("%(asctime)s %(name)s: %(message)s", "%H:%M:%S"))
    logger.addHandler(handler)
    logger.setLevel(level)
