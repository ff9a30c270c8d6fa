"""Adaptive backward-Euler time loop: retry failed steps, grow easy ones, stop at equilibrium.

A step is accepted only if Newton converged by a test on the residual (SNES reason
``CONVERGED_FNORM_ABS`` or ``CONVERGED_FNORM_RELATIVE``: ``ksponly`` or a step-length test do
not count), J > n_s0 everywhere (see :attr:`dolfinx_xfem.swelling.StepResult.accepted`) and
its time error is within tolerance; otherwise the state goes back to the last accepted one and
the step is retried with Δt × ``cutback`` (× the error factor after a too inaccurate step). A
PETSc error in a step (e.g. a failed MUMPS factorisation) is a failed step.

With crack growth (``crack_growth``), a converged step is checked for growth and nucleation
before it is accepted; if the cracks change, it is solved again (docs/model.md, "Crack growth"),
Newton starting from the solution on the old cracks; a re-solve that fails is retried with a
smaller Δt from that same start, not from the last accepted state (docs/design.md, "Newton
after growth").

Δt follows the local time error of backward Euler, estimated from the chemical potential:
e ≈ Δt/(Δt + Δt_prev) · max|μ − μ_pred| / abs(μ₀ − μ_ex), with μ_pred the linear extrapolation of
the two previous steps. Where there is no previous rate (the first two steps: the first one's
rate holds the load's switching on, a jump for a sudden immersion; the first after the end of
the ramp; after the cracks changed) the step is done again as two half steps and
e ≈ 2 max|μ_Δt − μ_Δt/2,Δt/2| / abs(μ₀ − μ_ex) (step doubling: backward Euler's local error is
C Δt², two halves make C Δt²/2). The step in which the cracks changed is not estimated: its
state depends on the number of sub-steps that reach it, not on their size (the new segment's
channel fills within microseconds; docs/design.md, "The time loop's acceptance rules"), so no
Δt would pass; the step after it is. A step with e > 2 × ``error_tolerance`` is retried smaller;
otherwise the next Δt = Δt · clip(0.9 √(tol/e), 0.2, ``growth``). Δt does not grow after a
step that needed more than ``easy_iterations`` Newton iterations (with modified Newton, more
Jacobians: its extra iterations with a kept Jacobian are cheap), nor beyond ``max_step``.

No step below ``min_step`` is tried (except to land on a stop time): a retry that would be
smaller is tried at ``min_step``. A converged step at ``min_step`` whose time error is still too
large is accepted, with a warning: its error does not fall with Δt there, it measures a
transient faster than ``min_step`` (after the cracks changed the error fell like √Δt in the
studies; docs/design.md, "The time loop's acceptance rules"), which backward Euler damps.

The loop gives up with a :class:`TimeSteppingError` that says where it stuck when a step at
``min_step`` fails, after ``max_rejections`` rejections in a row, or when it stagnates:
``stagnation_window`` attempts in a row with Δt < ``stagnation_fraction`` × ``initial_step``
(the step the problem was meant to start with: a crawl a hundred times below it is stuck). A
change of the cracks restarts that count: a crack that grows while Δt is tiny is progress.

The loop's state (:class:`LoopState`) is passed to a ``checkpoint`` callable after every
accepted step; a loop started from such a state continues as if it had not stopped.
"""

from __future__ import annotations

from dolfinx_xfem.logging_utils import step_lines
from dolfinx_xfem.materials import check_fields

import contextlib
import dataclasses
import logging
import sys
from collections.abc import Callable, Sequence

import numpy as np
from mpi4py import MPI

