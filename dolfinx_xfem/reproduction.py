"""The paper's studies reproduced: what each figure compares, our numbers, the report.

The studies are sweeps (:mod:`dolfinx_xfem.sweep`) named after the paper's figures
(``studies/paper/fig2_4_shell_modulus.toml`` …). :func:`write_report` reads their results and
writes, into the sweeps' folder, figures like the paper's and ``report.md``: for every
statement of the paper (§3), our number and whether it agrees. A statement is judged by a
rule fixed here, before any result was seen (the rules of :func:`findings`); where a run
stopped before its end time, the finding says so.
"""

from __future__ import annotations

from dolfinx_xfem.bead_results import (
    read_crack_lengths,
    read_events,
    read_nucleation_sites,
    run_observables,
)
from dolfinx_xfem.output import read_csv
from dolfinx_xfem.sweep import load_sweep

import dataclasses
import math
import pathlib
import tomllib

import numpy as np

__all__ = ["PAPER_STUDIES", "Finding", "StudyCase", "crack_paths", "findings", "read_study",
           "read_variants", "study_value", "write_report"]

PAPER_STUDIES = {
    "fig2_4_shell_modulus": ("Figs. 2 and 4", "materials.shell.shear_modulus", "G_shell [MPa]"),
    "fig3_middle_strength": ("Fig. 3", "materials.middle.ultimate_strength",
                             "τ_ult of the middle layer [MPa]"),
    "fig5_shell_strength": ("Fig. 5", "materials.shell.ultimate_strength",
                            "τ_ult of the shell [MPa]"),
    "fig6_shell_modulus": ("Fig. 6", "materials.shell.shear_modulus", "G_shell [MPa]"),
    "fig7_middle_modulus": ("Fig. 7", "materials.middle.shear_modulus", "G_middle [MPa]"),
    "fig8_cascade": ("Fig. 8", None, ""),
}
"""Sweep file stem → the paper's figure, the varied study key and its label."""

PAPER_COUNTS = {"fig5_shell_strength": {0.48: 7, 0.52: 5, 0.54: 0},
                "fig6_shell_modulus": {4.5: 9, 4.0: 5, 3.0: 0},
                "fig7_middle_modulus": {1.0: 7, 1.5: 5, 1.7: 0}}
"""The paper's nucleation counts (§3.2): the varied value → the count."""
COUNT_MARGIN = 1
"""A count agrees within this many nucleations, a zero only exactly (the issue's rule)."""
LENGTH_RATIO = 0.7
"""'Much smaller' (Fig. 2): at most this fraction of the smaller of the two lengths."""
LENGTH_SPREAD = 0.15
"""'Does not contribute to the length' (Fig. 3): every length within this of their mean."""
SYMMETRY_DEGREES = 15.0
"""'Roughly symmetric' (Figs. 5–7): each site's mirror image about the initial crack's
diameter lies, on average, within this many degrees of a site."""
STRESS_TIME = 3.0
"""The time [s] at which Fig. 4's middle-layer stress is compared: the load is held (the ramp
ends at 1 s) and no crack has grown yet in any case run here."""


@dataclasses.dataclass(frozen=True)
class StudyCase:
    """One case of a study: its folder, the value of the varied key, what its run gave."""

    name: str
    folder: pathlib.Path
    value: float | None
    study: dict
    """The case's whole study (parsed ``case.toml``)."""
    observables: dict | None
    """:func:`~dolfinx_xfem.bead_results.run_observables`, or None: it has not run."""

    @property
    def finished(self) -> bool:
        """Whether the run reached its end time."""
        return self.observables is not None and self.observables["outcome"] == "completed"

    @property
    def end_time(self) -> float:
        """How far the run got [s] (NaN: not run)."""
        return self.observables["end_time"] if self.observables else math.nan


@dataclasses.dataclass(frozen=True)
class Finding:
    """A statement of the paper, our number and the verdict."""

    figure: str
    statement: str
    ours: str
    agrees: bool | None
    """None: not judged (a run is missing or stopped before what the statement needs)."""


def study_value(table: dict, key: str):
    """The value of a dotted key (``materials.shell.shear_modulus``) in a study's tables."""
    for part in key.split("."):
        table = table[part]
    return table


