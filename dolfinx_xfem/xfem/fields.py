"""The total field of each side of the cracks as a plain dolfinx Function.

With the shifted-Heaviside enrichment (:mod:`~dolfinx_xfem.xfem.spaces`) a field is
u = Σ φ_i û_i + Σ φ_i (H(x) − H(x_i)) ũ_i. On the side where H = s (s = 1 on Ω⁺, the left of
a crack's direction, 0 on Ω⁻) it is the ordinary finite element function with the nodal
values û_i + (s − H(x_i)) ũ_i: :func:`side_function` builds it, of the field's own element
(P2 stays P2), so that every dolfinx tool takes it: ``dolfinx.io.VTXWriter``,
``XDMFFile.write_function``, ``Function.eval``, ``fem.assemble_scalar``. It is the total field
wherever that side is (it extends the side's field smoothly across the crack), and the
standard field away from the cracks, where the enrichment vanishes.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["SIDES", "side_function"]

SIDES = {"+": 1, "-": 0}
"""The Heaviside value H of each side: '+' is Ω⁺ (left of the crack's direction), '-' is Ω⁻."""


def side_function(enrichment: Enrichment, w: fem.Function, field: int, side: str,
                  out: fem.Function | None = None, name: str | None = None) -> fem.Function:
    """The total field ``field`` of ``w`` on side ``side`` ('+' or '-') of the cracks.

    Args:
        enrichment: the enrichment of the crack state ``w`` was computed on.
        w: a Function of the enriched space ``enrichment.space``.
        field: the index of a standard field of the enriched space.
        side: '+' (Ω⁺, left of the crack's direction) or '-' (Ω⁻).
        out: a Function of the field's collapsed space to fill (made if None), e.g. to write
            the same Function to a file at every step.
        name: the new Function's name (what ParaView shows); default ``field<i><side>``.

    Returns:
        A Function of the field's collapsed space (named like the field and the side), its
        ghosts updated. Not collective.

    Raises:
        ValueError: for an unknown side, a field out of range, or ``out`` of another space.
    """
    if side not in SIDES:
        raise ValueError(f"side_function: side must be '+' or '-', got {side!r}")
    space = enrichment.space
    if not 0 <= field < space.num_fields:
        raise ValueError(f"side_function: field {field} is not a standard field (0.."
                         f"{space.num_fields - 1})")
    V, std_map = space.collapsed(field)
    if out is None:
        out = fem.Function(V, name=name or f"field{field}{side}")
    elif out.function_space != V:
        raise ValueError("side_function: out must be a Function of the field's collapsed space")
    bs = V.dofmap.index_map_bs
    values = out.x.array.reshape(-1, bs)
    values[:] = w.x.array[std_map].reshape(-1, bs)
    if field in space.enriched:
        slot = space.enriched.index(field)
        _, enr_map = space.collapsed(space.enriched_subspace(field))
        shift = SIDES[side] - enrichment.node_side[slot]
        values += shift[:, None] * w.x.array[enr_map].reshape(-1, bs)
    return out
