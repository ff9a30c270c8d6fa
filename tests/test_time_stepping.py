"""The adaptive loop's rules, on a scripted stand-in for the problem (no finite elements)."""

import dolfinx_xfem as dx
from dolfinx_xfem.swelling import StepResult

import dataclasses
import logging

import numpy as np
import pytest
from mpi4py import MPI


@dataclasses.dataclass
class _Constant:
    value: float = 0.0


@dataclasses.dataclass
class ScriptedProblem:
    """Fails (or loses all fluid) whenever dt exceeds the given limits; counts accept/reject."""

    max_converging_dt: float = np.inf
    max_fluid_keeping_dt: float = np.inf
    iterations: int = 3
    distance_from_bath: float = 1.0
    solution: object = staticmethod(lambda t: np.zeros(1))
    """μ(t) at the nodes that a step to time t produces (the exact solution)."""
    relaxation_time: float | None = None
    """If given, a step is backward Euler on dμ/dt = (μ_b − μ)/τ instead (μ_b the load)."""
    converged_reason: str = "CONVERGED_FNORM_ABS"

    def __post_init__(self):
        self.mesh = type("Mesh", (), {"comm": MPI.COMM_SELF})()
        self.environment = dx.Environment()
        self.initial_chemical_potential = -0.35
        self.boundary_chemical_potential = _Constant()
        self.dt = _Constant()
        self.tried, self.accepted, self.rejected = [], 0, 0
        self.time = 0.0
        self.mu = (self.solution(0.0) if self.relaxation_time is None
                   else np.array([self.initial_chemical_potential]))
        self._last_accepted = self.mu

    def solve_step(self, dt, guess="accepted"):
        self.tried.append(dt)
        self._trial_time = self.time + dt
        if self.relaxation_time is None:
            self.mu = self.solution(self.time + dt)
        else:
            r = dt / self.relaxation_time
            self.mu = (self._last_accepted + r * self.boundary_chemical_potential.value) / (1 + r)
        converged = dt <= self.max_converging_dt
        margin = 0.1 if dt <= self.max_fluid_keeping_dt else -0.01
        reason = self.converged_reason if converged else "DIVERGED_MAX_IT"
        return StepResult(converged, self.iterations, reason, margin, np.zeros(1))

    def accept(self):
        self.accepted += 1
        self.time, self._last_accepted = self._trial_time, self.mu

    def reject(self):
        self.rejected += 1
        self.mu = self._last_accepted

    def save_state(self):
        return self.time, self.mu, self._last_accepted, self.accepted, self._trial_time

    def restore_state(self, state):
        self.time, self.mu, self._last_accepted, self.accepted, self._trial_time = state

    def chemical_potential_values(self):
        return np.array(self.mu, dtype=float)

    def max_chemical_potential_distance(self, value):
        return self.distance_from_bath


def test_failed_step_is_retried_smaller_and_never_accepted():
    problem = ScriptedProblem(max_converging_dt=0.3)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=1.0, max_step=1.0, growth=1.0)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert problem.tried[:3] == [1.0, 0.5, 0.25]
    assert all(r.dt <= 0.3 for r in records)
    assert problem.rejected == 2 and records[0].attempts == 3
    assert sum(r.dt for r in records) == pytest.approx(1.0)


def test_step_that_squeezes_out_the_fluid_is_rejected():
    problem = ScriptedProblem(max_fluid_keeping_dt=0.2)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.8, max_step=1.0)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert all(r.dt <= 0.2 for r in records)
    assert problem.rejected >= 2


def test_easy_steps_grow_up_to_max_step_and_land_on_the_ramp_end():
    problem = ScriptedProblem(iterations=2)
    stepping = dx.TimeStepping(end_time=10.0, initial_step=0.1, max_step=2.0, growth=2.0)
    load = dx.linear_ramp(-0.35, 0.0, 1.0)
    records = dx.run_time_loop(problem, load, stepping, progress=False, stop_times=[5.0])
    times = [r.time for r in records]
    assert 1.0 in times and 5.0 in times
    assert max(r.dt for r in records) == pytest.approx(2.0)
    assert records[-1].time == pytest.approx(10.0)
    assert problem.boundary_chemical_potential.value == 0.0


