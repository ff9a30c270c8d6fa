r"""XFEM forms in two stages: compile once, create a dolfinx Form for each crack state.

Like dolfinx's ``compile_form`` / ``create_form``: :func:`compile_form` compiles a UFL form on
an enriched space once (FFCx modules and numba wrapper kernels, held by the returned
:class:`CompiledForm`); :func:`create_form` makes the dolfinx :class:`Form` for one crack state
(an :class:`~dolfinx_xfem.xfem.enrichment.Enrichment`) without any compilation, so cracks can
grow and nucleate hundreds of times in a run.

One UFL form holds bulk and crack terms. Bulk terms (``dx``, and ``ds`` away from the cracks)
are written on the standard fields of the enriched space; on each piece of a cut cell they
see the total field û + Σ φ_i (H − H(x_i)) ũ_i. Crack terms are written with a
:func:`crack_measure` ``dΓ``, as interior-facet integrals with UFL's restrictions:

* ``u('+')`` is the total field on the face of Ω⁺ (where H = 1), ``u('-')`` on Ω⁻, so
  :func:`jump` (u) = u⁺ − u⁻ is the crack opening [[u]] and :func:`avg` (u) the mean;
* :func:`crack_normal` is the reference crack normal N, pointing from Ω⁻ into Ω⁺ (it is
  ``FacetNormal('-')``, UFL's outward normal of the '−' side; ``FacetNormal('+')`` = −N);
* fields that live on the cracks (crack fields, e.g. the crack chemical potential) are the
  same on both faces: write ``avg(mu_d)`` or ``mu_d('+')``;
* a history (:class:`~dolfinx_xfem.xfem.history.InterfaceHistory`) gives its stored values
  at the Gauss points of each segment, on both faces;
* each crack integral's subdomain id selects segments: by default the
  :attr:`~dolfinx_xfem.xfem.crack.Crack.tag` of their crack, or, with ``cell_tags``, the tag
  of the cell that holds them, so that two cracks or two materials can carry different laws.

Geometric quantities refer to the piece the FFCx kernel is called on, not the parent cell:
in bulk terms ``CellDiameter``, ``CellVolume`` and ``Circumradius`` are those of the
sub-triangle; in crack terms the pieces are equilateral triangles on the segment, so
``FacetArea`` is the segment's length and ``CellDiameter`` equals it. ``SpatialCoordinate``
and the integration weights are exact on both. For the parent cell's size use
:func:`parent_cell_size`, a DG0 Function (restrict it in crack terms).

The wrapper kernel of a cut cell finds its cut data through a DG0 coefficient holding the
cell's record number; the records (piece coordinates, transfer matrices, shifts) travel in
Constants placed after the form's own constants, located through a directory Constant
whose size does not change with the crack state.
"""

from __future__ import annotations

from dolfinx_xfem._dolfinx import import_dolfinx
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.kernels import KernelLayout, SpaceTable, build_wrapper
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace

import dataclasses

import numpy as np
import ufl

dolfinx = import_dolfinx()
from dolfinx import fem  # noqa: E402

__all__ = ["CompiledForm", "CrackSubdomains", "Form", "avg", "compile_form", "crack_measure",
           "crack_normal", "create_form", "form", "jump", "parent_cell_size"]

MAX_PIECES = 3
_RECORD_HEADER = 6  # a piece block starts with its triangle's 3 × 2 coordinates


class CrackSubdomains:
    """The ``subdomain_data`` of a crack measure: how crack segments get subdomain ids.

    Args:
        cell_tags: cell MeshTags; a segment's id is the tag of the cell that holds it. Without
            them, a segment's id is its crack's ``tag``.
    """

    def __init__(self, cell_tags=None):
        self.cell_tags = cell_tags

    def segment_ids(self, enrichment: Enrichment) -> np.ndarray:
        """The subdomain id of each owned crack segment (``enrichment.interface_cells``)."""
        if self.cell_tags is None:
            tags = np.array([c.tag for c in enrichment.cut.cracks], dtype=np.int64)
            return tags[enrichment.interface_crack]
        mesh = enrichment.space.function_space.mesh
        imap = mesh.topology.index_map(2)
        ids = np.full(imap.size_local + imap.num_ghosts, -1, dtype=np.int64)
        ids[self.cell_tags.indices] = self.cell_tags.values
        return ids[enrichment.interface_cells]


