"""Sphinx configuration: `sphinx-build -W --keep-going -b html docs docs/_build/html`."""

import os
import sys

import navservo

sys.path.insert(0, os.path.dirname(__file__))      # gallery_scraper.py, the gallery's image scraper

project = "navservo"
author = "the navservo authors"
copyright = "the navservo authors"
release = version = navservo.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "myst_parser",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
# docs/results/ holds the tables the benchmarks write; the pages include them.
templates_path = ["_templates"]
exclude_patterns = ["_build", "_templates", "results",
                    "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip"]

myst_enable_extensions = ["colon_fence"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": True, "inherited-members": False, "member-order": "bysource"}
autodoc_typehints = "none"              # the numpydoc sections say the types
numpydoc_show_class_members = False     # autodoc lists the members; numpydoc's own table would repeat them
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": "../examples/gallery",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",        # every plot_*.py runs during the build
    "download_all_examples": False,
    "remove_config_comments": True,
    "matplotlib_animations": False,
    "within_subsection_order": "FileNameSortKey",
    "image_scrapers": ("gallery_scraper.tight",),
}
os.environ.setdefault("MPLBACKEND", "Agg")

html_theme = "pydata_sphinx_theme"
html_title = f"navservo {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    # the pages that are one wide table get the page's width
    "secondary_sidebar_items": {"**": ["page-toc"], "comparison_edge": [], "comparison_own": [], "calibration": []},
    "footer_start": ["copyright"],
    "footer_end": [],
}
html_show_sourcelink = False
html_static_path = ["_static"]
html_css_files = ["navservo.css"]
# The guide's pages have no children to list: no left sidebar there (the API and the gallery keep theirs).
html_sidebars = {page: [] for page in ("index", "quickstart", "theory", "image_servo", "c_library", "metrics", "hybrid",
                                       "robot", "cluster", "performance", "reference")}


def _reexported_data_doc(app, what, name, obj, options, lines):
    """A constant navservo re-exports (``navservo.BLOWUPS``) has no docstring of its own: autodoc would show
    its type's.  Document it by the ``#:`` comment where it is defined."""
    if what != "data" or not name.startswith("navservo."):
        return
    from sphinx.pycode import ModuleAnalyzer

    short = name.rsplit(".", 1)[1]
    for module in ("controller", "geometry", "hybrid", "image_servo", "simulate", "results", "registry"):
        docs = ModuleAnalyzer.for_module(f"navservo.{module}").find_attr_docs()
        if ("", short) in docs:
            lines[:] = [line for line in docs[("", short)] if line.strip()]
            return


def setup(app):
    app.connect("autodoc-process-docstring", _reexported_data_doc)