def test_hard_steps_do_not_grow():
    problem = ScriptedProblem(iterations=9)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.1, max_step=1.0, easy_iterations=5)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert all(r.dt == pytest.approx(0.1) for r in records)


def test_loop_stops_at_equilibrium():
    problem = ScriptedProblem(distance_from_bath=1e-9)
    stepping = dx.TimeStepping(end_time=100.0, initial_step=0.1, equilibrium_tolerance=1e-6)
    records = dx.run_time_loop(problem, dx.linear_ramp(-0.35, 0.0, 0.5), stepping,
                               progress=False)
    assert records[-1].time == pytest.approx(0.5)


def test_gives_up_below_min_step():
    problem = ScriptedProblem(max_converging_dt=1e-9)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.1, min_step=1e-3)
    with pytest.raises(RuntimeError, match="time step fell below min_step"):
        dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert problem.accepted == 0
    assert problem.tried[-1] == 1e-3 and min(problem.tried) == 1e-3  # min_step, tried last


def test_a_time_error_that_min_step_cannot_meet_is_accepted_there(caplog):
    """A transient ten times faster than min_step: the doubling estimate ≈ 2τ/Δt grows as Δt
    falls, so no Δt >= min_step meets the tolerance. The loop tries min_step, accepts the step
    there with a warning, and goes on; backward Euler damps the unresolved transient."""
    tau, min_step = 1e-4, 1e-3
    problem = ScriptedProblem(relaxation_time=tau, iterations=2)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.01, min_step=min_step, max_step=1.0,
                               error_tolerance=2e-3)
    with caplog.at_level(logging.WARNING, logger="dolfinx_xfem.time_stepping"):
        records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert records[0].dt == min_step and min(r.dt for r in records) == min_step
    assert "at dt = min_step = 0.001 s; the step is accepted" in caplog.text
    assert records[-1].time == pytest.approx(1.0)
    assert max(r.dt for r in records) > 100 * min_step  # Δt grows again once the transient is gone


def test_linear_ramp():
    ramp = dx.linear_ramp(-0.4, 0.0, 2.0)
    assert ramp(0.0) == -0.4 and ramp(1.0) == pytest.approx(-0.2) and ramp(3.0) == 0.0
    assert dx.linear_ramp(-0.4, 0.0, 0.0)(1e-9) == 0.0
    with pytest.raises(ValueError, match="ramp duration"):
        dx.linear_ramp(0.0, 1.0, -1.0)


def test_time_error_control_follows_the_solution():
    """μ = μ₀ e^(−t/τ): steps stay small while μ changes fast and grow as it settles."""
    mu0, tau = -0.35, 1.0
    problem = ScriptedProblem(solution=lambda t: np.array([mu0 * np.exp(-t / tau)]),
                              iterations=2)
    tolerance = 1e-3
    stepping = dx.TimeStepping(end_time=10.0, initial_step=1e-3, max_step=10.0, growth=2.0,
                               error_tolerance=tolerance)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    times = np.array([0.0] + [r.time for r in records])
    dts = np.diff(times)
    # Local error of backward Euler on this ODE: dt²/2 |μ''| = dt²/2 |μ₀| e^(−t/τ)/τ².
    local_error = 0.5 * dts**2 * np.exp(-times[:-1] / tau) / tau**2
    assert np.all(local_error[2:] < 4 * tolerance)
    assert dts[-1] > 10 * dts[3]  # grew as the solution settled
    without = dx.run_time_loop(ScriptedProblem(solution=problem.solution, iterations=2),
                               lambda t: 0.0, dataclasses.replace(stepping, error_tolerance=0.0),
                               progress=False)
    assert len(without) < len(records)  # control off: growth by Newton effort alone


