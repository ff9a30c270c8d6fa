"""Adaptive backward-Euler time loop: retry failed steps, grow easy ones, stop at equilibrium.

A step is accepted only if SNES converged and J > n_s0 everywhere (see
:attr:`dolfinx_xfem.swelling.StepResult.accepted`); otherwise the state goes back to the last
accepted one and the step is retried with Δt × ``cutback``.

With crack growth (``crack_growth``), a converged step is checked for growth and nucleation
before it is accepted; if the cracks change, it is solved again (docs/model.md, "Crack growth").

Δt follows the local time error of backward Euler, estimated from the chemical potential:
e ≈ Δt/(Δt + Δt_prev) · max|μ − μ_pred| / |μ₀ − μ_ex|, with μ_pred the linear extrapolation of
the two previous steps. A step with e > 2 × ``error_tolerance`` is retried smaller; otherwise
the next Δt = Δt · clip(0.9 √(tol/e), 0.2, ``growth``). Δt does not grow after a step that
needed more than ``easy_iterations`` Newton iterations, nor beyond ``max_step``.
"""

from __future__ import annotations

from dolfinx_xfem.materials import check_fields

import dataclasses
import logging
from collections.abc import Callable, Sequence

import numpy as np
from mpi4py import MPI

__all__ = ["StepRecord", "TimeStepping", "linear_ramp", "run_time_loop"]

logger = logging.getLogger(__name__)


@dataclasses.dataclass(slots=True, frozen=True)
class TimeStepping:
    """Parameters of the adaptive time loop (times in s)."""

    end_time: float = 100.0
    """Stop at this time even if equilibrium has not been reached [s]."""
    initial_step: float = 0.01
    """First Δt tried [s]."""
    min_step: float = 1e-6
    """Give up (RuntimeError) when a step smaller than this fails [s]."""
    max_step: float = 10.0
    """Δt never grows beyond this [s]."""
    growth: float = 1.5
    """Factor on Δt after an easy step [-]."""
    cutback: float = 0.5
    """Factor on Δt after a failed step [-]."""
    easy_iterations: int = 5
    """A step is easy when Newton needs at most this many iterations."""
    equilibrium_tolerance: float = 1e-6
    """Stop once the load is held and max|μ − μ_ex| <= this × |μ₀ − μ_ex| [-]; 0 never stops."""
    error_tolerance: float = 2e-3
    """Target local time error per step, relative to |μ₀ − μ_ex| [-]; 0 switches control off."""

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
        })
        if not self.min_step <= self.initial_step <= self.max_step:
            raise ValueError("TimeStepping needs min_step <= initial_step <= max_step, got "
                             f"{self.min_step}, {self.initial_step}, {self.max_step}")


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


