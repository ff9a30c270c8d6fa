r"""UFL expressions evaluated at the crack's Gauss points or on the pieces of cut cells.

dolfinx's ``Expression`` sees only the standard part of an enriched field, and only at fixed
reference points of whole cells. :class:`QuadratureEvaluator` goes through the same wrapper
kernels as the forms instead, so that the values are those of each side's total field, exactly
where the forms integrate:

* ``where="crack"``: at the Gauss points of every owned crack segment (the points of a crack
  measure of the same degree, and of an :class:`~dolfinx_xfem.xfem.history.InterfaceHistory`);
  the expression is written as in crack integrals, with restrictions (``jump(u)``, ``u('+')``);
* ``where="pieces"``: at the quadrature points of every piece of every owned XFEM cell.

It assembles the vector of the form

.. math:: \sum_{p, j, c} \int e_c\, s_{pj}\, q_{pjc}

with q a DG0 test function holding one value per (piece, point, component), and selectors
s_pj: polynomials on the piece that are 1 at its point j and 0 at the others (given to the
wrapper kernel directly, the same on every piece). The quadrature rule picks the value at
point j, times its weight and the piece's Jacobian, which are divided out.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.forms import MAX_PIECES, compile_form, crack_measure, create_form
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace

import math

import basix
import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["QuadratureEvaluator"]


def _selector_space(mesh, cell: basix.CellType, points: np.ndarray, facet: bool):
    """A DG space and the nodal values of its selectors (one per point, 1 there, 0 elsewhere).

    On a segment (``facet``), the selector lives on facet 0 of the piece (parametrised from its
    vertex 1 to vertex 2) and is the Lagrange polynomial through the Gauss points. On a piece,
    it is the least-norm polynomial of the lowest degree that can take any values at the
    points.
    """
    n = len(points)
    if facet:
        degree = n - 1
        V = fem.functionspace(mesh, ("DG", degree))
        nodes = V.element.basix_element.points if degree > 0 else np.array([[0.5, 0.5]])
        on_facet = np.abs(nodes[:, 0] + nodes[:, 1] - 1.0) < 1e-12
        values = np.zeros((n, len(nodes)))
        for a in np.nonzero(on_facet)[0]:
            s = nodes[a, 1]
            for j in range(n):
                others = np.delete(points[:, 0], j)
                values[j, a] = np.prod((s - others) / (points[j, 0] - others))
        return V, values
    for degree in range(0, 8):
        element = basix.create_element(basix.ElementFamily.P, cell, degree,
                                       basix.LagrangeVariant.gll_warped, discontinuous=True)
        tabulated = element.tabulate(0, points)[0, :, :, 0]  # (points, dofs)
        if tabulated.shape[1] >= n and np.linalg.matrix_rank(tabulated) == n:
            V = fem.functionspace(mesh, ("DG", degree))
            return V, np.linalg.pinv(tabulated).T  # row j: the nodal values of selector j
    raise ValueError(f"no polynomial space separates {n} quadrature points")


class QuadratureEvaluator:
    """A UFL expression at the crack's Gauss points or on the pieces of cut cells, compiled once.

    Args:
        expression: a UFL expression of the enriched space's fields (any shape); for
            ``where="crack"`` written with restrictions, as in crack integrals.
        space: the enriched space.
        where: "crack" or "pieces".
        quadrature_degree: the degree of the points (that of the forms it is compared with).
        histories: crack histories the expression reads (``where="crack"``).
    """

    def __init__(self, expression, space: EnrichedFunctionSpace, *, where: str,
                 quadrature_degree: int, histories=()):
        if where not in ("crack", "pieces"):
            raise ValueError(f"QuadratureEvaluator: where must be 'crack' or 'pieces', got "
                             f"{where!r}")
        mesh = space.function_space.mesh
        self.where, self.space = where, space
        self.value_shape = tuple(expression.ufl_shape)
        components = math.prod(self.value_shape)
        cell = basix.CellType.interval if where == "crack" else basix.CellType.triangle
        self.points, self.weights = basix.make_quadrature(cell, quadrature_degree)
        n = len(self.weights)
        self.num_pieces = 1 if where == "crack" else MAX_PIECES
        V, selector_values = _selector_space(mesh, cell, self.points, where == "crack")
        self._selectors = [fem.Function(V, name=f"selector_{p}_{j}")
                           for p in range(self.num_pieces) for j in range(n)]
        fixed = {}
        for p in range(self.num_pieces):
            for j in range(n):
                table = np.zeros((MAX_PIECES, V.element.space_dimension))
                if where == "crack":
                    table[:] = selector_values[j]  # the same on both faces
                else:
                    table[p] = selector_values[j]  # on piece p only
                fixed[self._selectors[p * n + j]] = table
        size = self.num_pieces * n * components
        self._test_space = fem.functionspace(mesh, ("DG", 0, (size,)))
        q = ufl.TestFunction(self._test_space)
        flat = ([expression[idx] for idx in np.ndindex(*self.value_shape)]
                if self.value_shape else [expression])
        if where == "crack":
            measure = crack_measure(mesh, metadata={"quadrature_degree": quadrature_degree})
        else:
            measure = ufl.dx(domain=mesh, metadata={"quadrature_degree": quadrature_degree})
        if where == "crack":
            q = q("+")  # DG0: the parent cell's, on both faces
        integrand = 0
        for p in range(self.num_pieces):
            for j in range(n):
                s = self._selectors[p * n + j]
                s = s("+") if where == "crack" else s
                for c, e in enumerate(flat):
                    integrand += e * s * q[(p * n + j) * components + c]
        self._compiled = compile_form(integrand * measure, space, histories=histories,
                                      fixed=fixed, cut_cells_only=True)

    def evaluate(self, enrichment: Enrichment) -> np.ndarray:
        """Values at the points of this rank's records.

        Returns:
            ``(records, points, *value_shape)`` for ``where="crack"`` (records: the owned
            segments, in ``enrichment.interface_cells`` order), and
            ``(records, pieces, points, *value_shape)`` for ``"pieces"`` (records:
            ``enrichment.xfem_cells``; pieces beyond a cell's own are NaN).
        """
        form = create_form(self._compiled, enrichment)
        b = fem.assemble_vector(form)
        n, components = len(self.weights), math.prod(self.value_shape)
        size = self.num_pieces * n * components
        cells = enrichment.interface_cells if self.where == "crack" else enrichment.xfem_cells
        weights = self.point_weights(enrichment)
        if self.where == "crack":
            weights = weights[:, None]
        dofs = self._test_space.dofmap.list[cells, 0]
        raw = b.array.reshape(-1, size)[dofs].reshape(len(cells), self.num_pieces, n,
                                                      components)
        values = raw / weights[..., None]
        values = values.reshape(len(cells), self.num_pieces, n, *self.value_shape)
        return values[:, 0] if self.where == "crack" else values

    def point_weights(self, enrichment: Enrichment) -> np.ndarray:
        """The points' quadrature weights in physical measure (weight × abs(det J) of the record).

        Returns:
            ``(records, points)`` for ``where="crack"`` (× segment length), ``(records, pieces,
            points)`` for ``"pieces"`` (× the piece's abs(det J); NaN beyond a cell's own pieces).
        """
        if self.where == "crack":
            segments = [pieces[0][0][1:] for pieces in enrichment.interface_pieces]
            length = np.array([np.linalg.norm(q - p) for p, q in segments]).reshape(-1, 1)
            return length * self.weights[None, :]
        scale = np.full((len(enrichment.xfem_cells), MAX_PIECES, 1), np.nan)
        for k, pieces in enumerate(enrichment.pieces):
            for p, (tri, _) in enumerate(pieces):
                e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
                scale[k, p, 0] = abs(e1[0] * e2[1] - e1[1] * e2[0])  # |det J| of the piece
        return scale * self.weights[None, None, :]

    def minimum(self, enrichment: Enrichment) -> float:
        """The smallest value over all points of all ranks (a scalar expression)."""
        values = self.evaluate(enrichment)
        local = float(np.nanmin(values)) if np.isfinite(values).any() else np.inf
        return enrichment.space.function_space.mesh.comm.allreduce(local, op=MPI.MIN)