def _backward_euler_local_error(dt, mu_start, tau=1.0, bath=0.0, scale=0.35):
    """|exact − backward Euler| after one step of dμ/dt = (bath − μ)/τ, relative to scale."""
    exact = bath + (mu_start - bath) * np.exp(-dt / tau)
    euler = (mu_start + dt / tau * bath) / (1 + dt / tau)
    return abs(exact - euler) / scale


def test_first_step_of_a_sudden_immersion_is_error_controlled():
    """Δt = 50 s tried first on a 1 s transient: step doubling cuts it down to the tolerance."""
    problem = ScriptedProblem(relaxation_time=1.0, iterations=2)
    tolerance = 2e-3
    stepping = dx.TimeStepping(end_time=100.0, initial_step=50.0, max_step=50.0,
                               error_tolerance=tolerance)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    first = records[0]
    assert first.attempts > 1
    # the estimate is asymptotically exact; 2 × tolerance is the acceptance bound
    assert _backward_euler_local_error(first.dt, -0.35) <= 2 * tolerance * 1.5
    assert first.dt < 0.2


def test_kink_after_the_ramp_is_error_controlled():
    """The first step after the ramp's end has no rate to predict from; it is still checked."""
    tau, tolerance = 0.1, 1e-3
    stepping = dx.TimeStepping(end_time=2.0, initial_step=1e-3, max_step=1.0, growth=4.0,
                               error_tolerance=tolerance)
    load = dx.linear_ramp(-0.35, 0.0, 1.0)
    records = dx.run_time_loop(ScriptedProblem(relaxation_time=tau, iterations=2), load,
                               stepping, progress=False)
    end = next(k for k, r in enumerate(records) if r.time >= 1.0 - 1e-12)
    assert records[end].time == pytest.approx(1.0)
    mu_end = _mu_after(records, end, load, tau)
    error = _backward_euler_local_error(records[end + 1].dt, mu_end, tau=tau)
    assert error <= 2 * tolerance * 1.5


def test_a_convergence_test_that_did_not_look_at_the_residual_is_not_accepted():
    problem = ScriptedProblem(converged_reason="CONVERGED_ITS")  # e.g. snes_type ksponly
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.1, min_step=1e-12,
                               max_rejections=5)
    with pytest.raises(dx.TimeSteppingError, match="5 steps rejected in a row.*CONVERGED_ITS"):
        dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert problem.accepted == 0


def test_a_crawl_far_below_the_initial_step_stops_with_a_message():
    problem = ScriptedProblem(max_converging_dt=5e-5)  # like snes_max_it = 1 on the bead
    stepping = dx.TimeStepping(end_time=1.0, initial_step=0.01, min_step=1e-9)
    with pytest.raises(dx.TimeSteppingError, match="no progress: 50 attempts in a row"):
        dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False)
    assert problem.accepted > 10  # it was crawling, not failing


class _GrowsEvery:
    """Crack growth that changes the cracks at every ``period``-th check."""

    max_rounds, step_cap = 20, np.inf

    def __init__(self, period: int):
        self.period, self.calls = period, 0

    def check(self, time):
        self.calls += 1
        return self.calls % self.period == 0


def test_a_crawl_while_the_cracks_grow_is_progress():
    """Steps far below the initial step while a crack grows a little at a time: each change of
    the cracks restarts the stagnation count, so the loop goes on; the same crawl without
    growth stops (the test above)."""
    stepping = dx.TimeStepping(end_time=5e-3, initial_step=0.01, max_step=0.01, min_step=1e-9)
    with pytest.raises(dx.TimeSteppingError, match="no progress: 50 attempts in a row"):
        dx.run_time_loop(ScriptedProblem(max_converging_dt=5e-5), lambda t: 0.0, stepping,
                         progress=False)
    growth = _GrowsEvery(period=20)
    records = dx.run_time_loop(ScriptedProblem(max_converging_dt=5e-5), lambda t: 0.0,
                               stepping, progress=False, crack_growth=growth)
    assert records[-1].time == pytest.approx(5e-3)
    assert len(records) > 50 and growth.calls > 50  # a long crawl, with the cracks growing


