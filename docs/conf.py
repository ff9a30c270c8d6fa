"""Sphinx configuration of the dolfinx_xfem documentation.

Build with ``python -m sphinx -W --keep-going -b html docs docs/_build/html``. Before reading
the sources, two sets of pages are written into ``docs/_generated/`` (never edited by hand):

* ``demos/``: every ``demos/demo_*.py`` (jupytext "light" scripts) converted to markdown with
  jupytext, without running it;
* ``api/``: one page per module of the package, found on disk, in two wings: ``api/xfem/``
  (``dolfinx_xfem.xfem``) and ``api/hydrogel/`` (everything else). A package's page lists its
  re-exported names and links them to the module that defines (and documents) them, so each
  object is documented once.
"""

import importlib
import inspect
import pathlib
import sys

DOCS = pathlib.Path(__file__).resolve().parent
ROOT = DOCS.parent
GENERATED = DOCS / "_generated"
PACKAGE = "dolfinx_xfem"
XFEM = f"{PACKAGE}.xfem"

sys.path.insert(0, str(ROOT))  # document the checkout's package

project = "dolfinx_xfem"
author = "the dolfinx_xfem authors"
copyright = "the dolfinx_xfem authors"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]
root_doc = "index"

# MyST: $...$ and $$...$$ math, LaTeX environments, and anchors for headings down to level 3
# (model.md#crack-growth-paper-4-4-4-5, ...).
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence"]
myst_heading_anchors = 3

# autodoc and napoleon (Google-style docstrings); no network, so no intersphinx.
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented_params"
autodoc_preserve_defaults = True
autosummary_generate = False
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True
napoleon_use_rtype = False
napoleon_attr_annotations = True
nitpicky = False

html_theme = "furo"
html_title = "dolfinx_xfem"
html_static_path = []


# ---------------------------------------------------------------------------------------------
# Demos: jupytext "light" scripts to markdown pages, not executed
# ---------------------------------------------------------------------------------------------
def _write_if_changed(path: pathlib.Path, text: str):
    """Write ``text`` to ``path`` unless it holds it already (Sphinx rereads changed files)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    if not path.exists() or path.read_text(encoding="utf-8") != text:
        path.write_text(text, encoding="utf-8")


def _clear_stale(folder: pathlib.Path, keep: set[str]):
    """Remove generated pages in ``folder`` that no longer have a source."""
    if folder.is_dir():
        for path in folder.iterdir():
            if path.is_file() and path.name not in keep:
                path.unlink()


def demo_markdown(script: pathlib.Path) -> str:
    """The MyST markdown page of one demo script, with a note of where it comes from."""
    import jupytext

    notebook = jupytext.read(script, fmt="py:light")
    notebook.metadata = {"jupytext": {"notebook_metadata_filter": "-all",
                                      "cell_metadata_filter": "-all"}}
    text = jupytext.writes(notebook, fmt="md")
    source = script.relative_to(ROOT).as_posix()
    note = (f"\n:::{{note}}\nThis page is the demo script `{source}`, shown as it is and not "
            f"run when the documentation is built. Run it with `python {source}` (or "
            f"`scripts/run_demo.sh {script.stem.removeprefix('demo_')}`).\n:::\n")
    lines = text.splitlines(keepends=True)
    for i, line in enumerate(lines):  # after the title, if the demo starts with one
        if line.startswith("# "):
            lines.insert(i + 1, note)
            break
    else:
        lines.insert(0, f"# {script.stem}\n{note}")
    return "".join(lines)


def generate_demos():
    """Convert every ``demos/demo_*.py`` into ``_generated/demos/<name>.md``."""
    folder = GENERATED / "demos"
    scripts = sorted((ROOT / "demos").glob("demo_*.py"))
    for script in scripts:
        _write_if_changed(folder / f"{script.stem}.md", demo_markdown(script))
    _clear_stale(folder, {f"{script.stem}.md" for script in scripts})


# ---------------------------------------------------------------------------------------------
# API reference: one page per module, in two wings
# ---------------------------------------------------------------------------------------------
def package_modules() -> list[tuple[str, bool]]:
    """(name, is a package) of every public module of the package, from the files on disk."""
    modules = []
    for path in sorted((ROOT / PACKAGE).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        is_package = parts[-1] == "__init__"
        if is_package:
            parts = parts[:-1]
        if any(part.startswith("_") for part in parts):
            continue
        modules.append((".".join(parts), is_package))
    return modules


def _defining_name(package, name: str) -> str:
    """Full name of ``package.name`` in the module that defines it (where it is documented)."""
    obj = getattr(package, name)
    module = getattr(obj, "__module__", None)
    qualname = getattr(obj, "__qualname__", None)
    if (inspect.isclass(obj) or inspect.isfunction(obj)) and module and qualname:
        return f"{module}.{qualname}"
    for submodule in sorted(sys.modules):  # data: the submodule whose __all__ lists it
        if submodule.startswith(package.__name__ + ".") and name in getattr(
                sys.modules[submodule], "__all__", ()):
            if getattr(sys.modules[submodule], name, None) is obj:
                return f"{submodule}.{name}"
    return f"{package.__name__}.{name}"


def api_page(name: str, is_package: bool) -> str:
    """The reStructuredText page of one module."""
    lines = [name, "=" * len(name), "", f".. automodule:: {name}"]
    if not is_package:
        lines += ["   :members:", "   :show-inheritance:", ""]
        return "\n".join(lines)
    lines.append("")
    module = importlib.import_module(name)
    exported = [n for n in getattr(module, "__all__", ()) if not n.startswith("__")]
    if exported:
        lines += [".. rubric:: Names exported here", "",
                  "Each is documented in the module that defines it.", "",
                  ".. autosummary::", ""]
        # relative to the package: autosummary refuses names that repeat the current module
        lines += [f"   ~{_defining_name(module, n).removeprefix(name + '.')}" for n in exported]
        lines.append("")
    return "\n".join(lines)


def generate_api():
    """Write the module pages into ``_generated/api/xfem/`` and ``_generated/api/hydrogel/``."""
    importlib.import_module(PACKAGE)  # loads dolfinx the wheel's way, before anything else
    written = {"xfem": set(), "hydrogel": set()}
    for name, is_package in package_modules():
        wing = "xfem" if name == XFEM or name.startswith(XFEM + ".") else "hydrogel"
        _write_if_changed(GENERATED / "api" / wing / f"{name}.rst", api_page(name, is_package))
        written[wing].add(f"{name}.rst")
    for wing, names in written.items():
        _clear_stale(GENERATED / "api" / wing, names)


def _generate(app):
    generate_demos()
    generate_api()


def setup(app):
    """Write the generated pages before Sphinx looks for source files."""
    app.connect("builder-inited", _generate)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
