# # Your own cracked swelling gel: a strip with a stiff skin and a surface crack
#
# **Sample.** A gel strip 2 mm × 1 mm (plane strain; mm, N, s, MPa), its top 0.1 mm a stiffer
# skin: G = 4 MPa (the paper's shell) over G = 0.5 MPa, one fixed charge in both; the top in the
# bath, the other edges impermeable, the bottom on rollers; a pre-softened crack (no cohesion
# left) 0.07 mm deep into the skin (a little deeper once its tip is on an element edge).
# **Why it opens:** it holds pore fluid, so its faces carry the skeleton's effective stress
# only, which is tensile across it where the skin swells against the gel that is still dry;
# and the soft gel, which swells freely far more than the skin, stretches the skin once the
# fluid reaches it. Run `scripts/run_demo.sh swelling_square [--end-time T] [--overwrite]`
# (or `python demos/demo_swelling_square.py`, also under `mpiexec -n 2`).

# +
import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.output import HistoryWriter
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.plotting import plot_history
from dolfinx_xfem.run_folder import RunFolder, RunFolderError

import argparse
import pathlib

import dolfinx
import gmsh
import numpy as np
from mpi4py import MPI

parser = argparse.ArgumentParser(description="a swelling gel strip with a skin and a crack")
parser.add_argument("--end-time", type=float, default=20.0, help="simulated time [s]")
parser.add_argument("--overwrite", action="store_true", help="replace an earlier run's results")
args = parser.parse_args()
comm, out = MPI.COMM_WORLD, pathlib.Path("results/swelling_square")
try:  # refuses a folder with an earlier run's results (unless --overwrite)
    run = RunFolder.create(out, comm, study_text=f"end_time = {args.end_time}\n",
                           overwrite=args.overwrite)
except RunFolderError as err:
    raise SystemExit(f"demo_swelling_square.py: {err}") from None
# -

# ## Geometry and mesh: gmsh on rank 0, distributed by dolfinx
# Two rectangles and the bottom's midpoint fragmented into one body: physical surfaces 1 (gel),
# 2 (skin), curves 10 (top: the bath), 11 (bottom); 0.02 mm elements in the skin, 0.1 mm at the
# bottom: a few thousand triangles, four along the crack (not converged: finer opens less).

# +
L, H, T = 2.0, 1.0, 0.1  # length, height, skin thickness [mm]
gmsh.initialize()
gmsh.option.setNumber("General.Terminal", 0)
if comm.rank == 0:
    occ, model, field = gmsh.model.occ, gmsh.model, gmsh.model.mesh.field
    occ.fragment([(2, occ.addRectangle(0, 0, 0, L, H - T))],
                 [(2, occ.addRectangle(0, H - T, 0, L, T)), (0, occ.addPoint(L / 2, 0, 0))])
    occ.synchronize()
    for _, s in model.getEntities(2):
        model.addPhysicalGroup(2, [s], 2 if occ.getCenterOfMass(2, s)[1] > H - T else 1)
    top, bottom = ([c for _, c in model.getEntitiesInBoundingBox(-1, y - e, -1, 3, y + e, 1, 1)]
                   for y, e in ((H, 1e-6), (0.0, 1e-6)))
    model.addPhysicalGroup(1, top, 10, name="bath")
    model.addPhysicalGroup(1, bottom, 11, name="bottom")
    size = field.add("MathEval")  # 0.02 mm in the skin, growing linearly to 0.1 mm at y = 0
    field.setString(size, "F", f"max(0.02, 0.02 + 0.08 * ({H - T} - y) / {H - T})")
    field.setAsBackgroundMesh(size)
    gmsh.option.setNumber("Mesh.MeshSizeExtendFromBoundary", 0)
    model.mesh.generate(2)
mesh, cell_tags, facet_tags, *_ = dolfinx.io.gmsh.model_to_mesh(gmsh.model, comm, 0, gdim=2)
gmsh.finalize()
# -

# ## Materials, supports, the crack, the problem
# A `Material` per cell tag (one fixed charge: one stress-free start μ₀); the bottom on rollers,
# its midpoint held in x. The crack's first point lies outside (a mouth, open to the bath); its
# tip moves to the far edge of its cell; κ ≫ G_c/τ_ult: fully softened (bead `pre_softened`).

# +
materials = {1: dx.Material(shear_modulus=0.5, ultimate_strength=0.2),
             2: dx.Material(shear_modulus=4.0)}  # τ_ult = 0.52 MPa, G_c = 0.01 N/mm