def crack_measure(mesh, *, cell_tags=None, metadata: dict | None = None) -> ufl.Measure:
    """The measure dΓ of the cracks (see the module docstring for what restrictions mean).

    Args:
        mesh: the mesh.
        cell_tags: give segments the tags of their cells as subdomain ids (default: the tags
            of their cracks).
        metadata: e.g. ``{"quadrature_degree": 4}``; use the degree of any crack history.
    """
    return ufl.Measure("dS", domain=mesh, subdomain_data=CrackSubdomains(cell_tags),
                       metadata=metadata or {})


def jump(f):
    """[[f]] = f('+') − f('-') on a crack: the value on Ω⁺'s face minus Ω⁻'s."""
    return f("+") - f("-")


def avg(f):
    """⟨f⟩ = ½ (f('+') + f('-')), the mean of the two faces."""
    return 0.5 * (f("+") + f("-"))


def crack_normal(mesh):
    """The reference crack normal N in crack integrals, pointing from Ω⁻ into Ω⁺."""
    return ufl.FacetNormal(mesh)("-")


def parent_cell_size(mesh) -> fem.Function:
    """A DG0 Function with each cell's size (dolfinx ``mesh.h``, the longest edge)."""
    size = fem.Function(fem.functionspace(mesh, ("DG", 0)), name="parent_cell_size")
    imap = mesh.topology.index_map(2)
    cells = np.arange(imap.size_local + imap.num_ghosts, dtype=np.int32)
    size.x.array[:] = mesh.h(2, cells)
    return size


def _scalar_element(element):
    return element.sub_elements[0] if element.block_size > 1 else element


def _element_key(element) -> tuple:
    be = _scalar_element(element).basix_element
    return (int(be.family), int(be.cell_type), be.degree, be.discontinuous,
            int(be.lagrange_variant))


class _RecordLayout:
    """The elements that cut data must carry transfer matrices for, and the record layout."""

    def __init__(self, space: EnrichedFunctionSpace, spaces):
        W = space.function_space
        self.space = space
        self.elements, self._index = [], {}
        sub_elements = W.ufl_element().sub_elements
        for element in list(sub_elements) + [V.ufl_element() for V in spaces]:
            if element is W.ufl_element():
                continue
            self._register(element)
        self.element_dims = np.array([e.dim for e in self.elements], dtype=np.int64)
        squares = np.cumsum(self.element_dims**2)
        self.b_offsets = _RECORD_HEADER + np.concatenate([[0], squares[:-1]])
        offset = _RECORD_HEADER + int(squares[-1])
        shift_dims = [_scalar_element(sub_elements[f]).dim for f in space.enriched]
        self.shift_offsets = offset + np.concatenate([[0], np.cumsum(shift_dims)[:-1]])
        self.piece_size = offset + int(np.sum(shift_dims))
        self.record_size = 1 + MAX_PIECES * self.piece_size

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
        space = self.space
        W = space.function_space
        if V.ufl_element() == W.ufl_element():
            subs = W.ufl_element().sub_elements
            offsets = np.concatenate([[0], np.cumsum([sub.dim for sub in subs])[:-1]])
            rows = []
            for i, sub in enumerate(subs):
                partner, slot = -1, -1
                if i < space.num_fields and i in space.enriched:
                    partner = offsets[space.enriched_subspace(i)]
                    slot = space.enriched.index(i)
                rows.append([self._index[_element_key(sub)], sub.block_size, offsets[i],
                             partner, slot])
            return SpaceTable(rows, int(sum(sub.dim for sub in subs)))
        element = V.ufl_element()
        return SpaceTable([[self._index[_element_key(element)], element.block_size, 0, -1, -1]],
                          element.dim)

    def records(self, pieces_per_cell, reference_per_cell, shifts_per_cell) -> np.ndarray:
        """The cut-data records, one per cell: pieces, their transfer matrices and shifts."""
        out = np.zeros((len(pieces_per_cell), self.record_size))
        tabulated = {}
        for k, (pieces, ref, shifts) in enumerate(zip(pieces_per_cell, reference_per_cell,
                                                      shifts_per_cell, strict=True)):
            if len(pieces) > MAX_PIECES:
                raise RuntimeError(f"a cut cell has {len(pieces)} pieces")
            out[k, 0] = len(pieces)
            for p, ((tri, _), X, shift) in enumerate(zip(pieces, ref, shifts, strict=True)):
                block = out[k, 1 + p * self.piece_size:1 + (p + 1) * self.piece_size]
                block[:_RECORD_HEADER] = tri.ravel()
                for e, be in enumerate(self.elements):
                    if e not in tabulated:
                        tabulated[e] = be.points
                    xi = tabulated[e]
                    nodes = X[0] + xi[:, :1] * (X[1] - X[0]) + xi[:, 1:2] * (X[2] - X[0])
                    b0 = self.b_offsets[e]
                    block[b0:b0 + be.dim**2] = be.tabulate(0, nodes)[0, :, :, 0].ravel()
                for f, values in enumerate(shift):
                    s0 = self.shift_offsets[f]
                    block[s0:s0 + len(values)] = values
        return out.ravel()


