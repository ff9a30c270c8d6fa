"""The design map on run folders written by hand: which designs swell without cracking."""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, bead_study_to_toml
from dolfinx_xfem.design_map import design_points

import csv
import dataclasses
import math
import subprocess
import sys

import pytest
from fake_runs import fake_run

CRACKED = BeadStudy(cracks=BeadCracks(initial=[BeadCrack()]))
INTACT = BeadStudy()


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)


def _design(study, g_shell, tau_shell):
    materials = dict(study.materials)
    materials["shell"] = dataclasses.replace(materials["shell"], shear_modulus=g_shell,
                                             ultimate_strength=tau_shell)
    return dataclasses.replace(study, materials=materials)


def _sweeps(tmp_path):
    (tmp_path / "intact.toml").write_text(bead_study_to_toml(INTACT))
    (tmp_path / "cracked.toml").write_text(bead_study_to_toml(CRACKED))
    (tmp_path / "swelling.toml").write_text("""
[sweep]
name = "swelling"
base = "intact.toml"
directory = "map/swelling"
[grid]
"materials.shell.shear_modulus" = [2.0, 3.0, 4.0]
""")
    (tmp_path / "fracture.toml").write_text("""
[sweep]
name = "fracture"
base = "cracked.toml"
directory = "map/fracture"
[grid]
"materials.shell.shear_modulus" = [2.0, 3.0, 4.0]
"materials.shell.ultimate_strength" = [0.48, 0.54]
""")
    # the softer shell swells more (area ∝ radius gain); the stiff, weak shell cracks; the stiff
    # strong one stopped early without cracking (not known)
    for g, area in ((2.0, 0.2), (3.0, 0.15), (4.0, 0.1)):
        fake_run(tmp_path / f"map/swelling/shear_modulus={g:g}", _design(INTACT, g, 0.52),
                 area=area / 6.0, end_time=6.0)
    fake_run(tmp_path / "map/fracture/shear_modulus=2,ultimate_strength=0.48",
             _design(CRACKED, 2.0, 0.48))
    fake_run(tmp_path / "map/fracture/shear_modulus=2,ultimate_strength=0.54",
             _design(CRACKED, 2.0, 0.54))
    fake_run(tmp_path / "map/fracture/shear_modulus=4,ultimate_strength=0.48",
             _design(CRACKED, 4.0, 0.48), onset=4.0, growth=0.02, sites=[(-90.0, 4.5)])
    fake_run(tmp_path / "map/fracture/shear_modulus=4,ultimate_strength=0.54",
             _design(CRACKED, 4.0, 0.54), outcome="failed", end_time=4.4)
    # a design whose fracture run is still going: not run yet, not a run that stopped early
    fake_run(tmp_path / "map/fracture/shear_modulus=3,ultimate_strength=0.48",
             _design(CRACKED, 3.0, 0.48), outcome="running", end_time=2.0, onset=1.5)


def test_designs_that_swell_without_cracking(tmp_path):
    _sweeps(tmp_path)
    points = {(p.shell_modulus, p.shell_strength): p
              for p in design_points(tmp_path / "swelling.toml", tmp_path / "fracture.toml")}
    gain = {g: math.sqrt(0.25 + a / math.pi) - 0.5 for g, a in ((2.0, 0.2), (3.0, 0.15),
                                                                (4.0, 0.1))}
    for (g, _), p in points.items():
        assert p.radius_gain == pytest.approx(gain[g], rel=1e-12)
    assert points[(2.0, 0.48)].cracked is False and points[(2.0, 0.54)].cracked is False
    cracked = points[(4.0, 0.48)]
    assert cracked.cracked is True and cracked.onset == 4.0 and cracked.nucleations == 1
    assert cracked.crack_growth == pytest.approx(0.02 + 0.01, rel=1e-12)
    stopped = points[(4.0, 0.54)]  # stopped at 4.4 s without a crack growing
    assert stopped.cracked is None and stopped.outcome == "failed" and stopped.end_time == 4.4
    running = points[(3.0, 0.48)]
    assert running.outcome == "not run" and running.cracked is None
    assert math.isnan(running.onset) and math.isnan(running.end_time)
    assert points[(3.0, 0.54)].outcome == "not run"  # no folder at all


def test_the_map_command_writes_the_table_and_pictures(tmp_path):
    _sweeps(tmp_path)
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "map", "swelling.toml",
                             "fracture.toml", "--min-radius-gain", "0.05"], cwd=tmp_path,
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    with open(tmp_path / "map" / "design_map.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["cracked"] for r in rows] == ["False", "False", "unknown", "unknown", "True",
                                            "unknown"]
    assert [r["outcome"] for r in rows] == ["completed", "completed", "not run", "not run",
                                            "completed", "failed"]
    for name in ("design_map.png", "capacity_vs_fracture.png"):
        assert (tmp_path / "map" / name).stat().st_size > 20_000
