"""The bead study end to end: the CLI, its files, and output written as the run goes."""

from dolfinx_xfem.bead import BeadStudy, OutputOptions, bead_study_to_toml
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.output import HistoryWriter, read_csv
from dolfinx_xfem.time_stepping import StepRecord, TimeStepping

import dataclasses
import subprocess
import sys

import numpy as np
import pytest
from mpi4py import MPI


def small_study(directory) -> BeadStudy:
    return dataclasses.replace(
        BeadStudy(),
        geometry=BeadGeometry(surface_size=0.04, interior_size=0.08),
        time=TimeStepping(end_time=6.0, initial_step=0.05, max_step=2.0,
                          equilibrium_tolerance=0.0),
        output=OutputOptions(directory=str(directory), picture_times=[1.0]))


@pytest.fixture(scope="module")
def cli_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("cli")
    study = root / "study.toml"
    study.write_text(bead_study_to_toml(small_study(root / "out")))
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "run", str(study),
                             "--no-progress"], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    return root / "out", result


def test_cli_writes_fields_history_and_pictures(cli_run):
    out, result = cli_run
    for name in ("history.csv", "bead_history.png", "bead_chemical_potential_t0001p0000.png",
                 "bead_hoop_stress_t0001p0000.png", "bead_hoop_stress_t0006p0000.png"):
        assert (out / name).stat().st_size > 1000 or name == "history.csv", name
    for name in ("displacement.bp", "chemical_potential.bp", "stress.bp"):
        assert (out / name / "md.idx").exists(), name
    assert "step 0: t = 0.05 s" in result.stderr  # each step is logged with t, dt, its, reason
    assert "Newton its, |F| = " in result.stderr and "CONVERGED" in result.stderr


def test_history_records_swelling(cli_run):
    out, _ = cli_run
    rows = read_csv(out / "history.csv")
    times = np.array([r["time"] for r in rows])
    radius = np.array([r["outer_radius"] for r in rows])
    assert times[0] == 0.0 and times[-1] == pytest.approx(6.0)
    assert 1.0 in times  # steps land on the end of the ramp
    assert np.all(np.diff(radius) > 0)  # the bead takes up fluid and grows throughout
    assert rows[-1]["boundary_chemical_potential"] == 0.0
    assert rows[-1]["min_fluid_fraction"] > 1.0 - 0.17  # J > 1: the bead has swollen everywhere
    # The fluid taken up through the surface (its consistent flux) is the gain in area.
    uptake = np.array([r["fluid_uptake"] for r in rows])
    gain = np.array([r["swelling_area"] for r in rows])
    print(f"\nmax |uptake / area gain - 1| = {np.max(np.abs(uptake[1:] / gain[1:] - 1)):.1e}")
    np.testing.assert_allclose(uptake[1:], gain[1:], rtol=1e-8)
    # The stiff shell is stretched in hoop tension by the swelling interior.
    assert rows[-1]["shell_hoop_effective_stress"] > 0.1


def test_history_is_on_disk_before_the_run_ends(tmp_path):
    writer = HistoryWriter(tmp_path / "h.csv", MPI.COMM_SELF, {"time": lambda r: r.time})
    writer(StepRecord(0, 0.5, 0.5, 2, "CONVERGED_FNORM_ABS", 1))
    assert (tmp_path / "h.csv").read_text().splitlines() == ["time", "0.5"]
    writer.close()


def test_demo_study_file_is_complete_and_valid():
    from dolfinx_xfem.bead import load_bead_study

    import pathlib

    study = load_bead_study(pathlib.Path(__file__).parents[1] / "demos" / "bead.toml")
    assert study.materials == BeadStudy().materials  # the paper's Table 1
    assert study.geometry.surface_size == pytest.approx(0.01)


@pytest.fixture(scope="module")
def cracked_cli_run(tmp_path_factory):
    """`dolfinx-xfem run` on a study file with a crack table: the paper's initial crack."""
    from dolfinx_xfem.bead import BeadCrack, BeadCracks

    root = tmp_path_factory.mktemp("cracked_cli")
    study = dataclasses.replace(
        small_study(root / "out"),
        geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
        time=TimeStepping(end_time=1.5, initial_step=0.05, max_step=0.25,
                          equilibrium_tolerance=0.0),
        output=OutputOptions(directory=str(root / "out"), picture_times=[1.0]),
        cracks=BeadCracks(initial=[BeadCrack(45.0, 0.05)]))
    path = root / "study.toml"
    path.write_text(bead_study_to_toml(study))
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "run", str(path),
                             "--no-progress"], capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return root / "out", result


def test_cli_runs_a_cracked_study(cracked_cli_run):
    out, result = cracked_cli_run
    assert "1 crack(s)" in result.stderr
    rows = read_csv(out / "history.csv")
    assert rows[-1]["time"] == pytest.approx(1.5)
    assert rows[-1]["crack_length"] == pytest.approx(0.05, rel=0.2)  # tip snapped to an edge
    assert rows[-1]["mean_opening"] > 0 and rows[-1]["crack_fluid_volume"] > 0
    # Fluid taken up = the gel's gain in area + what the crack holds (the mass test's bound).
    uptake = np.array([r["fluid_uptake"] for r in rows[1:]])
    stored = np.array([r["swelling_area"] + r["crack_fluid_volume"] for r in rows[1:]])
    print(f"\nmax |uptake / (gain + crack) - 1| = {np.max(np.abs(uptake / stored - 1)):.1e}")
    np.testing.assert_allclose(uptake, stored, rtol=1e-6)
    assert (out / "cracked_bead.bp" / "md.idx").exists()
    profile = (out / "profiles.csv").read_text().splitlines()
    assert profile[0].startswith("time [s],crack,x [mm],y [mm],radius [mm],opening [mm]")
    assert len(profile) > 10
    for name in ("bead_chemical_potential_t0001p0000.png", "crack0_mu_t0001p0000.png",
                 "bead_history.png"):
        assert (out / name).stat().st_size > 10_000, name


def test_crack_table_round_trips_through_toml(tmp_path):
    from dolfinx_xfem.bead import BeadCrack, BeadCracks, load_bead_study

    study = dataclasses.replace(BeadStudy(), cracks=BeadCracks(
        initial=[BeadCrack(45.0, 0.05), BeadCrack(200.0, 0.03)], pre_softened=False,
        leak_off=1e-3))
    path = tmp_path / "s.toml"
    path.write_text(bead_study_to_toml(study))
    assert load_bead_study(path) == study
    text = path.read_text().replace("angle_degrees = 200.0", "angle_degree = 200.0")
    path.write_text(text)
    with pytest.raises(ValueError, match=r"cracks.initial\[1\].angle_degrees"):
        load_bead_study(path)
