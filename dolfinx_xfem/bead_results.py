"""What a bead run's folder says: the observables of the paper's studies (paper §3).

A run of :func:`dolfinx_xfem.bead.run_bead_study` leaves ``history.csv``, ``provenance.json``
and, with cracks, ``crack_lengths.csv`` and ``events.csv`` (with growth). These functions read
them back, also of a run that failed or was interrupted (then up to where it got), and reduce
them to the numbers the paper's studies compare: when the initial crack starts to propagate
(Figs. 2, 3), how long it grows (Figs. 2, 3), how many cracks nucleate and where (Figs. 5–8),
the stress in the middle layer (Fig. 4), and how much the bead swells (the design question of
the paper's introduction).
"""

from __future__ import annotations

from dolfinx_xfem.output import read_csv
from dolfinx_xfem.run_folder import read_outcome

import dataclasses
import math
import pathlib
import tomllib

__all__ = ["OBSERVABLE_UNITS", "CrackLengths", "NucleationSite", "read_crack_lengths",
           "read_events", "read_nucleation_sites", "run_observables"]

OBSERVABLE_UNITS = {
    "outcome": "", "end_time": "s", "steps": "-", "fluid_uptake": "mm²", "radius_gain": "mm",
    "propagation_onset": "s", "initial_crack_arrest": "s", "initial_crack_length": "mm",
    "initial_crack_growth": "mm",
    "total_crack_length": "mm", "cracks": "-", "nucleations": "-", "first_nucleation": "s",
    "nucleation_sites": "degrees@s", "max_middle_hoop_effective_stress": "MPa",
    "max_shell_hoop_effective_stress": "MPa"}
"""The observables of :func:`run_observables` and their units."""


@dataclasses.dataclass(frozen=True)
class CrackLengths:
    """Each crack's length inside the bead after every accepted step (``crack_lengths.csv``)."""

    times: dict[str, list[float]]
    """Crack name → the times [s] of its rows (from the step that made it)."""
    lengths: dict[str, list[float]]
    """Crack name → its length [mm] at those times."""
    initial: list[str]
    """The cracks of the first row's time: those the study starts with."""


@dataclasses.dataclass(frozen=True)
class NucleationSite:
    """Where and when a crack nucleated (a ``nucleate`` row of ``events.csv``)."""

    crack: str
    time: float
    """[s]"""
    angle: float
    """Polar angle of the site [degrees], in (−180, 180]."""


def read_crack_lengths(folder: str | pathlib.Path) -> CrackLengths:
    """The crack lengths of a run; no cracks (empty) if the run had none."""
    path = pathlib.Path(folder) / "crack_lengths.csv"
    times: dict[str, list[float]] = {}
    lengths: dict[str, list[float]] = {}
    rows = read_csv(path) if path.exists() else []
    for row in rows:
        times.setdefault(row["crack"], []).append(row["time"])
        lengths.setdefault(row["crack"], []).append(row["length"])
    first = rows[0]["time"] if rows else math.nan
    return CrackLengths(times, lengths, [n for n in times if times[n][0] == first])


def read_events(folder: str | pathlib.Path) -> list[dict]:
    """The rows of a run's ``events.csv`` (none if the run had no growth)."""
    path = pathlib.Path(folder) / "events.csv"
    return read_csv(path) if path.exists() else []


def read_nucleation_sites(folder: str | pathlib.Path) -> list[NucleationSite]:
    """The nucleations of a run, in the order they happened."""
    return _nucleation_sites(read_events(folder))


def _nucleation_sites(events: list[dict]) -> list[NucleationSite]:
    return [NucleationSite(e["crack"], e["time"], e["angle"])
            for e in events if e["kind"] == "nucleate"]


def run_observables(folder: str | pathlib.Path) -> dict:
    """The numbers a study compares, of the run in ``folder`` (see :data:`OBSERVABLE_UNITS`).

    * ``outcome``: as ``provenance.json`` records it (``completed``, ``failed``, ``running``
      for a run killed without a word, ``interrupted``); ``end_time`` and ``steps``: how far it
      got;
    * ``fluid_uptake``: the fluid taken up by the end; ``radius_gain``: the radius of the disk
      of the swollen area (∫ J dΩ₀) less the bead's radius R;
    * ``propagation_onset``: the first time an initial crack propagates (NaN: never);
      ``initial_crack_arrest``: the first time an initial crack's tip is stopped (by a material
      no crack may enter, or near another crack; NaN: never);
      ``initial_crack_length``: the initial cracks' length at the end, ``initial_crack_growth``
      its change; ``total_crack_length`` and ``cracks``: of all cracks at the end;
    * ``nucleations``, ``first_nucleation`` (NaN: none) and ``nucleation_sites``: each site
      as ``angle@time`` (degrees, s), separated by spaces;
    * the largest mean hoop effective stress in the middle layer and in the shell over the run.

    Raises:
        ValueError: if the folder holds no run (no ``history.csv`` or ``study.toml``).
    """
    folder = pathlib.Path(folder)
    for name in ("history.csv", "study.toml"):
        if not (folder / name).is_file():
            raise ValueError(f"{folder} holds no bead run: it has no {name}")
    history = read_csv(folder / "history.csv")
    radius = tomllib.loads((folder / "study.toml").read_text(encoding="utf-8"))[
        "geometry"]["outer_radius"]
    outcome = read_outcome(folder) or ""
    last = history[-1]
    cracks = read_crack_lengths(folder)
    events = read_events(folder)
    sites = _nucleation_sites(events)

    def first(kind: str) -> float:
        times = [e["time"] for e in events if e["kind"] == kind and e["crack"] in cracks.initial]
        return min(times) if times else math.nan

    def final(names) -> float:
        return sum(cracks.lengths[n][-1] for n in names)

    def start(names) -> float:
        return sum(cracks.lengths[n][0] for n in names)

    def largest(column: str) -> float:
        values = [row[column] for row in history[1:] if column in row]
        return max(values) if values else math.nan

    return {
        "outcome": outcome,
        "end_time": last["time"],
        "steps": len(history) - 1,
        "fluid_uptake": last["fluid_uptake"],
        "radius_gain": math.sqrt(radius**2 + last["swelling_area"] / math.pi) - radius,
        "propagation_onset": first("propagate"),
        "initial_crack_arrest": first("arrest"),
        "initial_crack_length": final(cracks.initial),
        "initial_crack_growth": final(cracks.initial) - start(cracks.initial),
        "total_crack_length": final(cracks.lengths),
        "cracks": len(cracks.lengths),
        "nucleations": len(sites),
        "first_nucleation": sites[0].time if sites else math.nan,
        "nucleation_sites": " ".join(f"{s.angle:.1f}@{s.time:.4g}" for s in sites),
        "max_middle_hoop_effective_stress": largest("middle_hoop_effective_stress"),
        "max_shell_hoop_effective_stress": largest("shell_hoop_effective_stress"),
    }
