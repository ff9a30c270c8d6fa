"""The compressed layout: SNES solves for the standard unknowns and the live enriched ones only.

* The number of unknowns is exactly the standard dofs plus, per enriched field, its enriched
  nodes times its components, plus the crack field's nodes on the cracks; with spare cells,
  plus every enriched and crack-field dof on their nodes.
* A step solved on the compressed system (with and without spare dofs held at 0) solves the
  full system that plain dolfinx assembles on the whole enriched space, with the enrichment's
  zero conditions as identity rows: its Newton correction there is at the solver's tolerance.

Runs on COMM_WORLD (tests/test_xfem_mpi.py runs it on 2 ranks too).
"""

import dolfinx_xfem as dx
from dolfinx_xfem import xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw
from dolfinx_xfem.xfem.matrices import reserve_cells
from dolfinx_xfem.xfem.parallel import any_rank

import dolfinx
import numpy as np
import pytest
from mpi4py import MPI
from newton_correction import newton_correction

CRACK = [[-0.1, 0.43], [0.55, 0.61]]


def gel_square(n=12):
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, n, n)
    imap = mesh.topology.index_map(2)
    cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
    tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))
    mesh.topology.create_connectivity(1, 2)
    bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    supports = (dx.locate_point_constraints(mesh, (1.0, 0.0), (0, 1))
                + dx.locate_point_constraints(mesh, (0.0, 0.0), (1,)))
    return dx.SwellingProblem(
        mesh, tags, {1: dx.Material(shear_modulus=1.0)}, dx.Environment(), bath, supports,
        crack_model=dx.CrackModel(CohesiveLaw(contact_stiffness=1e4)),
        cracks=[xfem.Crack(CRACK)])


def owned_count(V, nodes) -> int:
    """Global number of the flagged nodes of V times V's block size."""
    imap = V.dofmap.index_map
    comm = V.mesh.comm
    return comm.allreduce(int(np.count_nonzero(nodes[:imap.size_local])),
                          op=MPI.SUM) * V.dofmap.index_map_bs


def test_unknowns_are_standard_plus_enriched_nodes_times_components():
    problem = gel_square()
    space, enrichment = problem.space, problem.enrichment
    standard = sum(space.collapsed(f)[0].dofmap.index_map.size_global
                   * space.collapsed(f)[0].dofmap.index_map_bs for f in (0, 1))
    enriched = [owned_count(space.collapsed(space.enriched_subspace(f))[0], a)
                for f, a in zip(space.enriched, enrichment.active, strict=True)]
    crack = owned_count(space.collapsed(2)[0], enrichment.crack_field_active[0])
    exact = xfem.CompressedLayout(enrichment)
    total = space.function_space.dofmap.index_map.size_global
    print(f"\nfull space {total}, standard {standard}, enriched {enriched}, crack {crack}, "
          f"compressed {exact.size_global}")
    assert min(enriched) > 0 and crack > 0
    assert exact.size_global == standard + sum(enriched) + crack
    # With spare cells: every enriched and crack dof on their nodes, and the active ones.
    spare = reserve_cells(enrichment, 2)
    layout = xfem.CompressedLayout(enrichment, spare)
    expected = standard
    for subspace, active in zip([*map(space.enriched_subspace, space.enriched), 2],
                                [*enrichment.active, *enrichment.crack_field_active],
                                strict=True):
        V = space.collapsed(subspace)[0]
        nodes = active.copy()
        nodes[V.dofmap.list[np.nonzero(spare)[0]].ravel()] = True
        nodes = any_rank(V.dofmap.index_map, nodes)
        expected += owned_count(V, nodes)
    assert layout.size_global == expected > exact.size_global
    assert layout.serves(enrichment) and exact.serves(enrichment)
    assert problem.problem.A.getSize()[0] == problem.problem.layout.size_global


@pytest.mark.parametrize("reserve_layers", [0, 2])
def test_compressed_steps_solve_the_full_system(reserve_layers):
    problem = gel_square()
    if reserve_layers != problem.problem.reserve_layers:
        p = problem.problem
        problem.problem = xfem.NonlinearProblem(
            p.compiled_F, problem.w, problem.enrichment, J=p.compiled_J,
            bcs=p.bcs[:len(p._user_bcs)], petsc_options_prefix="layout0_",
            petsc_options=dx.swelling.default_petsc_options(), reserve_layers=reserve_layers,
            jacobian_reuse=problem.jacobian_reuse)
        problem.snes = problem.problem.solver
        problem.snes.setConvergenceHistory(reset=True)
    layout = problem.problem.layout
    total = problem.W.dofmap.index_map.size_global
    print(f"\nreserve layers {reserve_layers}: {layout.size_global} of {total} unknowns")
    mu0 = problem.initial_chemical_potential
    for k, dt in enumerate((0.05, 0.1, 0.2)):
        problem.boundary_chemical_potential.value = mu0 * (1.0 - 0.3 * (k + 1))
        result = problem.solve_step(dt)
        assert result.accepted, result
        change = problem.mesh.comm.allreduce(
            float(np.max(np.abs(problem.w.x.array - problem.w_n.x.array))), op=MPI.MAX)
        p = problem.problem
        correction = newton_correction(p.F, p.J, problem.w, p.bcs)
        print(f"  step {k}: {result.iterations} its, full-system Newton correction "
              f"{correction:.2e} of a change {change:.2e}")
        # converged to snes_rtol = 1e-10 of the step's residual: the full system's correction
        # is at that relative level of the step's change (a factor 10 for the conditioning)
        assert correction <= 1e-9 * change
        problem.accept()
    # the library's timers are in dolfinx's list (dolfinx.common.list_timings)
    for task in ("compute cut", "enrichment", "create form", "create matrix", "compressed layout",
                 "update problem", "assemble residual", "assemble Jacobian"):
        assert dolfinx.common.timing(f"~XFEM: {task}")[0] >= 1, task
    # the dofs zero by construction (dropped, or held as spare) stayed exactly zero
    assert np.all(problem.w.x.array[np.concatenate(
        [bc.dof_indices()[0] for bc in problem.enrichment.bcs])] == 0.0)
