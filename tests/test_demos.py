"""The demos run and write their pictures, serially and on 2 MPI ranks.

On 2 ranks the cracked bead (the demo that uses most of the library) is in the default suite;
the other demos' 2-rank runs are slow-marked, to keep the default suite within its time (their
physics on 2 ranks is checked by the MPI tests).
"""

from dolfinx_xfem.output import read_csv

import pathlib
import subprocess
import sys

import pytest

RANKS_SLOW_ON_2 = [1, pytest.param(2, marks=pytest.mark.slow)]

DEMOS = pathlib.Path(__file__).parents[1] / "demos"
MPIEXEC = pathlib.Path(sys.executable).parent / "mpiexec"


def run_demo(tmp_path, name: str, ranks: int = 1, *arguments: str):
    """Run demos/demo_<name>.py in ``tmp_path`` (under mpiexec for ranks > 1); it must succeed."""
    command = [sys.executable, str(DEMOS / f"demo_{name}.py"), *arguments]
    if ranks > 1:
        command = [str(MPIEXEC), "-n", str(ranks), *command]
    result = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert result.returncode == 0, result.stderr[-3000:]
    return result, command


@pytest.mark.parametrize("ranks", RANKS_SLOW_ON_2)
def test_xfem_plate_demo(tmp_path, ranks):
    result, _ = run_demo(tmp_path, "xfem_plate", ranks)
    assert "strain energy" in result.stdout
    assert (tmp_path / "results" / "plate" / "plate_split.bp").exists()
    for name in ("plate_opened.png", "crack_path.png"):
        assert (tmp_path / "results" / "plate" / name).stat().st_size > 10_000


@pytest.mark.parametrize("ranks", [1, 2])
def test_cracked_bead_demo(tmp_path, ranks):
    """The bead with its initial crack, coarse and short: the crack opens and takes in fluid."""
    run_demo(tmp_path, "cracked_bead", ranks, "--quick", "--end-time", "2")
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
    result, _ = run_demo(tmp_path, "growing_bead", 1, "--quick", "--end-time", "3.4")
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


@pytest.mark.parametrize("ranks", RANKS_SLOW_ON_2)
def test_swelling_square_demo(tmp_path, ranks):
    """The strip with a stiff skin, to t = 5 s: the surface crack opens and holds fluid."""
    result, command = run_demo(tmp_path, "swelling_square", ranks, "--end-time", "5")
    assert "mean opening" in result.stdout
    out = tmp_path / "results" / "swelling_square"
    rows = read_csv(out / "history.csv")
    assert rows[-1]["time"] == pytest.approx(5.0)
    at_1s = next(r for r in rows if r["time"] == pytest.approx(1.0))
    # An estimate that does not use the code: by t = 5 s the fluid has diffused sqrt(c t)
    # ~ 0.3 mm deep (c = k M = 0.01 mm⁴/(N s) × 1.8 MPa, the gel's drained oedometric
    # modulus at J = 1), so at least d = 0.1 mm of gel under the skin has swollen. Free, that
    # gel would grow by 21 % in length, the skin by 3.5 % (plane-strain free swelling at
    # G = 0.5 and 4 MPa). Bonded, with stiffnesses ~ G × thickness, the skin is stretched
    # beyond its own swelling by eps ~ G_g d (0.21 - 0.035) / (G_s T + G_g d) ~ 2 %, and an
    # edge crack of depth a = 0.07 mm in a layer so strained opens on average by ~ 4 eps a
    # ~ 5 µm (half-plane edge crack of one material: mouth opening 5.8 eps a, Tada; a stiff
    # film on a softer substrate opens several times more, Beuth 1992, and the skin's own
    # swelling adds to it). Asked: more than 2 µm, and less than the whole mismatch of the
    # strip's length, (0.21 - 0.035) × 2 mm.
    assert 2e-3 < rows[-1]["mean_opening"] < 0.35  # mm
    assert rows[-1]["mean_opening"] > at_1s["mean_opening"]  # more gel swollen, more stretch
    # the crack holds part of the fluid that came in from the bath
    assert 0 < rows[-1]["crack_fluid_volume"] < rows[-1]["fluid_uptake"]
    for name in ("mu_t1.png", "mu_t5.png", "mu_crack_t1.png", "mu_crack_t5.png", "history.png",
                 "crack_opening.png"):
        assert (out / name).stat().st_size > 10_000, name
    assert (out / "sides.bp").is_dir() and any((out / "sides.bp").iterdir())
    again = subprocess.run(command, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert again.returncode != 0 and "already holds results" in again.stderr  # never overwritten


@pytest.mark.parametrize("ranks", RANKS_SLOW_ON_2)
def test_swelling_bead_demo(tmp_path, ranks):
    """The flagship demo, coarse, to equilibrium: it swells and draws its pictures."""
    run_demo(tmp_path, "swelling_bead", ranks, "--quick")
    out = tmp_path / "results" / "bead"
    rows = read_csv(out / "history.csv")
    assert rows[-1]["outer_radius"] > rows[0]["outer_radius"]
    pictures = sorted(out.glob("bead_*_t*.png"))
    assert len(pictures) == 6 and all(p.stat().st_size > 10_000 for p in pictures)
    assert (out / "bead_history.png").stat().st_size > 10_000