def _kernels(ufcx_form, module, integral_type):
    """(address, active coefficient indices, integral index, id) of a type's integrals."""
    offsets = [ufcx_form.form_integral_offsets[i] for i in range(len(fem.IntegralType) + 1)]
    out = []
    for i in range(offsets[integral_type.value + 1] - offsets[integral_type.value]):
        position = offsets[integral_type.value] + i
        integral = ufcx_form.form_integrals[position]
        address = int(module.ffi.cast("uintptr_t", integral.tabulate_tensor_float64))
        active = [j for j in range(ufcx_form.num_coefficients)
                  if integral.enabled_coefficients[j]]
        out.append((address, active, i, int(ufcx_form.form_integral_ids[position])))
    return out


def _ordered_coefficients(ufl_form, ufcx_form):
    original = ufl_form.coefficients()
    return [original[ufcx_form.original_coefficient_positions[i]]
            for i in range(ufcx_form.num_coefficients)]


def _value_size(c) -> int:
    return int(np.asarray(c.value).size)


@dataclasses.dataclass
class _Integral:
    """One integral of the combined Form: its kernel (or wrapper) and where it runs."""

    integral_type: fem.IntegralType
    address: int
    active: np.ndarray
    entities: np.ndarray | None = None  # fixed entities (plain kernels of the bulk form)
    xfem_cells_of: np.ndarray | None = None  # cells of a bulk cell integral (split per state)
    crack_id: int | None = None  # subdomain id of a crack integral (-1: every segment)
    wrapper: object = None