def test_a_loop_resumed_from_its_state_continues_as_if_it_had_not_stopped():
    stepping = dx.TimeStepping(end_time=3.0, initial_step=1e-3, max_step=1.0, growth=2.0,
                               error_tolerance=1e-3)
    load = dx.linear_ramp(-0.35, 0.0, 1.0)
    states = []
    whole = dx.run_time_loop(ScriptedProblem(relaxation_time=0.3, iterations=2), load,
                             stepping, progress=False, checkpoint=states.append)
    k = len(states) // 2
    resumed = ScriptedProblem(relaxation_time=0.3, iterations=2)
    resumed.time = states[k].time
    resumed.mu = resumed._last_accepted = np.array([_mu_after(whole, k, load, 0.3)])
    rest = dx.run_time_loop(resumed, load, stepping, progress=False, start=states[k])
    assert [r.index for r in rest] == [r.index for r in whole[k + 1:]]
    assert [(r.time, r.dt) for r in rest] == [(r.time, r.dt) for r in whole[k + 1:]]


def _mu_after(records, k, load, tau):
    """μ after step k, replayed with the same steps (the scripted problem is deterministic)."""
    problem = ScriptedProblem(relaxation_time=tau, iterations=2)
    for r in records[: k + 1]:
        problem.boundary_chemical_potential.value = load(r.time)
        problem.solve_step(r.dt)
        problem.accept()
    return float(problem.mu[0])


class _GrowsOnce:
    """Crack growth that changes the cracks at its first check only, as update_cracks does:
    the problem's state becomes the solution on the old cracks, carried to the new ones."""

    max_rounds, step_cap = 20, np.inf

    def __init__(self, problem):
        self.problem, self.calls = problem, 0

    def check(self, time):
        self.calls += 1
        if self.calls == 1:
            self.problem.w = "carried"
            return True
        return False


@dataclasses.dataclass
class _GrowthProblem(ScriptedProblem):
    """Records Newton's starting state; the first solve that starts from the carried state
    fails."""

    failing_resolves: int = 1

    def __post_init__(self):
        super().__post_init__()
        self.w = self.w_n = "accepted"
        self.starts = []

    def solve_step(self, dt, guess="accepted"):
        if guess == "accepted":
            self.w = self.w_n
        self.starts.append(self.w)
        result = super().solve_step(dt, guess)
        if self.w == "carried" and self.failing_resolves > 0:
            self.failing_resolves -= 1
            result = dataclasses.replace(result, converged=False, reason="DIVERGED_MAX_IT")
        self.w = "newton result"
        return result

    def reject(self):
        super().reject()
        self.w = self.w_n

    def save_state(self):
        return super().save_state(), self.w, self.w_n

    def restore_state(self, state):
        super().restore_state(state[0])
        self.w, self.w_n = state[1], state[2]


def test_a_failed_resolve_after_growth_is_retried_from_the_solution_on_the_old_cracks():
    # docs/design.md, "Newton after growth": the last accepted state has every new segment
    # closed; the retries of a failed re-solve start where the re-solve started
    problem = _GrowthProblem()
    growth = _GrowsOnce(problem)
    stepping = dx.TimeStepping(end_time=1.0, initial_step=1.0, max_step=1.0, growth=1.0,
                               error_tolerance=0.0)
    records = dx.run_time_loop(problem, lambda t: 0.0, stepping, progress=False,
                               crack_growth=growth)
    assert problem.tried[:3] == [1.0, 1.0, 0.5]
    assert problem.starts[:3] == ["accepted", "carried", "carried"]
    # once a step is accepted, the next one starts from the accepted state again
    assert problem.starts[3] == "accepted"
    assert records[0].dt == 0.5 and records[0].attempts == 3
