"""Bad input to the cracked gel is refused with a message that says what is allowed."""

import dolfinx_xfem as dx
from dolfinx_xfem import CrackedSwellingProblem, CrackFluid, xfem

import numpy as np
import pytest

dolfinx = dx.import_dolfinx()
from mpi4py import MPI  # noqa: E402


def square():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 4, 4)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    return mesh, dolfinx.mesh.meshtags(mesh, 2, cells, np.ones_like(cells))


@pytest.mark.parametrize(("keywords", "message"), [
    ({"leak_off": 0.0}, "leak_off must be positive or None"),
    ({"fluid_viscosity": -1.0}, "fluid_viscosity"),
    ({"continuity_penalty": 0.0}, "continuity_penalty"),
])
def test_crack_fluid_rejects_bad_parameters(keywords, message):
    with pytest.raises(ValueError, match=message):
        CrackFluid(**keywords)


def test_cracked_problem_needs_a_crack():
    mesh, tags = square()
    with pytest.raises(ValueError, match="at least one crack; use SwellingProblem"):
        CrackedSwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), [], [],
                               cracks=[])


def test_cracked_problem_rejects_negative_history():
    mesh, tags = square()
    with pytest.raises(ValueError, match="initial_largest_opening must be >= 0"):
        CrackedSwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), [], [],
                               cracks=[xfem.Crack([[-0.1, 0.5], [0.5, 0.5]])],
                               initial_largest_opening=-1.0)
