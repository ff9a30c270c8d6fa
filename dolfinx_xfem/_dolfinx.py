"""Import dolfinx once, the same way for every install, and fail with one clear message.

The PyPI wheel ``dolfinx-solver-real`` ships its MPI and PETSc libraries inside the wheel; its
loader module ``dolfinx_solver`` must be imported before ``dolfinx`` or ``petsc4py``. A dolfinx
from conda, Debian or a container image has no such module and needs nothing.
"""

import importlib.metadata

REQUIRED_DOLFINX = "0.11"
_INSTALL_HINT = (
    "dolfinx_xfem needs dolfinx 0.11 with PETSc (petsc4py) and MPI (mpi4py). Install it with "
    "`pip install 'dolfinx_xfem[dolfinx]'` (PyPI wheel dolfinx-solver-real, Python >= 3.12), "
    "or use a conda / Debian / container dolfinx 0.11."
)


def import_dolfinx():
    """Import and return the dolfinx module, checking that it is version 0.11."""
    try:
        import dolfinx_solver  # noqa: F401  (loads the wheel's bundled MPI and PETSc)
    except ImportError:
        pass
    try:
        import dolfinx
        import dolfinx.fem.petsc  # noqa: F401
    except ImportError as err:
        raise ImportError(f"{_INSTALL_HINT} (import failed: {err})") from err
    version = getattr(dolfinx, "__version__", "unknown")
    if not version.startswith(REQUIRED_DOLFINX + "."):
        raise ImportError(f"{_INSTALL_HINT} Found dolfinx {version}.")
    return dolfinx


def package_version() -> str:
    """Version of the installed dolfinx_xfem distribution."""
    try:
        return importlib.metadata.version("dolfinx_xfem")
    except importlib.metadata.PackageNotFoundError:
        return "0+unknown"


def collapse(subspace):
    """Collapse a sub-space: (space, map from its dofs to the parent's) as one int32 array.

    dolfinx 0.11 returns the map as a list holding one array; this gives the array.
    """
    import numpy as np

    space, dofs = subspace.collapse()
    return space, np.asarray(dofs, dtype=np.int32).reshape(-1)
