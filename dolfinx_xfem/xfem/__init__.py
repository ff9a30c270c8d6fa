"""The extended finite element method on dolfinx meshes: cracks, cut cells, enrichment, forms.

A typical set-up reads like dolfinx::

    from dolfinx_xfem import xfem

    space = xfem.create_enriched_functionspace(mesh, [element])
    enrichment = xfem.Enrichment(space, xfem.compute_cut(mesh, xfem.Crack(points)))
    dGamma = xfem.crack_measure(mesh)
    compiled = xfem.compile_form(bulk * ufl.dx + crack * dGamma, space)   # once
    a = xfem.create_form(compiled, enrichment)                           # per crack state

and the solution is looked at with :func:`plot_field` (the deformed body, cracks open) or,
for dolfinx's own writers, as the total field of each side, :func:`side_function`.
"""

from dolfinx_xfem.xfem.averaging import NonlocalAverage
from dolfinx_xfem.xfem.checkpoint import Checkpoint, CheckpointError, write_checkpoint
from dolfinx_xfem.xfem.crack import Crack
from dolfinx_xfem.xfem.cut import (
    GEOMETRIC_TOLERANCE,
    MAX_TIP_MOVE,
    CutData,
    check_mesh,
    compute_cut,
    snap_tips_to_edges,
)
from dolfinx_xfem.xfem.enrichment import Enrichment
from dolfinx_xfem.xfem.evaluate import QuadratureEvaluator
from dolfinx_xfem.xfem.fields import SIDES, side_function
from dolfinx_xfem.xfem.forms import (
    CompiledForm,
    CrackSubdomains,
    Form,
    avg,
    compile_form,
    crack_measure,
    crack_normal,
    create_form,
    form,
    jump,
    parent_cell_size,
)
from dolfinx_xfem.xfem.growth import (
    CrackEvent,
    CrackGrowth,
    GrowthCriterion,
    GrowthResult,
    boundary_candidates,
    segment_distance,
)
from dolfinx_xfem.xfem.history import InterfaceHistory
from dolfinx_xfem.xfem.layout import CompressedLayout
from dolfinx_xfem.xfem.matrices import create_matrix
from dolfinx_xfem.xfem.newton import JacobianReuse
from dolfinx_xfem.xfem.output import (
    SplitVTXWriter,
    create_split_grid,
    gather_split_grid,
    plot_crack_paths,
)
from dolfinx_xfem.xfem.pictures import EmptyViewError, Picture, draw_triangles, plot_field
from dolfinx_xfem.xfem.pieces import (
    BodyParts,
    UnsupportedPart,
    check_boundary_cracks,
    check_cut,
    check_supports,
    connected_parts,
    held_points,
    unsupported_parts,
)
from dolfinx_xfem.xfem.problem import NonlinearProblem
from dolfinx_xfem.xfem.spaces import EnrichedFunctionSpace, create_enriched_functionspace

__all__ = [
    "GEOMETRIC_TOLERANCE",
    "MAX_TIP_MOVE",
    "SIDES",
    "BodyParts",
    "Checkpoint",
    "CheckpointError",
    "CompiledForm",
    "CompressedLayout",
    "CrackEvent",
    "CrackGrowth",
    "Crack",
    "CrackSubdomains",
    "CutData",
    "EnrichedFunctionSpace",
    "Enrichment",
    "Form",
    "GrowthCriterion",
    "GrowthResult",
    "InterfaceHistory",
    "JacobianReuse",
    "NonlinearProblem",
    "NonlocalAverage",
    "EmptyViewError", "Picture",
    "QuadratureEvaluator",
    "SplitVTXWriter",
    "UnsupportedPart",
    "avg",
    "boundary_candidates",
    "check_boundary_cracks",
    "check_cut",
    "check_mesh",
    "check_supports",
    "compile_form",
    "compute_cut",
    "connected_parts",
    "crack_measure",
    "crack_normal",
    "create_enriched_functionspace",
    "create_form",
    "create_matrix",
    "create_split_grid",
    "draw_triangles",
    "form",
    "gather_split_grid",
    "held_points",
    "jump",
    "parent_cell_size",
    "plot_field",
    "plot_crack_paths",
    "segment_distance",
    "side_function",
    "snap_tips_to_edges",
    "unsupported_parts",
    "write_checkpoint",
]
