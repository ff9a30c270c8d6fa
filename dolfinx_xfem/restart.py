"""Checkpoint and restart of a swelling run: the problem, the time loop and crack growth.

A checkpoint (:func:`write_run_checkpoint`, after an accepted step) holds everything the run
needs to continue exactly as if it had not stopped:

* the last accepted state w (u, μ, their enriched copies and μ_d) and the fluid taken up;
* the cracks' polylines and κ, the largest opening at the cracks' Gauss points (eq. 14);
* the cells the solver's layout was made for (``layout_cells`` of
  :class:`~dolfinx_xfem.xfem.NonlinearProblem`): a layout is kept while the cracks grow
  inside it, so it may be that of earlier cracks, and the direct solver's round-off depends
  on it;
* the time loop's :class:`~dolfinx_xfem.time_stepping.LoopState`: t, the next Δt, the number
  of steps, the rate dμ/dt and Δt of the last step (the time-error predictor), the stagnation
  count;
* crack growth: arrested tips, the step cap, the events so far;
* the caller's own small metadata (``extra``).

Everything is stored by original cell index (:mod:`dolfinx_xfem.xfem.checkpoint`), so a run
can be resumed on another number of ranks. :func:`read_run_checkpoint` restores a problem
built the same way (the same mesh, discretisation and crack model).
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.time_stepping import LoopState

import logging
import pathlib

import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["read_run_checkpoint", "write_run_checkpoint"]

logger = logging.getLogger(__name__)

LAYOUT = "solver_layout"
"""The per-cell values of the checkpoint that mark the solver layout's cells."""


def write_run_checkpoint(path: str | pathlib.Path, problem, loop: LoopState, growth=None,
                         extra: dict | None = None) -> pathlib.Path:
    """Write the run's state after an accepted step (collective; replaces ``path`` atomically).

    Args:
        path: the HDF5 file.
        problem: the :class:`~dolfinx_xfem.swelling.SwellingProblem` (its state accepted).
        loop: the time loop's state.
        growth: the run's :class:`~dolfinx_xfem.fracture.GelCrackGrowth`, or None.
        extra: JSON-serialisable metadata of the caller (e.g. output counters).
    """
    W = problem.W
    functions = {"state": (W, problem.w_n.x.array)}
    if loop.rate is not None:
        rate = fem.Function(W)  # the cells' rows hold ghost dofs too: scatter them
        rate.x.array[problem.owned_chemical_potential_dofs] = loop.rate
        rate.x.scatter_forward()
        functions["rate"] = (W, rate.x.array)
    cracked = problem.crack_model is not None
    state = {
        "loop": {"time": loop.time, "next_step": loop.next_step, "steps": loop.steps,
                 "previous_step": loop.previous_step, "tiny_attempts": loop.tiny_attempts,
                 "has_rate": loop.rate is not None},
        "fluid_uptake": problem.fluid_uptake,
        "boundary_chemical_potential": float(problem.boundary_chemical_potential.value),
        "cracked": cracked,
        "growth": None if growth is None else growth.state(),
        "extra": dict(extra or {}),
    }
    return xfem.write_checkpoint(
        path, problem.mesh, functions=functions,
        cracks=problem.cut.cracks if cracked else (),
        histories={"largest_opening": problem.opening_history} if cracked else None,
        cells={LAYOUT: problem.problem.layout_cells} if cracked else None, state=state)


def read_run_checkpoint(path: str | pathlib.Path, problem, growth=None) -> tuple[LoopState,
                                                                                 dict]:
    """Restore a run's state from a checkpoint into a freshly built problem (collective).

    Args:
        path: the checkpoint.
        problem: a problem built as the one that wrote it (same mesh, spaces and models).
        growth: the run's crack growth (restored too), or None.

    Returns:
        The time loop's state and the caller's metadata (``extra`` of the writer).

    Raises:
        CheckpointError: if the checkpoint does not fit the problem.
    """
    checkpoint = xfem.Checkpoint(path, problem.mesh.comm)
    state = checkpoint.state
    checkpoint.check_mesh(problem.mesh)
    cracked = problem.crack_model is not None
    if state["cracked"] != cracked or (state["growth"] is None) != (growth is None):
        raise xfem.CheckpointError(f"{path}: written by a run {'with' if state['cracked'] else
                                   'without'} cracks{' and growth' if state['growth'] else ''}"
                                   "; restart with the study that wrote it")
    if cracked and not _same_cracks(checkpoint.cracks, problem.cut.cracks):
        problem.update_cracks(checkpoint.cracks)
    if cracked and LAYOUT in checkpoint.cell_data:
        # The writer's layout, which may have been made for earlier cracks: the same unknowns
        # and matrix, so the same round-off as the run that wrote it.
        problem.problem.use_layout(checkpoint.read_cells(LAYOUT, problem.mesh) != 0.0)
    elif cracked:
        logger.warning("%s has no solver layout (written before they were stored): the "
                       "resumed run solves on the layout of the checkpoint's cracks, and may "
                       "differ from the uninterrupted one by round-off", path)
    W = problem.W
    checkpoint.read_array("state", W, problem.w_n.x.array)
    problem.w_n.x.scatter_forward()
    problem.w.x.array[:] = problem.w_n.x.array
    if cracked:
        checkpoint.read_history("largest_opening", problem.opening_history)
    problem.fluid_uptake = state["fluid_uptake"]
    problem.boundary_chemical_potential.value = state["boundary_chemical_potential"]
    loop = state["loop"]
    rate = None
    if loop["has_rate"]:
        values = np.zeros_like(problem.w.x.array)
        checkpoint.read_array("rate", W, values)
        rate = values[problem.owned_chemical_potential_dofs]
    if growth is not None:
        growth.restore(state["growth"])
    return LoopState(loop["time"], loop["next_step"], loop["steps"], rate,
                     loop["previous_step"], loop["tiny_attempts"]), state["extra"]


def _same_cracks(a, b) -> bool:
    return len(a) == len(b) and all(
        x.name == y.name and x.points.shape == y.points.shape
        and np.array_equal(x.points, y.points) for x, y in zip(a, b, strict=True))
