"""Numba wrapper kernels: an FFCx kernel called on the pieces of a cut cell or across a crack.

For every piece T (sub-triangle, or the whole cell) of an XFEM cell K, the wrapper maps the
parent's local unknowns to T's with a transfer matrix M_T and calls the FFCx kernel of the
plain UFL form on T's coordinates:

    A_K += M_Tᵀ A_T M_T,   b_K += M_Tᵀ b_T,   w_T = M_T w_K.

For a nodal element, B[a, i] = φ_i^K(X_a) with X_a the a-th node of T in K's reference
coordinates: exact, since φ_i^K restricted to T is a polynomial of the same degree. A blocked
element takes B ⊗ I, a mixed element one block per sub-element. In an enriched space the
standard block of a field also receives the enriched unknowns, weighted by the shift
(H_T − H(x_i)) of each node, so that T sees the total field û + Σ φ_i (H_T − H(x_i)) ũ_i;
the enriched block itself is mapped by B.

Across a crack the wrapper calls an FFCx *interior-facet* kernel once per crack segment, with
two pieces whose facet 0 is the segment: the '+' piece on Ω⁺ (restriction 0) and the '−'
piece on Ω⁻ (restriction 1). The two sides' transfer matrices are stacked,
M = [M_+; M_−], so that ``u('+')``, ``u('-')`` and ``jump(u)`` in the UFL form are the faces'
total fields.

Nothing physical happens here: the numbers come from the FFCx kernel of the user's form.
"""

from __future__ import annotations

import dataclasses
import functools

import numba
import numpy as np
from ffcx.codegeneration.utils import numba_ufcx_kernel_signature
from numba.core import types as nbtypes
from numba.extending import intrinsic

__all__ = ["KernelLayout", "SpaceTable", "build_wrapper", "compilation_count"]

_COMPILATIONS = [0]


def compilation_count() -> int:
    """Number of wrapper kernels compiled by numba in this process (for tests and timings)."""
    return _COMPILATIONS[0]


@intrinsic
def _data_pointer(typingctx, array):
    """Pointer to the first element of a contiguous numba array."""
    signature = nbtypes.CPointer(array.dtype)(array)

    def codegen(context, builder, sig, args):
        return context.make_array(sig.args[0])(context, builder, args[0]).data

    return signature, codegen


class SpaceTable:
    """Rows (element, block size, offset, enriched partner offset, shift slot) of one space.

    A plain space is one row; an enriched space has a row per sub-element.
    """

    def __init__(self, rows, dim: int):
        self.rows = np.asarray(rows, dtype=np.int64).reshape(-1, 5)
        self.dim = int(dim)


@dataclasses.dataclass(frozen=True)
class KernelLayout:
    """Where a wrapper finds its data; the same for every crack state of a compiled form.

    Attributes:
        index_offset: position of the cell's record number (a DG0 coefficient) in the packed
            coefficients.
        directory_offset: position, in the packed constants, of the directory: the offsets
            of the bulk records, the crack records and each history's values (read at run
            time, so that a crack state of another size needs no new compile).
        which: 0 for the bulk records, 1 for the crack records.
        record_size: length of one cell's record.
        piece_size: length of one piece's block in a record.
        element_dims: number of nodes of each registered element.
        b_offsets: where each element's transfer matrix starts in a piece block.
        shift_offsets: where each enriched field's shifts start in a piece block.
    """

    index_offset: int
    directory_offset: int
    which: int
    record_size: int
    piece_size: int
    element_dims: np.ndarray
    b_offsets: np.ndarray
    shift_offsets: np.ndarray


@numba.njit(cache=True)
def _transfer(M, rows, piece, element_dims, b_offsets, shift_offsets):
    """Fill M (T's dofs × K's dofs) for one space from the piece record."""
    M[:, :] = 0.0
    for r in range(rows.shape[0]):
        e, bs, off, partner, slot = rows[r, 0], rows[r, 1], rows[r, 2], rows[r, 3], rows[r, 4]
        n = element_dims[e]
        b0 = b_offsets[e]
        for a in range(n):
            for i in range(n):
                B = piece[b0 + a * n + i]
                for c in range(bs):
                    M[off + a * bs + c, off + i * bs + c] = B
                    if partner >= 0:
                        M[off + a * bs + c, partner + i * bs + c] = B * piece[
                            shift_offsets[slot] + i]