def run_time_loop(problem, load: Callable[[float], float], stepping: TimeStepping,
                  observers: Sequence[Callable[[StepRecord], None]] = (),
                  progress: bool = True, stop_times: Sequence[float] = (),
                  crack_growth=None) -> list[StepRecord]:
    """Advance ``problem`` (a :class:`~dolfinx_xfem.swelling.SwellingProblem`) in time.

    Args:
        problem: the problem; its boundary chemical potential follows ``load(t)``.
        load: boundary chemical potential as a function of time [MPa]; may carry an attribute
            ``hold_time`` after which it is constant (steps are cut to land on it).
        stepping: the time-loop parameters.
        observers: called after every accepted step (output, history, plots).
        progress: show a progress bar (rank 0, interactive terminals only).
        stop_times: times the steps must land on (e.g. output times), besides ``hold_time``.
        crack_growth: a :class:`~dolfinx_xfem.fracture.GelCrackGrowth`, or None: after every
            converged step it checks growth and nucleation; when the cracks change, the same
            step (from the last accepted state) is solved again, Newton starting from the
            solution on the old cracks (at most ``max_rounds`` times), and Δt never exceeds
            its ``step_cap``.

    Returns:
        The accepted steps.

    Raises:
        RuntimeError: if a step fails at Δt below ``stepping.min_step``.
    """
    comm = problem.mesh.comm
    hold_time = getattr(load, "hold_time", 0.0)
    landings = sorted({hold_time, *stop_times})
    bath = problem.environment.bath_chemical_potential
    load_scale = abs(problem.initial_chemical_potential - bath)
    bar = _progress_bar(stepping.end_time, progress and comm.rank == 0)
    estimator = _TimeErrorEstimator(problem, load_scale)
    t, dt, records, attempts, rounds = 0.0, stepping.initial_step, [], 0, 0
    resolve = False
    try:
        while t < stepping.end_time * (1 - 1e-12):
            dt_try = min(dt, stepping.end_time - t)
            for landing in landings:
                if t * (1 + 1e-12) < landing < t + dt_try * (1 + 1e-9):
                    dt_try = landing - t
                    break
            problem.boundary_chemical_potential.value = load(t + dt_try)
            result = (problem.solve_step(dt_try, guess="current") if resolve
                      else problem.solve_step(dt_try))
            resolve = False
            attempts += 1
            error = estimator.estimate(dt_try) if result.accepted else np.nan
            factor = _error_factor(error, stepping)
            too_inaccurate = result.accepted and error > 2 * stepping.error_tolerance > 0
            if not result.accepted or too_inaccurate:
                problem.reject()
                if too_inaccurate:
                    why, dt = f"time error {error:.2g} > 2 x {stepping.error_tolerance:g}", (
                        dt_try * factor)
                else:
                    why = result.reason if not result.converged else (
                        f"J - n_s0 = {result.min_fluid_fraction:.3g} <= 0")
                    dt = dt_try * stepping.cutback
                logger.info("t = %.6g s: step dt = %.3g s rejected (%s, %d Newton its); retrying "
                            "with dt = %.3g s", t + dt_try, dt_try, why, result.iterations, dt)
                if dt < stepping.min_step:
                    raise RuntimeError(f"time step fell below min_step = {stepping.min_step} s at "
                                       f"t = {t} s ({why})")
                continue
            if crack_growth is not None:
                if rounds < crack_growth.max_rounds and crack_growth.check(t + dt_try):
                    # the same step on the new cracks, from the solution on the old ones
                    rounds, resolve, dt = rounds + 1, True, dt_try
                    estimator.forget_rate()  # the solution jumps with the cracks
                    logger.info("t = %.6g s: the cracks changed; the step is solved again "
                                "(round %d)", t + dt_try, rounds)
                    continue
                if rounds == crack_growth.max_rounds:
                    logger.warning("t = %.6g s: %d rounds of growth in one step; the step is "
                                   "accepted, growth is checked again after the next one",
                                   t + dt_try, rounds)
            problem.accept()
            estimator.accept(dt_try, kink=rounds > 0 or abs(t + dt_try - hold_time)
                             < 1e-12 * (1 + t))
            t += dt_try
            record = StepRecord(len(records), t, dt_try, result.iterations, result.reason,
                                attempts)
            attempts = rounds = 0
            records.append(record)
            final = result.residual_history[-1] if len(result.residual_history) else np.nan
            logger.info("step %d: t = %.6g s, dt = %.3g s, %d Newton its, |F| = %.2e, %s",
                        record.index, t, dt_try, result.iterations, final, result.reason)
            for observe in observers:
                observe(record)
            bar.update(dt_try)
            dt = dt_try * factor
            if result.iterations > stepping.easy_iterations:
                dt = min(dt, dt_try)
            dt = min(dt, stepping.max_step)
            if crack_growth is not None:
                dt = min(dt, crack_growth.step_cap)
            if t >= hold_time and stepping.equilibrium_tolerance > 0:
                distance = problem.max_chemical_potential_distance(bath)
                if distance <= stepping.equilibrium_tolerance * load_scale:
                    logger.info("swelling equilibrium at t = %.6g s: max|mu - mu_ex| = %.3g MPa",
                                t, distance)
                    break
    finally:
        bar.close()
    return records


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
    step in which the cracks changed is not estimated, nor is the step after it.
    """

    def __init__(self, problem, scale: float):
        self.problem = problem
        self.scale = scale if scale > 0 else 1.0
        self.current = problem.chemical_potential_values()
        self.rate = None
        self.dt_prev = None

    def estimate(self, dt: float) -> float:
        if self.rate is None:
            return np.nan
        predicted = self.current + dt * self.rate
        new = self.problem.chemical_potential_values()
        local = float(np.max(np.abs(new - predicted))) if new.size else 0.0
        difference = self.problem.mesh.comm.allreduce(local, op=MPI.MAX)
        return dt / (dt + self.dt_prev) * difference / self.scale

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

    def close(self):
        pass


def _progress_bar(total: float, enabled: bool):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, unit="s", disable=None, leave=False,
                bar_format="{l_bar}{bar}| t = {n:.3g}/{total:.3g} s [{elapsed}<{remaining}]")
