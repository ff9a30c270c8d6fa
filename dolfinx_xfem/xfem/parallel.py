"""What all MPI ranks must agree on: errors that arise on some ranks only, flags on shared dofs.

A refusal that only the ranks holding a cell can see (a cell crossed twice by a crack, two
cracks too close) or an I/O error on rank 0 must not leave the other ranks waiting in the next
collective call: :func:`collective_errors` wraps such a block, which must itself hold no
collective call, and at its end all ranks learn whether any rank failed and raise the same
error. :func:`any_rank` agrees a flag on the dofs that several ranks hold.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx

import contextlib

import numpy as np

dolfinx = import_dolfinx()

__all__ = ["any_rank", "collective_errors"]

_AGREED = (ValueError, RuntimeError, OSError, NotImplementedError)


@contextlib.contextmanager
def collective_errors(comm):
    """Run a block whose errors may arise on some ranks only; raise them on every rank.

    ValueError, RuntimeError, OSError and NotImplementedError raised by the block on any rank
    are raised on all ranks, as the same type with the lowest failing rank's message (and its
    rank, when there are several ranks). The block must not make collective calls.
    """
    error = None
    try:
        yield
    except _AGREED as err:
        error = err
    errors = comm.allgather(None if error is None else (type(error), str(error)))
    failed = [(rank, e) for rank, e in enumerate(errors) if e is not None]
    if not failed:
        return
    rank, (kind, message) = failed[0]
    if comm.size > 1:
        message = f"{message} (on rank {rank})"
    if issubclass(kind, OSError):
        kind = OSError  # the errno of another rank's error means nothing here
    raise kind(message) from error


def any_rank(index_map, flags: np.ndarray) -> np.ndarray:
    """Per local (owned and ghost) index of ``index_map``: whether any rank holding it flags it."""
    vec = dolfinx.la.vector(index_map, 1)
    vec.array[:] = flags.astype(np.float64)
    vec.scatter_reverse(dolfinx.la.InsertMode.add)
    vec.scatter_forward()
    return vec.array > 0.5
