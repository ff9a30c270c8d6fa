"""``python -m dolfinx_xfem`` is the ``dolfinx-xfem`` command."""

import sys

from dolfinx_xfem.cli import main

sys.exit(main())
