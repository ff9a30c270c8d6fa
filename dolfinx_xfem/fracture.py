"""Cracks that grow and nucleate while the gel swells (paper §4.4, §4.5; docs/model.md).

:class:`GelCrackGrowth` joins the library's growth rule (:class:`~dolfinx_xfem.xfem.CrackGrowth`)
to a :class:`~dolfinx_xfem.swelling.SwellingProblem`: after every converged step the time loop
(:func:`~dolfinx_xfem.time_stepping.run_time_loop`) asks it to check the tips and the
nucleation sites; when a crack grows or nucleates the problem moves to the new cracks
(:meth:`~dolfinx_xfem.swelling.SwellingProblem.update_cracks`: new segments are fresh cohesive
cracks, κ = 0, with τ_ult and G_c of their cell's material; μ_d on new crack nodes starts at the
faces' mean μ) and the same step is solved again from the last accepted state, until nothing
changes or ``max_rounds`` re-solves **[choice: 20]**. Once any t*/τ_ult exceeds
``watch_ratio`` **[choice: 0.9]**, Δt is capped at ``capped_step`` **[choice: 0.1 s]**, the
interval at which the paper reports its cascade.

The traction a new segment would carry is that of the faces' skeleton, t* = n·σ_av·n − (π −
π_d) (docs/model.md, "Crack growth"): with the default crack fluid (the faces' own pore fluid,
π_d = π) it is n·σ_e·n averaged, the paper's criterion.
"""

from __future__ import annotations

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.materials import check_fields
from dolfinx_xfem.output import CsvRows, kept_on_resume

import dataclasses
import logging
import math
import pathlib
from collections.abc import Sequence

import numpy as np
import ufl

dolfinx = import_dolfinx()
from mpi4py import MPI  # noqa: E402

