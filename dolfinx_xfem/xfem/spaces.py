r"""Heaviside-enriched function spaces: standard fields and their enriched copies in one space.

For fields f₀ … f_{m−1} (e.g. P2 displacement, P1 chemical potential) the enriched space is
the dolfinx mixed space (f₀, …, f_{m−1}, f̃₀, …) with a full-mesh copy f̃ of every enriched
field. The shifted-Heaviside enrichment (docs/design.md)

.. math:: u = \sum_i \phi_i \hat u_i + \sum_{i \in E} \phi_i (H(x) - H(x_i)) \tilde u_i

vanishes outside the cells next to a crack, so only those need special integration, and the
sparsity never changes as cracks grow: enriched unknowns of nodes that are not enriched are
fixed to zero by Dirichlet conditions (and left out of the system the solver sees,
:mod:`~dolfinx_xfem.xfem.layout`). On a crack, the jump of the field is
[[u]] = Σ φ_i ũ_i, the enriched copy itself.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import collapse, import_dolfinx

import dataclasses
from collections.abc import Sequence

import basix.ufl
import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["EnrichedFunctionSpace", "create_enriched_functionspace", "node_dofs"]


def node_dofs(V: fem.FunctionSpace, nodes: np.ndarray) -> np.ndarray:
    """The dofs of nodes of a (collapsed, possibly blocked) space, node by node.

    ``nodes`` may be a list of nodes, or (cells, nodes) as in a dofmap: the last axis becomes
    each node's ``bs`` dofs in a row.
    """
    nodes = np.asarray(nodes)
    bs = V.dofmap.index_map_bs
    return (nodes[..., None] * bs + np.arange(bs)).reshape(*nodes.shape[:-1], -1)


@dataclasses.dataclass(frozen=True)
class EnrichedFunctionSpace:
    """A mixed space of standard fields and the enriched copies of some of them.

    Attributes:
        function_space: the dolfinx FunctionSpace (mixed element) of all the fields.
        num_fields: number of standard fields m; sub-space i < m is field i.
        enriched: indices of the enriched fields; sub-space m + k is the copy of
            ``enriched[k]``.
        crack_fields: indices of standard fields that live on the cracks only (e.g. the crack
            chemical potential μ_d of the ELP model): their unknowns away from the cracks'
            cells are fixed to zero; use them in interface forms.
    """

    function_space: fem.FunctionSpace
    num_fields: int
    enriched: tuple[int, ...]
    crack_fields: tuple[int, ...] = ()
    _collapsed: dict = dataclasses.field(default_factory=dict, compare=False, repr=False)

    def collapsed(self, subspace: int):
        """(collapsed space, dof map into the mixed space) of a sub-space, computed once."""
        if subspace not in self._collapsed:
            self._collapsed[subspace] = collapse(self.function_space.sub(subspace))
        return self._collapsed[subspace]

    def enriched_subspace(self, field: int) -> int:
        """Index of the sub-space holding the enriched copy of ``field``."""
        return self.num_fields + self.enriched.index(field)

    def split(self, function):
        """(standard fields, enriched fields) of a Function or Argument, as UFL expressions."""
        parts = ufl.split(function)
        return tuple(parts[: self.num_fields]), tuple(parts[self.num_fields:])


def create_enriched_functionspace(mesh, elements: Sequence, enriched: Sequence[int] | None = None,
                                  crack_fields: Sequence[int] = ()) -> EnrichedFunctionSpace:
    """Create the enriched mixed space of ``elements`` (basix.ufl elements, one per field).

    Args:
        mesh: a triangle mesh with affine geometry.
        elements: the standard fields' elements: Lagrange, scalar or blocked, degree <= 2.
        enriched: which fields get a Heaviside enrichment (default: all but crack fields).
        crack_fields: which fields live on the cracks only (not enriched).

    Raises:
        ValueError: for elements the cut-cell machinery cannot transfer exactly.
    """
    elements = list(elements)
    crack_fields = tuple(sorted(set(crack_fields)))
    enriched = tuple([k for k in range(len(elements)) if k not in crack_fields]
                     if enriched is None else sorted(set(enriched)))
    if set(enriched) & set(crack_fields):
        raise ValueError(f"fields {sorted(set(enriched) & set(crack_fields))} cannot be both "
                         "enriched and crack fields")
    if not elements:
        raise ValueError("create_enriched_functionspace needs at least one element")
    for i, element in enumerate(elements):
        scalar = element.sub_elements[0] if element.block_size > 1 else element
        be = scalar.basix_element
        if not (be.interpolation_is_identity and be.dof_transformations_are_identity):
            raise ValueError(f"element {i} ({element}) is not supported: cut cells need a nodal "
                             "element without dof transformations (Lagrange of degree <= 2)")
    if any(not 0 <= k < len(elements) for k in enriched + crack_fields):
        raise ValueError(f"field indices {enriched + crack_fields} out of range "
                         f"0..{len(elements) - 1}")
    mixed = basix.ufl.mixed_element(elements + [elements[k] for k in enriched])
    return EnrichedFunctionSpace(fem.functionspace(mesh, mixed), len(elements), enriched,
                                 crack_fields)
