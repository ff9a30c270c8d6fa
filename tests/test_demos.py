"""The demos run (serial, and the XFEM plate under MPI) and write their pictures."""

from dolfinx_xfem.output import read_csv

import pathlib
import subprocess
import sys

import pytest

DEMOS = pathlib.Path(__file__).parents[1] / "demos"
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


@pytest.mark.parametrize("ranks", [1, 2])
def test_xfem_plate_demo(tmp_path, ranks):
    command = [sys.executable, str(DEMOS / "demo_xfem_plate.py")]
    if ranks > 1:
        command = [str(MPIEXEC), "-n", str(ranks), *command]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "strain energy" in result.stdout
    assert (tmp_path / "results" / "plate" / "plate_split.bp").exists()
    for name in ("plate_opened.png", "crack_path.png"):
        assert (tmp_path / "results" / "plate" / name).stat().st_size > 10_000


@pytest.mark.parametrize("ranks", [1, 2])
def test_cracked_bead_demo(tmp_path, ranks):
    """The bead with its initial crack, coarse and short: the crack opens and takes in fluid."""
    command = [sys.executable, str(DEMOS / "demo_cracked_bead.py"), "--quick", "--end-time",
               "2"]
    if ranks > 1:
        command = [str(MPIEXEC), "-n", str(ranks), *command]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "results" / "cracked_bead"
    rows = read_csv(out / "history.csv")
    assert rows[-1]["time"] == pytest.approx(2.0)
    assert rows[-1]["mean_opening"] > 1e-3  # mm: open by t = 2 s
    assert rows[-1]["crack_fluid_volume"] > 0
    assert (out / "cracked_bead.bp").exists()
    assert len((out / "profiles.csv").read_text().splitlines()) > 10
    for name in ("crack_profiles.png", "bead_history.png", "crack0_mu_t0002p0000.png",
                 "bead_chemical_potential_t0002p0000.png"):
        assert (out / name).stat().st_size > 10_000


def test_growing_bead_demo(tmp_path):
    """The baseline with growth, coarse and up to the first propagation (t = 3.33 s there)."""
    command = [sys.executable, str(DEMOS / "demo_growing_bead.py"), "--quick", "--end-time",
               "3.4"]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    out = tmp_path / "results" / "growing_bead"
    events = read_csv(out / "events.csv")
    assert [e["kind"] for e in events][:1] == ["propagate"] and events[0]["crack"] == "crack 0"
    lengths = [r["length"] for r in read_csv(out / "crack_lengths.csv")
               if r["crack"] == "crack 0"]
    assert lengths[-1] > lengths[0] + 0.005  # mm: one element of 0.02 mm (radially ~0.008)
    assert "propagate" in result.stdout
    for name in ("crack_lengths.png", "crack_pattern.png", "bead_hoop_stress_t0003p0000.png",
                 "bead_history.png"):
        assert (out / name).stat().st_size > 10_000
    assert (out / "cracked_bead.bp").exists() and (out / "cracked_bead_1.bp").exists()
