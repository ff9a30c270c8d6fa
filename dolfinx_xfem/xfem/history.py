"""History on the cracks: values stored at the quadrature points of every crack segment.

Cohesive laws remember the largest opening reached at each point of a crack (paper eq. 14);
here such values live at the Gauss points of each segment (the points FFCx uses for a ``ds``
integral of the same quadrature degree). An interface form reads them through
:attr:`InterfaceHistory.function`, a DG_k Function (k = points − 1) that UFL sees as any
coefficient (restricted, ``function('+')``, in crack integrals); on each segment the wrapper
kernel gives it the values stored for that segment (the degree-k polynomial through them, so
exactly them at the Gauss points). Update :attr:`InterfaceHistory.values` only after a step has
converged, e.g. from a :class:`~dolfinx_xfem.xfem.evaluate.QuadratureEvaluator` of the law's
updated history, then :meth:`sync`.
"""

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment

import basix
import numpy as np

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["InterfaceHistory"]


class InterfaceHistory:
    """Scalar values at the Gauss points of the owned crack segments of an enrichment.

    Args:
        enrichment: the enrichment whose crack segments carry the history.
        quadrature_degree: degree of the segment quadrature; use the same in the interface
            form's ``ds`` metadata so that the form sees exactly the stored values.
        name: name of the UFL-visible function.
        initial: the value of points that have no history yet.
    """

    def __init__(self, enrichment: Enrichment, quadrature_degree: int, name: str = "history",
                 initial: float = 0.0):
        mesh = enrichment.space.function_space.mesh
        self.quadrature_degree = quadrature_degree
        self.initial = initial
        points, self.weights = basix.make_quadrature(basix.CellType.interval, quadrature_degree)
        self.points = points[:, 0]
        k = len(self.points) - 1
        self.function = fem.Function(fem.functionspace(mesh, ("DG", k)), name=name)
        self.interpolation = self._interpolation_matrix(self.function.function_space, k)
        self._set_state(enrichment)

    def _set_state(self, enrichment: Enrichment) -> None:
        """Segments of ``enrichment``, all at ``initial``."""
        mesh = enrichment.space.function_space.mesh
        self.enrichment = enrichment
        owned = enrichment.cut.segment_cell < mesh.topology.index_map(2).size_local
        self.segments = enrichment.cut.segments[owned]
        self.values = np.full((len(self.segments), len(self.points)), float(self.initial))
        self.constant = fem.Constant(mesh, np.zeros(max(self.values.size, 1)))
        self.sync()

    def _interpolation_matrix(self, V, k: int) -> np.ndarray:
        """The (T's DG_k nodes × points) matrix from point values to node values.

        Node values of the polynomial through the point values on facet 0 of a piece (the
        segment, parametrised by y from vertex 1 to vertex 2); other nodes do not matter there.
        """
        element = V.ufl_element().basix_element
        if k == 0:
            return np.ones((1, 1))
        nodes = element.points
        L = np.zeros((len(nodes), len(self.points)))
        on_facet = np.abs(nodes[:, 0] + nodes[:, 1] - 1.0) < 1e-12
        for a in np.nonzero(on_facet)[0]:
            s = nodes[a, 1]
            for j, sj in enumerate(self.points):
                others = np.delete(self.points, j)
                L[a, j] = np.prod((s - others) / (sj - others))
        return L

    def sync(self) -> None:
        """Copy :attr:`values` into the Constant that the kernels read."""
        if self.values.size:
            self.constant.value[:] = self.values.ravel()

    def normals(self) -> np.ndarray:
        """(segments, 2) unit reference crack normals, pointing to Ω⁺."""
        t = self.segments[:, 1] - self.segments[:, 0]
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1)[:, None]

    def update(self, enrichment: Enrichment) -> None:
        """Move to a new crack state (same mesh), in place: :attr:`function` stays the same.

        A cell whose segment is unchanged keeps its values; new segments start from
        ``initial``. Forms that use this history must be created anew (``create_form``).

        "Unchanged" allows the end points to move by 1e-3 of the segment's length: where a
        crack grows from a tip on an edge, the old last cell may see a sliver of the new
        segment within the geometric tolerance, which moves its chord a little.
        """
        old_cells = {int(c): i for i, c in enumerate(self.enrichment.interface_cells)}
        old_segments, old_values = self.segments, self.values
        self._set_state(enrichment)
        for i, cell in enumerate(enrichment.interface_cells):
            j = old_cells.get(int(cell))
            if j is None:
                continue
            length = np.linalg.norm(old_segments[j, 1] - old_segments[j, 0])
            if np.max(np.abs(self.segments[i] - old_segments[j])) <= 1e-3 * length:
                self.values[i] = old_values[j]
        self.sync()