class CompiledForm:
    """A UFL form on an enriched space, compiled once for every crack state.

    Holds the FFCx modules of the bulk and crack parts and the numba wrapper kernels; see
    :func:`compile_form`.
    """

    def __init__(self, ufl_form: ufl.Form, space: EnrichedFunctionSpace, histories=(),
                 form_compiler_options: dict | None = None, jit_options: dict | None = None,
                 fixed: dict | None = None, cut_cells_only: bool = False):
        self.ufl_form, self.space, self.histories = ufl_form, space, tuple(histories)
        fixed = dict(fixed or {})
        mesh = space.function_space.mesh
        bulk, crack, self._crack_data = [], [], {}
        for itg in ufl_form.integrals():
            data = itg.subdomain_data()
            if not isinstance(data, CrackSubdomains):
                bulk.append(itg)
                continue
            sid = -1 if itg.subdomain_id() in ("everywhere", "otherwise") else itg.subdomain_id()
            if self._crack_data.setdefault(sid, data) is not data:
                raise ValueError(f"crack integrals with subdomain id {sid} come from two crack "
                                 "measures; use one crack measure per id")
            crack.append(ufl.Integral(itg.integrand(), "interior_facet", itg.ufl_domain(),
                                      itg.subdomain_id(), itg.metadata(), None))
        options = {"form_compiler_options": dict(form_compiler_options or {}),
                   "jit_options": jit_options}
        self.bulk = fem.form(ufl.Form(bulk), **options) if bulk else None
        self.bulk_ufl = ufl.Form(bulk) if bulk else None
        self.crack_ufl = ufl.Form(crack) if crack else None
        self.crack = None
        if crack:
            self.crack = fem.compile_form(mesh.comm, self.crack_ufl, **{
                "form_compiler_options": {"scalar_type": np.float64,
                                          **(form_compiler_options or {})},
                "jit_options": jit_options})
        self.spaces = [arg.ufl_function_space() for arg in ufl_form.arguments()]

        parts = []
        if self.bulk is not None:
            parts.append((self.bulk_ufl, self.bulk.ufcx_form, self.bulk.module))
        if self.crack is not None:
            parts.append((self.crack_ufl, self.crack.ufcx_form, self.crack.module))
        # One coefficient list and one constant list for the combined Form: the bulk form's
        # first, in its kernel's order (its plain FFCx kernel reads them where they are), then
        # the crack form's new ones, then the record numbers and the records.
        self.coefficients, self.constants = [], []
        for f, ufcx_form, _ in parts:
            for c in _ordered_coefficients(f, ufcx_form):
                if all(c is not d for d in self.coefficients):
                    self.coefficients.append(c)
            for c in f.constants():
                if all(c is not d for d in self.constants):
                    self.constants.append(c)
        history_of = {id(h.function): h for h in self.histories}
        fixed_of = {id(c): table for c, table in fixed.items()}
        special = set(history_of) | set(fixed_of)
        coef_position = {id(c): k for k, c in enumerate(self.coefficients)}
        const_position = {id(c): k for k, c in enumerate(self.constants)}
        coef_offsets = np.cumsum([0] + [c.function_space.element.space_dimension
                                        for c in self.coefficients])
        const_offsets = np.cumsum([0] + [_value_size(c) for c in self.constants])
        self.layout = _RecordLayout(space, self.spaces + [
            c.function_space for c in self.coefficients if id(c) not in special])
        arg_tables = [self.layout.table(V) for V in self.spaces]
        directory_offset = int(const_offsets[-1])
        history_slot = {id(h.function): s for s, h in enumerate(self.histories)}

        def wrapper(f, ufcx_form, address, active, which):
            own = _ordered_coefficients(f, ufcx_form)
            own_offsets = np.cumsum([0] + [c.function_space.element.space_dimension
                                           for c in own])
            coefs = [(self.layout.table(c.function_space), int(coef_offsets[coef_position[id(c)]]),
                      int(own_offsets[j])) for j, c in enumerate(own)
                     if j in active and id(c) not in special]
            constant_values = [(int(own_offsets[j]), fixed_of[id(c)]) for j, c in enumerate(own)
                               if j in active and id(c) in fixed_of]
            hist = [(int(own_offsets[j]), history_of[id(c)].interpolation,
                     history_slot[id(c)]) for j, c in enumerate(own)
                    if j in active and id(c) in history_of]
            if hist and which == 0:
                raise ValueError("crack histories can only be used in crack integrals")
            own_consts = list(f.constants())
            own_const_offsets = np.cumsum([0] + [_value_size(c) for c in own_consts])
            consts = [(int(const_offsets[const_position[id(c)]]), int(own_const_offsets[j]),
                       _value_size(c)) for j, c in enumerate(own_consts)]
            layout = KernelLayout(int(coef_offsets[-1]) + which, directory_offset, which,
                                  self.layout.record_size, self.layout.piece_size,
                                  self.layout.element_dims, self.layout.b_offsets,
                                  self.layout.shift_offsets)
            kernel = build_wrapper(address, len(self.spaces), arg_tables, coefs,
                                   int(own_offsets[-1]), consts, int(own_const_offsets[-1]),
                                   layout, two_sided=which == 1, histories=hist,
                                   fixed=constant_values)
            actives = [coef_position[id(own[j])] for j in active]
            return kernel, np.array(actives + [len(self.coefficients) + which], dtype=np.int8)

        self._integrals: list[_Integral] = []
        if self.bulk is not None:
            cpp = self.bulk._cpp_object
            for integral_type in fem.IntegralType:
                for address, active, i, _ in _kernels(self.bulk.ufcx_form, self.bulk.module,
                                                       integral_type):
                    entities = np.asarray(cpp.domains(integral_type, i), dtype=np.int32)
                    plain = np.array(active, dtype=np.int8)
                    if integral_type != fem.IntegralType.cell:
                        if cut_cells_only:
                            raise ValueError("a form on the cut cells only has cell integrals")
                        self._integrals.append(_Integral(integral_type, address, plain,
                                                         entities=entities))
                        continue
                    kernel, actives = wrapper(self.bulk_ufl, self.bulk.ufcx_form, address,
                                              active, 0)
                    if not cut_cells_only:
                        self._integrals.append(_Integral(integral_type, address, plain,
                                                         xfem_cells_of=entities))
                    self._integrals.append(_Integral(integral_type, kernel.address, actives,
                                                     xfem_cells_of=entities, wrapper=kernel))
        if self.crack is not None:
            for integral_type in fem.IntegralType:
                found = _kernels(self.crack.ufcx_form, self.crack.module, integral_type)
                if found and integral_type != fem.IntegralType.interior_facet:
                    raise RuntimeError(f"crack part compiled to {integral_type} integrals")
                for address, active, _, sid in found:
                    kernel, actives = wrapper(self.crack_ufl, self.crack.ufcx_form, address,
                                              active, 1)
                    self._integrals.append(_Integral(fem.IntegralType.cell, kernel.address,
                                                     actives, crack_id=sid, wrapper=kernel))
        self._record_space = fem.functionspace(mesh, ("DG", 0))
        self._needs_permutations = (self.bulk is not None
                                    and self.bulk._cpp_object.needs_facet_permutations)

    @property
    def rank(self) -> int:
        """Number of arguments of the form."""
        return len(self.spaces)


