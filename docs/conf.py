"""Sphinx configuration: the Markdown pages through myst-parser, the furo theme, and the
API reference from the packages' docstrings (autodoc + autosummary)."""

import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import cadqn_sb3  # noqa: E402

project = "cadqn-sb3"
author = "the cadqn-sb3 developers"
release = version = cadqn_sb3.__version__
copyright = "the cadqn-sb3 developers, MIT licence"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}  # autosummary writes .rst stubs
root_doc = "index"
exclude_patterns = ["_build"]
templates_path = ["_templates"]  # a class page documents its own members, not torch's

# Markdown: `#anchor` links to every heading down to ###, so a broken anchor is a warning.
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence", "deflist", "attrs_inline"]
suppress_warnings = ["myst.header"]  # pages quote the changelog, whose headings skip levels

autosummary_generate = True
autosummary_imported_members = True
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
autodoc_inherit_docstrings = False  # not Gymnasium's or SB3's docstrings on our overrides
# -n (make docs): every cross-reference must resolve, except into the libraries the
# package builds on, which this offline build does not link to.
nitpick_ignore_regex = [
    (
        r"py:.*",
        r"(numpy|np|torch|nn|gymnasium|gym|stable_baselines3|pettingzoo|collections|pathlib|enum|typing|argparse)(\..*)?",
    ),
    (r"py:class", r"QNetwork|DictReplayBuffer"),  # SB3's, by their short names
    # type aliases and a path constant named in docstrings, not public API
    (r"py:data", r"(cadqn_sb3\.envs\.conflict_env\.)?TeammatePolicy|MissionTeammates|ZOO_DIR|TRACE_KEYS"),
    # the runtime's docstrings name its modules; the reference documents the package's API
    (r"py:mod", r"cadqn_sb3\.runtime\..*"),
    (r"py:attr", r"cadqn_sb3\.runtime\.planner\..*"),
]
napoleon_google_docstring = False
napoleon_numpy_docstring = False

html_theme = "furo"
html_title = f"cadqn-sb3 {release}"
html_static_path: list[str] = []


def _doc_comment(app, what, name, obj, options, lines):
    """A constant re-exported by a package: its ``#:`` comment where it is defined, not the
    docstring of its type (autodoc looks for the comment in the package's ``__init__``)."""
    if what != "data":
        return
    import importlib
    import pkgutil

    from sphinx.pycode import ModuleAnalyzer

    package, _, attr = name.rpartition(".")
    pkg = importlib.import_module(package)
    for info in pkgutil.iter_modules(getattr(pkg, "__path__", []), package + "."):
        module = importlib.import_module(info.name)
        if getattr(module, attr, None) is obj:
            comment = ModuleAnalyzer.for_module(info.name).find_attr_docs().get(("", attr))
            lines[:] = list(comment or [])
            return


def setup(app):
    app.connect("autodoc-process-docstring", _doc_comment)