supports = [dx.DisplacementConstraint(1, 1, facet_tags.find(11)),
            *dx.locate_point_constraints(mesh, (L / 2, 0.0), (0,))]
mouth = np.array([L / 2 + 0.01, H + 0.02])  # 0.02 mm above the top
crack, _ = xfem.snap_tips_to_edges(mesh, xfem.Crack([mouth, mouth - (0, 0.09)], name="crack"))
softened = 100 * max(m.fracture_toughness / m.ultimate_strength for m in materials.values())
problem = dx.SwellingProblem(
    mesh, cell_tags, materials, dx.Environment(), facet_tags.find(10), supports,
    crack_model=dx.CrackModel(CohesiveLaw(contact_stiffness=1e4), dx.CrackFluid(),
                              initial_largest_opening=softened), cracks=[crack])
mu0 = problem.initial_chemical_potential
# -

# ## Observers and the time loop
# `HistoryWriter` writes a CSV row per step. At three times `plot_field` draws the split mesh
# moved by each side's total displacement (the crack shows open); `side_function` gives that
# displacement as a plain dolfinx Function, for dolfinx's `VTXWriter`.

# +
history = HistoryWriter(out / "history.csv", comm, {
    "time": lambda r: r.time, "mean_opening": lambda r: problem.mean_opening(),
    "crack_fluid_volume": lambda r: problem.crack_fluid_volume(),
    "fluid_uptake": lambda r: problem.fluid_uptake}, units={
    "time": "s", "mean_opening": "mm", "crack_fluid_volume": "mm²", "fluid_uptake": "mm²"})
times, profiles = sorted({1.0, 5.0, args.end_time}), {}
views = {"": (-0.25, L + 0.25, -0.1, H + 0.25), "_crack": (0.75, 1.25, H - 0.3, H + 0.15)}
sides = [xfem.side_function(problem.enrichment, problem.w, 0, s, name=f"u{s}") for s in "+-"]
vtx = dolfinx.io.VTXWriter(comm, out / "sides.bp", sides)  # u⁺ and u⁻, for ParaView


def snapshot(record):
    """At the chosen times: the pictures, the sides' displacements and the crack profile."""
    if not np.isclose(record.time, times).any():
        return
    profiles[record.time] = problem.crack_profile()  # collective, like plot_field
    for suffix, box in views.items():  # the same box (and colours) at every time
        xfem.plot_field(problem.enrichment, problem.w, out / f"mu{suffix}_t{record.time:g}.png",
                        field=1, title=f"μ at t = {record.time:g} s, deformed (true scale)",
                        label="chemical potential μ [MPa]", box=box, clim=(mu0, 0.0))
    for f, side in zip(sides, "+-", strict=True):
        xfem.side_function(problem.enrichment, problem.w, 0, side, out=f)
    vtx.write(record.time)


# the bath's μ: μ₀ → 0 in 1 s; a time-error target looser than the bead's 2e-3
dx.run_time_loop(problem, dx.linear_ramp(mu0, 0.0, 1.0),
                 dx.TimeStepping(end_time=args.end_time, max_step=2.0, error_tolerance=5e-3),
                 observers=[history, snapshot], stop_times=times)
vtx.close()
history.close()
# -

# ## Plots on rank 0: the history, and the opening along the crack

# +
if comm.rank == 0:
    plot_history(history.rows, "time", [
        ("mean opening [mm]", [("mean_opening", "crack")]),
        ("fluid taken up [mm²]", [("fluid_uptake", "by the strip (gel and crack)")]),
        ("crack fluid [mm²]", [("crack_fluid_volume", "held in the crack")])], out / "history.png")
    import matplotlib.pyplot as plt  # (plot_history chose the Agg backend)
    fig, ax = plt.subplots(figsize=(6, 4))
    for t, p in profiles.items():
        ax.plot(p["arc_length"], 1e3 * p["opening"], marker=".", label=f"t = {t:g} s")
    ax.set(xlabel="distance from the mouth [mm]", ylabel="normal opening u_n [µm]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.savefig(out / "crack_opening.png", dpi=120)
    last = history.rows[-1]
    print(f"t = {last['time']:g} s: mean opening {last['mean_opening']:.3e} mm, fluid uptake "
          f"{last['fluid_uptake']:.3e} mm²; results in {out}/")
run.finish("completed")
# -
