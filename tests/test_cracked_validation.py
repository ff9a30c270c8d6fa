"""Bad input to the cracked gel is refused with a message that says what is allowed."""

import dolfinx_xfem as dx
from dolfinx_xfem import CrackFluid, CrackModel, xfem
from dolfinx_xfem.physics.cohesive import CohesiveLaw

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


def test_cracks_need_a_crack_model():
    mesh, tags = square()
    with pytest.raises(ValueError, match="cracks need a crack_model"):
        dx.SwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), [], [],
                           cracks=[xfem.Crack([[-0.1, 0.5], [0.5, 0.5]])])


def test_crack_model_rejects_negative_history():
    with pytest.raises(ValueError, match="initial_largest_opening must be >= 0"):
        CrackModel(initial_largest_opening=-1.0)


def test_cohesive_law_must_suit_every_material():
    mesh, tags = square()
    brittle = dx.Material(ultimate_strength=0.5, fracture_toughness=1e-6)
    with pytest.raises(ValueError, match=r"material 1: CohesiveLaw.initial_opening .* must be far"):
        dx.SwellingProblem(mesh, tags, {1: brittle}, dx.Environment(), [], [],
                           crack_model=CrackModel(CohesiveLaw()),
                           cracks=[xfem.Crack([[-0.1, 0.5], [0.5, 0.5]])])


def test_update_cracks_needs_a_crack_model():
    mesh, tags = square()
    bath = dolfinx.mesh.locate_entities_boundary(mesh, 1, lambda x: np.isclose(x[1], 1.0))
    problem = dx.SwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), bath, [])
    with pytest.raises(ValueError, match="update_cracks needs a problem with a crack_model"):
        problem.update_cracks([xfem.Crack([[-0.1, 0.5], [0.5, 0.5]])])
