"""``python -m dolfinx_xfem`` is the ``dolfinx-xfem`` command."""

from dolfinx_xfem.cli import main

import sys

sys.exit(main())