def build_wrapper(kernel_address: int, rank: int, arguments: list[SpaceTable],
                  coefficients: list[tuple[SpaceTable, int, int]], kernel_coefficient_size: int,
                  constants: list[tuple[int, int, int]], kernel_constant_size: int,
                  layout: KernelLayout, two_sided: bool = False,
                  histories: list[tuple[int, np.ndarray, int]] = (),
                  fixed: list[tuple[int, np.ndarray]] = ()):
    """Compile the wrapper of one FFCx kernel (rank 0, 1 or 2), as a cell kernel for dolfinx.

    The work is done by one generic cfunc, :func:`_run_packed`, compiled once and cached on
    disk by numba. The wrapper is a cfunc whose only code is a call of it through its
    address, passing the addresses of this kernel's tables (packed by :func:`_pack` and kept
    alive as ``wrapper.tables``): numba links nothing into it, so a wrapper compiles in tens
    of milliseconds, not the second that inlining the generic code cost.

    Args:
        kernel_address: address of the FFCx ``tabulate_tensor_float64``.
        rank: number of arguments of the form.
        arguments: the transfer table of each argument space.
        coefficients: (table, offset in the packed data dolfinx passes, offset in the FFCx
            kernel's own one-sided layout) of each of the kernel's coefficients.
        kernel_coefficient_size: length of the kernel's own one-sided packed coefficients.
        constants: (offset in dolfinx's packed constants, offset in the kernel's, size).
        kernel_constant_size: length of the kernel's own packed constants.
        layout: where the cut data lie.
        two_sided: the FFCx kernel is an interior-facet kernel, called once per record with
            its pieces 0 ('+') and 1 ('−') on facet 0 (the crack segment); otherwise a cell
            kernel called on every piece.
        histories: (offset in the kernel's one-sided coefficients, interpolation matrix
            (nodes × points), slot of its offset in the directory) of each history
            coefficient: its values on record k are L @ values[k], on both sides.
        fixed: (offset in the kernel's one-sided coefficients, values (pieces × dim)) of each
            coefficient that takes the same values on the p-th piece of every record
            (on side p of a crack), whatever the cell: polynomials in the piece's own
            reference coordinates.
    """
    _COMPILATIONS[0] += 1
    dims = [t.dim for t in arguments] + [1] * (2 - rank)
    rows0 = arguments[0].rows if rank > 0 else np.zeros((0, 5), dtype=np.int64)
    rows1 = arguments[1].rows if rank > 1 else np.zeros((0, 5), dtype=np.int64)
    coef_rows = [t.rows for t, _, _ in coefficients]
    coef_table = (np.concatenate(coef_rows) if coef_rows else
                  np.zeros((0, 5), dtype=np.int64)).astype(np.int64)
    # coefficient j: dim, offset in dolfinx's data, offset in the kernel's, first table row
    coef_info = np.array([[t.dim, src, dst, 0] for t, src, dst in coefficients] + [[0, 0, 0, 0]],
                         dtype=np.int64)
    coef_info[:, 3] = np.cumsum([0] + [len(r) for r in coef_rows])
    const_table = np.array(constants, dtype=np.int64).reshape(-1, 3)
    # history h: offset in the kernel's data, directory slot, rows, columns, start in hist_L
    hist_info = np.array([[h[0], h[2], h[1].shape[0], h[1].shape[1], 0] for h in histories]
                         + [[0, 0, 0, 0, 0]], dtype=np.int64)
    hist_info[:, 4] = np.cumsum([0] + [h[1].size for h in histories])
    hist_L = np.concatenate([h[1].ravel() for h in histories] + [np.zeros(1)])
    # fixed coefficient f: offset in the kernel's data, dim, start in fixed_values
    fixed_info = np.array([[dst, table.shape[1], 0] for dst, table in fixed] + [[0, 0, 0]],
                          dtype=np.int64)
    fixed_info[:, 2] = np.cumsum([0] + [table.size for _, table in fixed])
    fixed_values = np.concatenate([table.ravel() for _, table in fixed] + [np.zeros(1)])
    sizes = np.array([
        rank, dims[0], dims[1], 2 if two_sided else 1, len(coefficients),
        int(max([1] + [t.dim for t, _, _ in coefficients])),
        max(kernel_coefficient_size, 1), max(kernel_constant_size, 1), len(histories),
        layout.index_offset, layout.directory_offset, layout.which, layout.record_size,
        layout.piece_size, len(fixed)], dtype=np.int64)
    tables, values = _pack(np.int64(kernel_address), [
        sizes, rows0, rows1, coef_info, coef_table, const_table, hist_info, fixed_info,
        np.asarray(layout.element_dims, dtype=np.int64),
        np.asarray(layout.b_offsets, dtype=np.int64),
        np.asarray(layout.shift_offsets, dtype=np.int64)], [hist_L, fixed_values])
    tables_address, values_address = np.int64(tables.ctypes.data), np.int64(values.ctypes.data)
    run = _run_packed_address()

    @numba.cfunc(_UFCX_SIGNATURE, nopython=True)
    def wrapper(A_, w_, c_, coords_, local_index_, permutation_, custom_data_):
        _call_packed(run, A_, w_, c_, coords_, local_index_, permutation_, tables_address,
                     values_address)

    wrapper.tables = (tables, values)  # the cfunc reads them through their addresses
    return wrapper


