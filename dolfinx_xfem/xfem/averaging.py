r"""Nonlocal (Gaussian-weighted) averages of a field at any points (paper eq. 13).

.. math::
    \bar\sigma(x) = \frac{\sum_i w_i\, g(|x - x_i|)\, \sigma_i}{\sum_i w_i\, g(|x - x_i|)},
    \qquad g(r) = e^{-r^2 / (2 l_a^2)}, \quad |x - x_i| \le c\, l_a,

over the quadrature points x_i of the mesh, with w_i the point's quadrature weight times the
area it stands for (a volume average: on a uniform mesh the same as the plain sum of Remmers et
al., fair on a graded one), the factor 1/l_a³ of the paper cancelling, and positions in the
reference configuration. On cut cells the points are those of each piece, with the piece's own
side's total field, so a crack's two faces are averaged with their own stress.

Each rank sums over its owned cells for all query points (the same points on every rank) and
one reduction adds the ranks' sums: the result is the same on any number of ranks, up to the
order of floating-point additions. The sums are a sparse matrix of weights (query point ×
quadrature point within the cut-off) times the values; the matrix is kept while the query
points and the quadrature points stay the same (a growth check after every step, until the
cracks change), so that a repeated average only evaluates the field.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.evaluate import QuadratureEvaluator
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace

import math

import basix
import numpy as np
import scipy.sparse
import ufl
from scipy.spatial import cKDTree

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402
from mpi4py import MPI  # noqa: E402

__all__ = ["NonlocalAverage"]


class NonlocalAverage:
    """The Gaussian-weighted volume average of a UFL expression at any points (eq. 13).

    Args:
        expression: a UFL expression (any shape) of the enriched space's standard fields; on cut
            cells it is evaluated with each piece's total field.
        space: the enriched space.
        length: l_a, the averaging length [mesh units].
        cutoff: points farther than ``cutoff`` × l_a do not count (default 3, where the weight
            is e^{-4.5} ≈ 1 %).
        quadrature_degree: the degree of the quadrature points averaged over.
    """

    def __init__(self, expression, space: EnrichedFunctionSpace, *, length: float,
                 cutoff: float = 3.0, quadrature_degree: int = 4):
        if not length > 0 or not math.isfinite(length):
            raise ValueError(f"NonlocalAverage: the averaging length must be positive, got "
                             f"{length}")
        if not cutoff > 0 or not math.isfinite(cutoff):
            raise ValueError(f"NonlocalAverage: the cut-off must be positive, got {cutoff}")
        self.space, self.length, self.cutoff = space, float(length), float(cutoff)
        mesh = space.function_space.mesh
        self.mesh = mesh
        self.value_shape = tuple(expression.ufl_shape)
        x = ufl.SpatialCoordinate(mesh)
        flat = ([expression[i] for i in np.ndindex(*self.value_shape)]
                if self.value_shape else [expression])
        located = ufl.as_vector([x[0], x[1], *flat])
        self._points, self._weights = basix.make_quadrature(basix.CellType.triangle,
                                                            quadrature_degree)
        self._plain = fem.Expression(located, self._points)
        self._pieces = QuadratureEvaluator(located, space, where="pieces",
                                           quadrature_degree=quadrature_degree)
        num_owned = mesh.topology.index_map(2).size_local
        x_cells = mesh.geometry.x[mesh.geometry.dofmaps[0][:num_owned]][:, :, :2]
        e1, e2 = x_cells[:, 1] - x_cells[:, 0], x_cells[:, 2] - x_cells[:, 0]
        self._cell_det = np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        self._kept = None  # (query points, positions, weights, weight matrix) of the last call

    def _local_points(self, enrichment: Enrichment | None):
        """(positions (n, 2), weights (n,), values (n, components)) of this rank's owned cells."""
        num_owned = self.mesh.topology.index_map(2).size_local
        plain = np.ones(num_owned, dtype=bool)
        if enrichment is not None:
            plain[enrichment.xfem_cells] = False
        cells = np.nonzero(plain)[0].astype(np.int32)
        size = 2 + math.prod(self.value_shape)
        values = [self._plain.eval(self.mesh, cells).reshape(len(cells), -1, size)]
        weights = [self._cell_det[cells, None] * self._weights[None, :]]
        if enrichment is not None:  # collective: on every rank, with XFEM cells or not
            piece_values = self._pieces.evaluate(enrichment)  # (cells, pieces, points, size)
            piece_weights = self._pieces.point_weights(enrichment)  # (cells, pieces, points)
            real = np.isfinite(piece_weights[:, :, 0])  # the cells' own pieces
            values.append(piece_values[real])
            weights.append(piece_weights[real])
        values = np.concatenate([v.reshape(-1, size) for v in values])
        weights = np.concatenate([w.ravel() for w in weights])
        return values[:, :2], weights, values[:, 2:]

    def evaluate(self, points, enrichment: Enrichment | None = None) -> np.ndarray:
        """The averages at ``points`` (m, 2), the same points on every rank (collective).

        Args:
            points: the query points, in the reference configuration.
            enrichment: the current crack state (None: no cracks, every cell plain).

        Returns:
            ``(m, *value_shape)``; NaN at a point with no quadrature point within the cut-off.
        """
        points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        positions, weights, values = self._local_points(enrichment)
        sums = np.zeros((len(points), values.shape[1] + 1))
        if len(positions) and len(points):
            matrix = self._weight_matrix(points, positions, weights)
            sums[:, :-1] = matrix @ values
            sums[:, -1] = np.asarray(matrix.sum(axis=1)).ravel()
        total = np.empty_like(sums)
        self.mesh.comm.Allreduce(sums, total, op=MPI.SUM)
        with np.errstate(invalid="ignore", divide="ignore"):
            average = total[:, :-1] / total[:, -1:]
        return average.reshape(len(points), *self.value_shape)

    def _weight_matrix(self, points: np.ndarray, positions: np.ndarray, weights: np.ndarray):
        """w_i g(|x − x_i|) of each query point x and quadrature point x_i within the cut-off.

        A CSR matrix, query points × quadrature points; the last call's if the points are the
        same.
        """
        kept = self._kept
        if (kept is not None and np.array_equal(kept[0], points)
                and np.array_equal(kept[1], positions) and np.array_equal(kept[2], weights)):
            return kept[3]
        pairs = cKDTree(points).sparse_distance_matrix(
            cKDTree(positions), self.cutoff * self.length, output_type="ndarray")
        g = weights[pairs["j"]] * np.exp(-pairs["v"] ** 2 / (2 * self.length**2))
        matrix = scipy.sparse.csr_matrix((g, (pairs["i"], pairs["j"])),
                                         shape=(len(points), len(positions)))
        self._kept = (points.copy(), positions.copy(), weights.copy(), matrix)
        return matrix
