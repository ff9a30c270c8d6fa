"""dolfinx Forms from UFL forms on an enriched space: FFCx kernels and cut-cell wrappers.

``form(F, enrichment)`` compiles the plain UFL form F once with FFCx, then builds a dolfinx
``Form`` whose cell integrals are, for each integral of F, the FFCx kernel on the cells the
cracks leave alone and a numba wrapper (:mod:`dolfinx_xfem.xfem.kernels`) on the XFEM cells.
The wrapper finds its cell's cut data through a DG0 coefficient holding the cell's record
number; the records (piece coordinates, transfer matrices, shifts) travel in a Constant placed
after the form's own constants. Growing a crack rebuilds Forms without any JIT.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.kernels import SpaceTable, build_cell_wrapper

import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["form"]

MAX_PIECES = 3
_WRAPPERS: dict = {}


def _scalar_element(element):
    return element.sub_elements[0] if element.block_size > 1 else element


def _element_key(element) -> tuple:
    be = _scalar_element(element).basix_element
    return (int(be.family), int(be.cell_type), be.degree, be.discontinuous,
            int(be.lagrange_variant))


class _Layout:
    """The elements that cut data must carry transfer matrices for, and the record layout."""

    def __init__(self, enrichment: Enrichment, spaces):
        W = enrichment.space.space
        self.elements, self._index = [], {}
        sub_elements = W.ufl_element().sub_elements
        for element in list(sub_elements) + [V.ufl_element() for V in spaces]:
            if element is W.ufl_element():
                continue
            self._register(element)
        self.element_dims = np.array([e.dim for e in self.elements], dtype=np.int64)
        self.b_offsets = 6 + np.concatenate([[0], np.cumsum(self.element_dims**2)[:-1]])
        offset = 6 + int(np.sum(self.element_dims**2))
        self.shift_dims = [_scalar_element(sub_elements[f]).dim
                           for f in enrichment.space.enriched]
        self.shift_offsets = offset + np.concatenate([[0], np.cumsum(self.shift_dims)[:-1]])
        self.piece_size = offset + int(np.sum(self.shift_dims))
        self.record_size = 1 + MAX_PIECES * self.piece_size
        self.enriched = enrichment.space

    def _register(self, element):
        if element.num_sub_elements > 0 and element.block_size == 1:
            raise NotImplementedError(f"coefficients in mixed spaces other than the enriched "
                                      f"space are not supported ({element})")
        key = _element_key(element)
        be = _scalar_element(element).basix_element
        if not (be.interpolation_is_identity and be.dof_transformations_are_identity):
            raise ValueError(f"{element}: cut cells need nodal elements without dof "
                             "transformations (Lagrange/DG of degree <= 2)")
        if key not in self._index:
            self._index[key] = len(self.elements)
            self.elements.append(be)

    def table(self, V) -> SpaceTable:
        """Transfer table of a space: the enriched space, or a plain nodal one."""
        W = self.enriched.space
        if V.ufl_element() == W.ufl_element():
            rows, offsets, offset = [], [], 0
            subs = W.ufl_element().sub_elements
            for sub in subs:
                offsets.append(offset)
                offset += sub.dim
            for i, sub in enumerate(subs):
                partner, slot = -1, -1
                if i < self.enriched.num_fields and i in self.enriched.enriched:
                    partner = offsets[self.enriched.enriched_subspace(i)]
                    slot = self.enriched.enriched.index(i)
                rows.append([self._index[_element_key(sub)], sub.block_size, offsets[i],
                             partner, slot])
            return SpaceTable(rows, offset)
        element = V.ufl_element()
        return SpaceTable([[self._index[_element_key(element)], element.block_size, 0, -1, -1]],
                          element.dim)

    def records(self, pieces_per_cell, reference_per_cell, shifts_per_cell) -> np.ndarray:
        """The cut-data records, one per cell: pieces, their transfer matrices and shifts."""
        out = np.zeros((len(pieces_per_cell), self.record_size))
        for k, (pieces, ref, shifts) in enumerate(zip(pieces_per_cell, reference_per_cell,
                                                      shifts_per_cell, strict=True)):
            if len(pieces) > MAX_PIECES:
                raise RuntimeError(f"a cut cell has {len(pieces)} pieces")
            out[k, 0] = len(pieces)
            for p, ((tri, _), X, shift) in enumerate(zip(pieces, ref, shifts, strict=True)):
                base = 1 + p * self.piece_size
                block = out[k, base:base + self.piece_size]
                block[:6] = tri.ravel()
                for e, be in enumerate(self.elements):
                    xi = be.points
                    nodes = X[0] + xi[:, :1] * (X[1] - X[0]) + xi[:, 1:2] * (X[2] - X[0])
                    B = be.tabulate(0, nodes)[0, :, :, 0]
                    b0 = self.b_offsets[e]
                    block[b0:b0 + be.dim**2] = B.ravel()
                for f, values in enumerate(shift):
                    s0 = self.shift_offsets[f]
                    block[s0:s0 + len(values)] = values
        return out.ravel()


def _record_index(mesh, cells: np.ndarray) -> fem.Function:
    """DG0 function holding, in each listed cell, its record number (−1 elsewhere)."""
    index = fem.Function(fem.functionspace(mesh, ("DG", 0)), name="xfem_record")
    index.x.array[:] = -1.0
    index.x.array[cells] = np.arange(len(cells))
    index.x.scatter_forward()
    return index


def _kernels(compiled, integral_type):
    """(address, active coefficient indices, integral index) of a compiled form's integrals."""
    ufcx = compiled.ufcx_form
    offsets = [ufcx.form_integral_offsets[i] for i in range(len(fem.IntegralType) + 1)]
    out = []
    for i in range(offsets[integral_type.value + 1] - offsets[integral_type.value]):
        integral = ufcx.form_integrals[offsets[integral_type.value] + i]
        address = int(compiled.module.ffi.cast("uintptr_t", integral.tabulate_tensor_float64))
        active = [j for j in range(ufcx.num_coefficients) if integral.enabled_coefficients[j]]
        out.append((address, active, i))
    return out


