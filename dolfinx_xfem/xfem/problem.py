"""A nonlinear problem on an enriched space whose cracks can change: SNES with its own matrix.

The matrix keeps the couplings of the cells around the cracks too (two layers by default), so
that a crack state whose XFEM cells stay within them reuses it: no new matrix, and a direct
solver keeps its analysis of the pattern.

:class:`NonlinearProblem` is what :class:`dolfinx.fem.petsc.NonlinearProblem` is for a plain
space, for compiled XFEM forms: it owns the residual and Jacobian Forms of the current crack
state, a Jacobian matrix without the structural zeros of enriched and crack fields
(:func:`~dolfinx_xfem.xfem.matrices.create_matrix`), the Dirichlet conditions (the user's and
the enrichment's), and a SNES solver. :meth:`NonlinearProblem.update` moves it to a new crack
state without any compilation and keeps the unknowns: enriched dofs that become active start
at 0 (so the field is unchanged), crack-field dofs that become active take values the caller
gives.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.forms import CompiledForm, compile_form, create_form
from dolfinx_xfem.xfem.matrices import covers, create_matrix, reserve_cells

from collections.abc import Callable, Sequence

import numpy as np
import ufl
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
        reserve_layers: layers of cells around the XFEM cells that the matrix keeps couplings
            for, so that it serves later crack states in them (0: the XFEM cells only).
    """

    def __init__(self, F: CompiledForm, u: fem.Function, enrichment: Enrichment, *,
                 J: CompiledForm | None = None, bcs: Sequence[fem.DirichletBC] = (),
                 petsc_options_prefix: str, petsc_options: dict | None = None,
                 reserve_layers: int = 2):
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
        self.b = fem_petsc.create_vector(V)
        self.x = fem_petsc.create_vector(V)
        self.b.setOptionsPrefix(f"{petsc_options_prefix}b_")
        self.x.setOptionsPrefix(f"{petsc_options_prefix}x_")
        self.solver = PETSc.SNES().create(V.mesh.comm)
        self.solver.setOptionsPrefix(petsc_options_prefix)
        self._prefix = petsc_options_prefix
        self.reserve_layers = reserve_layers
        self.A = None
        self.update(enrichment, bcs)
        self.solver.setFunction(self._residual, self.b)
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
        # Enriched dofs that are no longer enriched go to 0, newly enriched ones are 0 already.
        for bc in enrichment.bcs:
            bc.set(self.u.x.array)
        if crack_field_values is not None and old is not None:
            freed = np.setdiff1d(_held_dofs(old, old.space.crack_fields),
                                 _held_dofs(enrichment, enrichment.space.crack_fields))
            if freed.size:
                self.u.x.array[freed] = crack_field_values(freed)
        self.u.x.scatter_forward()
        # The matrix is made for the cells around the cracks too; while the cracks stay within
        # them it serves unchanged, and a direct solver keeps its analysis of the pattern.
        if self.A is not None and covers(self._full_cells, enrichment):
            return
        if self.A is not None:
            self.A.destroy()
        self._full_cells = reserve_cells(enrichment, self.reserve_layers)
        self.A = create_matrix(enrichment, self._full_cells)
        self.A.setOptionsPrefix(f"{self._prefix}A_")
        self.solver.setJacobian(self._jacobian, self.A)

    def _residual(self, snes, x, b):
        fem_petsc.assemble_residual(snes, x, b, self.u, self.F, self.J, self.bcs)

    def _jacobian(self, snes, x, A, P):
        fem_petsc.assemble_jacobian(snes, x, A, P, self.u, self.J, None, self.bcs)

    def solve(self) -> fem.Function:
        """Run Newton from the current ``u``; ``u`` holds the result (check the SNES reason)."""
        fem_petsc.assign(self.u, self.x)
        self.solver.solve(None, self.x)
        self.x.ghostUpdate(addv=PETSc.InsertMode.INSERT, mode=PETSc.ScatterMode.FORWARD)
        fem_petsc.assign(self.x, self.u)
        return self.u

    def __del__(self):
        for obj in (getattr(self, name, None) for name in ("solver", "A", "b", "x")):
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
