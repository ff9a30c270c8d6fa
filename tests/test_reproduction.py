"""The reproduction report's rules, on run folders written by hand.

Each folder holds what a bead run writes (case.toml, provenance.json, history.csv,
crack_lengths.csv, events.csv) with numbers chosen so that a statement of the paper holds or
fails; the report must say which.
"""

import dolfinx_xfem  # noqa: F401
from dolfinx_xfem.bead import BeadCrack, BeadCracks, BeadStudy, bead_study_to_toml
from dolfinx_xfem.bead_results import run_observables
from dolfinx_xfem.reproduction import crack_paths, findings, read_study, write_report

import dataclasses
import shutil
import subprocess
import sys

import numpy as np
import pytest
from fake_runs import fake_run

BASE = BeadStudy(cracks=BeadCracks(initial=[BeadCrack()]))


@pytest.fixture(autouse=True)
def _in_tmp_path(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # a sweep's directory is relative to where it runs


def _shell(study, modulus):
    materials = dict(study.materials)
    materials["shell"] = dataclasses.replace(materials["shell"], shear_modulus=modulus)
    return dataclasses.replace(study, materials=materials)


def _sweep_file(tmp_path, stem, key, values, base_value):
    (tmp_path / "base.toml").write_text(bead_study_to_toml(BASE))
    lines = ["[sweep]", f'name = "{stem}"', 'base = "base.toml"', 'directory = "results"']
    for value in values:
        lines += ["[[cases]]"]
        lines += ['name = "baseline"'] if value == base_value else [
            f'name = "v={value}"', f'"{key}" = {value}']
    path = tmp_path / f"{stem}.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _shell_modulus_study(tmp_path, growths):
    path = _sweep_file(tmp_path, "fig2_4_shell_modulus", "materials.shell.shear_modulus",
                       [2.0, 3.0, 3.5, 4.0, 4.5], 4.0)
    onsets = {2.0: None, 3.0: 5.0, 3.5: 4.6, 4.0: 4.3, 4.5: 4.0}
    for modulus in onsets:
        name = "baseline" if modulus == 4.0 else f"v={modulus}"
        fake_run(tmp_path / "results" / name, _shell(BASE, modulus), onset=onsets[modulus],
                  growth=growths[modulus], middle=0.3 - 0.01 * modulus,
                  area=0.06 - 0.002 * modulus)
    return path


def _verdicts(found):
    return {f.statement: f.agrees for f in found}


def test_the_shell_modulus_study_agrees_or_not_by_its_rules(tmp_path):
    path = _shell_modulus_study(tmp_path, {2.0: 0.0, 3.0: 0.10, 3.5: 0.12, 4.0: 0.08,
                                           4.5: 0.06})
    verdicts = _verdicts(findings({"fig2_4_shell_modulus": read_study(path)}))
    assert all(verdicts.values()), verdicts  # 0.06 ≤ 0.7 × 0.10: much smaller
    shutil.rmtree(tmp_path / "results")
    path = _shell_modulus_study(tmp_path, {2.0: 0.0, 3.0: 0.10, 3.5: 0.12, 4.0: 0.08,
                                           4.5: 0.08})
    verdicts = _verdicts(findings({"fig2_4_shell_modulus": read_study(path)}))
    much_smaller = [s for s in verdicts if "much smaller" in s]
    assert verdicts.pop(much_smaller[0]) is False  # 0.08 > 0.7 × 0.10
    assert all(verdicts.values())


def test_counts_agree_within_one_and_zeros_exactly(tmp_path):
    path = _sweep_file(tmp_path, "fig6_shell_modulus", "materials.shell.shear_modulus",
                       [4.5, 4.0, 3.0], 4.0)
    symmetric = [(45 + d, 4.5) for d in (30, -30, 60, -60, 90, -90, 120, -120)]
    results = tmp_path / "results"

    def run(name, modulus, sites):
        shutil.rmtree(results / name, ignore_errors=True)
        fake_run(results / name, _shell(BASE, modulus), sites=sites)

    run("v=4.5", 4.5, symmetric)  # 8 of 9
    run("baseline", 4.0, symmetric[:4])  # 4 of 5
    run("v=3.0", 3.0, [])
    found = findings({"fig6_shell_modulus": read_study(path)})
    assert [f.agrees for f in found] == [True, True, True, True]
    assert "symmetric" in found[3].statement
    run("v=3.0", 3.0, [(200.0, 5.9)])  # 1 of 0: a zero is exact
    assert [f.agrees for f in findings({"fig6_shell_modulus": read_study(path)})][:3] == [
        True, True, False]
    run("v=3.0", 3.0, [])
    run("v=4.5", 4.5, [(100.0 + 10 * k, 4.5) for k in range(8)])  # all on one side
    found = findings({"fig6_shell_modulus": read_study(path)})
    assert [f.agrees for f in found] == [True, True, True, False]


def test_a_run_that_stopped_early_is_not_judged_on_a_missing_count(tmp_path):
    path = _sweep_file(tmp_path, "fig5_shell_strength", "materials.shell.ultimate_strength",
                       [0.48, 0.52, 0.54], 0.52)
    strengths = {0.48: "v=0.48", 0.52: "baseline", 0.54: "v=0.54"}
    for value, name in strengths.items():
        shell = dataclasses.replace(BASE.materials["shell"], ultimate_strength=value)
        study = dataclasses.replace(BASE, materials={**BASE.materials, "shell": shell})
        fake_run(tmp_path / "results" / name, study, sites=[(10.0, 4.5)] * (value == 0.48),
                  outcome="failed" if value == 0.48 else "completed", end_time=4.6)
    found = findings({"fig5_shell_strength": read_study(path)})
    assert found[0].agrees is None and "run to 4.6 s" in found[0].ours  # 1 of 7 so far
    assert found[1].agrees is False  # 0 of 5, the run completed
    assert found[2].agrees is True


def test_crack_paths_follow_the_events(tmp_path):
    folder = tmp_path / "run"
    fake_run(folder, BASE, onset=4.0, growth=0.02, sites=[(-90.0, 4.5)])
    path = _sweep_file(tmp_path, "fig8_cascade", "x", [], None)
    (tmp_path / "results").mkdir()
    (tmp_path / "results" / "baseline").symlink_to(folder)
    path.write_text(path.read_text() + '[[cases]]\nname = "baseline"\n')
    case = read_study(path)[0]
    paths = crack_paths(case)
    assert np.allclose(paths["crack 0"][-1], 0.43 * np.array([1, 1]) / np.sqrt(2))
    assert np.allclose(paths["crack 0"][0], 0.5 * np.array([1, 1]) / np.sqrt(2))
    assert np.allclose(paths["crack 1"], [[0, -0.5], [0, -0.49]], atol=1e-15)
    assert list(crack_paths(case, until=4.2)) == ["crack 0"]
    found = findings({"fig8_cascade": [case]})
    assert found[0].agrees is True  # propagation (4.0 s) before nucleation (4.5 s)


def test_the_observables_of_a_run(tmp_path):
    fake_run(tmp_path / "run", BASE, onset=4.0, growth=0.02, arrest=4.25,
             sites=[(-90.0, 4.5), (30.0, 4.75)])
    observed = run_observables(tmp_path / "run")
    assert observed["propagation_onset"] == 4.0 and observed["initial_crack_arrest"] == 4.25
    assert observed["initial_crack_growth"] == pytest.approx(0.02, rel=1e-12)
    assert observed["total_crack_length"] == pytest.approx(0.05 + 0.02 + 2 * 0.01, rel=1e-12)
    assert (observed["nucleations"], observed["first_nucleation"]) == (2, 4.5)
    assert observed["nucleation_sites"] == "-90.0@4.5 30.0@4.75"
    fake_run(tmp_path / "intact", BASE)
    observed = run_observables(tmp_path / "intact")
    assert np.isnan(observed["propagation_onset"]) and np.isnan(observed["initial_crack_arrest"])


def test_the_report_command_writes_the_report_and_its_figures(tmp_path):
    path = _shell_modulus_study(tmp_path, {2.0: 0.0, 3.0: 0.10, 3.5: 0.12, 4.0: 0.08,
                                           4.5: 0.06})
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "report", str(path)],
                            capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert result.returncode == 0, result.stderr
    report = (tmp_path / "results" / "report.md").read_text()
    assert "5 agree, 0 disagree, 0 not judged" in report
    for name in ("fig2_4_shell_modulus_patterns.png", "fig2_4_shell_modulus_lengths.png",
                 "fig4_middle_stress.png"):
        assert (tmp_path / "results" / name).stat().st_size > 10_000
        assert f"]({name})" in report


