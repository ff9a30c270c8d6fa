"""dolfinx_xfem: extended finite elements for dolfinx 0.11, and the swelling hydrogel bead.

The hydrogel model follows Ding, Remij, Remmers, Huyghe, Polymers 2019, 11(5), 926.
"""

from dolfinx_xfem._dolfinx import import_dolfinx, package_version

import_dolfinx()

from dolfinx_xfem.logging_utils import configure_logging  # noqa: E402
from dolfinx_xfem.materials import Environment, Material, ParameterError  # noqa: E402
from dolfinx_xfem.models import CrackFluid, CrackModel, GelFields, SwellingModel  # noqa: E402
from dolfinx_xfem.swelling import (  # noqa: E402
    DisplacementConstraint,
    StepResult,
    SwellingProblem,
    locate_point_constraints,
)
from dolfinx_xfem.time_stepping import (  # noqa: E402
    LoopState,
    StepRecord,
    TimeStepping,
    TimeSteppingError,
    linear_ramp,
    run_time_loop,
)

__version__ = package_version()

__all__ = [
    "CrackFluid",
    "CrackModel",
    "DisplacementConstraint",
    "Environment",
    "GelFields",
    "LoopState",
    "Material",
    "ParameterError",
    "StepRecord",
    "StepResult",
    "SwellingModel",
    "SwellingProblem",
    "TimeStepping",
    "TimeSteppingError",
    "__version__",
    "configure_logging",
    "linear_ramp",
    "locate_point_constraints",
    "run_time_loop",
]