def _study_case(folder: pathlib.Path, case, key: str | None, name: str) -> StudyCase:
    study = tomllib.loads(case.study_text)
    try:
        observed = run_observables(folder)
    except ValueError:
        observed = None
    return StudyCase(name, folder, study_value(study, key) if key else None, study, observed)


def _ordered(cases: list[StudyCase]) -> list[StudyCase]:
    return sorted(cases, key=lambda c: (c.value is None, c.value))


def read_study(sweep_path: str | pathlib.Path) -> list[StudyCase]:
    """The cases of a sweep file and their results (a case not run yet has none)."""
    sweep = load_sweep(sweep_path)
    key = PAPER_STUDIES.get(pathlib.Path(sweep_path).stem, (None, None))[1]
    return _ordered([_study_case(sweep.folder(c), c, key, c.name) for c in sweep.cases])


def read_variants(paper_sweeps: list[str | pathlib.Path], sensitivity_sweep: str | pathlib.Path
                  ) -> dict[str, dict[str, list[StudyCase]]]:
    """The paper's studies under each point of a sensitivity sweep's grid.

    The sensitivity sweep's ``[[cases]]`` are the paper's cases by name (``baseline``,
    ``G_shell=3`` …); its grid changes one modelling choice. Returns, for each point
    (``averaging_length=0.02``), the studies as :func:`read_study` gives them (sweep stem →
    cases).
    """
    sweep = load_sweep(sensitivity_sweep)
    by_point: dict[str, dict[str, object]] = {}
    for case in sweep.cases:
        label = ", ".join(f"{k.split('.')[-1]}={v:g}" if isinstance(v, float) else
                          f"{k.split('.')[-1]}={v}" for k, v in case.point.items())
        by_point.setdefault(label, {})[case.entry] = case
    variants = {}
    for label, cases in by_point.items():
        studies = {}
        for path in map(pathlib.Path, paper_sweeps):
            key = PAPER_STUDIES[path.stem][1]
            studies[path.stem] = _ordered([
                _study_case(sweep.folder(cases[c.name]), cases[c.name], key, c.name)
                for c in load_sweep(path).cases if c.name in cases])
        variants[label] = studies
    return variants


def crack_paths(case: StudyCase, until: float = math.inf) -> dict[str, np.ndarray]:
    """Each crack's path up to time ``until``: its mouth, then its tip after each event.

    The initial cracks start radially from the surface (the study's angle) to their first
    tip; a nucleated crack from its site on the surface.
    """
    geometry = case.study["geometry"]
    radius = geometry["outer_radius"]
    lengths = read_crack_lengths(case.folder)
    events = [e for e in read_events(case.folder) if e["time"] <= until]
    paths: dict[str, list] = {}
    for name, crack in zip(lengths.initial, case.study["cracks"]["initial"], strict=False):
        angle = math.radians(crack["angle_degrees"])
        first = next((e for e in events if e["crack"] == name and e["kind"] != "nucleate"), None)
        inner = radius - lengths.lengths[name][0]
        tip = (first["x"], first["y"]) if first else (inner * math.cos(angle),
                                                        inner * math.sin(angle))
        paths[name] = [(radius * math.cos(angle), radius * math.sin(angle)), tip]
    for event in events:
        if event["kind"] == "nucleate":
            paths[event["crack"]] = [(event["x"], event["y"]), (event["new_x"], event["new_y"])]
        elif event["kind"] == "propagate" and event["crack"] in paths:
            paths[event["crack"]].append((event["new_x"], event["new_y"]))
    return {name: np.array(points) for name, points in paths.items()}


def _initial_length_history(case: StudyCase) -> tuple[np.ndarray, np.ndarray]:
    lengths = read_crack_lengths(case.folder)
    if not lengths.initial:
        return np.zeros(0), np.zeros(0)
    name = lengths.initial[0]
    return np.array(lengths.times[name]), np.array(lengths.lengths[name])


def _history_at(case: StudyCase, column: str, time: float) -> float:
    """A history column at ``time`` (linear between steps; NaN beyond the run)."""
    rows = read_csv(case.folder / "history.csv")
    times = np.array([r["time"] for r in rows])
    if case.observables is None or time > times[-1]:
        return math.nan
    return float(np.interp(time, times, [r[column] for r in rows]))


# -- the verdicts --------------------------------------------------------------------------------
def _stopped(cases: list[StudyCase]) -> str:
    early = [f"{c.name} at t = {c.end_time:.3g} s" for c in cases if not c.finished]
    return f" (stopped early: {', '.join(early)})" if early else ""


