"""Modified Newton with a safe fallback: reuse the Jacobian while the residual falls fast.

A Newton step costs a residual, a Jacobian and, with a direct solver, a numeric factorisation;
once Newton has come close, the Jacobian of the step's first iterate serves the later ones
nearly as well, and its factorisation is reused for the price of two triangular solves.
:class:`JacobianReuse` decides in the Jacobian callback of a PETSc SNES (``newtonls``): at the
first iteration of every solve it assembles the Jacobian; at a later iteration it keeps the
last one if the previous iteration reduced the residual norm by at least the factor
``max_contraction`` and the residual is below ``max_residual`` times the solve's first one,
and assembles anew otherwise. The second condition keeps modified Newton to the range where
Newton is near its solution (its frozen-Jacobian rate grows with the distance to it): far
from it, where a cohesive law softens or contact changes, an early reuse can carry the
iterate into the wrong contact state, measured on a gel square with a fresh cohesive crack.
Once an iteration with a kept Jacobian falls short, the rest of the solve is full Newton:
with non-smooth laws (contact, the cohesive envelope) a stale Jacobian can otherwise send the
iterates round a cycle of contact states. An unchanged matrix keeps its PETSc state, so the
preconditioner (MUMPS's LU factors) is not set
up again.

The convergence test is SNES's own, with its tolerances: a solve that converges converges to
the same nonlinear tolerance as full Newton, in more but cheaper iterations.
"""

from __future__ import annotations

import numpy as np

__all__ = ["JacobianReuse"]


class JacobianReuse:
    """When to reuse a SNES's Jacobian (and its factorisation): while Newton contracts fast.

    Args:
        max_contraction: keep the Jacobian at iteration k ≥ 1 if
            ‖F(x_k)‖ ≤ max_contraction ‖F(x_{k−1})‖; 0 gives full Newton.
        max_residual: and if ‖F(x_k)‖ ≤ max_residual ‖F(x_0)‖.

    Attributes:
        assemblies: Jacobians assembled in the last solve.
        reuses: iterations of the last solve that reused the Jacobian.

    :class:`~dolfinx_xfem.xfem.problem.NonlinearProblem` asks :meth:`needs_assembly` in its
    Jacobian callback; :meth:`install` wraps the callback of any other SNES (e.g. that of
    :class:`dolfinx.fem.petsc.NonlinearProblem`).
    """

    def __init__(self, max_contraction: float = 0.1, max_residual: float = 1e-3):
        if not 0.0 <= max_contraction < 1.0:
            raise ValueError(f"max_contraction must be in [0, 1), got {max_contraction}")
        if not 0.0 < max_residual <= 1.0:
            raise ValueError(f"max_residual must be in (0, 1], got {max_residual}")
        self.max_contraction = float(max_contraction)
        self.max_residual = float(max_residual)
        self.assemblies = 0
        self.reuses = 0
        self._first_norm = self._previous_norm = np.inf
        self._reused_last = self._full_newton = False

    def needs_assembly(self, snes) -> bool:
        """Called at the Jacobian evaluation of each iteration: whether to assemble anew."""
        iteration = snes.getIterationNumber()
        norm = snes.getFunctionNorm()
        if iteration == 0:  # a new solve: its first Jacobian
            self.assemblies, self.reuses = 1, 0
            self._first_norm = self._previous_norm = norm
            self._reused_last = self._full_newton = False
            return True
        contracted = (norm <= self.max_contraction * self._previous_norm
                      and norm <= self.max_residual * self._first_norm)
        if self._reused_last and not contracted:
            self._full_newton = True  # the kept Jacobian fell short: full Newton from here
        reuse = contracted and not self._full_newton
        self._previous_norm = norm
        self._reused_last = reuse
        if reuse:
            self.reuses += 1
        else:
            self.assemblies += 1
        return not reuse

    def install(self, snes) -> None:
        """Wrap the Jacobian callback that ``snes`` has now, so that it follows this rule."""
        A, P, (assemble, args, kwargs) = snes.getJacobian()
        args, kwargs = tuple(args or ()), dict(kwargs or {})

        def jacobian(snes, x, A, P):
            if self.needs_assembly(snes):
                assemble(snes, x, A, P, *args, **kwargs)

        snes.setJacobian(jacobian, A, P)
