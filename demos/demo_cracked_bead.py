# # A swelling bead with a crack that holds fluid (XFEM, enhanced local pressure)
#
# **Sample.** The paper's bead (Ding et al., Polymers 2019, §2): a disk of soft core, middle and
# stiff surface-cross-linked shell (`demos/bead.toml`), with the paper's initial crack: radial,
# at 45°, from the outer surface through the shell (0.05 mm).
#
# **Load.** The chemical potential of the bath on the outer surface ramps from the stress-free
# μ₀ = −π(J = 1) to 0 over 1 s. The gel takes up fluid from the surface inwards; the core and the
# middle swell more than the stiff shell can follow, so the shell's hoop stress turns tensile.
#
# **Crack.** The mesh knows nothing of the crack: u and μ jump across it by a Heaviside
# enrichment, and the crack has its own chemical potential μ_d (the ELP) with
#
# * traction continuity with the crack fluid pressure p_d = μ_d (paper eq. 9) and the cohesive
#   law of the shell (eq. 14: τ_ult = 0.52 MPa, G_c = 0.01 N/mm), penalty contact when closed.
#   The initial crack is a real crack: it starts fully softened (κ ≫ G_c/τ_ult), so it carries
#   no cohesion, only contact. (A fresh cohesive crack would hold: with the crack fluid's
#   π_d = 0 its faces carry about σ_e − π ≈ 0.36 MPa < τ_ult by t = 6 s.);
# * fluid flow along the crack by the cubic law (eqs. 10, 11), stored in its opening, and
#   exchanged with both faces (μ^± = μ_d, weakly);
# * the mouth open to the bath (μ_d = μ_ex there).
#
# The crack does not grow here (growth and nucleation come with their own issue).
#
# Run: `scripts/run_demo.sh cracked_bead` (or `python demos/demo_cracked_bead.py [--quick]`,
# also under `mpiexec -n 2`). It writes to `results/cracked_bead/`: `history.csv` and
# `profiles.csv` (as they are computed), `cracked_bead.bp` (ParaView: warp by displacement),
# pictures of the opened crack coloured by μ, and plots of the opening and μ_d along the crack.

# +
import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.bead import create_bead_problem, load_bead_study
from dolfinx_xfem.logging_utils import configure_logging
from dolfinx_xfem.meshes import BeadGeometry, RadialSlit
from dolfinx_xfem.output import HistoryWriter
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.plotting import plot_history, render_field

import argparse
import csv
import dataclasses
import pathlib
import time

import numpy as np
from mpi4py import MPI

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true",
                    help="coarse mesh (0.02 mm in the shell): a 40 s check")
parser.add_argument("--end-time", type=float, default=None, help="simulated time [s]")
parser.add_argument("--output", default="results/cracked_bead", help="output folder")
args = parser.parse_args()
comm = MPI.COMM_WORLD
configure_logging(comm)
out = pathlib.Path(args.output)
if comm.rank == 0:
    out.mkdir(parents=True, exist_ok=True)

study = load_bead_study(pathlib.Path(__file__).parent / "bead.toml")
end_time = args.end_time or 6.0
if args.quick:
    study = dataclasses.replace(study, geometry=BeadGeometry(surface_size=0.02,
                                                             interior_size=0.08))
study = dataclasses.replace(study, time=dataclasses.replace(study.time, end_time=end_time,
                                                            max_step=0.25))
profile_times = [t for t in (0.5, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0) if t <= end_time]
# -

# ## The cracked bead as a dolfinx problem
# `create_bead_problem` meshes the bead, puts the crack in (its tip moves to the far edge of its
# cell: XFEM tips lie on element edges) and returns a `CrackedSwellingProblem`: a SNES problem
# on the enriched space (P2 u, P1 μ, P1 μ_d, and the enriched copies of u and μ).

# +
shell = study.materials["shell"]
law = CohesiveLaw(ultimate_strength=shell.ultimate_strength,
                  fracture_toughness=shell.fracture_toughness,
                  contact_stiffness=1e4)  # MPa/mm: closing stays below 1e-4 mm at 1 MPa
crack_spec = RadialSlit(angle_degrees=45.0,
                        length=study.geometry.outer_radius - study.geometry.inner_radius)
problem, cell_tags, facet_tags = create_bead_problem(
    study, comm, crack=crack_spec, cohesive_law=law,
    initial_largest_opening=100 * law.fracture_toughness / law.ultimate_strength)
crack = problem.cracks[0]
if comm.rank == 0:
    print(f"crack from {crack.points[0]} to tip {crack.points[-1]} "
          f"(r = {np.linalg.norm(crack.points[-1]):.4f} mm); "
          f"{problem.W.dofmap.index_map.size_global * problem.W.dofmap.index_map_bs} unknowns",
          flush=True)
# -

