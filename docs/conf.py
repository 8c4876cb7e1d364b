"""Sphinx configuration of the rover-soil-env documentation (Furo theme, MyST Markdown pages).

Build (as CI does, warnings are errors)::

    python -m sphinx -W --keep-going -b html docs /tmp/rover-soil-docs
"""

from __future__ import annotations

import importlib.util
import re
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # the checkout's packages win over an installed copy

project = "rover-soil-env"
author = "rover-soil-env developers"
copyright = "2026, rover-soil-env developers"
try:
    release = version("rover-soil-env")
except PackageNotFoundError:  # building from a source tree that is not installed
    release = "0+unknown"
version = release

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# study/headline/ is the output of `rover-soil sweep-report`: its report is a page, the rest are data
exclude_patterns = ["_build", "study/*/results.md", "Thumbs.db", ".DS_Store"]

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 3  # [text](page.md#a-heading) links to headings down to H3

autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autodoc_inherit_docstrings = False  # Gymnasium's and SB3's docstrings are theirs to document
# With only the `docs` extra installed, the modules that need the `rl` or `render` extra are documented
# against stand-ins; with them (the `dev` install, CI), against the real packages.
autodoc_mock_imports = [
    name for name in ("stable_baselines3", "torch", "PIL") if importlib.util.find_spec(name) is None
]
napoleon_google_docstring = True
napoleon_numpy_docstring = True

html_theme = "furo"
html_title = f"rover-soil-env {release}"
html_static_path: list[str] = []


# Docstrings are reStructuredText with Google-style sections (napoleon), except that the env's
# follows Gymnasium in using Markdown headings ("## Rewards") and pipe tables, which the spec
# tables (rover_soil_env.envs.spec) generate: those two constructs are translated here.
_TABLE_RULE = re.compile(r"^\|?\s*:?-{3,}:?\s*(\|\s*:?-{3,}:?\s*)*\|?$")
_HEADING = re.compile(r"^(\s*)#{1,6}\s+(.+?)\s*$")


def _cells(row: str) -> list[str]:
    row = row.strip()
    row = row[1:] if row.startswith("|") else row
    row = row[:-1] if row.endswith("|") and not row.endswith("\\|") else row
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", row)]


def markdown_to_rst(lines: list[str]) -> list[str]:
    """``lines`` with Markdown pipe tables as ``list-table`` directives and headings as rubrics."""
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        is_table = line.strip().startswith("|") and i + 1 < len(lines) and _TABLE_RULE.match(lines[i + 1].strip())
        if is_table:
            indent = line[: len(line) - len(line.lstrip())]
            rows = [_cells(line)]
            i += 2
            while i < len(lines) and lines[i].strip().startswith("|"):
                rows.append(_cells(lines[i]))
                i += 1
            out += [f"{indent}.. list-table::", f"{indent}   :header-rows: 1", ""]
            for row in rows:
                out += [f"{indent}   * - {row[0] or ' '}"] + [f"{indent}     - {c or ' '}" for c in row[1:]]
            out.append("")
            continue
        heading = _HEADING.match(line)
        out += [f"{heading.group(1)}.. rubric:: {heading.group(2)}", ""] if heading else [line]
        i += 1
    return out


def _process_docstring(app, what, name, obj, options, lines: list[str]) -> None:
    lines[:] = markdown_to_rst(lines)


def setup(app):
    app.connect("autodoc-process-docstring", _process_docstring)