def _monotone(values: list[float], decreasing: bool) -> bool:
    pairs = zip(values, values[1:], strict=False)
    return all((b < a) if decreasing else (b > a) for a, b in pairs)


def _format(value: float, unit: str = "") -> str:
    return "—" if value is None or math.isnan(value) else f"{value:.3g}{unit}"


def _complete(cases: list[StudyCase], found: list[Finding]) -> list[Finding]:
    """A comparison over a study is judged only once all its cases have run."""
    missing = len(cases) - len(_ran(cases))
    if not missing:
        return found
    return [dataclasses.replace(f, ours=f"{f.ours} ({missing} of {len(cases)} cases not run)",
                                agrees=None) for f in found]


def findings(studies: dict[str, list[StudyCase]]) -> list[Finding]:
    """The paper's statements (§3) judged on the studies' results (sweep stem → cases).

    The rules: an ordering must hold strictly over every case; 'much smaller' is at most
    :data:`LENGTH_RATIO` of the smaller length; 'not how far' is every final length within
    :data:`LENGTH_SPREAD` of their mean; counts within :data:`COUNT_MARGIN` (zeros exact);
    'roughly symmetric' is :data:`SYMMETRY_DEGREES`. Lengths are the initial crack's growth.
    """
    result = []
    if cases := studies.get("fig2_4_shell_modulus"):
        result += _complete(cases, _shell_modulus_findings(cases))
    if cases := studies.get("fig3_middle_strength"):
        result += _complete(cases, _middle_strength_findings(cases))
    for stem in ("fig5_shell_strength", "fig6_shell_modulus", "fig7_middle_modulus"):
        if cases := studies.get(stem):
            result += _complete(cases, _count_findings(stem, cases))
    if cases := studies.get("fig8_cascade"):
        result += _cascade_findings(cases[0])
    return result


def _ran(cases: list[StudyCase]) -> list[StudyCase]:
    return [c for c in cases if c.observables is not None]


def _shell_modulus_findings(cases: list[StudyCase]) -> list[Finding]:
    figure = "Fig. 2"
    ran = _ran(cases)
    out = []
    soft = [c for c in ran if c.value == 2.0]
    if soft:
        onset = soft[0].observables["propagation_onset"]
        out.append(Finding(figure, "G_shell = 2.0 MPa: the initial crack opens without "
                           "propagating", f"first propagation at {_format(onset, ' s')} (run to "
                           f"{soft[0].end_time:.3g} s)",
                           math.isnan(onset) if soft[0].finished or not math.isnan(onset)
                           else None))
    growing = [c for c in ran if c.value in (3.0, 3.5, 4.0, 4.5)]
    onsets = [c.observables["propagation_onset"] for c in growing]
    text = ", ".join(f"{c.value:g}: {_format(t, ' s')}" for c, t in zip(growing, onsets,
                                                                        strict=True))
    out.append(Finding(figure, "The stiffer the shell, the earlier the initial crack "
                       "propagates (G_shell 3.0, 3.5, 4.5 MPa)", f"onset by G_shell: {text}",
                       _monotone(onsets, decreasing=True)
                       if len(onsets) > 1 and not any(map(math.isnan, onsets)) else None))
    growth = {c.value: c.observables["initial_crack_growth"] for c in ran}
    if all(v in growth for v in (3.0, 3.5, 4.5)):
        ratio = growth[4.5] / min(growth[3.0], growth[3.5]) if min(growth[3.0],
                                                                  growth[3.5]) > 0 else math.nan
        out.append(Finding(figure, "The final crack length at G_shell = 4.5 MPa is much smaller "
                           "than at 3.0 and 3.5 MPa",
                           f"growth 3.0: {growth[3.0]:.3g} mm, 3.5: {growth[3.5]:.3g} mm, 4.5: "
                           f"{growth[4.5]:.3g} mm; ratio {_format(ratio)} (≤ {LENGTH_RATIO} "
                           f"agrees){_stopped(ran)}",
                           None if math.isnan(ratio) else bool(ratio <= LENGTH_RATIO)))
    area = [(c.value, _history_at(c, "swelling_area", STRESS_TIME)) for c in ran]
    values = [a for _, a in area]
    out.append(Finding("Fig. 4", "A stiffer shell resists the bead's deformation",
                       f"swelling area ∫(J − 1) dΩ₀ at t = {STRESS_TIME:g} s by G_shell: "
                       + ", ".join(f"{g:g}: {_format(a, ' mm²')}" for g, a in area),
                       _monotone(values, decreasing=True)
                       if len(values) > 1 and not any(map(math.isnan, values)) else None))
    stress = [(c.value, _history_at(c, "middle_hoop_effective_stress", STRESS_TIME))
              for c in ran]
    values = [s for _, s in stress]
    out.append(Finding("Fig. 4", "Less deformation comes with a smaller stress in the middle "
                       "layer",
                       f"mean middle-layer hoop effective stress at t = {STRESS_TIME:g} s by "
                       f"G_shell: " + ", ".join(f"{g:g}: {_format(s, ' MPa')}" for g, s in stress),
                       _monotone(values, decreasing=True)
                       if len(values) > 1 and not any(map(math.isnan, values)) else None))
    return out