# ## What is recorded as it is computed
# A history row per step (`history.csv`), the crack profile at chosen times (`profiles.csv`),
# and the fields on the split mesh (`cracked_bead.bp`).

# +
columns = {
    "time": lambda r: r.time,
    "dt": lambda r: r.dt,
    "newton_iterations": lambda r: r.iterations,
    "boundary_chemical_potential": lambda r: float(problem.boundary_chemical_potential.value),
    "mean_opening": lambda r: problem.mean_opening(),
    "crack_fluid_volume": lambda r: problem.crack_fluid_volume(),
    "leak_off_rate": lambda r: problem.leak_off_rate(),
    "fluid_uptake": lambda r: problem.fluid_uptake,
}
history = HistoryWriter(out / "history.csv", comm, columns)
vtx = xfem.SplitVTXWriter(problem.enrichment, problem.w,
                          {"displacement": 0, "chemical_potential": 1},
                          out / "cracked_bead.bp")
profiles: dict[float, dict] = {}
profile_file = out / "profiles.csv"
if comm.rank == 0:
    with open(profile_file, "w", newline="") as f:
        csv.writer(f).writerow(["time", "radius", "opening", "crack_potential",
                                "largest_opening"])


def at_profile_time(record) -> bool:
    """Whether the step ends at one of the profile times (the loop lands on them)."""
    return any(abs(record.time - t) < 1e-9 for t in profile_times)


def record_profile(record) -> None:
    """Opening and μ_d along the crack (Gauss points, by reference radius) at chosen times."""
    if not at_profile_time(record):
        return
    p = problem.crack_profile()
    radius = np.linalg.norm(p["points"], axis=1)
    order = np.argsort(radius)
    profiles[record.time] = {name: values[order] for name, values in p.items()}
    profiles[record.time]["radius"] = radius[order]
    if comm.rank == 0:
        with open(profile_file, "a", newline="") as f:
            rows = zip(radius[order], p["opening"][order], p["crack_potential"][order],
                       p["largest_opening"][order], strict=True)
            csv.writer(f).writerows([record.time, *row] for row in rows)


# -

# ## Pictures of the opened crack, coloured by μ
# The split mesh, deformed by the total displacement (no magnification), near the crack.

# +
direction = crack.points[0] / np.linalg.norm(crack.points[0])
window = (*(0.48 * direction), 0.06)


def picture(record) -> None:
    """The opened crack, coloured by μ, at the chosen times."""
    if not at_profile_time(record):
        return
    grid = xfem.gather_split_grid(problem.enrichment, problem.w, 0, {"mu": 1})
    if comm.rank == 0:
        render_field(grid, "mu", out / f"crack_mu_t{record.time:06.3f}.png".replace(".", "p", 1),
                     title=f"chemical potential, t = {record.time:.2f} s (crack at 45 deg)",
                     unit="mu [MPa]", clim=(problem.initial_chemical_potential, 0.0),
                     view=window)


start = time.perf_counter()
records = dx.run_time_loop(
    problem, dx.linear_ramp(problem.initial_chemical_potential,
                            study.environment.bath_chemical_potential, study.loading.ramp_time),
    study.time, observers=[history, lambda r: vtx.write(r.time), record_profile, picture],
    stop_times=profile_times)
history.close()
vtx.close()
wall = time.perf_counter() - start
# -

# ## Plots: the opening and μ_d along the crack, and the history

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_open, ax_mu) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    for t, p in profiles.items():
        ax_open.plot(p["radius"], 1e3 * p["opening"], marker=".", label=f"t = {t:g} s")
        ax_mu.plot(p["radius"], p["crack_potential"], marker=".", label=f"t = {t:g} s")
    ax_open.axhline(0.0, color="k", lw=0.5)
    ax_open.set_ylabel("normal opening u_n [µm]")
    ax_mu.set_ylabel("crack chemical potential μ_d [MPa]")
    ax_mu.set_xlabel("reference radius along the crack [mm] (mouth at the right)")
    for ax in (ax_open, ax_mu):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "crack_profiles.png", dpi=120)
    plt.close(fig)
    rows = history.rows
    plot_history(rows, "time", [
        ("mean opening [mm]", [("mean_opening", "crack")]),
        ("fluid [mm²]", [("fluid_uptake", "taken up by the bead"),
                         ("crack_fluid_volume", "held in the crack")]),
        ("μ on the surface [MPa]", [("boundary_chemical_potential", "bath")]),
    ], out / "cracked_bead_history.png")
    last = rows[-1]
    print(f"t = {last['time']:.3g} s after {len(records)} steps ({wall:.1f} s): mean opening "
          f"{last['mean_opening']:.4e} mm, crack holds {last['crack_fluid_volume']:.3e} mm², "
          f"bead took up {last['fluid_uptake']:.4e} mm²; results in {out}/")
# -
