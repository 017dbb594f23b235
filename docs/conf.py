"""Sphinx configuration of the aiactl documentation site (``make docs``).

Why Sphinx + numpydoc + MyST (and not MkDocs + mkdocstrings): our users come
from python-control, NumPy and SciPy, whose references are Sphinx + numpydoc;
the docstrings are already numpydoc (``help()`` shows the same text as the
site); autodoc/autosummary build the reference from the installed package
and numpydoc checks the sections; MyST lets the existing ``docs/*.md`` be the
user guide unchanged; sphinx-gallery runs the examples and renders their
figures; all four were already in the lock (the ``docs`` extra).

The build is strict: ``make docs`` passes ``-W --keep-going -n`` (warnings are
errors, nitpicky: every cross-reference must resolve).  Generated sources
(``api/``, ``cli.rst``, ``auto_examples/``) are written into this folder by
the build and are not committed.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

import aiactl  # noqa: E402
import api_pages  # noqa: E402
import cli_reference  # noqa: E402

project = "aiactl"
author = "the aiactl developers"
copyright = "the aiactl developers, MIT licence"  # noqa: A001
version = release = aiactl.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
    "xref_public",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "_templates", "_generated", "**/README.md", "auto_examples/*.ipynb",
                    "auto_examples/*.py", "auto_examples/*.zip", "auto_examples/*.md5",
                    "auto_examples/*.json",
                    "figures/**/*.md"]  # generated tables, included by the pages that show them
templates_path = ["_templates"]
nitpicky = True

# -- generated pages: the API reference from __all__, the CLI reference from argparse
api_pages.write_pages(HERE / "api")
cli_reference.write(HERE / "cli.rst")
# the controller field table of core.md, from the C X-macro (tools/field_table.py)
sys.path.insert(0, str(HERE.parent / "tools"))
import field_table  # noqa: E402

field_table.write(HERE / "_generated" / "controller_fields.md")

# -- autodoc / autosummary / numpydoc
autosummary_generate = True
autosummary_imported_members = True
autodoc_typehints = "none"          # the numpydoc sections carry the types
autodoc_member_order = "bysource"
numpydoc_show_class_members = False  # autodoc lists the members; no second table
numpydoc_class_members_toctree = False
numpydoc_attributes_as_param_list = True
numpydoc_xref_param_type = True
numpydoc_xref_ignore = "all"         # only our own types (aliases below) become links
numpydoc_xref_aliases = xref_aliases = {
    name: f"{mod}.{name}" for mod, name, obj in api_pages.public_objects()
    if isinstance(obj, type)
}
# part of what tests/test_docstrings.py enforces, also reported by the build (PR01 is checked
# by the test, which lets record classes document their fields as Attributes)
numpydoc_validation_checks = {"PR02"}

# -- MyST: the user guide
myst_enable_extensions = ["dollarmath", "colon_fence"]
myst_heading_anchors = 4

# -- sphinx-gallery: examples/python, run on every build, figures in the site
sphinx_gallery_conf = {
    "examples_dirs": str(HERE.parent / "examples" / "python"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "plot_gallery": "False" if os.environ.get("AIACTL_DOCS_NO_GALLERY") else "True",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "only_warn_on_example_error": False,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
    "reset_modules": ("matplotlib",),
    "show_memory": False,
    "show_signature": False,
    "image_scrapers": ("matplotlib",),
    "capture_repr": ("_repr_html_",),
}

# -- HTML
html_theme = "alabaster"
html_title = f"aiactl {release}"
html_static_path: list[str] = []
html_theme_options = {
    "description": "Adaptive-interaction PI control of pneumatic actuators",
    "fixed_sidebar": True,
    "page_width": "1100px",
    "sidebar_width": "230px",
}
html_sidebars = {"**": ["about.html", "navigation.html", "relations.html", "searchbox.html"]}
