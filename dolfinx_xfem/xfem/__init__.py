"""The extended finite element method on dolfinx meshes: cracks, cut cells, enrichment."""

from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.cut import GEOMETRIC_TOLERANCE, CutData, compute_cut, snap_tips_to_edges

__all__ = ["GEOMETRIC_TOLERANCE", "Crack", "CutData", "compute_cut", "snap_tips_to_edges"]
