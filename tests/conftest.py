"""Test set-up: import dolfinx through the package, so the PyPI wheel's loader runs first."""

import dolfinx_xfem  # noqa: F401  (imports dolfinx_solver before dolfinx when it is present)
