"""Run folders written by hand: what a bead run leaves, with chosen numbers."""

from dolfinx_xfem.bead import bead_study_to_toml

import csv
import json
import math

import numpy as np


def _write(path, header, rows):
    with open(path, "w", newline="") as f:
        csv.writer(f).writerows([header, *rows])


def fake_run(folder, study, *, onset=None, growth=0.0, sites=(), end_time=6.0,
             outcome="completed", middle=0.2, area=0.05, arrest=None):
    """A run folder: the initial crack grows by ``growth`` at ``onset`` (and its tip is stopped
    at ``arrest``), cracks nucleate at ``sites`` ((angle, time) pairs)."""
    folder.mkdir(parents=True)
    (folder / "case.toml").write_text(bead_study_to_toml(study))
    (folder / "study.toml").write_text(bead_study_to_toml(study))
    (folder / "provenance.json").write_text(json.dumps({"outcome": outcome, "segments": []}))
    times = np.linspace(0, end_time, 13)
    _write(folder / "history.csv",
           ["time [s]", "swelling_area [mm²]", "fluid_uptake [mm²]",
            "middle_hoop_effective_stress [MPa]", "shell_hoop_effective_stress [MPa]"],
           [[t, area * t, area * t, middle * t / 3, 0.5] for t in times])
    rows, events = [[0.0, "crack 0", 0.05]], []
    angle = math.radians(45.0)
    tip = 0.45
    if onset is not None:
        events.append([onset, "crack 0", "propagate", tip * math.cos(angle), tip * math.sin(angle),
                       (tip - growth) * math.cos(angle), (tip - growth) * math.sin(angle), 45.0,
                       0.41, 0.4])
        rows.append([onset, "crack 0", 0.05 + growth])
    if arrest is not None:
        end = (tip - growth) * math.cos(angle), (tip - growth) * math.sin(angle)
        events.append([arrest, "crack 0", "arrest", *end, *end, 45.0, 0.5, 0.01])
    for k, (degrees, time) in enumerate(sites, start=1):
        a = math.radians(degrees)
        events.append([time, f"crack {k}", "nucleate", 0.5 * math.cos(a), 0.5 * math.sin(a),
                       0.49 * math.cos(a), 0.49 * math.sin(a), degrees, 0.53, 0.52])
        rows.append([time, f"crack {k}", 0.01])
    _write(folder / "crack_lengths.csv", ["time [s]", "crack", "length [mm]"], rows)
    _write(folder / "events.csv", ["time [s]", "crack", "kind", "x [mm]", "y [mm]", "new_x [mm]",
                                   "new_y [mm]", "angle [degrees]", "traction [MPa]",
                                   "strength [MPa]"], events)
