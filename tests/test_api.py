"""The public API is what it says it is."""

import importlib
import subprocess
import sys

import pytest

MODULES = ["dolfinx_xfem", "dolfinx_xfem.physics", "dolfinx_xfem.physics.hydrogel",
           "dolfinx_xfem.physics.cohesive", "dolfinx_xfem.physics.crack_flow",
           "dolfinx_xfem.physics.crack_faces", "dolfinx_xfem.models",
           "dolfinx_xfem.materials", "dolfinx_xfem.swelling", "dolfinx_xfem.time_stepping",
           "dolfinx_xfem.meshes", "dolfinx_xfem.bead", "dolfinx_xfem.output",
           "dolfinx_xfem.plotting", "dolfinx_xfem.parameters", "dolfinx_xfem.cli",
           "dolfinx_xfem.logging_utils", "dolfinx_xfem.xfem", "dolfinx_xfem.xfem.crack",
           "dolfinx_xfem.xfem.cut", "dolfinx_xfem.xfem.spaces", "dolfinx_xfem.xfem.enrichment",
           "dolfinx_xfem.xfem.kernels", "dolfinx_xfem.xfem.forms", "dolfinx_xfem.xfem.history",
           "dolfinx_xfem.xfem.matrices", "dolfinx_xfem.xfem.problem",
           "dolfinx_xfem.xfem.evaluate", "dolfinx_xfem.xfem.parallel",
           "dolfinx_xfem.xfem.output", "dolfinx_xfem.xfem.checkpoint", "dolfinx_xfem.restart",
           "dolfinx_xfem.run_folder", "dolfinx_xfem.xfem.pieces"]


@pytest.mark.parametrize("name", MODULES)
def test_all_names_exist(name):
    module = importlib.import_module(name)
    assert module.__doc__
    for attr in module.__all__:
        assert hasattr(module, attr), f"{name}.__all__ lists missing {attr}"


def test_version_from_metadata():
    import dolfinx_xfem

    import importlib.metadata

    assert dolfinx_xfem.__version__ == importlib.metadata.version("dolfinx_xfem")


def test_wrong_dolfinx_gives_one_clear_error():
    code = ("import sys, types; fake = types.ModuleType('dolfinx'); fake.__version__ = '0.9.0';"
            "sys.modules['dolfinx'] = fake; sys.modules['dolfinx.fem'] = fake;"
            "sys.modules['dolfinx.fem.petsc'] = fake;"
            "import dolfinx_xfem")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode != 0
    assert "dolfinx_xfem needs dolfinx 0.11" in result.stderr
    assert "Found dolfinx 0.9.0" in result.stderr


def test_cli_help():
    result = subprocess.run([sys.executable, "-m", "dolfinx_xfem", "run", "--help"],
                            capture_output=True, text=True, check=True)
    assert "TOML" in result.stdout