class Form(fem.Form):
    """The dolfinx Form of a :class:`CompiledForm` on one crack state.

    It is an ordinary dolfinx Form for ``assemble_*``, ``apply_lifting`` and SNES; it keeps
    alive the compiled form and the crack state's data (record numbers and records).
    """

    def __init__(self, cpp_form, compiled: CompiledForm, enrichment: Enrichment, data: tuple):
        super().__init__(cpp_form)
        self.compiled, self.enrichment = compiled, enrichment
        self._data = data


def compile_form(form: ufl.Form, space: EnrichedFunctionSpace, *, histories=(),
                 form_compiler_options: dict | None = None, jit_options: dict | None = None,
                 fixed: dict | None = None, cut_cells_only: bool = False) -> CompiledForm:
    """Compile a UFL form with bulk and crack integrals on an enriched space, once.

    Timed as ``~XFEM: compile form``.

    Args:
        form: the UFL form, on the fields of ``space.function_space`` (see the module
            docstring for what fields and restrictions mean on cut cells and cracks).
        space: the enriched space.
        histories: the :class:`~dolfinx_xfem.xfem.history.InterfaceHistory` objects whose
            ``function`` crack integrals use.
        form_compiler_options: passed to FFCx.
        jit_options: passed to FFCx's JIT.
        fixed: Function → (pieces × dofs) values: coefficients that, on the p-th piece of
            every cell (side p of a crack), are the polynomial with row p's values in the
            piece's reference coordinates (e.g. the point selectors of
            :class:`~dolfinx_xfem.xfem.evaluate.QuadratureEvaluator`).
        cut_cells_only: integrate the bulk cell integrals over the XFEM cells only.
    """
    with dolfinx.common.Timer("~XFEM: compile form"):
        return CompiledForm(form, space, histories, form_compiler_options, jit_options, fixed,
                            cut_cells_only)


def form(form: ufl.Form, enrichment: Enrichment, *, histories=(),
         form_compiler_options: dict | None = None, jit_options: dict | None = None) -> Form:
    """Compile and create in one call, for a single crack state (like :func:`dolfinx.fem.form`).

    Where cracks change, compile once with :func:`compile_form` and call :func:`create_form`
    for each state instead.
    """
    compiled = compile_form(form, enrichment.space, histories=histories,
                            form_compiler_options=form_compiler_options,
                            jit_options=jit_options)
    return create_form(compiled, enrichment)


