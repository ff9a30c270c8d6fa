"""The crack history the MPI scripts print: one row per accepted step of a cracked gel."""

import dolfinx_xfem as dx

import numpy as np


def run_and_record(problem, load, end_time: float) -> list[list[float]]:
    """Run ``problem`` to ``end_time`` (steps from 0.05 s, at most 0.25 s); the rows.

    Each row: t, mean opening, crack fluid volume, fluid taken up, leak-off rate, largest
    opening, smallest and largest μ_d (collective: every rank calls it).
    """
    rows = []

    def observe(record):
        profile = problem.crack_profile()
        rows.append([record.time, problem.mean_opening(), problem.crack_fluid_volume(),
                     problem.fluid_uptake, problem.leak_off_rate(),
                     float(np.max(profile["opening"])),
                     float(np.min(profile["crack_potential"])),
                     float(np.max(profile["crack_potential"]))])

    stepping = dx.TimeStepping(end_time=end_time, initial_step=0.05, max_step=0.25,
                               equilibrium_tolerance=0.0, error_tolerance=0.0)
    dx.run_time_loop(problem, load, stepping, [observe], progress=False)
    return rows