@intrinsic
def _call_kernel(typingctx, address, A, w, c, coords, local_index, permutation):
    """Call the ufcx kernel at ``address`` (custom data: a null pointer, unused by FFCx)."""
    signature = nbtypes.void(address, A, w, c, coords, local_index, permutation)

    def codegen(context, builder, sig, args):
        from llvmlite import ir

        void_pointer = ir.IntType(8).as_pointer()
        argument_types = [a.type for a in args[1:]] + [void_pointer]
        function_type = ir.FunctionType(ir.VoidType(), argument_types)
        kernel = builder.inttoptr(args[0], function_type.as_pointer())
        builder.call(kernel, list(args[1:]) + [ir.Constant(void_pointer, None)])
        return context.get_dummy_value()

    return signature, codegen


@numba.njit(cache=True)
def _run(A_, w_, c_, local_index_, permutation_, address, sizes, rows0, rows1, coef_info,
         coef_table, const_table, hist_info, hist_L, fixed_info, fixed_values, element_dims,
         b_offsets, shift_offsets):
    """The wrapper's work (see :func:`build_wrapper`): transfer, call, transfer back."""
    rank, n0, n1, sides = sizes[0], sizes[1], sizes[2], sizes[3]
    num_coefficients, max_coef_dim, w_size, c_size = sizes[4], sizes[5], sizes[6], sizes[7]
    num_histories, index_offset, directory_offset = sizes[8], sizes[9], sizes[10]
    which, record_size, piece_size, num_fixed = sizes[11], sizes[12], sizes[13], sizes[14]
    two_sided = sides == 2
    rows_T = sides * n0 if rank > 0 else 1
    cols_T = sides * n1 if rank > 1 else 1
    w = numba.carray(w_, (index_offset + 1,))
    k = int(w[index_offset])
    directory = numba.carray(c_, (directory_offset + 2 + num_histories,))
    start = int(directory[directory_offset + which]) + k * record_size
    extent = start + record_size
    for r in range(const_table.shape[0]):
        extent = max(extent, const_table[r, 0] + const_table[r, 2])
    for h in range(num_histories):
        extent = max(extent, int(directory[directory_offset + 2 + hist_info[h, 1]])
                     + (k + 1) * hist_info[h, 3])
    c = numba.carray(c_, (extent,))
    record = c[start:start + record_size]
    c_T = np.zeros(c_size)
    for r in range(const_table.shape[0]):
        for m in range(const_table[r, 2]):
            c_T[const_table[r, 1] + m] = c[const_table[r, 0] + m]
    A = numba.carray(A_, (n0, n1))
    A_T = np.zeros((rows_T, cols_T))
    M0 = np.zeros((sides * n0, n0))
    M1 = np.zeros((sides * n1, n1))
    Mc = np.zeros((max_coef_dim, max_coef_dim))
    w_T = np.zeros(sides * w_size)
    coords = np.zeros((sides, 3, 3))
    facet_index = np.zeros(2, dtype=np.int32)
    facet_permutation = np.zeros(2, dtype=np.uint8)
    num_calls = 1 if two_sided else int(record[0])
    for call in range(num_calls):
        for s in range(sides):
            p = s if two_sided else call
            piece = record[1 + p * piece_size:1 + (p + 1) * piece_size]
            for v in range(3):
                coords[s, v, 0] = piece[2 * v]
                coords[s, v, 1] = piece[2 * v + 1]
            for j in range(num_coefficients):
                n, src, dst = coef_info[j, 0], coef_info[j, 1], coef_info[j, 2]
                _transfer(Mc[:n, :n], coef_table[coef_info[j, 3]:coef_info[j + 1, 3]],
                          piece, element_dims, b_offsets, shift_offsets)
                for a in range(n):
                    value = 0.0
                    for i in range(n):
                        value += Mc[a, i] * w[src + i]
                    w_T[sides * dst + s * n + a] = value
            for h in range(num_histories):
                dst, nr, nc, L0 = hist_info[h, 0], hist_info[h, 2], hist_info[h, 3], hist_info[h, 4]
                src = int(c[directory_offset + 2 + hist_info[h, 1]]) + k * nc
                for a in range(nr):
                    value = 0.0
                    for j in range(nc):
                        value += hist_L[L0 + a * nc + j] * c[src + j]
                    w_T[sides * dst + s * nr + a] = value
            for f in range(num_fixed):
                dst, dim, f0 = fixed_info[f, 0], fixed_info[f, 1], fixed_info[f, 2]
                for a in range(dim):
                    w_T[sides * dst + s * dim + a] = fixed_values[f0 + p * dim + a]
            if rank > 0:
                _transfer(M0[s * n0:(s + 1) * n0, :], rows0, piece, element_dims, b_offsets,
                          shift_offsets)
            if rank > 1:
                _transfer(M1[s * n1:(s + 1) * n1, :], rows1, piece, element_dims, b_offsets,
                          shift_offsets)
        A_T[:, :] = 0.0
        if two_sided:
            _call_kernel(address, _data_pointer(A_T), _data_pointer(w_T), _data_pointer(c_T),
                         _data_pointer(coords), _data_pointer(facet_index),
                         _data_pointer(facet_permutation))
        else:
            _call_kernel(address, _data_pointer(A_T), _data_pointer(w_T), _data_pointer(c_T),
                         _data_pointer(coords), local_index_, permutation_)
        if rank == 0:
            A[0, 0] += A_T[0, 0]
        elif rank == 1:
            for i in range(n0):
                value = 0.0
                for a in range(rows_T):
                    value += M0[a, i] * A_T[a, 0]
                A[i, 0] += value
        else:
            tmp = np.zeros((rows_T, n1))
            for a in range(rows_T):
                for j in range(n1):
                    value = 0.0
                    for b in range(cols_T):
                        value += A_T[a, b] * M1[b, j]
                    tmp[a, j] = value
            for i in range(n0):
                for j in range(n1):
                    value = 0.0
                    for a in range(rows_T):
                        value += M0[a, i] * tmp[a, j]
                    A[i, j] += value