def _record_index(space, cells: np.ndarray) -> fem.Function:
    """DG0 function holding, in each listed cell, its record number (−1 elsewhere)."""
    index = fem.Function(space, name="xfem_record")
    index.x.array[:] = -1.0
    index.x.array[cells] = np.arange(len(cells))
    index.x.scatter_forward()
    return index


def create_form(compiled: CompiledForm, enrichment: Enrichment) -> Form:
    """The dolfinx Form of ``compiled`` on the crack state of ``enrichment``; no compilation.

    Timed as ``~XFEM: create form``.

    Raises:
        ValueError: if the enrichment is of another space, or a history is on another crack
            state (call its ``update`` first).
        NotImplementedError: for bulk facet integrals over XFEM cells (not supported yet).
    """
    with dolfinx.common.Timer("~XFEM: create form"):
        return _create_form(compiled, enrichment)


def _create_form(compiled: CompiledForm, enrichment: Enrichment) -> Form:
    if enrichment.space is not compiled.space:
        raise ValueError("create_form: the enrichment is of another enriched space than the "
                         "compiled form's")
    for h in compiled.histories:
        if h.enrichment is not enrichment:
            raise ValueError(f"history '{h.function.name}' is on another crack state; call "
                             "its update(enrichment) first")
    mesh = enrichment.space.function_space.mesh
    layout = compiled.layout
    bulk_index = _record_index(compiled._record_space, enrichment.xfem_cells)
    crack_index = _record_index(compiled._record_space, enrichment.interface_cells)
    bulk_records = layout.records(enrichment.pieces, enrichment.reference_pieces,
                                  enrichment.shifts)
    crack_records = layout.records(enrichment.interface_pieces, enrichment.interface_reference,
                                   enrichment.interface_shifts)
    records = [fem.Constant(mesh, r if r.size else np.zeros(1))
               for r in (bulk_records, crack_records)]
    sizes = [max(bulk_records.size, 1), max(crack_records.size, 1)] + [
        max(h.values.size, 1) for h in compiled.histories]
    directory_offset = int(np.sum([_value_size(c) for c in compiled.constants]))
    starts = (directory_offset + 2 + len(compiled.histories)
              + np.concatenate([[0], np.cumsum(sizes)[:-1]]))
    directory = fem.Constant(mesh, starts.astype(np.float64))
    segment_ids = {sid: data.segment_ids(enrichment) for sid, data in
                   compiled._crack_data.items()}

    integrals: dict = {}
    for itg in compiled._integrals:
        entries = integrals.setdefault(itg.integral_type, [])
        if itg.crack_id is not None:
            cells = enrichment.interface_cells
            if itg.crack_id != -1:
                cells = cells[segment_ids[itg.crack_id] == itg.crack_id]
        elif itg.xfem_cells_of is not None:
            in_xfem = enrichment.xfem_cell_marker[itg.xfem_cells_of]
            cells = itg.xfem_cells_of[in_xfem if itg.wrapper is not None else ~in_xfem]
        else:
            # (cell, local facet) pairs, one pair per facet and side
            if enrichment.xfem_cell_marker[itg.entities.reshape(-1, 2)[:, 0]].any():
                raise NotImplementedError("bulk facet integrals on cells next to a crack are "
                                          "not supported yet")
            cells = itg.entities.ravel()
        # dolfinx numbers a form's integrals 0, 1, … in the order they are given.
        entries.append((len(entries), itg.address, np.ascontiguousarray(cells, dtype=np.int32),
                        itg.active))

    cpp_form = fem.form_cpp_class(np.float64)(
        [V._cpp_object for V in compiled.spaces], integrals,
        [c._cpp_object for c in compiled.coefficients]
        + [bulk_index._cpp_object, crack_index._cpp_object],
        [c._cpp_object for c in compiled.constants] + [directory._cpp_object]
        + [r._cpp_object for r in records] + [h.constant._cpp_object for h in compiled.histories],
        compiled._needs_permutations, [], mesh._cpp_object)
    return Form(cpp_form, compiled, enrichment,
                (bulk_index, crack_index, directory, records,
                 tuple(h.constant for h in compiled.histories)))
