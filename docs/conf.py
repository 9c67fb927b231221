"""Sphinx configuration of the arnn-cosim documentation (built offline, warnings as errors).

Build: ``.venv/bin/python -m sphinx -W --keep-going -b html docs build/docs``.  The examples
gallery (``examples/``) runs every example at build time; they build their FMUs into
``build/fmus/`` (``ARNN_COSIM_FMU_DIR`` overrides it), reused while their spec is unchanged.
"""

from __future__ import annotations

import os
import sys
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
os.environ.setdefault("ARNN_COSIM_FMU_DIR", str(ROOT / "build" / "fmus"))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "arnn-cosim"
author = "The arnn-cosim developers"
copyright = "2026, The arnn-cosim developers"
try:
    release = metadata.version("arnn-cosim")
except metadata.PackageNotFoundError:  # pragma: no cover - building from an uninstalled checkout
    release = "unknown"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    # docs/_ext/figures.py: every quoted figure from a record of docs/_data/ ({{ record.figure }})
    "figures",
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "_data", "_ext"]
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist", "substitution"]
myst_heading_anchors = 3

autosummary_generate = True
autodoc_default_options = {"members": True, "show-inheritance": True}
templates_path = ["_templates"]
# Source links only from where an object is defined: a name a package re-exports would otherwise
# link back to an anchor that exists only on the package's page.
viewcode_follow_imported_members = False
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "abort_on_example_error": True,
    # Run every example at every build (they take seconds), so no page shows the output of an
    # older version of the code.
    "run_stale_examples": True,
    "download_all_examples": False,
    "remove_config_comments": True,
    "show_memory": False,
    "reset_modules": ("matplotlib",),
}

# Every internal reference must resolve; names of other projects cannot be checked offline.
nitpicky = True
nitpick_ignore_regex = [
    (r"py:.*", r"(casadi|numpy|np|scipy|fmpy|distributed|dask|matplotlib|pathlib|collections|typing|os|argparse|concurrent|zipfile|sympy|pymoca|tqdm|lxml|ctypes)(\..*)?"),
]


html_theme = "furo"
html_title = f"arnn-cosim {release}"
html_static_path = ["_static"]