__all__ = ["LoopState", "StepRecord", "TimeStepping", "TimeSteppingError", "linear_ramp",
           "run_time_loop"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(slots=True, frozen=True)
class TimeStepping:
    """Parameters of the adaptive time loop (times in s)."""

    end_time: float = 100.0
    """Stop at this time even if equilibrium has not been reached [s]."""
    initial_step: float = 0.01
    """First Δt tried [s]."""
    min_step: float = 1e-6
    """Smallest Δt tried [s]; a failure there ends the run, a converged step is accepted."""
    max_step: float = 10.0
    """Δt never grows beyond this [s]."""
    growth: float = 1.5
    """Factor on Δt after an easy step [-]."""
    cutback: float = 0.5
    """Factor on Δt after a failed step [-]."""
    easy_iterations: int = 5
    """A step is easy when Newton needs at most this many iterations (with modified Newton:
    Jacobians)."""
    equilibrium_tolerance: float = 1e-6
    """Stop once the load is held and max|μ − μ_ex| <= this × abs(μ₀ − μ_ex) [-]; 0 never stops."""
    error_tolerance: float = 2e-3
    """Target local time error per step, relative to abs(μ₀ − μ_ex) [-]; 0 switches control off."""
    max_rejections: int = 20
    """Give up after this many rejected attempts in a row."""
    stagnation_window: int = 50
    """Give up when this many attempts in a row use dt < stagnation_fraction × initial_step."""
    stagnation_fraction: float = 1e-2
    """Steps this much smaller than initial_step count towards stagnation [-]."""

    def __post_init__(self):
        check_fields(self, {
            "end_time": {"low": 0.0},
            "initial_step": {"low": 0.0},
            "min_step": {"low": 0.0},
            "max_step": {"low": 0.0},
            "growth": {"low": 1.0, "low_open": False},
            "cutback": {"low": 0.0, "high": 1.0},
            "easy_iterations": {"low": 1, "low_open": False},
            "equilibrium_tolerance": {"low": 0.0, "low_open": False},
            "error_tolerance": {"low": 0.0, "low_open": False},
            "max_rejections": {"low": 1, "low_open": False},
            "stagnation_window": {"low": 2, "low_open": False},
            "stagnation_fraction": {"low": 0.0, "high": 1.0},
        })
        if not self.min_step <= self.initial_step <= self.max_step:
            raise ValueError("TimeStepping needs min_step <= initial_step <= max_step, got "
                             f"{self.min_step}, {self.initial_step}, {self.max_step}")


class TimeSteppingError(RuntimeError):
    """The time loop cannot go on: the message says where it stuck and what to try."""


def linear_ramp(start: float, end: float, duration: float) -> Callable[[float], float]:
    """Load that goes linearly from ``start`` at t = 0 to ``end`` at t = ``duration``, then holds.

    ``duration = 0`` is a step: the value is ``end`` for every t > 0.
    """
    if duration < 0:
        raise ValueError(f"ramp duration must be >= 0, got {duration}")

    def value(t: float) -> float:
        fraction = 1.0 if duration == 0 or t >= duration else t / duration
        return start + (end - start) * fraction

    value.hold_time = duration
    return value


@dataclasses.dataclass(slots=True, frozen=True)
class StepRecord:
    """An accepted step, as passed to observers."""

    index: int
    time: float
    dt: float
    iterations: int
    reason: str
    attempts: int


@dataclasses.dataclass
class LoopState:
    """Where the time loop is, after an accepted step: enough to continue it exactly.

    ``rate`` is dμ/dt of the last step at the owned μ dofs (None where no rate is known), the
    time-error estimate's predictor; ``tiny_attempts`` the attempts in a row so far with a
    step below the stagnation threshold.
    """

    time: float = 0.0
    next_step: float = 0.0
    steps: int = 0
    rate: np.ndarray | None = None
    previous_step: float | None = None
    tiny_attempts: int = 0


_RESIDUAL_TESTS = ("CONVERGED_FNORM_ABS", "CONVERGED_FNORM_RELATIVE")
"""SNES reasons of a convergence test that looked at the residual."""


def run_time_loop(problem, load: Callable[[float], float], stepping: TimeStepping,
                  observers: Sequence[Callable[[StepRecord], None]] = (),
                  progress: bool = True, stop_times: Sequence[float] = (),
                  crack_growth=None, start: LoopState | None = None,
                  checkpoint: Callable[[LoopState], None] | None = None) -> list[StepRecord]:
    """Advance ``problem`` (a :class:`~dolfinx_xfem.swelling.SwellingProblem`) in time.

    Args:
        problem: the problem; its boundary chemical potential follows ``load(t)``.
        load: boundary chemical potential as a function of time [MPa]; may carry an attribute
            ``hold_time`` after which it is constant (steps are cut to land on it).
        stepping: the time-loop parameters.
        observers: called after every accepted step (output, history, plots).
        progress: report the steps: a progress bar on a terminal, else a log line per step
            on stderr (rank 0; :func:`~dolfinx_xfem.logging_utils.step_lines`); False: quiet.
        stop_times: times the steps must land on (e.g. output times), besides ``hold_time``.
        crack_growth: a :class:`~dolfinx_xfem.fracture.GelCrackGrowth`, or None: after every
            converged step it checks growth and nucleation; when the cracks change, the same
            step (from the last accepted state) is solved again, Newton starting from the
            solution on the old cracks (at most ``max_rounds`` times), and Δt never exceeds
            its ``step_cap``.
        start: continue from this state (the problem restored to it), e.g. from a checkpoint.
        checkpoint: called with the loop's state after every accepted step (after the
            observers).

    Returns:
        The steps accepted in this call.

    Raises:
        TimeSteppingError: if a step fails at ``stepping.min_step``, after
            ``stepping.max_rejections`` rejections in a row, or when the loop stagnates.
    """
    comm = problem.mesh.comm
    hold_time = getattr(load, "hold_time", 0.0)
    landings = sorted({hold_time, *stop_times})
    bath = problem.environment.bath_chemical_potential
    load_scale = abs(problem.initial_chemical_potential - bath)
    state = start if start is not None else LoopState(next_step=stepping.initial_step)
    t, dt = state.time, state.next_step
    estimator = _TimeErrorEstimator(problem, load_scale, state.rate, state.previous_step)
    records, attempts, rounds, rejections = [], 0, 0, 0
    tiny = state.tiny_attempts
    resolve = False
    carried = None  # Newton's start of a re-solve after growth, kept for its retries
    with _progress(stepping.end_time, t, progress, comm) as bar:
        while t < stepping.end_time * (1 - 1e-12):
            dt_try = min(dt, stepping.end_time - t)
            for landing in landings:
                if t * (1 + 1e-12) < landing < t + dt_try * (1 + 1e-9):
                    dt_try = landing - t
                    break
            tiny = tiny + 1 if dt_try < stepping.stagnation_fraction * stepping.initial_step \
                else 0
            if tiny >= stepping.stagnation_window and t + dt_try < stepping.end_time:
                raise TimeSteppingError(
                    f"no progress: {tiny} attempts in a row with dt < "
                    f"{stepping.stagnation_fraction:g} x initial_step at t = {t:.6g} s (dt now "
                    f"{dt_try:.3g} s); Newton is struggling there: check snes_max_it and the "
                    "solver options, or try a slower ramp")
            problem.boundary_chemical_potential.value = load(t + dt_try)
            if resolve:
                carried = problem.save_state()
            result = _solve(problem, dt_try, "accepted" if carried is None else "current")
            resolve = False
            attempts += 1
            error = np.nan
            # not after a change of the cracks in this step (see the module docstring)
            if result.accepted and stepping.error_tolerance > 0 and rounds == 0:
                error = estimator.estimate(dt_try)
                if not np.isfinite(error):
                    error = _doubling_error(problem, load, t, dt_try, estimator)
            factor = _error_factor(error, stepping)
            too_inaccurate = result.accepted and error > 2 * stepping.error_tolerance > 0
            at_min_step = dt_try <= stepping.min_step * (1 + 1e-9)
            if too_inaccurate and at_min_step:
                logger.warning("t = %.6g s: time error %.2g > 2 x %g at dt = min_step = %.3g s; "
                               "the step is accepted (its error does not fall with dt: a "
                               "transient faster than min_step)", t + dt_try, error,
                               stepping.error_tolerance, dt_try)
                too_inaccurate = False
            if not result.accepted or too_inaccurate:
                if carried is None:
                    problem.reject()
                else:
                    # a re-solve after growth failed: its retries start where it started, from
                    # the solution on the old cracks, not from the last accepted state, in
                    # which every new segment is closed (docs/design.md, "Newton after growth")
                    problem.restore_state(carried)
                rejections += 1
                if too_inaccurate:
                    why, dt = f"time error {error:.2g} > 2 x {stepping.error_tolerance:g}", (
                        dt_try * factor)
                else:
                    why = result.reason if not result.converged else (
                        f"J - n_s0 = {result.min_fluid_fraction:.3g} <= 0")
                    dt = dt_try * stepping.cutback
                if at_min_step:
                    raise TimeSteppingError(
                        f"time step fell below min_step = {stepping.min_step} s at t = {t} s "
                        f"({why}); try a smaller initial_step or max_step, a slower ramp, or "
                        "a looser snes_rtol")
                dt = max(dt, stepping.min_step)
                logger.info("t = %.6g s: step dt = %.3g s rejected (%s, %d Newton its); retrying "
                            "with dt = %.3g s", t + dt_try, dt_try, why, result.iterations, dt)
                if rejections >= stepping.max_rejections:
                    raise TimeSteppingError(
                        f"{rejections} steps rejected in a row at t = {t} s, the last with "
                        f"dt = {dt_try:.3g} s ({why}); try a smaller initial_step or max_step "
                        "or check the solver options")
                continue
            rejections = 0
            if crack_growth is not None:
                if rounds < crack_growth.max_rounds and crack_growth.check(t + dt_try):
                    # the same step on the new cracks, from the solution on the old ones
                    rounds, resolve, dt = rounds + 1, True, dt_try
                    tiny = 0  # a crack that grows is progress, however small the steps
                    estimator.forget_rate()  # the solution jumps with the cracks
                    logger.info("t = %.6g s: the cracks changed; the step is solved again "
                                "(round %d)", t + dt_try, rounds)
                    continue
                if rounds == crack_growth.max_rounds:
                    logger.warning("t = %.6g s: %d rounds of growth in one step; the step is "
                                   "accepted, growth is checked again after the next one",
                                   t + dt_try, rounds)
            problem.accept()
            carried = None
            # No rate across the start (the load switched on: a sudden immersion jumps), the end
            # of the ramp, or a change of the cracks: the next step is estimated by doubling.
            estimator.accept(dt_try, kink=rounds > 0 or t == 0.0 or abs(t + dt_try - hold_time)
                             < 1e-12 * (1 + t))
            t += dt_try
            record = StepRecord(state.steps + len(records), t, dt_try, result.iterations,
                                result.reason, attempts)
            attempts = rounds = 0
            records.append(record)
            final = result.residual_history[-1] if len(result.residual_history) else np.nan
            logger.info("step %d: t = %.6g s, dt = %.3g s, %d Newton its, |F| = %.2e, %s",
                        record.index, t, dt_try, result.iterations, final, result.reason)
            for observe in observers:
                observe(record)
            bar.update(dt_try)
            dt = dt_try * factor
            work = result.iterations if result.jacobians is None else result.jacobians
            if work > stepping.easy_iterations:
                dt = min(dt, dt_try)
            dt = min(max(dt, stepping.min_step), stepping.max_step)
            if crack_growth is not None:
                dt = min(dt, crack_growth.step_cap)
            if checkpoint is not None:
                checkpoint(LoopState(t, dt, record.index + 1, estimator.rate,
                                     estimator.dt_prev, tiny))
            if t >= hold_time and stepping.equilibrium_tolerance > 0:
                distance = problem.max_chemical_potential_distance(bath)
                if distance <= stepping.equilibrium_tolerance * load_scale:
                    logger.info("swelling equilibrium at t = %.6g s: max|mu - mu_ex| = %.3g MPa",
                                t, distance)
                    break
    return records


def _solve(problem, dt: float, guess: str):
    """One attempt; only a convergence test on the residual counts as converged."""
    result = problem.solve_step(dt, guess=guess)
    if result.converged and result.reason not in _RESIDUAL_TESTS:
        return dataclasses.replace(
            result, converged=False,
            reason=f"{result.reason}: Newton stopped without a test on the residual (use "
                   "snes_type newtonls with snes_rtol/snes_atol)")
    return result


def _doubling_error(problem, load, t: float, dt: float, estimator) -> float:
    """Time error of a converged step without a previous rate, by two half steps.

    The problem is left as it was: the full step's solution, not yet accepted.
    """
    full = problem.save_state()
    mu_full = problem.chemical_potential_values()
    error = np.inf
    problem.boundary_chemical_potential.value = load(t + 0.5 * dt)
    if _solve(problem, 0.5 * dt, "accepted").accepted:
        problem.accept()
        problem.boundary_chemical_potential.value = load(t + dt)
        if _solve(problem, 0.5 * dt, "accepted").accepted:
            error = 2 * estimator.distance(mu_full, problem.chemical_potential_values())
    problem.restore_state(full)
    problem.boundary_chemical_potential.value = load(t + dt)
    problem.dt.value = dt
    return error


def _error_factor(error: float, stepping: TimeStepping) -> float:
    """Step-size factor from the time-error estimate (``growth`` when there is none)."""
    if stepping.error_tolerance == 0 or not np.isfinite(error):
        return stepping.growth
    if error == 0:
        return stepping.growth
    return float(np.clip(0.9 * np.sqrt(stepping.error_tolerance / error), 0.2, stepping.growth))


class _TimeErrorEstimator:
    """Local error of backward Euler from the predictor–corrector difference in μ.

    No estimate is available for the first step, nor for the first step after a kink in the
    load (the end of the ramp) or a change of the cracks, where the solution's rate jumps: a
    step in which the cracks changed is not estimated, nor is the step after it (the loop
    estimates those by step doubling instead).
    """

    def __init__(self, problem, scale: float, rate=None, dt_prev=None):
        self.problem = problem
        self.scale = scale if scale > 0 else 1.0
        self.current = problem.chemical_potential_values()
        self.rate = rate
        self.dt_prev = dt_prev

    def estimate(self, dt: float) -> float:
        if self.rate is None:
            return np.nan
        predicted = self.current + dt * self.rate
        new = self.problem.chemical_potential_values()
        return dt / (dt + self.dt_prev) * self.distance(new, predicted)

    def distance(self, a: np.ndarray, b: np.ndarray) -> float:
        """max|a − b| over the μ nodes of all ranks, relative to the load's scale."""
        local = float(np.max(np.abs(a - b))) if a.size else 0.0
        return self.problem.mesh.comm.allreduce(local, op=MPI.MAX) / self.scale

    def forget_rate(self) -> None:
        """No estimate until two steps after this (the solution jumped)."""
        self.rate = None

    def accept(self, dt: float, kink: bool) -> None:
        new = self.problem.chemical_potential_values()
        self.rate = None if kink else (new - self.current) / dt
        self.current, self.dt_prev = new, dt


class _NoBar:
    def update(self, _):
        pass


@contextlib.contextmanager
def _progress(total: float, initial: float, enabled: bool, comm):
    """A tqdm bar on a terminal (rank 0), else the log line of every step; or nothing."""
    if not enabled:
        yield _NoBar()
    elif comm.rank == 0 and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=total, initial=initial, unit="s", leave=False,
                   bar_format="{l_bar}{bar}| t = {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
        try:
            yield bar
        finally:
            bar.close()
    else:
        with step_lines(comm):
            yield _NoBar()
