# # A surface-cross-linked hydrogel bead swelling in a bath
#
# **Domain.** A disk of radius 0.5 mm in plane strain, made of three gels: a soft core
# (r < 0.2 mm, G = 0.05 MPa), a middle part (G = 1.5 MPa) and a stiff surface-cross-linked
# shell 0.05 mm thick (G = 4 MPa) — the sample of Ding, Remij, Remmers & Huyghe, *Polymers*
# 2019, 11(5), 926, Figure 1 and Table 1.
#
# **PDE.** Large-deformation poroelasticity of a charged gel in the reference configuration:
# momentum balance ∇₀·P = 0 with the total stress σ_tot = σ_e − (μ + π) I (paper eq. 16),
# a compressible Neo-Hookean skeleton σ_e (eq. 15), the Donnan osmotic pressure π(J) (eq. 12),
# and the fluid mass balance J̇ + ∇₀·Q = 0 with Darcy flux Q = −J F⁻¹ k F⁻ᵀ ∇₀μ (eq. 7).
# The bead starts stress-free at μ₀ = −π(J = 1); the chemical potential on the outer surface
# ramps to the bath value 0 in 1 s, the bead takes up fluid and swells, and the stiff shell is
# stretched in hoop tension: that tension is what cracks real beads.
#
# **Discretisation.** P2 displacement / P1 chemical potential (Taylor–Hood-like, stable in the
# undrained limit), backward Euler with adaptive steps, Newton (PETSc SNES) with MUMPS; a gmsh
# mesh graded to be fine in the shell.
#
# Run it with `scripts/run_demo.sh` (sets everything up), or in a prepared environment with
# `python demos/demo_swelling_bead.py [--quick]`, or in parallel with
# `mpiexec -n 2 python demos/demo_swelling_bead.py`. Everything is written as it is computed
# into `results/bead/`.

# +
from dolfinx_xfem import configure_logging
from dolfinx_xfem.bead import load_bead_study, run_bead_study
from dolfinx_xfem.run_folder import RunFolderError

import argparse
import dataclasses
import pathlib

from mpi4py import MPI

parser = argparse.ArgumentParser(description="The swelling hydrogel bead of Ding et al. 2019")
parser.add_argument("--quick", action="store_true",
                    help="coarser mesh (0.02 mm in the shell instead of 0.01 mm)")
parser.add_argument("--output", default="results/bead", help="output folder")
parser.add_argument("--overwrite", action="store_true",
                    help="replace the results of an earlier run in the output folder")
args = parser.parse_args()
configure_logging(MPI.COMM_WORLD)
# -

# ## The study
# Every parameter lives in one TOML file (`demos/bead.toml`, written by
# `dolfinx-xfem template`): geometry and mesh sizes, the three materials, the bath, the load
# ramp, the time-step control and the output. Here we only change the mesh for a quick run.

# +
study = load_bead_study(pathlib.Path(__file__).with_name("bead.toml"))
if args.quick:
    study = dataclasses.replace(
        study, geometry=dataclasses.replace(study.geometry, surface_size=0.02))
study = dataclasses.replace(study, output=dataclasses.replace(study.output,
                                                               directory=args.output))
# -

# ## Solve to swelling equilibrium
# Each step is logged (t, Δt, Newton iterations, SNES reason). A step whose Newton iteration
# fails, or which would squeeze out all the fluid somewhere (J ≤ n_s0), is retried with half
# the step; easy steps grow by 1.5×. The run stops when μ is within 1e-4·|μ₀| of the bath
# everywhere.

try:
    result = run_bead_study(study, overwrite=args.overwrite)
except RunFolderError as err:  # an earlier run's results are there: say so, no traceback
    raise SystemExit(f"demo_swelling_bead.py: {err}") from None

# ## What came out
# `history.csv` has one row per step: the mean outer radius, the smallest J, and the hoop
# stress in the shell (mean and maximum of the effective stress, mean of the total stress).
# The pictures show the deformed bead coloured by μ and by the hoop effective stress at
# t = 1 s (end of the ramp), t = 5 s (about when the paper's cracks start growing) and at
# equilibrium; `bead_history.png` plots radius and hoop stress against time. Open the `.bp`
# folders in ParaView for u, μ, J, σ_e and σ_tot at every step.

if MPI.COMM_WORLD.rank == 0:
    first, last = result.history[0], result.history[-1]
    print(f"outer radius {first['outer_radius']:.5f} mm -> {last['outer_radius']:.5f} mm "
          f"at t = {last['time']:.4g} s ({len(result.history) - 1} steps, "
          f"{result.wall_time:.1f} s wall time)")
    peak = max(result.history, key=lambda row: row["max_shell_hoop_effective_stress"])
    print(f"largest hoop effective stress in the shell: "
          f"{peak['max_shell_hoop_effective_stress']:.4f} MPa at t = {peak['time']:.4g} s "
          f"(shell strength {study.materials['shell'].ultimate_strength} MPa)")
    print("files:\n  " + "\n  ".join(str(f) for f in result.files))