_UFCX_SIGNATURE = numba_ufcx_kernel_signature(np.float64, np.float64)
_NUM_INT_TABLES, _NUM_FLOAT_TABLES = 11, 2
_HEADER = 3 + 3 * (_NUM_INT_TABLES + _NUM_FLOAT_TABLES)


def _pack(address, int_tables, float_tables):
    """All of a wrapper's tables in one int64 and one float64 array, with a directory.

    The int64 array starts with its length, the kernel's address and the float array's
    length, then (offset, rows, columns) of every table (the float tables' offsets are into
    the float array); :func:`_run_packed` reads them back.
    """
    ints = [np.asarray(t, dtype=np.int64) for t in int_tables]
    ints = [t.reshape(-1, 1) if t.ndim == 1 else t for t in ints]
    floats = [np.asarray(t, dtype=np.float64).ravel() for t in float_tables]
    header = np.zeros(_HEADER, dtype=np.int64)
    offset = _HEADER
    for j, t in enumerate(ints):
        header[3 + 3 * j:6 + 3 * j] = (offset, t.shape[0], t.shape[1])
        offset += t.size
    float_offset = 0
    for j, t in enumerate(floats):
        header[3 + 3 * (_NUM_INT_TABLES + j):6 + 3 * (_NUM_INT_TABLES + j)] = (
            float_offset, t.size, 1)
        float_offset += t.size
    header[:3] = (offset, address, float_offset)
    return (np.concatenate([header] + [t.ravel() for t in ints]),
            np.concatenate(floats) if floats else np.zeros(1))


