"""Sphinx configuration of the wavefamily documentation site.

Build (from the repository root; ``pip install -e '.[docs]'`` first)::

    python3 -m sphinx -W --keep-going -b html docs docs/_build/html

``-W`` makes every warning an error: a broken cross-reference, a docstring whose markup does
not parse, or a public name without a docstring fails the build (and CI, ``.ci/run``).
The API pages in ``docs/api/`` are written from the package on every build
(``docs/api/public_api.py``); the chapters are the Markdown files of ``docs/`` (MyST); the
examples in ``examples/`` are shown with their output, run during the build (``docs/examples.md``).
"""

from __future__ import annotations

import inspect
import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))  # document this checkout, not an installed copy
sys.path.insert(0, str(HERE / "api"))
os.environ.setdefault("MPLBACKEND", "Agg")

import public_api  # noqa: E402

import wavefamily  # noqa: E402

project = "wavefamily"
author = "the wavefamily authors"
copyright = "2026, " + author
release = wavefamily.__version__  # the one place: wavefamily/__init__.py
version = ".".join(release.split(".")[:2])

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "sphinx.ext.viewcode",
    "sphinx.ext.intersphinx",
    "examples_ext",
]
sys.path.insert(0, str(HERE))  # examples_ext.py lives beside this file

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
exclude_patterns = ["_build", "notes", "api/public_api.py", "Thumbs.db", ".DS_Store"]

# MyST: the chapters are plain GitHub Markdown; headings get anchors so that chapter#section works
myst_enable_extensions = ["dollarmath", "colon_fence", "deflist"]
myst_heading_anchors = 3

# autodoc + napoleon (numpy-style docstrings)
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "description"
autodoc_typehints_format = "short"
autodoc_preserve_defaults = True
autodoc_inherit_docstrings = False
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_rtype = False
napoleon_use_param = False  # "x : array, shape (3, n)" stays prose (no cross-references made of its words)
napoleon_use_ivar = False
napoleon_preprocess_types = False
# the docstrings use ``x`` for code and `x` (default role) for names: both render as code
default_role = "code"
smartquotes = False  # primes are the paper's: T', P', w'' must not become curly quotes
nitpicky = False  # types in docstrings are prose ("array, shape (3, n)"), not cross-references

intersphinx_mapping = {}  # no network at build time: nothing is fetched

html_theme = "alabaster"
html_title = f"wavefamily {release}"
html_static_path = []
html_theme_options = {"description": "travelling waves of a filament driven by motors", "fixed_sidebar": True}

# docs/filament.md uses H4 under H2 for its worked cases (another chapter's style, legal Markdown)
suppress_warnings = ["myst.header"]
# Types in Attributes sections are prose ("array, shape (n,)"); Sphinx makes a cross-reference of
# each word there and warns when a word ("n", "k", "S") is also an attribute of two classes.
# Those words are not references (nitpicky is off for the same reason): only this warning is off.
suppress_warnings += ["ref.python"]


def _write_api(app):
    public_api.write_pages(HERE / "api")


def _plain_bars(line: str) -> str:
    """Escape ``|`` outside inline literals: the docstrings write |x| for absolute values and
    norms (plain numpy-style text), which reST would read as a substitution."""
    parts = line.split("``")
    for i in range(0, len(parts), 2):  # even parts are outside ``...``
        parts[i] = parts[i].replace("\\|", "|").replace("|", "\\|")
    return "``".join(parts)


_SECTIONS = {"parameters", "returns", "yields", "raises", "attributes", "notes", "examples", "see also",
             "other parameters", "warns", "references", "methods", "warnings"}


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip())


def plain_text_docstring(app, what, name, obj, options, lines):
    """autodoc-process-docstring (run before napoleon): make the package's plain-text docstrings
    valid reST without changing their text.

    * ``|x|`` (absolute values, norms) is escaped outside inline literals;
    * an indented block after a blank line that is indented deeper than the paragraph before it
      (formulas, matrices, aligned tables of equations) becomes a literal block, shown as typed;
    * outside numpy sections (Parameters, Returns, ...), a ``term : text`` line with an indented
      continuation gets the blank lines reST wants around a definition-list item;
    * a data object without a doc comment loses the docstring of its type (``dict``'s).
    """
    if what in ("data", "attribute") and lines and obj is not None and \
            inspect.cleandoc(type(obj).__doc__ or "").splitlines()[:1] == [l.strip() for l in lines[:1]]:
        lines[:] = []
        return
    out: list[str] = []
    literal_indent = None  # indentation of the paragraph that owns the current literal block
    in_section = False
    src = list(lines)
    for i, line in enumerate(src):
        stripped = line.strip()
        nxt = src[i + 1] if i + 1 < len(src) else ""
        if stripped and set(stripped) == {"-"} and out and out[-1].strip().lower() in _SECTIONS:
            in_section = True
        if literal_indent is not None and stripped and _indent(line) <= literal_indent:
            literal_indent = None
        if literal_indent is None and stripped and out and not out[-1].strip():
            prev = next((l for l in reversed(out) if l.strip()), None)
            if prev is not None and _indent(line) > _indent(prev) and not in_section:
                if not prev.rstrip().endswith("::") and not prev.lstrip().startswith((".. ", ">>>")):
                    out += ["::", ""]
                literal_indent = _indent(prev)
            elif prev is not None and prev.rstrip().endswith("::"):
                literal_indent = _indent(prev)
        if literal_indent is None and not in_section and stripped and out and out[-1].strip() \
                and _indent(line) == _indent(out[-1]) and nxt.strip() and _indent(nxt) > _indent(line) \
                and " : " in line and not out[-1].rstrip().endswith("::"):
            out.append("")  # a definition-list term right after a paragraph line
        if literal_indent is None and stripped and not stripped.startswith(">>>"):
            line = _plain_bars(line)
        if out and out[-1].strip() and stripped and literal_indent is None and not in_section \
                and _indent(line) < _indent(out[-1]) and not out[-1].lstrip().startswith((".. ", ":")):
            out.append("")  # an indented block (definition, quote) ends: reST wants a blank line
        out.append(line)
    lines[:] = out


def setup(app):
    app.connect("builder-inited", _write_api)
    app.connect("autodoc-process-docstring", plain_text_docstring, priority=100)  # before napoleon