def _middle_strength_findings(cases: list[StudyCase]) -> list[Finding]:
    ran = _ran(cases)
    onsets = [c.observables["propagation_onset"] for c in ran]
    text = ", ".join(f"{c.value:g}: {_format(t, ' s')}" for c, t in zip(ran, onsets, strict=True))
    out = [Finding("Fig. 3", "The higher the middle layer's strength, the later the crack "
                   "starts to propagate", f"onset by τ_middle: {text}",
                   _monotone(onsets, decreasing=False)
                   if len(onsets) > 1 and not any(map(math.isnan, onsets)) else None)]
    growth = np.array([c.observables["initial_crack_growth"] for c in ran])
    spread = (np.max(np.abs(growth / growth.mean() - 1)) if growth.size and growth.mean() > 0
              else math.nan)
    out.append(Finding("Fig. 3", "The strength changes when and how fast the crack grows, not "
                       "how far", "growth by τ_middle: " + ", ".join(
                           f"{c.value:g}: {g:.3g} mm" for c, g in zip(ran, growth, strict=True))
                       + f"; largest deviation from the mean {_format(100 * spread, ' %')} "
                       f"(≤ {100 * LENGTH_SPREAD:g} % agrees){_stopped(ran)}",
                       None if math.isnan(spread) else bool(spread <= LENGTH_SPREAD)))
    return out


def _count_findings(stem: str, cases: list[StudyCase]) -> list[Finding]:
    figure, _, label = PAPER_STUDIES[stem]
    paper = PAPER_COUNTS[stem]
    ran = {c.value: c for c in _ran(cases)}
    out = []
    for value, expected in paper.items():
        case = ran.get(value)
        if case is None:
            out.append(Finding(figure, f"{label.split(' [')[0]} = {value:g}: {expected} "
                               f"nucleations", "not run", None))
            continue
        count = case.observables["nucleations"]
        agrees = count == expected if expected == 0 else abs(count - expected) <= COUNT_MARGIN
        out.append(Finding(figure, f"{label.split(' [')[0]} = {value:g}: {expected} "
                           f"nucleations", f"{count} (run to {case.end_time:.3g} s)",
                           bool(agrees) if case.finished or count > expected + COUNT_MARGIN
                           else None))
    sites = [s.angle for c in ran.values() for s in read_nucleation_sites(c.folder)]
    angle = _initial_angle(cases[0])
    if sites:
        mismatch = _mirror_mismatch(sites, angle)
        out.append(Finding(figure, "The sites are roughly symmetric about the diameter through "
                           "the initial crack", f"mean distance of a mirrored site to the "
                           f"nearest site {mismatch:.3g}° over {len(sites)} sites (≤ "
                           f"{SYMMETRY_DEGREES:g}° agrees)", bool(mismatch <= SYMMETRY_DEGREES)))
    return out


def _initial_angle(case: StudyCase) -> float:
    initial = case.study["cracks"]["initial"]
    return initial[0]["angle_degrees"] if initial else 0.0


def _mirror_mismatch(angles: list[float], axis: float) -> float:
    """Mean angular distance [degrees] from each site's mirror image to the nearest site.

    The mirror is the diameter at ``axis`` degrees (both its ends).
    """
    angles = np.asarray(angles)
    mirrored = 2 * axis - angles
    difference = np.abs((mirrored[:, None] - angles[None, :] + 180) % 360 - 180)
    return float(difference.min(axis=1).mean())


