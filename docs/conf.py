"""Sphinx configuration: furo theme, MyST Markdown pages, MyST-NB notebooks executed at build."""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
# The package of this checkout, for autodoc and for the tutorials' kernels (which inherit the
# environment), whatever else is installed.
sys.path[:0] = [str(ROOT), str(DOCS / "_ext")]
os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(ROOT),
                                                          os.environ.get("PYTHONPATH")]))
os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")

import auv_formation_env  # noqa: E402

project = "auv-formation-env"
author = "auv-formation-env developers"
copyright = "2026, auv-formation-env developers"
release = version = auv_formation_env.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.viewcode",
    "afe_tables",
]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
# evaluation/report.md is the main job's report, kept as data for the evaluation page's tables.
exclude_patterns = ["_build", "**/.ipynb_checkpoints", "README.md", "evaluation/report.md"]
myst_enable_extensions = ["colon_fence", "dollarmath", "deflist"]
myst_heading_anchors = 3
# Cross-references that do not resolve fail the strict build.
nitpicky = False

# Tutorials: executed on every build; a failing cell fails it.
nb_execution_mode = "force"
nb_execution_raise_on_error = True
nb_execution_timeout = 300
nb_execution_show_tb = True
nb_merge_streams = True
# Markdown outputs (the evaluation report) are parsed as MyST, so their tables render.
nb_render_markdown_format = "myst"

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_mock_imports: list[str] = []
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True

html_theme = "furo"
html_title = "auv-formation-env"
html_static_path = ["_static"]
html_css_files = ["custom.css"]



def _is_rule(line: str) -> bool:
    text = line.strip()
    return bool(text) and set(text) <= {"=", " "} and "==" in text


def _plain_docstrings(app, what, name, obj, options, lines):
    """Docstrings are written for people reading the code: ``|x|`` means a norm, not an RST
    substitution, and a ``===`` field table may have a first column wider than its rule. Escape
    the bars and show such tables (top rule to third rule) as literal blocks; the code stays as
    it is."""
    rules = [i for i, line in enumerate(lines) if _is_rule(line)]
    tables = [(rules[k], rules[k + 2]) for k in range(0, len(rules) - 2, 3)]
    out, i = [], 0
    while i < len(lines):
        table = next(((a, b) for a, b in tables if a == i), None)
        if table:
            out += ["::", ""] + ["    " + line for line in lines[table[0]:table[1] + 1]] + [""]
            i = table[1] + 1
            continue
        out.append(lines[i].replace("|", r"\|"))
        i += 1
    lines[:] = out


def setup(app):
    app.connect("autodoc-process-docstring", _plain_docstrings)