def test_the_report_refuses_other_sweeps(tmp_path):
    path = _sweep_file(tmp_path, "my_sweep", "x", [], None)
    with pytest.raises(ValueError, match="not one of the paper's studies"):
        write_report([path])


def test_the_sensitivity_table_says_which_statements_hold_under_every_choice(tmp_path):
    paper = _sweep_file(tmp_path, "fig6_shell_modulus", "materials.shell.shear_modulus",
                        [4.5, 4.0, 3.0], 4.0)
    (tmp_path / "sensitivity.toml").write_text("""
[sweep]
name = "ramp"
base = "base.toml"
directory = "sensitivity"
[grid]
"loading.ramp_time" = [0.5, 2.0]
[[cases]]
name = "v=4.5"
"materials.shell.shear_modulus" = 4.5
[[cases]]
name = "baseline"
[[cases]]
name = "v=3.0"
"materials.shell.shear_modulus" = 3.0
""")
    nine, five = ([(45 + d, 4.5) for d in (10, -10, 40, -40, 70, -70, 100, -100, 130)][:n]
                  for n in (9, 5))
    counts = {"results": (nine, five, []), "sensitivity/{},ramp_time=0.5": (nine, five, []),
              "sensitivity/{},ramp_time=2": (nine, five[:3], [])}  # 3 of 5: disagrees
    for pattern, sites in counts.items():
        for (name, modulus), at in zip((("v=4.5", 4.5), ("baseline", 4.0), ("v=3.0", 3.0)),
                                       sites, strict=True):
            folder = (tmp_path / pattern.format(name)) if "{}" in pattern else (
                tmp_path / pattern / name)
            fake_run(folder, _shell(BASE, modulus), sites=at)
    report = write_report([paper], sensitivity=[tmp_path / "sensitivity.toml"]).read_text()
    table = report.split("## Sensitivity")[1]
    assert "| ramp_time=0.5 | ramp_time=2 | holds under all |" in table
    assert "| Fig. 6 | G_shell = 4.5: 9 nucleations | ✓ | ✓ | ✓ | yes |" in table
    assert "| Fig. 6 | G_shell = 4: 5 nucleations | ✓ | ✓ | ✗ | no |" in table
