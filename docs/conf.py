"""Sphinx configuration of synth's documentation.

Build (warnings are errors)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import synth

project = "synth"
author = "the synth developers"
copyright = "2026, the synth developers"
release = synth.__version__
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "examples/README.rst", "examples/*.py", "Thumbs.db", ".DS_Store"]
templates_path = ["_templates"]

# --- API reference: every module under synth, found by walking the package
autosummary_generate = True
autosummary_imported_members = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_mock_imports: list[str] = []

# --- numpydoc
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True
# Every numpydoc check except those the current docstrings do not meet yet (remove a code
# from this set once the docstrings are fixed): SA01/EX01/ES01 (See Also, Examples, extended
# summary), PR01/PR04/PR07 (parameters not all documented, typed, described),
# RT01/RT02/RT03 (Returns section missing, named, described), GL08 (no docstring), SS05
# (summary in the third person), GL02 (one-line "#:" comments of module constants), and, for
# docstrings being written in parallel branches now, SS03 (summary ends with a period), SS06
# (one-line summary) and YD01 (Yields section of generators).
NUMPYDOC_NOT_YET = {"SA01", "EX01", "ES01", "PR01", "PR04", "PR07", "RT01", "RT02", "RT03", "GL08",
                    "SS05", "GL02", "SS03", "SS06", "YD01"}
numpydoc_validation_checks = {"all", *NUMPYDOC_NOT_YET}
numpydoc_validation_exclude = {r"\._[a-z]", r"\.__[a-z]+__$"}

# --- Markdown (theory notes)
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# --- gallery of runnable examples
sphinx_gallery_conf = {
    "examples_dirs": "examples",
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "image_scrapers": ("matplotlib",),
    "abort_on_example_error": True,
    "run_stale_examples": False,
    "within_subsection_order": "FileNameSortKey",
    "show_memory": False,
    "matplotlib_animations": False,
}


html_theme = "furo"
html_title = f"synth {release}"
html_static_path: list[str] = []
nitpicky = False
suppress_warnings = ["config.cache"]