def _cascade_findings(case: StudyCase) -> list[Finding]:
    if case.observables is None:
        return [Finding("Fig. 8", "The cascade", "not run", None)]
    onset = case.observables["propagation_onset"]
    sites = read_nucleation_sites(case.folder)
    first = sites[0].time if sites else math.nan
    out = [Finding("Fig. 8", "The initial crack propagates before the first nucleation "
                   "(t = 4.8 s: only the initial crack grows)",
                   f"first propagation {_format(onset, ' s')}, first nucleation "
                   f"{_format(first, ' s')}",
                   None if math.isnan(onset) or math.isnan(first) else bool(onset < first))]
    if sites:
        times = np.array([s.time for s in sites]) - first
        bins = [int(np.sum((times > 0.1 * (k - 1) + 1e-9) & (times <= 0.1 * k + 1e-9)))
                if k else int(np.sum(times <= 1e-9)) for k in range(4)]
        out.append(Finding("Fig. 8", "A cascade: one nucleation, another 0.1 s later, three "
                           "more 0.1 s after that (4.9, 5.0, 5.1 s)",
                           f"nucleations at {', '.join(f'{s.time:.3g}' for s in sites)} s; in "
                           f"0.1 s windows from the first: {bins[0]}, {bins[1]}, {bins[2]}, "
                           f"{bins[3]} (run to {case.end_time:.3g} s)", None))
    return out


# -- the figures and the report --------------------------------------------------------------------
def _bead_outline(ax, study: dict) -> None:
    import matplotlib.pyplot as plt

    geometry = study["geometry"]
    for key, style in (("outer_radius", "-"), ("inner_radius", ":"), ("core_radius", ":")):
        ax.add_patch(plt.Circle((0, 0), geometry[key], fill=False, color="0.5", lw=0.8,
                                ls=style))
    radius = geometry["outer_radius"]
    ax.set_xlim(-1.05 * radius, 1.05 * radius)
    ax.set_ylim(-1.05 * radius, 1.05 * radius)
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def _draw_cracks(ax, case: StudyCase, until: float = math.inf, colour="C3") -> None:
    initial = read_crack_lengths(case.folder).initial
    for name, path in crack_paths(case, until).items():
        ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.2)
        if name not in initial:
            ax.plot(*path[0], "o", color=colour, ms=3)


def plot_crack_patterns(cases: list[StudyCase], label: str, filename: pathlib.Path) -> None:
    """The crack patterns of a study's cases side by side, at the end of each run."""
    import matplotlib.pyplot as plt

    ran = _ran(cases)
    figure, axes = plt.subplots(1, len(ran), figsize=(2.6 * len(ran), 2.9), squeeze=False)
    for ax, case in zip(axes[0], ran, strict=True):
        _bead_outline(ax, case.study)
        _draw_cracks(ax, case)
        value = f"{label.split(' [')[0]} = {case.value:g}" if case.value is not None else case.name
        ax.set_title(f"{value}\n{case.observables['nucleations']} nucleations, t = "
                     f"{case.end_time:.3g} s", fontsize=8)
    figure.tight_layout()
    figure.savefig(filename, dpi=130)
    plt.close(figure)


def plot_sites(cases: list[StudyCase], label: str, filename: pathlib.Path) -> None:
    """The nucleation sites of a study's cases superimposed (as the paper's Figs. 5–7)."""
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots(figsize=(4.2, 4.2))
    _bead_outline(ax, cases[0].study)
    radius = cases[0].study["geometry"]["outer_radius"]
    angle = math.radians(_initial_angle(cases[0]))
    ax.plot([0, radius * math.cos(angle)], [0, radius * math.sin(angle)], color="0.3", lw=1)
    for k, case in enumerate(_ran(cases)):
        sites = read_nucleation_sites(case.folder)
        theta = np.radians([s.angle for s in sites])
        ax.plot(radius * np.cos(theta), radius * np.sin(theta), "o", color=f"C{k}", ms=5,
                label=f"{label.split(' [')[0]} = {case.value:g}: {len(sites)}")
    ax.legend(fontsize=7, loc="lower left")
    figure.tight_layout()
    figure.savefig(filename, dpi=130)
    plt.close(figure)


