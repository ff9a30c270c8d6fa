# # A plate with an inclined edge crack, by XFEM
#
# **Domain.** The unit square in plane strain, with a straight crack from the left edge at
# (0, 0.4) to a tip at (0.5, 0.55). The mesh is a structured mesh that knows nothing of the
# crack.
#
# **PDE.** Linear elasticity, ∇·σ = 0 with σ = 2μ ε(u) + λ tr ε(u) I (E = 100, ν = 0.3); the
# bottom on rollers, the top pulled by a unit traction, the crack faces traction-free.
#
# **Discretisation.** P2 displacement with a shifted-Heaviside enrichment (Belytschko & Black
# 1999; Moës, Dolbow & Belytschko 1999): u = Σ φ_i û_i + Σ_{i enriched} φ_i (H − H(x_i)) ũ_i.
# The user writes the ordinary UFL form; `dolfinx_xfem.xfem.form` integrates it over the
# pieces of the cut cells. The jump closes on the element edge that holds the tip.
#
# Run: `python demos/demo_xfem_plate.py` (or `mpiexec -n 2 python demos/demo_xfem_plate.py`).
# It writes `results/plate/plate_opened.png` and `results/plate/crack_path.png`.

# +
from dolfinx_xfem import xfem
from dolfinx_xfem.xfem import (
    Crack,
    Enrichment,
    SplitVTXWriter,
    compute_cut,
    create_enriched_functionspace,
    plot_crack_paths,
)
from dolfinx_xfem.xfem import form as xfem_form

import pathlib

import basix.ufl
import dolfinx
import numpy as np
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

out = pathlib.Path("results/plate")
if MPI.COMM_WORLD.rank == 0:
    out.mkdir(parents=True, exist_ok=True)
mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 32, 32)
# -

# ## The crack and the enriched space
# A crack is a polyline; its first point lies outside the plate, so that end is a mouth. The
# cut analysis finds the cut cells and their sub-triangles; the enrichment decides which
# nodes carry a jump and fixes the enriched unknowns of all other nodes to zero.

# +
crack = Crack([[-0.1, 0.37], [0.5, 0.55]], name="edge crack")
cut = compute_cut(mesh, crack)
space = create_enriched_functionspace(mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
enrichment = Enrichment(space, cut)
W = space.function_space
# -

# ## The forms: plain UFL on the standard field
# `space.split` gives the standard fields (here u) and their enriched copies; the bulk form
# uses only u, and on each piece of a cut cell u stands for the total field of that side.

# +
E, nu = 100.0, 0.3
lmbda, mu = E * nu / ((1 + nu) * (1 - 2 * nu)), E / (2 * (1 + nu))


def sigma(u):
    """Cauchy stress of linear isotropic elasticity."""
    eps = ufl.sym(ufl.grad(u))
    return 2 * mu * eps + lmbda * ufl.tr(eps) * ufl.Identity(2)


(u,), _ = space.split(ufl.TrialFunction(W))
(v,), _ = space.split(ufl.TestFunction(W))
top = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
ds_top = ufl.Measure("ds", domain=mesh,
                     subdomain_data=dolfinx.mesh.meshtags(mesh, 1, top, np.full_like(top, 1)))(1)
traction = fem.Constant(mesh, np.array([0.0, 1.0]))
a = xfem_form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx, enrichment)
L = xfem_form(ufl.dot(traction, v) * ds_top, enrichment)
# -

# ## Boundary conditions and the solve (plain dolfinx + PETSc)

# +
mesh.topology.create_connectivity(1, 2)
bottom = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 0.0))
origin = dolfinx.mesh.locate_entities_boundary(mesh, 0, lambda x: np.isclose(x[0], 0.0)
                                               & np.isclose(x[1], 0.0))
Wu = W.sub(0)
bcs = [fem.dirichletbc(0.0, fem.locate_dofs_topological(Wu.sub(1), 1, bottom), Wu.sub(1)),
       fem.dirichletbc(0.0, fem.locate_dofs_topological(Wu.sub(0), 0, origin), Wu.sub(0)),
       *enrichment.bcs]
A = fem_petsc.assemble_matrix(a, bcs=bcs)
A.assemble()
b = fem_petsc.assemble_vector(L)
fem_petsc.apply_lifting(b, [a], bcs=[bcs])
b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
fem_petsc.set_bc(b, bcs)
solver = PETSc.KSP().create(mesh.comm)
solver.setOperators(A)
solver.setType("preonly")
solver.getPC().setType("lu")
solver.getPC().setFactorSolverType("mumps")
w = fem.Function(W)
solver.solve(b, w.x.petsc_vec)
w.x.scatter_forward()
(uh,), _ = space.split(w)
energy = mesh.comm.allreduce(0.5 * fem.assemble_scalar(fem.form(ufl.dot(traction, uh) * ds_top)))
num_owned = mesh.topology.index_map(2).size_local
num_cut = mesh.comm.allreduce(int(np.sum(cut.split_cells < num_owned)))
if mesh.comm.rank == 0:
    print(f"{num_cut} cut cells, strain energy {energy:.6f}")
# -

# ## Pictures
# `plot_field` draws the total field of each side on the split mesh, displaced by the
# displacement (× 10 here, so that the crack shows open), over the undeformed outline and
# crack; the crack path plot shows the crack as analysed, its tip on an element edge.

# +
xfem.plot_field(enrichment, w, out / "plate_opened.png", field=0, warp=10.0, label="|u|",
                title="plate with an edge crack, displacement × 10", length_unit="-")
plot_crack_paths(cut, out / "crack_path.png", mesh=mesh, title="edge crack, tip on an edge")
if mesh.comm.rank == 0:
    print(f"wrote {out / 'plate_opened.png'} and {out / 'crack_path.png'}")
# -

# ## ParaView
# The same split mesh as a VTX file: open `results/plate/plate_split.bp` in ParaView and use
# "Warp By Vector" on the displacement.

writer = SplitVTXWriter(enrichment, w, {"displacement": 0}, out / "plate_split.bp")
writer.write(0.0)
writer.close()