@numba.njit(cache=True)
def _int_table(t, j):
    base = 3 + 3 * j
    return t[t[base]:t[base] + t[base + 1] * t[base + 2]].reshape((t[base + 1], t[base + 2]))


@numba.njit(cache=True)
def _vector(t, j):
    base = 3 + 3 * j
    return t[t[base]:t[base] + t[base + 1]]


def _run_packed(A_, w_, c_, coords_, local_index_, permutation_, tables_, values_):
    """:func:`_run` with the tables of :func:`_pack`, as a cfunc (:func:`_run_packed_address`)."""
    t = numba.carray(tables_, (1,))
    t = numba.carray(tables_, (t[0],))
    v = numba.carray(values_, (max(t[2], 1),))
    fl = 3 + 3 * _NUM_INT_TABLES
    hist_L = v[t[fl]:t[fl] + t[fl + 1]]
    fixed_values = v[t[fl + 3]:t[fl + 3] + t[fl + 4]]
    _run(A_, w_, c_, local_index_, permutation_, t[1], _vector(t, 0), _int_table(t, 1),
         _int_table(t, 2), _int_table(t, 3), _int_table(t, 4), _int_table(t, 5),
         _int_table(t, 6), hist_L, _int_table(t, 7), fixed_values, _vector(t, 8),
         _vector(t, 9), _vector(t, 10))


@functools.cache
def _run_packed_address() -> np.int64:
    """The address of :func:`_run_packed` compiled as a cfunc, on first use.

    Compiled when the first wrapper is built, not at import, and loaded from numba's disk
    cache after the first run on a machine.
    """
    signature = nbtypes.void(*_UFCX_SIGNATURE.args[:6], nbtypes.CPointer(nbtypes.int64),
                             nbtypes.CPointer(nbtypes.float64))
    return np.int64(numba.cfunc(signature, nopython=True, cache=True)(_run_packed).address)


@intrinsic
def _call_packed(typingctx, function, A, w, c, coords, local_index, permutation, tables,
                 values):
    """Call :func:`_run_packed` at address ``function`` with the tables at two addresses."""
    signature = nbtypes.void(function, A, w, c, coords, local_index, permutation, tables,
                             values)

    def codegen(context, builder, sig, args):
        from llvmlite import ir

        int_pointer, double_pointer = ir.IntType(64).as_pointer(), ir.DoubleType().as_pointer()
        argument_types = [a.type for a in args[1:7]] + [int_pointer, double_pointer]
        function_type = ir.FunctionType(ir.VoidType(), argument_types)
        target = builder.inttoptr(args[0], function_type.as_pointer())
        builder.call(target, list(args[1:7]) + [builder.inttoptr(args[7], int_pointer),
                                                builder.inttoptr(args[8], double_pointer)])
        return context.get_dummy_value()

    return signature, codegen
