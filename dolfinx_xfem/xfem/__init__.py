"""The extended finite element method on dolfinx meshes: cracks, cut cells, enrichment, forms.

A typical set-up reads like dolfinx::

    from dolfinx_xfem import xfem

    cut = xfem.compute_cut(mesh, xfem.Crack(points))
    space = xfem.create_enriched_functionspace(mesh, [element])
    enrichment = xfem.Enrichment(space, cut)
    a = xfem.form(bulk_ufl_form, enrichment, interface=crack_ufl_form)
"""

from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.cut import GEOMETRIC_TOLERANCE, CutData, compute_cut, snap_tips_to_edges
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.forms import form
from dolfinx_xfem.xfem.history import InterfaceHistory
from dolfinx_xfem.xfem.matrices import create_matrix
from dolfinx_xfem.xfem.output import (
    SplitVTXWriter,
    create_split_grid,
    gather_split_grid,
    plot_crack_paths,
)
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace, create_enriched_functionspace

__all__ = [
    "GEOMETRIC_TOLERANCE",
    "Crack",
    "CutData",
    "EnrichedFunctionSpace",
    "Enrichment",
    "InterfaceHistory",
    "SplitVTXWriter",
    "compute_cut",
    "create_enriched_functionspace",
    "create_matrix",
    "create_split_grid",
    "form",
    "gather_split_grid",
    "plot_crack_paths",
    "snap_tips_to_edges",
]