def plot_crack_lengths(cases: list[StudyCase], label: str, filename: pathlib.Path) -> None:
    """The initial crack's length against time, a curve per case (as Figs. 2, 3)."""
    import matplotlib.pyplot as plt

    figure, ax = plt.subplots(figsize=(5.2, 3.4))
    for case in _ran(cases):
        times, lengths = _initial_length_history(case)
        ax.step(times, 1e3 * lengths, where="post",
                label=f"{label.split(' [')[0]} = {case.value:g}")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("initial crack length [µm]")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(filename, dpi=130)
    plt.close(figure)


def plot_middle_stress(cases: list[StudyCase], filename: pathlib.Path) -> None:
    """The middle layer's mean hoop effective stress (Fig. 4's argument).

    Against time, and against G_shell at :data:`STRESS_TIME`.
    """
    import matplotlib.pyplot as plt

    figure, (left, right) = plt.subplots(1, 2, figsize=(8.4, 3.4))
    ran = _ran(cases)
    for case in ran:
        rows = read_csv(case.folder / "history.csv")
        left.plot([r["time"] for r in rows], [r["middle_hoop_effective_stress"] for r in rows],
                  label=f"G_shell = {case.value:g}")
    left.axvline(STRESS_TIME, color="0.5", lw=0.8, ls=":")
    left.set_xlabel("time [s]")
    left.set_ylabel("middle layer: mean hoop σ_e [MPa]")
    left.legend(fontsize=8)
    right.plot([c.value for c in ran],
               [_history_at(c, "middle_hoop_effective_stress", STRESS_TIME) for c in ran], "o-")
    right.set_xlabel("G_shell [MPa]")
    right.set_ylabel(f"at t = {STRESS_TIME:g} s [MPa]")
    for ax in (left, right):
        ax.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(filename, dpi=130)
    plt.close(figure)


def plot_cascade(case: StudyCase, filename: pathlib.Path, spacing: float = 0.1) -> list[float]:
    """The baseline's cracks at four output times ``spacing`` apart (as Fig. 8); their times.

    The first is the last output time before the first nucleation.
    """
    import matplotlib.pyplot as plt

    sites = read_nucleation_sites(case.folder)
    first = sites[0].time if sites else case.end_time
    start = spacing * math.floor(first / spacing - 1e-9)
    times = [start + spacing * k for k in range(4)]
    figure, axes = plt.subplots(1, 4, figsize=(10.4, 2.9))
    for ax, time in zip(axes, times, strict=True):
        _bead_outline(ax, case.study)
        _draw_cracks(ax, case, until=time + 1e-9)
        new = [s for s in sites if time - spacing < s.time <= time + 1e-9]
        radius = case.study["geometry"]["outer_radius"]
        for site in new:
            theta = math.radians(site.angle)
            ax.add_patch(plt.Circle((radius * math.cos(theta), radius * math.sin(theta)),
                                    0.04, fill=False, color="red", lw=1))
        ax.set_title(f"t = {time:.3g} s", fontsize=9)
    figure.tight_layout()
    figure.savefig(filename, dpi=130)
    plt.close(figure)
    return times


def write_report(sweep_paths: list[str | pathlib.Path], output: str | pathlib.Path | None = None,
                 sensitivity: list[str | pathlib.Path] = ()) -> pathlib.Path:
    """Figures and ``report.md`` of the paper's studies, from their sweeps' results.

    Args:
        sweep_paths: the studies' sweep files (their stems name the figures,
            :data:`PAPER_STUDIES`); other sweep files are refused.
        output: the folder to write into (default: the first sweep's directory).
        sensitivity: sensitivity sweeps (:func:`read_variants`): the report then says, for
            each statement, whether it holds under every choice.

    Returns:
        the report's path.
    """
    import matplotlib

    matplotlib.use("Agg")
    studies = {}
    for path in map(pathlib.Path, sweep_paths):
        if path.stem not in PAPER_STUDIES:
            raise ValueError(f"{path}: not one of the paper's studies "
                             f"({', '.join(PAPER_STUDIES)})")
        studies[path.stem] = read_study(path)
    output = pathlib.Path(output) if output else load_sweep(sweep_paths[0]).directory
    output.mkdir(parents=True, exist_ok=True)
    pictures = []
    for stem, cases in studies.items():
        figure, key, label = PAPER_STUDIES[stem]
        if not _ran(cases):
            continue
        if key is not None:
            plot_crack_patterns(cases, label, output / f"{stem}_patterns.png")
            pictures.append((f"{figure}: crack patterns", f"{stem}_patterns.png"))
        if stem in ("fig2_4_shell_modulus", "fig3_middle_strength"):
            plot_crack_lengths(cases, label, output / f"{stem}_lengths.png")
            pictures.append((f"{figure}: the initial crack's length", f"{stem}_lengths.png"))
        if stem == "fig2_4_shell_modulus":
            plot_middle_stress(cases, output / "fig4_middle_stress.png")
            pictures.append(("Fig. 4: the middle layer's stress", "fig4_middle_stress.png"))
        if stem in PAPER_COUNTS:
            plot_sites(cases, label, output / f"{stem}_sites.png")
            pictures.append((f"{figure}: nucleation sites", f"{stem}_sites.png"))
        if stem == "fig8_cascade":
            times = plot_cascade(cases[0], output / "fig8_cascade.png")
            pictures.append((f"Fig. 8: the cascade at {', '.join(f'{t:.3g}' for t in times)} s",
                             "fig8_cascade.png"))
    found = findings(studies)
    variants = {label: findings(v) for path in sensitivity
                for label, v in read_variants(sweep_paths, path).items()}
    text = _report_text(studies, found, pictures) + _sensitivity_text(found, variants)
    path = output / "report.md"
    path.write_text(text, encoding="utf-8")
    return path


