"""The design map: swelling capacity against fracture over the shell and middle-layer design.

The paper's introduction names the design question: surface cross-linking buys a strong shell
but costs swelling capacity and makes the shell brittle. The map answers it over a grid of
(G_shell, τ_shell, G_middle) from two sweeps (``studies/design_map/``):

* *swelling capacity*: the intact bead (no crack) swells to equilibrium; its radius gain and
  fluid uptake depend on the stiffnesses only (a strength does not enter an intact bead);
* *fracture*: the bead with the paper's initial crack, growth and nucleation on, to the end
  time: when the initial crack starts to grow, how many cracks nucleate, how far all cracks
  grow.

A design *swells by at least* a named radius gain *without cracking* when the intact bead
gains that much and, with the initial flaw, no crack grows or nucleates up to the end time.
:func:`write_design_map` writes ``design_map.csv``, ``design_map.png`` (heat maps, a column
per G_middle) and ``capacity_vs_fracture.png``.
"""

from __future__ import annotations

from dolfinx_xfem.reproduction import read_study, study_value

import csv
import dataclasses
import math
import pathlib

import numpy as np

__all__ = ["DesignPoint", "design_points", "write_design_map"]

PAPER_DESIGNS = [(4.0, 0.52, 1.5), (2.0, 0.52, 1.5), (3.0, 0.52, 1.5), (3.5, 0.52, 1.5),
                 (4.5, 0.52, 1.5), (4.0, 0.48, 1.5), (4.0, 0.54, 1.5), (4.0, 0.52, 1.0),
                 (4.0, 0.52, 1.7)]
"""(G_shell, τ_shell, G_middle) of the paper's cases (Figs. 2, 5–7), marked on the map."""


@dataclasses.dataclass(frozen=True)
class DesignPoint:
    """One design of the map and what its two runs gave (NaN: not run or not reached)."""

    shell_modulus: float
    shell_strength: float
    middle_modulus: float
    radius_gain: float
    """The intact bead's radius gain at equilibrium [mm]."""
    fluid_uptake: float
    """The intact bead's fluid uptake at equilibrium [mm²]."""
    swelling_time: float
    """When the intact bead reached equilibrium (its run's end) [s]."""
    onset: float
    """When the initial crack first propagated [s] (NaN: not by ``end_time``)."""
    nucleations: float
    crack_growth: float
    """All cracks' length at the end less the initial crack's length at the start [mm]."""
    end_time: float
    """How far the fracture run got [s]."""
    outcome: str
    """The fracture run's: ``completed`` (it reached its end time), ``failed`` (it stopped
    early), or ``not run`` (not yet, or still running: its numbers are NaN)."""

    @property
    def finished(self) -> bool:
        """Whether the fracture run reached its end time."""
        return self.outcome == "completed"

    @property
    def cracked(self) -> bool | None:
        """Whether any crack grew or nucleated (None: not known: stopped early, or not run)."""
        if self.outcome == "not run":
            return None
        if not (math.isnan(self.onset) and self.nucleations == 0):
            return True
        return False if self.finished else None


def design_points(swelling_sweep, fracture_sweep) -> list[DesignPoint]:
    """The designs of the fracture sweep with the swelling of their intact beads."""
    swelling = {}
    for case in read_study(swelling_sweep):
        key = (study_value(case.study, "materials.shell.shear_modulus"),
               study_value(case.study, "materials.middle.shear_modulus"))
        swelling[key] = case.observables if case.finished else None
    points = []
    for case in read_study(fracture_sweep):
        g_shell = study_value(case.study, "materials.shell.shear_modulus")
        g_middle = study_value(case.study, "materials.middle.shear_modulus")
        intact = swelling.get((g_shell, g_middle))
        ended = case.observables and case.observables["outcome"] in ("completed", "failed")
        o = case.observables if ended else None
        initial = o["initial_crack_length"] - o["initial_crack_growth"] if o else math.nan
        points.append(DesignPoint(
            g_shell, study_value(case.study, "materials.shell.ultimate_strength"), g_middle,
            intact["radius_gain"] if intact else math.nan,
            intact["fluid_uptake"] if intact else math.nan,
            intact["end_time"] if intact else math.nan,
            o["propagation_onset"] if o else math.nan,
            o["nucleations"] if o else math.nan,
            o["total_crack_length"] - initial if o else math.nan,
            o["end_time"] if o else math.nan, o["outcome"] if o else "not run"))
    return points


def _write_csv(points: list[DesignPoint], path: pathlib.Path) -> None:
    names = [f.name for f in dataclasses.fields(DesignPoint)]
    with open(path, "w", newline="") as f:
        writer = csv.writer(f)
        writer.writerow([*names, "cracked"])
        for p in points:
            writer.writerow([*(getattr(p, n) for n in names),
                             "unknown" if p.cracked is None else p.cracked])


def _edges(values: np.ndarray) -> np.ndarray:
    middle = (values[1:] + values[:-1]) / 2
    return np.concatenate([[2 * values[0] - middle[0]], middle, [2 * values[-1] - middle[-1]]])


def _shared_scale(values: list[float], low: float | None):
    """One colour scale for a measure in every column, from ``low`` (None: the least) up."""
    from matplotlib.colors import Normalize

    known = [v for v in values if not math.isnan(v)]
    if not known:
        return Normalize(0.0, 1.0)
    bottom = min(known) if low is None else low
    top = max(known)
    return Normalize(bottom, top if top > bottom else bottom + 1.0)


