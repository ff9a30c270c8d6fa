"""The documentation site builds without a warning (sphinx-build -W) and has its pages.

The API reference has a page per module (two wings: the XFEM library and the hydrogel
application) and every demos/demo_*.py becomes a page, converted by docs/conf.py without
running it.
"""

import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).parents[1]

# the modules the site must document, by wing
XFEM_MODULES = ["dolfinx_xfem.xfem"]
HYDROGEL_MODULES = [
    "dolfinx_xfem", "dolfinx_xfem.physics", "dolfinx_xfem.models", "dolfinx_xfem.swelling",
    "dolfinx_xfem.time_stepping", "dolfinx_xfem.materials", "dolfinx_xfem.fracture",
    "dolfinx_xfem.bead", "dolfinx_xfem.bead_pictures", "dolfinx_xfem.bead_results",
    "dolfinx_xfem.sweep", "dolfinx_xfem.reproduction", "dolfinx_xfem.design_map",
    "dolfinx_xfem.plotting",
    "dolfinx_xfem.meshes", "dolfinx_xfem.restart", "dolfinx_xfem.run_folder",
    "dolfinx_xfem.output", "dolfinx_xfem.parameters", "dolfinx_xfem.cli",
    "dolfinx_xfem.logging_utils",
]


def test_docs_build(tmp_path):
    html = tmp_path / "html"
    command = [sys.executable, "-m", "sphinx", "-W", "--keep-going", "-j", "1", "-b", "html",
               "-d", str(tmp_path / "doctrees"), str(ROOT / "docs"), str(html)]
    result = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr

    for page in ("index", "model", "design", "equations", "demos", "api/index", "api/xfem",
                 "api/hydrogel"):
        assert (html / f"{page}.html").is_file(), page
    api = html / "_generated" / "api"
    for wing, modules in (("xfem", XFEM_MODULES), ("hydrogel", HYDROGEL_MODULES)):
        for module in modules:
            page = api / wing / f"{module}.html"
            assert page.is_file(), page
            assert f'id="module-{module}"' in page.read_text(encoding="utf-8"), module
    # every module of the XFEM library has its page, with what it defines
    for path in (ROOT / "dolfinx_xfem" / "xfem").glob("[!_]*.py"):
        assert (api / "xfem" / f"dolfinx_xfem.xfem.{path.stem}.html").is_file(), path
    crack = (api / "xfem" / "dolfinx_xfem.xfem.crack.html").read_text(encoding="utf-8")
    assert 'id="dolfinx_xfem.xfem.crack.Crack"' in crack

    demos = sorted((ROOT / "demos").glob("demo_*.py"))
    assert demos
    index = (html / "demos.html").read_text(encoding="utf-8")
    for demo in demos:
        page = html / "_generated" / "demos" / f"{demo.stem}.html"
        assert page.is_file(), page
        assert f"{demo.stem}.html" in index, demo.stem
        assert f"demos/{demo.name}" in page.read_text(encoding="utf-8")
    assert "\\tag{14}" in (html / "equations.html").read_text(encoding="utf-8")
