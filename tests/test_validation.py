"""Bad input gives a ValueError that names what was wrong."""

import dolfinx_xfem as dx
from dolfinx_xfem.bead import BeadStudy, bead_study_to_toml, load_bead_study
from dolfinx_xfem.meshes import BeadGeometry, check_bead_tags, read_bead_mesh

import dataclasses

import dolfinx
import numpy as np
import pytest
from mpi4py import MPI


@pytest.mark.parametrize(("field", "value", "match"), [
    ("shear_modulus", -1.0, r"Material\.shear_modulus = -1\.0 is outside"),
    ("shear_modulus", 0.0, r"Material\.shear_modulus"),
    ("porosity", 1.0, r"Material\.porosity = 1\.0 is outside the allowed range \(0, 1\)"),
    ("porosity", -0.1, r"Material\.porosity"),
    ("fixed_charge_density", -1e-6, r"Material\.fixed_charge_density"),
    ("intrinsic_permeability", float("nan"), r"intrinsic_permeability must be a finite"),
])
def test_bad_material(field, value, match):
    with pytest.raises(ValueError, match=match):
        dx.Material(**{field: value})


def test_bad_environment():
    with pytest.raises(ValueError, match=r"Environment\.external_concentration"):
        dx.Environment(external_concentration=-154e-6)
    with pytest.raises(ValueError, match=r"Environment\.temperature"):
        dx.Environment(temperature=0.0)


def test_bad_time_stepping_and_geometry():
    with pytest.raises(ValueError, match=r"min_step <= initial_step <= max_step"):
        dx.TimeStepping(initial_step=100.0, max_step=1.0)
    with pytest.raises(ValueError, match=r"TimeStepping\.cutback"):
        dx.TimeStepping(cutback=1.0)
    with pytest.raises(ValueError, match=r"core_radius < inner_radius < outer_radius"):
        BeadGeometry(inner_radius=0.6)


@pytest.fixture
def study_file(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(bead_study_to_toml(BeadStudy()))
    return path


def test_toml_round_trip(study_file):
    assert load_bead_study(study_file) == BeadStudy()


def test_missing_toml_key_is_named(study_file):
    text = study_file.read_text()
    lines = text.splitlines()
    shell = lines.index("[materials.shell]")
    lines = [ln for i, ln in enumerate(lines) if not (i > shell and ln.startswith("shear_mod"))]
    study_file.write_text("\n".join(lines))
    with pytest.raises(ValueError, match=r"missing TOML key\(s\) materials\.shell\.shear_modulus"):
        load_bead_study(study_file)


def test_missing_toml_table_is_named(study_file):
    text = study_file.read_text().replace("[loading]\nramp_time", "[other]\nramp_time")
    study_file.write_text(text)
    with pytest.raises(ValueError, match=r"unknown TOML table\(s\) \['other'\]"):
        load_bead_study(study_file)


def test_bad_toml_values_are_named(study_file):
    text = study_file.read_text()
    study_file.write_text(text.replace("porosity = 0.83", "porosity = 1.83", 1))
    with pytest.raises(ValueError, match=r"\[materials\.core\] Material\.porosity = 1\.83"):
        load_bead_study(study_file)
    study_file.write_text(text.replace("ramp_time = 1.0", 'ramp_time = "long"'))
    with pytest.raises(ValueError, match=r"loading\.ramp_time must be a float"):
        load_bead_study(study_file)
    study_file.write_text(text.replace("ramp_time = 1.0", "ramp_time = 1.0\nramp_shape = 2"))
    with pytest.raises(ValueError, match=r"unknown TOML key\(s\) loading\.ramp_shape"):
        load_bead_study(study_file)
    study_file.write_text(text.replace("[geometry]", "[geometry"))
    with pytest.raises(ValueError, match=r"is not valid TOML"):
        load_bead_study(study_file)


def test_cli_reports_a_bad_study(study_file, capsys):
    from dolfinx_xfem.cli import main

    text = study_file.read_text().replace("shear_modulus = 4.0", "shear_modulus = -4.0")
    study_file.write_text(text)
    assert main(["run", str(study_file)]) == 2
    assert "materials.shell" in capsys.readouterr().err


def _write_msh(path, with_groups: bool):
    import gmsh

    gmsh.initialize(interruptible=False)
    gmsh.option.setNumber("General.Terminal", 0)
    try:
        gmsh.model.add("disk")
        disk = gmsh.model.occ.addDisk(0, 0, 0, 0.5, 0.5)
        gmsh.model.occ.synchronize()
        if with_groups:
            gmsh.model.addPhysicalGroup(2, [disk], 1, name="core")
            boundary = [c for _, c in gmsh.model.getBoundary([(2, disk)])]
            gmsh.model.addPhysicalGroup(1, boundary, 10, name="outer")
        gmsh.option.setNumber("Mesh.MeshSizeMax", 0.2)
        gmsh.model.mesh.generate(2)
        gmsh.option.setNumber("Mesh.SaveAll", 0 if with_groups else 1)
        gmsh.write(str(path))
    finally:
        gmsh.finalize()


def test_mesh_without_bead_groups_is_refused(tmp_path):
    path = tmp_path / "disk.msh"
    _write_msh(path, with_groups=True)
    with pytest.raises(ValueError, match=r"lacks the cell physical group\(s\) 'middle' \(tag 2\), "
                                         r"'shell' \(tag 3\)"):
        read_bead_mesh(str(path), MPI.COMM_SELF)
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_SELF, 2, 2)
    with pytest.raises(ValueError, match=r"no cell physical groups; it needs 'core' \(tag 1\)"):
        check_bead_tags(None, None, MPI.COMM_SELF)
    del mesh


def test_problem_refuses_untagged_cells_and_missing_points():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    tags = dolfinx.mesh.meshtags(mesh, 2, cells, np.full_like(cells, 7))
    with pytest.raises(ValueError, match=r"cells have no material: cell tags present \[7\]"):
        dx.SwellingProblem(mesh, tags, {1: dx.Material()}, dx.Environment(), [], [])
    with pytest.raises(ValueError, match=r"point support at \(0\.3, 0\.3\)"):
        dx.locate_point_constraints(mesh, (0.3, 0.3), (0,))
    with pytest.raises(ValueError, match=r"chemical_potential_facets is empty"):
        dx.SwellingProblem(mesh, tags, {7: dx.Material()}, dx.Environment(),
                           np.array([], dtype=np.int32), [])


def test_regions_must_share_the_stress_free_state():
    mesh = dolfinx.mesh.create_unit_square(MPI.COMM_WORLD, 2, 2)
    cells = np.arange(mesh.topology.index_map(2).size_local, dtype=np.int32)
    tags = dolfinx.mesh.meshtags(mesh, 2, cells, (cells % 2 + 1).astype(np.int32))
    materials = {1: dx.Material(), 2: dx.Material(fixed_charge_density=100e-6)}
    with pytest.raises(ValueError, match=r"same osmotic pressure"):
        dx.SwellingProblem(mesh, tags, materials, dx.Environment(), [0], [])


def test_study_needs_the_three_regions():
    with pytest.raises(ValueError, match=r"exactly the regions \['core', 'middle', 'shell'\]"):
        dataclasses.replace(BeadStudy(), materials={"core": dx.Material()})
