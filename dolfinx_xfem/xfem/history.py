"""History on the cracks: values stored at the quadrature points of every crack segment.

Cohesive laws remember the largest opening reached at each point of a crack (paper eq. 14);
here such values live at the Gauss points of each segment (the points FFCx uses for a ``ds``
integral of the same quadrature degree). An interface form reads them through
:attr:`InterfaceHistory.function`, a DG_k Function (k = points − 1) that UFL sees as any
coefficient; on each segment the wrapper kernel gives it the values stored for that segment
(the degree-k polynomial through them, so exactly them at the Gauss points). Update
:attr:`InterfaceHistory.values` only after a step has converged, then :meth:`sync`.
"""

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment, reference_coordinates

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

    def quadrature_points(self) -> np.ndarray:
        """(segments, points, 2) physical coordinates of the Gauss points."""
        p, q = self.segments[:, 0], self.segments[:, 1]
        return p[:, None, :] + self.points[None, :, None] * (q - p)[:, None, :]

    def normals(self) -> np.ndarray:
        """(segments, 2) unit crack normals, pointing to Ω⁺."""
        t = self.segments[:, 1] - self.segments[:, 0]
        n = np.stack([-t[:, 1], t[:, 0]], axis=1)
        return n / np.linalg.norm(n, axis=1)[:, None]

    def evaluate(self, w, subspace: int) -> np.ndarray:
        """(segments, points, block size) values Σ φ_i f_i of a sub-space's field at the points.

        For a crack field (μ_d) that is its value on the crack; for the enriched copy of a
        field it is the jump (see :meth:`evaluate_jump`).
        """
        space = self.enrichment.space
        mesh = space.function_space.mesh
        V, dofs = space.collapsed(subspace)
        bs = V.dofmap.index_map_bs
        element = V.ufl_element()
        scalar = element.sub_elements[0] if element.block_size > 1 else element
        values = w.x.array[dofs].reshape(-1, bs)
        geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
        points = self.quadrature_points()
        out = np.zeros((len(self.segments), len(self.points), bs))
        for s, cell in enumerate(self.enrichment.interface_cells):
            X = reference_coordinates(geometry[cell], points[s])
            phi = scalar.basix_element.tabulate(0, X)[0, :, :, 0]
            out[s] = phi @ values[V.dofmap.list[cell]]
        return out

    def evaluate_jump(self, w, field: int) -> np.ndarray:
        """(segments, points, block size) jump [[f]] = Σ φ_i f̃_i of ``field`` at the points."""
        return self.evaluate(w, self.enrichment.space.enriched_subspace(field))

    def evaluate_average_gradient(self, w, field: int) -> np.ndarray:
        """(segments, points, bs, 2) gradient of the mean ⟨f⟩ = ½(f⁺ + f⁻) at the points.

        ⟨f⟩ = Σ φ_i (f̂_i + (½ − H(x_i)) f̃_i) (the mean of the two faces' shifts),
        whose gradient is the mean of the faces' gradients.
        """
        enrichment = self.enrichment
        space = enrichment.space
        mesh = space.function_space.mesh
        V, std = space.collapsed(field)
        _, enr = space.collapsed(space.enriched_subspace(field))
        slot = space.enriched.index(field)
        bs = V.dofmap.index_map_bs
        element = V.ufl_element()
        scalar = element.sub_elements[0] if element.block_size > 1 else element
        standard, enriched = w.x.array[std].reshape(-1, bs), w.x.array[enr].reshape(-1, bs)
        geometry = mesh.geometry.x[mesh.geometry.dofmaps[0]][:, :, :2]
        points = self.quadrature_points()
        out = np.zeros((len(self.segments), len(self.points), bs, 2))
        for s, cell in enumerate(enrichment.interface_cells):
            x = geometry[cell]
            jacobian = np.array([x[1] - x[0], x[2] - x[0]]).T
            X = reference_coordinates(x, points[s])
            dphi = scalar.basix_element.tabulate(1, X)[1:3, :, :, 0]  # (2, points, nodes)
            dphi = np.einsum("jk,jpa->pak", np.linalg.inv(jacobian), dphi)  # J⁻ᵀ ∇_X φ
            nodes = V.dofmap.list[cell]
            plus, minus = enrichment.interface_shifts[s]
            shift = 0.5 * (plus[slot] + minus[slot])  # ½ − H(x_i) on enriched nodes
            mean = standard[nodes] + shift[:, None] * enriched[nodes]
            out[s] = np.einsum("pak,ab->pbk", dphi, mean)
        return out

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