def write_design_map(swelling_sweep, fracture_sweep, output: str | pathlib.Path,
                     min_radius_gain: float) -> list[pathlib.Path]:
    """The map's table and pictures in ``output``; returns the files.

    The designs that swell by at least ``min_radius_gain`` [mm] without cracking are outlined.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import patheffects

    output = pathlib.Path(output)
    output.mkdir(parents=True, exist_ok=True)
    points = design_points(swelling_sweep, fracture_sweep)
    _write_csv(points, output / "design_map.csv")
    shells = np.array(sorted({p.shell_modulus for p in points}))
    strengths = np.array(sorted({p.shell_strength for p in points}))
    middles = sorted({p.middle_modulus for p in points})
    by = {(p.shell_modulus, p.shell_strength, p.middle_modulus): p for p in points}
    end = max((p.end_time for p in points if not math.isnan(p.end_time)), default=math.nan)
    measures = [("onset of propagation [s]", lambda p: p.onset, "viridis", None),
                ("nucleated cracks", lambda p: p.nucleations, "magma_r", 0.0),
                ("crack growth [mm]", lambda p: p.crack_growth, "magma_r", 0.0)]
    scales = [_shared_scale([get(p) for p in points], low) for _, get, _, low in measures]
    figure, axes = plt.subplots(len(measures) + 1, len(middles), squeeze=False,
                                figsize=(3.6 * len(middles), 2.9 * (len(measures) + 1)))
    for column, g_middle in enumerate(middles):
        top = axes[0, column]
        gains = [by.get((g, strengths[0], g_middle)) for g in shells]
        top.plot(shells, [1e3 * p.radius_gain if p else math.nan for p in gains], "o-")
        top.axhline(1e3 * min_radius_gain, color="C2", ls="--", lw=1)
        top.set_title(f"G_middle = {g_middle:g} MPa", fontsize=10)
        top.set_xlabel("G_shell [MPa]")
        top.set_ylabel("intact radius gain [µm]")
        top.grid(alpha=0.3)
        for row, ((label, get, cmap, _), scale) in enumerate(zip(measures, scales,
                                                                 strict=True), start=1):
            ax = axes[row, column]
            grid = np.array([[get(by[(g, t, g_middle)]) if (g, t, g_middle) in by else math.nan
                              for g in shells] for t in strengths], dtype=float)
            image = ax.pcolormesh(_edges(shells), _edges(strengths), grid, cmap=cmap,
                                  shading="flat", norm=scale)
            figure.colorbar(image, ax=ax, label=label)
            for i, t in enumerate(strengths):
                for j, g in enumerate(shells):
                    p = by.get((g, t, g_middle))
                    if p is None:
                        continue
                    if p.cracked is False and p.radius_gain >= min_radius_gain:
                        ax.add_patch(plt.Rectangle((_edges(shells)[j], _edges(strengths)[i]),
                                                   np.diff(_edges(shells))[j],
                                                   np.diff(_edges(strengths))[i], fill=False,
                                                   ec="C2", lw=2.5))
                    if p.outcome == "failed":  # its numbers are those up to the stop
                        ax.text(g, t, "?", ha="center", va="center", fontsize=9,
                                path_effects=[patheffects.withStroke(linewidth=2, foreground="w")])
                    if (g, t, g_middle) in PAPER_DESIGNS:
                        ax.plot(g, t, "o", ms=3.5, mfc="k", mec="w", mew=0.8)
            ax.set_xlabel("G_shell [MPa]")
            ax.set_ylabel("τ_ult of the shell [MPa]")
            ax.set_xticks(shells)
            ax.set_yticks(strengths)
    figure.suptitle(f"Swelling capacity against fracture (to t = {end:.3g} s)\ngreen: the intact "
                    f"bead gains ≥ {1e3 * min_radius_gain:g} µm in radius and no crack grows;\n"
                    f"dots: the paper's cases; ?: the run stopped early (its numbers: up to then); "
                    "blank: not run",
                    fontsize=9)
    figure.tight_layout()
    figure.savefig(output / "design_map.png", dpi=130)
    plt.close(figure)

    figure, ax = plt.subplots(figsize=(5.6, 4.0))
    markers = dict(zip(middles, "os^Dv", strict=False))
    colour = plt.get_cmap("viridis")
    for p in points:
        if p.outcome == "not run":
            continue
        shade = colour((p.shell_strength - strengths[0]) / max(np.ptp(strengths), 1e-12))
        ax.plot(1e3 * p.radius_gain, p.crack_growth, markers[p.middle_modulus], color=shade,
                mfc=shade if p.finished else "none", ms=6)
    ax.axvline(1e3 * min_radius_gain, color="C2", ls="--", lw=1)
    for g_middle, marker in markers.items():
        ax.plot([], [], marker, color="0.4", label=f"G_middle = {g_middle:g}")
    ax.set_xlabel("intact bead's radius gain at equilibrium [µm]")
    ax.set_ylabel(f"crack growth by t = {end:.3g} s [mm]")
    ax.set_title(f"colour: τ_ult of the shell {strengths[0]:g}–{strengths[-1]:g} MPa; "
                 f"open: stopped early", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    figure.tight_layout()
    figure.savefig(output / "capacity_vs_fracture.png", dpi=130)
    plt.close(figure)
    return [output / n for n in ("design_map.csv", "design_map.png", "capacity_vs_fracture.png")]
