"""dolfinx Forms from UFL forms on an enriched space: FFCx kernels and cut-cell wrappers.

``form(F, enrichment)`` compiles the plain UFL form F once with FFCx, then builds a dolfinx
``Form`` whose cell integrals are, for each integral of F, the FFCx kernel on the cells the
cracks leave alone and a numba wrapper (:mod:`dolfinx_xfem.xfem.kernels`) on the XFEM cells.
The wrapper finds its cell's cut data through a DG0 coefficient holding the cell's record
number; the records (piece coordinates, transfer matrices, shifts) travel in a Constant placed
after the form's own constants. Growing a crack rebuilds Forms without any JIT.
"""

from __future__ import annotations

import numpy as np
import ufl

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.kernels import SpaceTable, build_cell_wrapper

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

    def records(self, enrichment: Enrichment) -> np.ndarray:
        """The cut-data records of the XFEM cells, one row each."""
        out = np.zeros((len(enrichment.xfem_cells), self.record_size))
        for k, (pieces, ref, shifts) in enumerate(zip(enrichment.pieces,
                                                      enrichment.reference_pieces,
                                                      enrichment.shifts, strict=True)):
            if len(pieces) > MAX_PIECES:
                raise RuntimeError(f"cell {enrichment.xfem_cells[k]} has {len(pieces)} pieces")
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


def form(ufl_form: ufl.Form, enrichment: Enrichment, *, form_compiler_options: dict | None = None,
         jit_options: dict | None = None) -> fem.Form:
    """A dolfinx Form of ``ufl_form`` that holds on the cracked mesh of ``enrichment``.

    The UFL form is written on the standard fields of the enriched space (``space.split``);
    on each piece of a cut cell they take the total values û + Σ φ_i (H − H(x_i)) ũ_i.

    Args:
        ufl_form: a bilinear, linear or functional form with cell integrals; its arguments live
            in the enriched space (or plain nodal spaces), its coefficients in the enriched space
            or plain nodal spaces.
        enrichment: the enrichment of the space by the current cracks.
        form_compiler_options: passed to :func:`dolfinx.fem.form`.
        jit_options: passed to :func:`dolfinx.fem.form`.

    Raises:
        NotImplementedError: for facet integrals over XFEM cells (not supported yet).
    """
    plain = fem.form(ufl_form, form_compiler_options=form_compiler_options,
                     jit_options=jit_options)
    cpp = plain._cpp_object
    ufcx = plain.ufcx_form
    mesh = enrichment.space.space.mesh
    original = ufl_form.coefficients()
    coefficients = [original[ufcx.original_coefficient_positions[i]]
                    for i in range(ufcx.num_coefficients)]
    constants = list(ufl_form.constants())
    spaces = [arg.ufl_function_space() for arg in ufl_form.arguments()]
    layout = _Layout(enrichment, spaces + [c.function_space for c in coefficients])
    arg_tables = [layout.table(V) for V in spaces]
    coef_tables, offset = [], 0
    for c in coefficients:
        coef_tables.append((layout.table(c.function_space), offset))
        offset += c.function_space.element.space_dimension
    coefficient_size = offset
    constants_offset = int(sum(np.asarray(c.value).size for c in constants))

    index = fem.Function(fem.functionspace(mesh, ("DG", 0)), name="xfem_cell_record")
    index.x.array[:] = -1.0
    index.x.array[enrichment.xfem_cells] = np.arange(len(enrichment.xfem_cells))
    index.x.scatter_forward()
    records = layout.records(enrichment)
    cut_data = fem.Constant(mesh, records if records.size else np.zeros(1))

    integrals = {}
    integral_offsets = [ufcx.form_integral_offsets[i] for i in range(len(fem.IntegralType) + 1)]
    for integral_type in fem.IntegralType:
        start = integral_offsets[integral_type.value]
        entries = []
        for i in range(integral_offsets[integral_type.value + 1] - start):
            ufcx_integral = ufcx.form_integrals[start + i]
            address = int(plain.module.ffi.cast("uintptr_t", ufcx_integral.tabulate_tensor_float64))
            active = np.array([j for j in range(ufcx.num_coefficients)
                               if ufcx_integral.enabled_coefficients[j]], dtype=np.int8)
            entities = np.asarray(cpp.domains(integral_type, i), dtype=np.int32)
            if integral_type != fem.IntegralType.cell:
                # (cell, local facet) pairs, one pair per facet and side
                cells = entities.reshape(-1, 2)[:, 0]
                entities = np.ascontiguousarray(entities.ravel())
                if np.isin(cells, enrichment.xfem_cells).any():
                    raise NotImplementedError("facet integrals on cells next to a crack are not "
                                              "supported yet")
                entries.append((len(entries), address, entities, active))
                continue
            in_xfem = np.isin(entities, enrichment.xfem_cells)
            entries.append((len(entries), address, entities[~in_xfem], active))
            key = (address, layout.record_size, tuple(map(tuple, (t.rows.ravel() for t in
                                                                    arg_tables))),
                   tuple(tuple(t.rows.ravel()) + (o,) for t, o in coef_tables),
                   constants_offset, len(ufl_form.arguments()))
            if key not in _WRAPPERS:
                _WRAPPERS[key] = build_cell_wrapper(
                    address, len(ufl_form.arguments()), arg_tables, coef_tables,
                    coefficient_size, coefficient_size, constants_offset, layout.record_size,
                    layout.piece_size, MAX_PIECES, layout.element_dims, layout.b_offsets,
                    layout.shift_offsets)
            wrapper = _WRAPPERS[key]
            # dolfinx numbers a form's integrals 0, 1, … in the order they are given.
            entries.append((len(entries), wrapper.address, entities[in_xfem],
                            np.append(active, ufcx.num_coefficients).astype(np.int8)))
        if entries:
            integrals[integral_type] = entries

    formtype = fem.form_cpp_class(np.float64)
    cpp_form = formtype([V._cpp_object for V in spaces], integrals,
                        [c._cpp_object for c in coefficients] + [index._cpp_object],
                        [c._cpp_object for c in constants] + [cut_data._cpp_object],
                        cpp.needs_facet_permutations, [], mesh._cpp_object)
    result = fem.Form(cpp_form, ufcx, plain.code, plain.module)
    result._xfem_keepalive = (plain, index, cut_data, coefficients, constants)
    return result
