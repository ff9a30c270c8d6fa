# # A swelling bead with a crack that holds fluid (XFEM, enhanced local pressure)
#
# **Sample.** The paper's bead (Ding et al., Polymers 2019, §2): a disk of soft core, middle and
# stiff surface-cross-linked shell, with the paper's initial crack: radial, at 45°, from the
# outer surface through the shell (0.05 mm). Everything is in the study file
# `demos/cracked_bead.toml`, the same file `dolfinx-xfem run` takes: its `[[cracks.initial]]`
# table puts the crack in, `[cracks]` sets its physics.
#
# **Load.** The chemical potential of the bath on the outer surface ramps from the stress-free
# μ₀ = −π(J = 1) to 0 over 1 s. The gel takes up fluid from the surface inwards; the core and the
# middle swell more than the stiff shell can follow, so the shell's hoop stress turns tensile.
#
# **Crack.** The mesh knows nothing of the crack: u and μ jump across it by a Heaviside
# enrichment, and the crack has its own chemical potential μ_d (the ELP) with
#
# * traction continuity with the crack fluid pressure p_d = μ_d (paper eq. 9) and the cohesive
#   law of the shell (eq. 14, its τ_ult = 0.52 MPa and G_c = 0.01 N/mm from the material),
#   penalty contact when closed. The initial crack is a real crack (`pre_softened = true`): it
#   starts fully softened, so it carries no cohesion, only contact;
# * fluid flow along the crack by the cubic law (eqs. 10, 11), stored in its opening, and
#   exchanged with both faces (μ^± = μ_d, weakly);
# * the mouth open to the bath (μ_d = μ_ex there).
#
# The crack does not grow here (growth and nucleation come with their own issue).
#
# Run: `scripts/run_demo.sh cracked_bead` (or `python demos/demo_cracked_bead.py [--quick]`,
# also under `mpiexec -n 2`); the same run from the command line is
# `dolfinx-xfem run demos/cracked_bead.toml`. It writes to `results/cracked_bead/`: `history.csv`
# and `profiles.csv` (as they are computed), `cracked_bead.bp` (ParaView: warp by
# displacement), pictures of the bead and of the opened crack coloured by μ, and plots of the
# opening and μ_d along the crack.

# +
from dolfinx_xfem import configure_logging
from dolfinx_xfem.bead import load_bead_study, run_bead_study, shortened_study
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.output import read_csv
from dolfinx_xfem.run_folder import RunFolderError

import argparse
import dataclasses
import pathlib

import numpy as np
from mpi4py import MPI

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true",
                    help="coarse mesh (0.02 mm in the shell): a 40 s check")
parser.add_argument("--end-time", type=float, default=None, help="simulated time [s]")
parser.add_argument("--output", default="results/cracked_bead", help="output folder")
parser.add_argument("--overwrite", action="store_true",
                    help="replace the results of an earlier run in the output folder")
args = parser.parse_args()
comm = MPI.COMM_WORLD
configure_logging(comm)

study = load_bead_study(pathlib.Path(__file__).parent / "cracked_bead.toml")
end_time = args.end_time or study.time.end_time
if args.quick:
    study = dataclasses.replace(study, geometry=BeadGeometry(surface_size=0.02,
                                                             interior_size=0.08))
study = shortened_study(study, end_time, args.output)
# -

# ## The run: the CLI's path
# `run_bead_study` meshes the bead, puts the crack in (its tip moves to the far edge of its
# cell: XFEM tips lie on element edges), sets up the gel composed of the bulk model and the
# crack model on the enriched space (P2 u, P1 μ, P1 μ_d and the enriched copies of u and μ),
# runs the adaptive time loop and writes everything as it is computed.

try:
    result = run_bead_study(study, comm, overwrite=args.overwrite)
except RunFolderError as err:  # an earlier run's results are there: say so, no traceback
    raise SystemExit(f"demo_cracked_bead.py: {err}") from None
out = pathlib.Path(study.output.directory)

# ## Plots: the opening and μ_d along the crack, from `profiles.csv`

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(out / "profiles.csv")
    fig, (ax_open, ax_mu) = plt.subplots(2, 1, figsize=(7, 6.5), sharex=True)
    for t in sorted({r["time"] for r in rows}):
        at = [r for r in rows if r["time"] == t and r["crack"] == 0]  # mouth to tip
        s = np.array([r["distance_from_mouth"] for r in at])
        ax_open.plot(s, [1e3 * r["opening"] for r in at], marker=".", label=f"t = {t:g} s")
        ax_mu.plot(s, [r["crack_potential"] for r in at], marker=".", label=f"t = {t:g} s")
    ax_open.axhline(0.0, color="k", lw=0.5)
    ax_open.set_ylabel("normal opening u_n [µm]")
    ax_mu.set_ylabel("crack chemical potential μ_d [MPa]")
    ax_mu.set_xlabel("distance along the crack from its mouth [mm] (reference configuration)")
    for ax in (ax_open, ax_mu):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "crack_profiles.png", dpi=120)
    plt.close(fig)
    last = result.history[-1]
    print(f"t = {last['time']:.3g} s after {len(result.history) - 1} steps "
          f"({result.wall_time:.1f} s): mean opening {last['mean_opening']:.4e} mm, crack holds "
          f"{last['crack_fluid_volume']:.3e} mm², bead took up {last['fluid_uptake']:.4e} mm²; "
          f"results in {out}/")
# -
