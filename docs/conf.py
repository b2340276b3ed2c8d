"""Sphinx configuration of the shapeplan documentation.

Build (warnings are errors, as in tests/test_docs.py)::

    python -m sphinx -W --keep-going -b html docs docs/_build/html

Sphinx + myst-nb + furo: autodoc writes the API reference from the library's (Google
style) docstrings, and myst-nb executes the tutorials — jupytext ``py:percent`` files —
at every build, so what they print and draw comes from the code.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent

# Document and execute the checkout, not whatever shapeplan is installed: autodoc imports
# from sys.path, the notebook kernels (child processes) read PYTHONPATH.
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), os.environ.get("PYTHONPATH")) if p)
# The kernels must keep matplotlib's inline backend: with MPLBACKEND=Agg the figures are
# silently dropped from the pages.
os.environ.pop("MPLBACKEND", None)

# The tutorials write their meshcat playback here; it is copied to the site's root, so
# docs/_playback/playback/<robot>.html is served as <site>/playback/<robot>.html.
PLAYBACK = DOCS / "_playback"
(PLAYBACK / "playback").mkdir(parents=True, exist_ok=True)

import shapeplan  # noqa: E402  (after the sys.path change above)

project = "shapeplan"
author = "the shapeplan developers"
copyright = "the shapeplan developers"
release = version = shapeplan.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    # MathJax served from the site itself (copied into _static/mathjax), not from a CDN:
    # the pages' equations render offline.
    "sphinx-mathjax-offline",
]

# .md pages are MyST (notebooks when they carry a kernelspec); .py files are jupytext
# py:percent notebooks, executed at build time.
nb_custom_formats = {".py": ["jupytext.reads", {"fmt": "py:percent"}]}
exclude_patterns = ["_build", "_playback", "conf.py", "**/.ipynb_checkpoints"]

nb_execution_mode = "force"
nb_execution_timeout = 300  # [s] per notebook
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# Google-style docstrings, as the library writes them.
napoleon_google_docstring = True
napoleon_numpy_docstring = False
# Attributes as attribute entries: the docstrings' "a, b: ..." lines stay one entry (as
# :ivar: fields, Sphinx would read "a," as a type and "b" as the name).
napoleon_use_ivar = False
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_typehints_description_target = "documented"
autodoc_default_options = {"members": True, "show-inheritance": True}

html_theme = "furo"
html_title = f"shapeplan {release}"
html_extra_path = ["_playback"]
