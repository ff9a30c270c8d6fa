# # A swelling bead whose cracks grow and nucleate (XFEM, no remeshing)
#
# **Sample.** The paper's baseline bead (Ding et al., Polymers 2019, Table 1): core G = 0.05,
# middle G = 1.5 / τ_ult = 0.4, shell G = 4.0 / τ_ult = 0.52 MPa, G_c = 0.01 N/mm, with its
# initial crack: radial, 45°, through the shell. Everything is in `demos/growing_bead.toml`,
# the file `dolfinx-xfem run` takes; its `[growth]` table switches growth on and names every
# choice of the growth rule.
#
# **Load.** The bath's chemical potential on the surface ramps from the stress-free μ₀ to 0 over
# 1 s; the core and middle swell more than the stiff shell can follow, so the shell's hoop
# stress turns tensile and rises over the next seconds.
#
# **Growth** (paper §4.4–4.5, docs/model.md "Crack growth"). After every converged step:
#
# * the effective stress is averaged around each crack tip and each surface facet midpoint of
#   the shell with Gaussian weights of length l_a = 3 surface elements (eq. 13);
# * a tip grows when the plane within 45° of the crack that carries most, t* = n·σ_av·n,
#   reaches τ_ult of the cell ahead: one element along that plane, a fresh cohesive segment
#   (κ = 0) with the cell's τ_ult and G_c;
# * a surface site nucleates a crack normal to its largest stress when t* reaches the shell's
#   τ_ult and no crack lies within 30 surface elements, the highest t*/τ_ult first;
# * then the same step is solved again on the new cracks, until nothing changes; once
#   t*/τ_ult > 0.9 somewhere, Δt ≤ 0.1 s.
#
# The crack fluid is the faces' pore fluid (π_d = ½(π⁺ + π⁻)), so a segment is inserted exactly
# when its faces would carry τ_ult.
#
# Run: `scripts/run_demo.sh growing_bead` (the paper's mesh, 0.01 mm at the surface) or with
# `--quick` (0.02 mm, l_a = 0.03 mm as on the paper's mesh; a few minutes); the same run from the
# command line is `dolfinx-xfem run demos/growing_bead.toml`. It writes to
# `results/growing_bead/`: `events.csv` (every propagation, nucleation and arrest as it
# happens), `crack_lengths.csv` (each crack's length after every step), `history.csv`,
# `cracked_bead*.bp` (ParaView, one file per crack state), pictures of the whole bead coloured
# by the hoop effective stress with the shell's strength marked, `crack_pattern.png`, and here
# `crack_lengths.png`.

# +
from dolfinx_xfem import configure_logging
from dolfinx_xfem.bead import load_bead_study, run_bead_study, shortened_study
from dolfinx_xfem.meshes import BeadGeometry
from dolfinx_xfem.output import read_csv
from dolfinx_xfem.run_folder import RunFolderError

import argparse
import dataclasses
import pathlib

from mpi4py import MPI

parser = argparse.ArgumentParser(description=__doc__)
parser.add_argument("--quick", action="store_true",
                    help="coarse mesh (0.02 mm at the surface, l_a = 0.03 mm)")
parser.add_argument("--end-time", type=float, default=None, help="simulated time [s]")
parser.add_argument("--output", default="results/growing_bead", help="output folder")
parser.add_argument("--overwrite", action="store_true",
                    help="replace the results of an earlier run in the output folder")
args = parser.parse_args()
comm = MPI.COMM_WORLD
configure_logging(comm)

study = load_bead_study(pathlib.Path(__file__).parent / "growing_bead.toml")
if args.quick:
    study = dataclasses.replace(
        study, geometry=BeadGeometry(surface_size=0.02, interior_size=0.08),
        growth=dataclasses.replace(study.growth, averaging_length=0.03))
# At 0.02 mm the initial crack starts its run through the middle layer at 4.2 s, where Newton
# fails (an open problem, see the README); the quick run stops before it.
end_time = args.end_time or (4.1 if args.quick else study.time.end_time)
study = shortened_study(study, end_time, args.output)
# -

# ## The run
# `run_bead_study` meshes the bead, puts the initial crack in, and runs the time loop with the
# growth check after every converged step; nothing is remeshed and nothing is compiled when
# the cracks change (the forms are compiled once for the enriched space).

try:
    result = run_bead_study(study, comm, overwrite=args.overwrite)
except RunFolderError as err:  # an earlier run's results are there: say so, no traceback
    raise SystemExit(f"demo_growing_bead.py: {err}") from None
out = pathlib.Path(study.output.directory)

# ## Crack length against time, from `crack_lengths.csv`

# +
if comm.rank == 0:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = read_csv(out / "crack_lengths.csv")
    fig, ax = plt.subplots(figsize=(7, 4))
    for name in dict.fromkeys(r["crack"] for r in rows):
        mine = [r for r in rows if r["crack"] == name]
        ax.plot([float(r["time"]) for r in mine], [1e3 * float(r["length"]) for r in mine],
                label=name)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("crack length in the bead [µm]")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "crack_lengths.png", dpi=120)
    plt.close(fig)
    for time, event in result.growth.events:
        print(f"t = {time:.3f} s: {event.crack} {event.kind} at ({event.position[0]:.4f}, "
              f"{event.position[1]:.4f}) mm, t* = {event.traction:.3f} MPa, "
              f"τ_ult = {event.strength:.2f} MPa")
    print(f"t = {result.history[-1]['time']:.3g} s after {len(result.history) - 1} steps "
          f"({result.wall_time:.1f} s), {len(result.growth.events)} events; results in {out}/")
# -
