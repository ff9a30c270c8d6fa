"""A nonlinear problem on an enriched space whose cracks can change: SNES on the live unknowns.

SNES sees only the unknowns of a :class:`~dolfinx_xfem.xfem.layout.CompressedLayout`: the
standard fields, and the enriched copies and crack fields on the nodes of the cells around the
cracks (two layers by default). A crack state whose XFEM cells stay within them reuses the
layout and the matrix: no new matrix, and a direct solver keeps its analysis of the pattern.
The dofs that are zero by construction have no rows and are never lifted; the spare ones of
the layout that a crack state does not use are held at 0 by rows of the matrix.

:class:`NonlinearProblem` is what :class:`dolfinx.fem.petsc.NonlinearProblem` is for a plain
space, for compiled XFEM forms: it owns the residual and Jacobian Forms of the current crack
state, a Jacobian matrix without the structural zeros of enriched and crack fields
(:func:`~dolfinx_xfem.xfem.matrices.create_matrix`), the Dirichlet conditions (the user's and
the enrichment's), and a SNES solver, optionally with modified Newton
(:class:`~dolfinx_xfem.xfem.newton.JacobianReuse`). :meth:`NonlinearProblem.update` moves it
to a new crack state without any compilation and keeps the unknowns: enriched dofs that
become active start at 0 (so the field is unchanged), crack-field dofs that become active take
values the caller gives.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.forms import CompiledForm, compile_form, create_form
from dolfinx_xfem.xfem.layout import CompressedLayout
from dolfinx_xfem.xfem.matrices import covers, create_matrix, reserve_cells
from dolfinx_xfem.xfem.newton import JacobianReuse
from dolfinx_xfem.xfem.parallel import collective_errors

from collections.abc import Callable, Sequence

import numpy as np
import ufl
from mpi4py import MPI
from petsc4py import PETSc

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from dolfinx.fem import petsc as fem_petsc  # noqa: E402

__all__ = ["NonlinearProblem"]


class NonlinearProblem:
    """Newton (SNES) for F(u) = 0 with compiled XFEM forms, on one crack state at a time.

    Args:
        F: the compiled residual (:func:`~dolfinx_xfem.xfem.forms.compile_form`).
        u: the unknown, a Function of the enriched space.
        enrichment: the current crack state.
        J: the compiled Jacobian; by default the derivative of F, compiled here.
        bcs: Dirichlet conditions of this crack state (the enrichment's are added).
        petsc_options_prefix: PETSc prefix of the solver, its matrix and vectors.
        petsc_options: SNES/KSP/PC options, set under the prefix.
        reserve_layers: layers of cells around the XFEM cells that the unknowns and the
            matrix are made for, so that they serve later crack states in them (0: the active
            dofs and the XFEM cells only).
        jacobian_reuse: modified Newton's rule (default: full Newton).

    Attributes:
        bcs: the crack state's Dirichlet conditions, the user's and the enrichment's.
        layout: the unknowns SNES solves for; ``x``, ``b`` and ``A`` are numbered by it.
        layout_cells: the marker of the local cells (owned and ghost) that the layout and the
            matrix were made for: the XFEM cells of the crack state that needed a new layout
            and ``reserve_layers`` layers around them. Later crack states inside them keep
            it, so it depends on the sequence of crack states, not on the current one alone;
            :meth:`use_layout` restores it (a restart).

    Timed as ``~XFEM: assemble residual`` and ``~XFEM: assemble Jacobian`` (the SNES
    callbacks), ``~XFEM: update problem`` (:meth:`update`), and, inside, the cut-cell
    machinery's own timers (``~XFEM: create form``, ``~XFEM: create matrix``, ``~XFEM:
    compressed layout``); :func:`dolfinx.common.list_timings` lists them.
    """

    def __init__(self, F: CompiledForm, u: fem.Function, enrichment: Enrichment, *,
                 J: CompiledForm | None = None, bcs: Sequence[fem.DirichletBC] = (),
                 petsc_options_prefix: str, petsc_options: dict | None = None,
                 reserve_layers: int = 2, jacobian_reuse: JacobianReuse | None = None):
        if not petsc_options_prefix:
            raise ValueError("NonlinearProblem needs a non-empty petsc_options_prefix")
        if u.function_space is not F.space.function_space:
            raise ValueError("NonlinearProblem: u must be a Function of the compiled forms' "
                             "enriched space")
        self.u = u
        self.compiled_F = F
        self.compiled_J = J if J is not None else compile_form(
            ufl.derivative(F.ufl_form, u), F.space, histories=F.histories)
        V = u.function_space
        self._b_full = fem_petsc.create_vector(V)
        self.solver = PETSc.SNES().create(V.mesh.comm)
        self.solver.setOptionsPrefix(petsc_options_prefix)
        self._prefix = petsc_options_prefix
        self.reserve_layers = reserve_layers
        self.jacobian_reuse = jacobian_reuse
        self.A = self.x = self.b = self.layout = None
        if jacobian_reuse is not None:
            jacobian_reuse.attach(self.solver)
        self.update(enrichment, bcs)
        options = PETSc.Options()
        options.prefixPush(petsc_options_prefix)
        for key, value in (petsc_options or {}).items():
            options[key] = value
        self.solver.setFromOptions()
        for key in petsc_options or {}:
            del options[key]
        options.prefixPop()

    def update(self, enrichment: Enrichment, bcs: Sequence[fem.DirichletBC] = (),
               crack_field_values: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        """Move to a new crack state: new Forms and BCs, a new matrix if needed; u is kept.

        Args:
            enrichment: the new crack state (its histories must have been updated to it).
            bcs: the Dirichlet conditions of the new state (the enrichment's are added).
            crack_field_values: given the dofs of crack fields that the new state frees (they
                were held at 0), returns their values; by default they stay 0.

        Timed as ``~XFEM: update problem``.
        """
        with dolfinx.common.Timer("~XFEM: update problem"):
            self._update(enrichment, bcs, crack_field_values)

    def _update(self, enrichment, bcs, crack_field_values) -> None:
        old = getattr(self, "enrichment", None)
        self.enrichment = enrichment
        self.F = create_form(self.compiled_F, enrichment)
        self.J = create_form(self.compiled_J, enrichment)
        self.bcs = list(bcs) + list(enrichment.bcs)
        self._user_bcs = list(bcs)
        # Enriched dofs that are no longer enriched go to 0, newly enriched ones are 0 already.
        for bc in enrichment.bcs:
            bc.set(self.u.x.array)
        if crack_field_values is not None and old is not None:
            freed = np.setdiff1d(_held_dofs(old, old.space.crack_fields),
                                 _held_dofs(enrichment, enrichment.space.crack_fields))
            if freed.size:
                self.u.x.array[freed] = crack_field_values(freed)
        self.u.x.scatter_forward()
        # Unknowns and matrix are made for the cells around the cracks too; while the cracks
        # stay within them they serve unchanged, and a direct solver keeps its analysis.
        if self.layout is None or not (covers(self._full_cells, enrichment)
                                       and self.layout.serves(enrichment)):
            self._new_layout(enrichment)
        self._assembly_bcs = self._user_bcs + self.layout.held_bcs(enrichment)

    @property
    def layout_cells(self) -> np.ndarray:
        """The cells the layout and the matrix were made for (see the class's attributes)."""
        return self._full_cells

    def use_layout(self, cells: np.ndarray) -> None:
        """Solve the current crack state on the layout and matrix made for ``cells``.

        The layout (the unknowns, their numbering, the matrix's pattern) decides the direct
        solver's ordering and so its round-off: a run resumed from a checkpoint repeats the
        one that wrote it to the last bit only on its layout (:attr:`layout_cells`), which a
        problem moved to the checkpoint's cracks does not have when the writer kept a layout
        made for earlier cracks.

        Args:
            cells: a marker over the local cells (owned and ghost), the :attr:`layout_cells`
                of the problem to repeat; it must cover the current XFEM cells.

        Raises:
            ValueError: if the cells do not cover the current crack state.
        """
        cells = np.asarray(cells, dtype=bool)
        comm = self.u.function_space.mesh.comm
        with collective_errors(comm):
            if cells.shape != self._full_cells.shape:
                raise ValueError(f"use_layout: a marker of {cells.shape} cells, the mesh has "
                                 f"{self._full_cells.shape} local cells")
        if not covers(cells, self.enrichment):
            raise ValueError("use_layout: the cells do not cover the current XFEM cells")
        if comm.allreduce(bool(np.array_equal(cells, self._full_cells)), op=MPI.LAND):
            return
        # Every active dof is on a node of an XFEM cell, so the new layout serves this state.
        self._new_layout(self.enrichment, cells)
        self._assembly_bcs = self._user_bcs + self.layout.held_bcs(self.enrichment)

    def _new_layout(self, enrichment: Enrichment, cells: np.ndarray | None = None) -> None:
        """New unknowns, vectors and matrix for ``cells``, by default those around the cracks."""
        resized = self.layout is not None
        for obj in (self.A, self.x, self.b):
            if obj is not None:
                obj.destroy()
        self._full_cells = (reserve_cells(enrichment, self.reserve_layers) if cells is None
                            else cells)
        self.layout = CompressedLayout(enrichment,
                                       self._full_cells if self.reserve_layers > 0 else None)
        self.A = create_matrix(enrichment, self._full_cells, self.layout)
        self.A.setOptionsPrefix(f"{self._prefix}A_")
        self.x, self.b = self.layout.create_vector(), self.layout.create_vector()
        self.x.setOptionsPrefix(f"{self._prefix}x_")
        self.b.setOptionsPrefix(f"{self._prefix}b_")
        if resized:  # SNES and its KSP drop their work vectors and factors of the old size
            self.solver.reset()
        self.solver.setFunction(self._residual, self.b)
        self.solver.setJacobian(self._jacobian, self.A)

    def _to_full(self, x: PETSc.Vec) -> None:
        """Set ``u`` from the compressed unknowns (its other dofs are 0 or held)."""
        self.u.x.array[self.layout.owned_dofs] = x.array_r
        self.u.x.scatter_forward()

    def _residual(self, snes, x, b):
        with dolfinx.common.Timer("~XFEM: assemble residual"):
            self._to_full(x)
            b_full, u = self._b_full, self.u.x.petsc_vec
            with b_full.localForm() as local:
                local.set(0.0)
            fem_petsc.assemble_vector(b_full, self.F)
            # Only the user's conditions are lifted: the enrichment's are zero by construction.
            fem_petsc.apply_lifting(b_full, [self.J], bcs=[self._user_bcs], x0=[u], alpha=-1.0)
            b_full.ghostUpdate(addv=PETSc.InsertMode.ADD, mode=PETSc.ScatterMode.REVERSE)
            fem_petsc.set_bc(b_full, self._assembly_bcs, x0=u, alpha=-1.0)
            b.array[:] = b_full.array_r[self.layout.owned_dofs]

    def _jacobian(self, snes, x, A, P):
        if self.jacobian_reuse is not None and not self.jacobian_reuse.assemble_next:
            return
        with dolfinx.common.Timer("~XFEM: assemble Jacobian"):
            self._to_full(x)  # u may not hold x: JacobianReuse may have undone an iterate
            A.zeroEntries()
            fem_petsc.assemble_matrix(A, self.J, bcs=self._assembly_bcs, diag=1.0)
            A.assemble()

    def solve(self) -> fem.Function:
        """Run Newton from the current ``u``; ``u`` holds the result (check the SNES reason)."""
        self.x.array[:] = self.u.x.array[self.layout.owned_dofs]
        self.solver.solve(None, self.x)
        self._to_full(self.x)
        return self.u

    def __del__(self):
        for obj in (getattr(self, name, None) for name in ("solver", "A", "b", "x", "_b_full")):
            if obj is not None:
                obj.destroy()


def _held_dofs(enrichment: Enrichment, fields: Sequence[int]) -> np.ndarray:
    """Local dofs of the given sub-spaces that the enrichment holds at zero."""
    space = enrichment.space
    held = [bc.dof_indices()[0] for bc in enrichment.bcs]
    dofs = np.concatenate(held) if held else np.zeros(0, dtype=np.int32)
    field_dofs = [space.collapsed(f)[1] for f in fields]
    if not field_dofs:
        return np.zeros(0, dtype=np.int32)
    return np.intersect1d(dofs, np.concatenate(field_dofs))
