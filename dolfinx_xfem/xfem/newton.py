"""Modified Newton with a safe fallback: reuse the Jacobian while the residual falls fast.

A Newton step costs a residual, a Jacobian and, with a direct solver, a numeric factorisation;
once Newton has come close, the Jacobian of the step's first iterate serves the later ones
nearly as well, and its factorisation is reused for the price of two triangular solves.
:class:`JacobianReuse` decides at the start of each iteration of a PETSc SNES (``newtonls``,
through its update callback) and the Jacobian callback follows: at the first iteration of
every solve it assembles the Jacobian; at a later iteration it keeps the last one if the
previous iteration reduced the residual norm by at least the factor ``max_contraction`` and
that rate, kept up, passes SNES's residual test before its last iteration (``snes_max_it``),
and assembles anew otherwise. The fallback is safe:

* an iteration with a kept Jacobian that falls short of the contraction is undone: the
  solve goes on with a Newton iteration (a new Jacobian) from the iterate before it, and
  reuse starts again only after an iteration that contracted. So the iterates are those of
  full Newton, but for the kept-Jacobian iterations that did contract. Far from the
  solution, where a cohesive law softens or contact changes, a stale Jacobian's iterate can
  lie in another contact state; kept, it can send Newton round a cycle of contact states
  (seen on a gel square and on the coarse bead with a fresh cohesive crack,
  ``tests/test_modified_newton.py``, ``tests/test_bead_pictures.py``).

An unchanged matrix keeps its PETSc state, so the preconditioner (MUMPS's LU factors) is not
set up again.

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

    Attributes:
        assemblies: Jacobians assembled in the last solve.
        reuses: iterations of the last solve that reused the Jacobian.
        undone: iterations of the last solve undone because a kept Jacobian fell short (each
            costs a residual and a pair of triangular solves).
        assemble_next: whether the coming Jacobian evaluation assembles (set at the start of
            each iteration).

    :class:`~dolfinx_xfem.xfem.problem.NonlinearProblem` attaches it (:meth:`attach`) and reads
    :attr:`assemble_next` in its Jacobian callback; :meth:`install` does both for any other
    SNES (e.g. that of :class:`dolfinx.fem.petsc.NonlinearProblem`).
    """

    def __init__(self, max_contraction: float = 0.1):
        if not 0.0 <= max_contraction < 1.0:
            raise ValueError(f"max_contraction must be in [0, 1), got {max_contraction}")
        self.max_contraction = float(max_contraction)
        self.assemblies = 0
        self.reuses = 0
        self.undone = 0
        self._previous_norm = np.inf
        self._reused_last = False
        self._saved = None
        self.assemble_next = True

    def attach(self, snes) -> None:
        """Let this rule see each iteration of ``snes`` (its update callback) before the Jacobian.

        The Jacobian callback then assembles only if :attr:`assemble_next`.
        """
        snes.setUpdate(self._decide)

    def _decide(self, snes, iteration: int) -> None:
        """At the start of an iteration: assemble or keep the Jacobian; undo a bad kept step.

        If the last iteration, made with a kept Jacobian, fell short of the contraction, its
        iterate is undone: the SNES's solution and residual go back to the iterate before it,
        from which a Newton iteration goes on.
        """
        norm = snes.getFunctionNorm()
        if iteration == 0:  # a new solve: its first Jacobian
            self.assemblies, self.reuses, self.undone = 1, 0, 0
            self._first_norm = norm
            self._previous_norm = norm
            self._reused_last = False
            self.assemble_next = True
            return
        x, f = snes.getSolution(), snes.getFunction()[0]
        if self._reused_last and norm > self.max_contraction * self._previous_norm:
            self._saved[0].copy(x)
            self._saved[1].copy(f)
            snes.setFunctionNorm(self._previous_norm)
            norm = self._previous_norm
            self.undone += 1
        reuse = (norm <= self.max_contraction * self._previous_norm
                 and self._converges_in_time(snes, iteration, norm))
        self._previous_norm = norm
        self._reused_last = reuse
        if reuse:
            self.reuses += 1
            self._remember(x, f)
        else:
            self.assemblies += 1
        self.assemble_next = not reuse

    def _converges_in_time(self, snes, iteration: int, norm: float) -> bool:
        """Whether the last rate, kept up, meets SNES's residual test before its last iteration."""
        rtol, atol, _, max_it = snes.getTolerances()
        target = max(atol, rtol * self._first_norm)
        rate = norm / self._previous_norm
        if norm <= target or rate <= 0.0:
            return True
        needed = np.log(target / norm) / np.log(rate)
        return bool(iteration + needed < max_it - 1)

    def _remember(self, x, f) -> None:
        """Keep copies of the iterate and its residual, to undo a step that falls short."""
        if self._saved is None or self._saved[0].getSize() != x.getSize():
            self._saved = (x.duplicate(), f.duplicate())
        x.copy(self._saved[0])
        f.copy(self._saved[1])

    def install(self, snes) -> None:
        """Wrap the Jacobian callback that ``snes`` has now, so that it follows this rule."""
        A, P, (assemble, args, kwargs) = snes.getJacobian()
        args, kwargs = tuple(args or ()), dict(kwargs or {})

        def jacobian(snes, x, A, P):
            if self.assemble_next:
                assemble(snes, x, A, P, *args, **kwargs)

        snes.setJacobian(jacobian, A, P)
        self.attach(snes)
