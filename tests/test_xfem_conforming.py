"""XFEM against a conforming reference: an inclined edge crack in a plate under tension.

XFEM runs on structured meshes that ignore the crack; the reference is plain dolfinx on a gmsh
mesh whose nodes are duplicated along the crack (a slit). Both use P2 elements, plane strain.
The crack goes from the left edge at (0, 0.4) to the tip (0.5, 0.55); the tip lies on the
grid line x = 0.5 of every structured mesh, so XFEM's crack is exactly the slit's. The bottom
is on rollers (u_y = 0, u_x = 0 at the origin), the top pulled by a unit traction.
Both discretisations converge to the same solution at the rate the tip singularity allows;
their difference in crack-mouth opening and strain energy must fall under refinement and be
below 2 % on the finest meshes.
"""

from dolfinx_xfem import xfem
from dolfinx_xfem._dolfinx import collapse
from dolfinx_xfem.xfem import Crack, compute_cut
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.spaces import create_enriched_functionspace

import basix.ufl
import dolfinx
import gmsh
import numpy as np
import pytest
import ufl
from dolfinx import fem
from dolfinx.fem import petsc as fem_petsc
from mpi4py import MPI
from petsc4py import PETSc

MOUTH, TIP = np.array([0.0, 0.4]), np.array([0.5, 0.55])
E, NU = 1.0, 0.3
LMBDA, MU = E * NU / ((1 + NU) * (1 - 2 * NU)), E / (2 * (1 + NU))
LEVELS = (8, 16, 32)


def sigma(u):
    eps = ufl.sym(ufl.grad(u))
    return 2 * MU * eps + LMBDA * ufl.tr(eps) * ufl.Identity(2)


def slit_mesh(n: int):
    """gmsh mesh of the unit square with the crack as a line, nodes duplicated along it."""
    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.model.add("slit")
        occ = gmsh.model.occ
        rect = occ.addRectangle(0, 0, 0, 1, 1)
        line = occ.addLine(occ.addPoint(*MOUTH, 0), occ.addPoint(*TIP, 0))
        occ.fragment([(2, rect)], [(1, line)])
        occ.synchronize()
        gmsh.option.setNumber("Mesh.MeshSizeMax", 1.0 / n)
        gmsh.option.setNumber("Mesh.MeshSizeMin", 1.0 / n)
        gmsh.model.mesh.generate(2)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        order = np.argsort(tags)
        tags, x = tags[order], coords.reshape(-1, 3)[order]
        _, _, element_nodes = gmsh.model.mesh.getElements(2)
        cells = np.searchsorted(tags, element_nodes[0].reshape(-1, 3).astype(np.int64))
    finally:
        gmsh.finalize()
    t = (TIP - MOUTH) / np.linalg.norm(TIP - MOUTH)
    n_ = np.array([-t[1], t[0]])
    s, d = (x[:, :2] - MOUTH) @ t, (x[:, :2] - MOUTH) @ n_
    on_crack = (np.abs(d) < 1e-10) & (s > -1e-10) & (s < np.linalg.norm(TIP - MOUTH) - 1e-10)
    plus = ((x[cells].mean(axis=1)[:, :2] - MOUTH) @ n_) > 0
    copy = np.full(len(x), -1)
    copy[on_crack] = len(x) + np.arange(on_crack.sum())
    x = np.vstack([x, x[on_crack]])
    cells = np.where(plus[:, None] & on_crack[cells], copy[cells], cells)
    domain = ufl.Mesh(basix.ufl.element("Lagrange", "triangle", 1, shape=(2,)))
    return dolfinx.mesh.create_mesh(MPI.COMM_SELF, cells.astype(np.int64), domain, x[:, :2])


def boundary_conditions(mesh, V):
    bottom = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 0.0))
    origin = dolfinx.mesh.locate_entities_boundary(
        mesh, 0, lambda x: np.isclose(x[0], 0.0) & np.isclose(x[1], 0.0))
    top = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    mesh.topology.create_connectivity(1, 2)
    bcs = [fem.dirichletbc(0.0, fem.locate_dofs_topological(V.sub(1), 1, bottom), V.sub(1)),
           fem.dirichletbc(0.0, fem.locate_dofs_topological(V.sub(0), 0, origin), V.sub(0))]
    tags = dolfinx.mesh.meshtags(mesh, 1, top, np.full_like(top, 1))
    return bcs, ufl.Measure("ds", domain=mesh, subdomain_data=tags, subdomain_id=1)


def solve(a, L, bcs, space):
    A = fem_petsc.assemble_matrix(a, bcs=bcs)
    A.assemble()
    b = fem_petsc.assemble_vector(L)
    fem_petsc.apply_lifting(b, [a], bcs=[bcs])
    b.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
    fem_petsc.set_bc(b, bcs)
    ksp = PETSc.KSP().create(space.mesh.comm)
    ksp.setOperators(A)
    ksp.setType("preonly")
    ksp.getPC().setType("lu")
    ksp.getPC().setFactorSolverType("mumps")
    w = fem.Function(space)
    ksp.solve(b, w.x.petsc_vec)
    w.x.scatter_forward()
    ksp.destroy(), A.destroy(), b.destroy()
    return w