def _ordered_coefficients(ufl_form, compiled):
    original = ufl_form.coefficients()
    ufcx = compiled.ufcx_form
    return [original[ufcx.original_coefficient_positions[i]] for i in range(ufcx.num_coefficients)]


def form(ufl_form: ufl.Form | None, enrichment: Enrichment, *, interface: ufl.Form | None = None,
         histories=(), form_compiler_options: dict | None = None,
         jit_options: dict | None = None) -> fem.Form:
    """A dolfinx Form of bulk and crack-interface UFL forms on the cracked mesh.

    In the bulk form the standard fields of the enriched space (``space.split``) take, on each
    piece of a cut cell, the total values û + Σ φ_i (H − H(x_i)) ũ_i. In the ``interface`` form,
    written with ``ufl.ds`` and integrated over the crack segments, the standard fields are the
    averages ⟨u⟩ = û + Σ φ_i (½ − H(x_i)) ũ_i, the enriched fields the jumps [[u]] = Σ φ_i ũ_i,
    and ``ufl.FacetNormal`` is the crack normal n, pointing to Ω⁺.

    Args:
        ufl_form: the bulk form (cell integrals; facet integrals away from the cracks), or None.
        enrichment: the enrichment of the space by the current cracks.
        interface: the crack form (one ``ds`` integral), with the same arguments, or None.
        histories: the :class:`~dolfinx_xfem.xfem.history.InterfaceHistory` objects whose
            ``function`` the interface form uses; each reads its stored point values.
        form_compiler_options: passed to :func:`dolfinx.fem.form`.
        jit_options: passed to :func:`dolfinx.fem.form`.

    Raises:
        NotImplementedError: for bulk facet integrals over XFEM cells (not supported yet).
    """
    if ufl_form is None and interface is None:
        raise ValueError("form needs a bulk form, an interface form, or both")
    options = {"form_compiler_options": form_compiler_options, "jit_options": jit_options}
    mesh = enrichment.space.space.mesh
    parts = [(f, fem.form(f, **options)) for f in (ufl_form, interface) if f is not None]
    reference = (ufl_form if ufl_form is not None else interface)
    spaces = [arg.ufl_function_space() for arg in reference.arguments()]
    if interface is not None and [a.ufl_function_space() for a in interface.arguments()] != spaces:
        raise ValueError("the bulk and interface forms must have the same arguments")

    # One coefficient list and one constant list for the combined Form: the bulk form's first,
    # in its kernel's order (its plain FFCx kernel reads them where they are), then the
    # interface form's new ones, then the record numbers and the records.
    coefficients, constants = [], []
    for f, compiled in parts:
        for c in _ordered_coefficients(f, compiled):
            if all(c is not d for d in coefficients):
                coefficients.append(c)
        for c in f.constants():
            if all(c is not d for d in constants):
                constants.append(c)
    history_of = {id(h.function): h for h in histories}
    for h in histories:
        if h.enrichment is not enrichment:
            raise ValueError(f"history '{h.function.name}' belongs to another crack state; "
                             "use InterfaceHistory.transfer")
    coef_position = {id(c): k for k, c in enumerate(coefficients)}
    const_position = {id(c): k for k, c in enumerate(constants)}
    coef_offsets = np.cumsum([0] + [c.function_space.element.space_dimension
                                    for c in coefficients])
    const_offsets = np.cumsum([0] + [np.asarray(c.value).size for c in constants])
    layout = _Layout(enrichment, spaces + [c.function_space for c in coefficients
                                           if id(c) not in history_of])
    arg_tables = [layout.table(V) for V in spaces]
    bulk_index = _record_index(mesh, enrichment.xfem_cells)
    interface_index = _record_index(mesh, enrichment.interface_cells)
    bulk_records = layout.records(enrichment.pieces, enrichment.reference_pieces,
                                  enrichment.shifts)
    interface_records = layout.records(enrichment.interface_pieces,
                                       enrichment.interface_reference,
                                       enrichment.interface_shifts)
    records = [fem.Constant(mesh, r if r.size else np.zeros(1))
               for r in (bulk_records, interface_records)]
    index_offsets = (int(coef_offsets[-1]), int(coef_offsets[-1]) + 1)
    # The directory (offsets of the records and histories, whose sizes change with the crack
    # state) sits right after the user's constants, at an offset that does not.
    directory_offset = int(const_offsets[-1])
    sizes = [max(bulk_records.size, 1), max(interface_records.size, 1)] + [
        max(h.values.size, 1) for h in histories]
    starts = directory_offset + 2 + len(histories) + np.concatenate([[0], np.cumsum(sizes)[:-1]])
    directory = fem.Constant(mesh, starts.astype(np.float64))
    history_slot = {id(h.function): s for s, h in enumerate(histories)}

    def wrapped(f, compiled, address, active, facet, which):
        own = _ordered_coefficients(f, compiled)
        own_offsets = np.cumsum([0] + [c.function_space.element.space_dimension for c in own])
        coefs = [(layout.table(c.function_space), int(coef_offsets[coef_position[id(c)]]),
                  int(own_offsets[j])) for j, c in enumerate(own)
                 if j in active and id(c) not in history_of]
        hist = [(int(own_offsets[j]), history_of[id(c)].interpolation,
                 history_slot[id(c)]) for j, c in enumerate(own)
                if j in active and id(c) in history_of]
        if hist and not facet:
            raise ValueError("crack histories can only be used in the interface form")
        own_consts = list(f.constants())
        own_const_offsets = np.cumsum([0] + [np.asarray(c.value).size for c in own_consts])
        consts = [(int(const_offsets[const_position[id(c)]]), int(own_const_offsets[j]),
                   int(np.asarray(c.value).size))
                  for j, c in enumerate(own_consts)]
        key = (address, facet, which, layout.record_size,
               tuple(tuple(t.rows.ravel()) for t in arg_tables),
               tuple((tuple(t.rows.ravel()), a, b) for t, a, b in coefs), tuple(consts),
               index_offsets[which], directory_offset,
               tuple((a, L.tobytes(), b) for a, L, b in hist))
        if key not in _WRAPPERS:
            _WRAPPERS[key] = build_cell_wrapper(
                address, len(spaces), arg_tables, coefs, int(own_offsets[-1]), consts,
                int(own_const_offsets[-1]), index_offsets[which], directory_offset, which,
                layout.record_size, layout.piece_size, MAX_PIECES, layout.element_dims,
                layout.b_offsets, layout.shift_offsets, facet=facet, histories=hist)
        actives = [coef_position[id(own[j])] for j in active]
        return _WRAPPERS[key], np.array(actives + [len(coefficients) + which], dtype=np.int8)

    integrals: dict = {}
    for f, compiled in parts:
        is_interface = f is interface
        cpp = compiled._cpp_object
        for integral_type in fem.IntegralType:
            for address, active, i in _kernels(compiled, integral_type):
                entries = integrals.setdefault(integral_type if not is_interface else
                                               fem.IntegralType.cell, [])
                if is_interface:
                    if integral_type != fem.IntegralType.exterior_facet:
                        raise ValueError("the interface form must have only ds integrals")
                    wrapper, actives = wrapped(f, compiled, address, active, True, 1)
                    entries.append((len(entries), wrapper.address, enrichment.interface_cells,
                                    actives))
                    continue
                entities = np.asarray(cpp.domains(integral_type, i), dtype=np.int32)
                if integral_type != fem.IntegralType.cell:
                    # (cell, local facet) pairs, one pair per facet and side
                    cells = entities.reshape(-1, 2)[:, 0]
                    if enrichment.xfem_cell_marker[cells].any():
                        raise NotImplementedError("bulk facet integrals on cells next to a "
                                                  "crack are not supported yet")
                    entries.append((len(entries), address, np.ascontiguousarray(
                        entities.ravel()), np.array(active, dtype=np.int8)))
                    continue
                in_xfem = enrichment.xfem_cell_marker[entities]
                # dolfinx numbers a form's integrals 0, 1, … in the order they are given.
                entries.append((len(entries), address, entities[~in_xfem],
                                np.array(active, dtype=np.int8)))
                wrapper, actives = wrapped(f, compiled, address, active, False, 0)
                entries.append((len(entries), wrapper.address, entities[in_xfem], actives))

    formtype = fem.form_cpp_class(np.float64)
    cpp_form = formtype([V._cpp_object for V in spaces], integrals,
                        [c._cpp_object for c in coefficients]
                        + [bulk_index._cpp_object, interface_index._cpp_object],
                        [c._cpp_object for c in constants] + [directory._cpp_object]
                        + [r._cpp_object for r in records]
                        + [h.constant._cpp_object for h in histories],
                        any(c._cpp_object.needs_facet_permutations for _, c in parts), [],
                        mesh._cpp_object)
    first = parts[0][1]
    result = fem.Form(cpp_form, first.ufcx_form, first.code, first.module)
    result._xfem_keepalive = (parts, bulk_index, interface_index, directory, records,
                              coefficients, constants, tuple(histories))
    return result