__all__ = ["CrackEventWriter", "CrackLengthWriter", "GelCrackGrowth", "GrowthOptions",
           "crack_lengths"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(slots=True, frozen=True)
class GrowthOptions:
    """Crack growth and nucleation in a study (docs/model.md, "Crack growth")."""

    enabled: bool = False
    """Let cracks grow and nucleate (false: the cracks stay as they start)."""
    averaging_length: float = 0.0
    """l_a of the averaged stress (eq. 13) [mm]; 0: 3 × the element size at the surface."""
    cutoff: float = 3.0
    """Quadrature points beyond cutoff × l_a do not count in the average [-]."""
    kink_limit_degrees: float = 45.0
    """Largest angle between a new segment and the crack (or the inward normal) [degrees]."""
    vertex_margin: float = 0.05
    """A new tip stays this fraction of its edge's length away from the edge's ends [-]."""
    arrest_distance: float = 3.0
    """A tip stops when it comes this many element sizes near another crack [-]."""
    nucleation: bool = True
    """Let new cracks nucleate at the bath surface."""
    nucleation_materials: list[str] = dataclasses.field(default_factory=lambda: ["shell"])
    """Materials whose bath surface may nucleate cracks."""
    arrest_materials: list[str] = dataclasses.field(default_factory=lambda: ["core"])
    """Materials no crack may enter: a tip that reaches one stops."""
    spacing_elements: float = 30.0
    """No nucleation within this many surface element sizes of a crack [-]."""
    max_rounds: int = 20
    """Re-solves of one step after growth, at most [-]."""
    watch_ratio: float = 0.9
    """Once t*/τ_ult exceeds this anywhere, Δt is capped at capped_step [-]."""
    capped_step: float = 0.1
    """Δt cap once cracks are close to growing [s]."""

    def __post_init__(self):
        check_fields(self, {"averaging_length": {"low": 0.0, "low_open": False},
                            "cutoff": {"low": 0.0},
                            "kink_limit_degrees": {"low": 0.0, "high": 90.0},
                            "vertex_margin": {"low": 0.0, "high": 0.5},
                            "arrest_distance": {"low": 0.0},
                            "spacing_elements": {"low": 0.0},
                            "max_rounds": {"low": 1, "low_open": False},
                            "watch_ratio": {"low": 0.0},
                            "capped_step": {"low": 0.0}})


def crack_lengths(problem) -> np.ndarray:
    """Reference length of each crack inside the body [mm] (collective)."""
    cut = problem.cut
    owned = cut.segment_cell < problem.mesh.topology.index_map(2).size_local
    lengths = np.linalg.norm(cut.segments[owned, 1] - cut.segments[owned, 0], axis=1)
    local = np.bincount(cut.segment_crack[owned], lengths, minlength=len(cut.cracks))
    return problem.mesh.comm.allreduce(local, op=MPI.SUM)


class GelCrackGrowth:
    """Growth and nucleation of a cracked :class:`~dolfinx_xfem.swelling.SwellingProblem`.

    Args:
        problem: the problem (with a crack model; it may start without cracks).
        criterion: the growth rule's parameters (:class:`~dolfinx_xfem.xfem.GrowthCriterion`).
        candidates: nucleation sites (:func:`~dolfinx_xfem.xfem.boundary_candidates`) or None.
        max_rounds, watch_ratio, capped_step: see the module.
        barrier_cells: local cells no crack may enter (:class:`~dolfinx_xfem.xfem.CrackGrowth`).
    """

    def __init__(self, problem, criterion: xfem.GrowthCriterion, *, candidates=None,
                 max_rounds: int = 20, watch_ratio: float = 0.9, capped_step: float = 0.1,
                 barrier_cells=None):
        if problem.crack_model is None:
            raise ValueError("crack growth needs a problem with a crack_model")
        self.problem = problem
        stress = problem.effective_stress()
        if problem.crack_osmotic_pressure is not None:  # a crack fluid of its own π_d
            stress = stress - (problem.osmotic_pressure() - problem.crack_osmotic_pressure
                               ) * ufl.Identity(3)
        self.growth = xfem.CrackGrowth(
            problem.space, stress, problem.material_fields["ultimate_strength"], criterion,
            candidates=candidates, quadrature_degree=problem._quadrature_degree,
            barrier_cells=barrier_cells)
        self.max_rounds, self.watch_ratio, self.capped_step = max_rounds, watch_ratio, capped_step
        self.step_cap = math.inf
        """The largest Δt the time loop may take (``capped_step`` once cracks are close)."""
        self.max_ratio = -math.inf
        """The largest t*/τ_ult at the last check."""
        self.events: list[tuple[float, xfem.CrackEvent]] = []
        self.event_listeners: list = []
        """Called with (time, event) for every event (e.g. :class:`CrackEventWriter`)."""

    def state(self) -> dict:
        """What a restart needs (JSON-serialisable): arrested tips, the cap, the events."""
        return {"arrested": self.growth.arrested, "step_cap": self.step_cap,
                "max_ratio": self.max_ratio,
                "events": [[t, dataclasses.asdict(e)] for t, e in self.events]}

    def restore(self, state: dict) -> None:
        """Continue from a :meth:`state` (the cracks themselves are the problem's)."""
        self.growth.arrested = state["arrested"]
        self.step_cap, self.max_ratio = float(state["step_cap"]), float(state["max_ratio"])
        self.events = [(t, xfem.CrackEvent(**{**e, "position": tuple(e["position"]),
                                              "new_tip": tuple(e["new_tip"])}))
                       for t, e in state["events"]]

    def check(self, time: float) -> bool:
        """Check the current (converged, not yet accepted) state; move to new cracks if due.

        Timed as ``~Gel: growth check`` (the cracks' update as ``~Gel: update cracks``).

        Returns:
            True if a crack grew or nucleated (the step must be solved again).
        """
        problem = self.problem
        with dolfinx.common.Timer("~Gel: growth check"):
            result = self.growth.check(problem.cut.cracks, problem.enrichment)
        self.max_ratio = result.max_ratio
        if result.max_ratio > self.watch_ratio and self.step_cap > self.capped_step:
            logger.info("t = %.6g s: t*/tau_ult = %.3g > %g: dt capped at %g s", time,
                        result.max_ratio, self.watch_ratio, self.capped_step)
            self.step_cap = self.capped_step
        for event in result.events:
            logger.info("t = %.6g s: %s %s at (%.4g, %.4g) -> (%.4g, %.4g), t* = %.4g MPa, "
                        "tau_ult = %.4g MPa", time, event.crack, event.kind, *event.position,
                        *event.new_tip, event.traction, event.strength)
            self.events.append((time, event))
            for listener in self.event_listeners:
                listener(time, event)
        if result.changed:
            problem.update_cracks(result.cracks)
        return result.changed


class CrackEventWriter:
    """The events in a CSV file, a row as each happens (rank 0).

    Columns: time [s], crack, kind (propagate / nucleate / arrest), x, y (where the criterion
    was evaluated), new_x, new_y (the tip after the event), angle (polar angle of x, y
    [degrees]), traction t* and strength τ_ult [MPa].

    Args:
        path: the file.
        comm: the communicator (rank 0 writes).
        until: a resumed run's checkpoint time: the file is cut back to it.
        restored: with ``until``, the events the checkpoint holds (``GelCrackGrowth.events``):
            those stamped after ``until`` are written again. An event carries the time of the
            attempt that found it, and the cracks of a re-solve that fails are kept while Δt
            is cut back, so a checkpoint at ``until`` can hold segments of events stamped
            later (measured: the paper bead at τ_ult = 0.3 MPa, 13 of 49 propagations were
            stamped after its checkpoint and were lost from the file on resume).
    """

    def __init__(self, path: pathlib.Path, comm, until: float | None = None,
                 restored: Sequence[tuple[float, xfem.CrackEvent]] = ()):
        self.path = pathlib.Path(path)
        self._csv = CsvRows(self.path, comm, [
            "time [s]", "crack", "kind", "x [mm]", "y [mm]", "new_x [mm]", "new_y [mm]",
            "angle [degrees]", "traction [MPa]", "strength [MPa]"],
                            until=until)
        if until is not None:
            for time, event in restored:
                if not kept_on_resume(time, until):  # else the cut file still holds its row
                    self(time, event)

    def __call__(self, time: float, event: xfem.CrackEvent) -> None:
        """Append the event's row."""
        x, y = event.position
        self._csv.append([[time, event.crack, event.kind, x, y, *event.new_tip,
                           math.degrees(math.atan2(y, x)), event.traction, event.strength]])


class CrackLengthWriter:
    """Each crack's length inside the body after every accepted step, in a CSV file (rank 0).

    Rows: time [s], crack, length [mm]; :attr:`rows` keeps them.
    """

    def __init__(self, problem, path: pathlib.Path, until: float | None = None):
        self.problem, self.path = problem, pathlib.Path(path)
        self._csv = CsvRows(self.path, problem.mesh.comm, ["time [s]", "crack", "length [mm]"],
                            until=until)
        self.rows: list[tuple[float, str, float]] = [
            (float(t), name, float(length)) for t, name, length in self._csv.kept]

    def __call__(self, record) -> None:
        """Append the lengths after an accepted step (collective)."""
        lengths = crack_lengths(self.problem)
        rows = [(record.time, crack.name, float(length))
                for crack, length in zip(self.problem.cut.cracks, lengths, strict=True)]
        self.rows += rows
        self._csv.append(rows)