def _report_text(studies, found: list[Finding], pictures) -> str:
    verdict = {True: "agrees", False: "**disagrees**", None: "not judged"}
    lines = ["# The paper's studies reproduced", "",
             "Generated by `dolfinx-xfem report` from the studies' results. Each statement of "
             "the paper (Ding et al. 2019, §3) with our number and the verdict of a rule fixed "
             "before the runs (`dolfinx_xfem.reproduction.findings`).", "",
             "| figure | the paper | ours | verdict |", "|---|---|---|---|"]
    lines += [f"| {f.figure} | {f.statement} | {f.ours} | {verdict[f.agrees]} |" for f in found]
    counts = {True: 0, False: 0, None: 0}
    for f in found:
        counts[f.agrees] += 1
    lines += ["", f"{counts[True]} agree, {counts[False]} disagree, {counts[None]} not judged.",
              "", "## The cases", "", "| study | case | outcome | t reached [s] | onset [s] | "
              "initial crack arrested [s] | initial crack growth [mm] | nucleations | "
              "sites (degrees@s) |", "|---|---|---|---|---|---|---|---|---|"]
    for stem, cases in studies.items():
        for c in cases:
            o = c.observables or {}
            lines.append(f"| {stem} | {c.name} | {o.get('outcome', 'not run')} | "
                         f"{_format(o.get('end_time', math.nan))} | "
                         f"{_format(o.get('propagation_onset', math.nan))} | "
                         f"{_format(o.get('initial_crack_arrest', math.nan))} | "
                         f"{_format(o.get('initial_crack_growth', math.nan))} | "
                         f"{o.get('nucleations', '—')} | {o.get('nucleation_sites', '') or '—'} |")
    lines += ["", "## Figures", ""]
    lines += [f"### {title}\n\n![{title}]({name})\n" for title, name in pictures]
    return "\n".join(lines) + "\n"


def _sensitivity_text(found: list[Finding], variants: dict[str, list[Finding]]) -> str:
    """A table: each statement's verdict under the studies' choices and under each variant."""
    if not variants:
        return ""
    mark = {True: "✓", False: "✗", None: "–"}
    labels = list(variants)
    lines = ["", "## Sensitivity to the modelling choices", "",
             "Each statement's verdict under the studies' choices and under each other choice "
             "(✓ agrees, ✗ disagrees, – not judged); it holds when it agrees under all.", "",
             "| figure | the paper | studies | " + " | ".join(labels) + " | holds under all |",
             "|---|---|---|" + "---|" * len(labels) + "---|"]
    for f in found:
        others = [next((g.agrees for g in variants[label] if g.statement == f.statement
                        and g.figure == f.figure), None) for label in labels]
        verdicts = [f.agrees, *others]
        holds = "yes" if all(v is True for v in verdicts) else (
            "no" if any(v is False for v in verdicts) else "not judged")
        lines.append(f"| {f.figure} | {f.statement} | " + " | ".join(mark[v] for v in verdicts)
                     + f" | {holds} |")
    return "\n".join(lines) + "\n"