class PlateProblem:
    """The XFEM plate: P2 enriched displacement, bulk and load forms, all conditions.

    The forms are compiled once; :meth:`update` moves the plate to another crack.
    """

    def __init__(self, mesh, crack, space=None):
        self.mesh = mesh
        self.space = space or create_enriched_functionspace(
            mesh, [basix.ufl.element("P", "triangle", 2, shape=(2,))])
        W = self.space.function_space
        (u,), _ = self.space.split(ufl.TrialFunction(W))
        (v,), _ = self.space.split(ufl.TestFunction(W))
        self._bcs, self.ds_top = boundary_conditions(mesh, W.sub(0))
        self.traction = fem.Constant(mesh, np.array([0.0, 1.0]))
        self.compiled_a = xfem.compile_form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx, self.space)
        self.compiled_L = xfem.compile_form(ufl.dot(self.traction, v) * self.ds_top, self.space)
        self.update(crack)

    def update(self, crack):
        """Forms and conditions for a new crack: no compilation."""
        self.enrichment = Enrichment(self.space, compute_cut(self.mesh, crack))
        self.a = xfem.create_form(self.compiled_a, self.enrichment)
        self.L = xfem.create_form(self.compiled_L, self.enrichment)
        self.bcs = self._bcs + self.enrichment.bcs

    def solve(self):
        return solve(self.a, self.L, self.bcs, self.space.function_space)

    def energy(self, w):
        """½ ∫ t·u over the loaded top (rank-local)."""
        (uh,), _ = self.space.split(w)
        return 0.5 * fem.assemble_scalar(fem.form(ufl.dot(self.traction, uh) * self.ds_top))


def edge_crack():
    direction = (TIP - MOUTH) / np.linalg.norm(TIP - MOUTH)
    return Crack([MOUTH - 0.1 * direction, TIP])


def xfem_solution(n: int):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, n, n)
    plate = PlateProblem(mesh, edge_crack())
    assert np.allclose(plate.enrichment.cut.cracks[0].points[-1], TIP, atol=1e-12)  # on an edge
    W = plate.space.function_space
    w = plate.solve()
    energy = plate.energy(w)
    jump_space, jump_map = collapse(W.sub(1))
    jump = fem.Function(jump_space)
    jump.x.array[:] = w.x.array[jump_map]
    opening = _eval(mesh, jump, MOUTH)
    return energy, opening


def slit_solution(n: int):
    mesh = slit_mesh(n)
    V = fem.functionspace(mesh, ("P", 2, (2,)))
    u, v = ufl.TrialFunction(V), ufl.TestFunction(V)
    bcs, ds_top = boundary_conditions(mesh, V)
    traction = fem.Constant(mesh, np.array([0.0, 1.0]))
    uh = solve(fem.form(ufl.inner(sigma(u), ufl.grad(v)) * ufl.dx),
               fem.form(ufl.dot(traction, v) * ds_top), bcs, V)
    energy = 0.5 * fem.assemble_scalar(fem.form(ufl.dot(traction, uh) * ds_top))
    # The mouth has a node on each face of the slit: the one in cells on the normal's side is +.
    t = (TIP - MOUTH) / np.linalg.norm(TIP - MOUTH)
    normal = np.array([-t[1], t[0]])
    x = V.tabulate_dof_coordinates()[:, :2]
    mouth_nodes = np.nonzero(np.linalg.norm(x - MOUTH, axis=1) < 1e-12)[0]
    assert len(mouth_nodes) == 2
    dofmap = V.dofmap.list
    centroids = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2].mean(axis=1)
    side = {}
    for node in mouth_nodes:
        cell = np.nonzero(np.any(dofmap == node, axis=1))[0][0]
        side[((centroids[cell] - MOUTH) @ normal) > 0] = uh.x.array.reshape(-1, 2)[node]
    return energy, side[True] - side[False]


def _eval(mesh, f, point):
    p = np.zeros((1, 3))
    p[0, :2] = point
    tree = dolfinx.geometry.bb_tree(mesh, 2)
    cells = dolfinx.geometry.compute_colliding_cells(
        mesh, dolfinx.geometry.compute_collisions_points(tree, p), p).links(0)
    return f.eval(p, cells[:1])


@pytest.fixture(scope="module")
def results():
    return {n: (xfem_solution(n), slit_solution(n)) for n in LEVELS}


def test_xfem_matches_the_slit_mesh_and_the_difference_falls(results):
    energy_diff, opening_diff = [], []
    for n, ((e_x, o_x), (e_s, o_s)) in results.items():
        energy_diff.append(abs(e_x - e_s) / e_s)
        opening_diff.append(np.linalg.norm(o_x - o_s) / np.linalg.norm(o_s))
        print(f"n = {n}: energy XFEM {e_x:.6f} slit {e_s:.6f} (rel. diff {energy_diff[-1]:.2e}); "
              f"CMOD XFEM {np.linalg.norm(o_x):.6f} slit {np.linalg.norm(o_s):.6f} "
              f"(rel. diff {opening_diff[-1]:.2e})")
    rates = {name: np.log2(np.array(d[:-1]) / np.array(d[1:]))
             for name, d in (("energy", energy_diff), ("CMOD", opening_diff))}
    print(f"observed rates of the difference: {rates}")
    assert energy_diff[-1] < 0.02 and opening_diff[-1] < 0.02
    assert all(b < a for a, b in zip(energy_diff[:-1], energy_diff[1:], strict=True))
    assert all(b < a for a, b in zip(opening_diff[:-1], opening_diff[1:], strict=True))
