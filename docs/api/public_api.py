"""The public API of wavefamily, found from the package itself (one place for the docs and tests).

A *public module* is every module of the package whose dotted name has no part starting with an
underscore, less the command-line modules (documented in ``docs/cli.md``) and the figure modules
(run by ``wavefamily reproduce``), plus :mod:`wavefamily._validate`, whose helpers and errors
are part of the contract of every entry point.  A module's *public names* are its ``__all__``;
a module without ``__all__`` exports the names it defines itself (no leading underscore) and
the ones it imports from its own submodules (a package's re-exports).

Each public object is documented once, at its *home*: the module that defines it (its
``__module__``) if that module is public, otherwise the first public module that lists it;
other modules that export it link to the home.  :func:`write_pages` writes one reST page per
public module into ``docs/api/`` (run by ``docs/conf.py`` on every build, so the pages never
lag the code); :func:`undocumented` lists the public functions and classes without a docstring
of their own (the test that fails on one is ``tests/test_docs.py``).
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import inspect
import pkgutil
from pathlib import Path

EXTRA = ["wavefamily._validate"]
SKIP_PARTS = ("cli", "cli_onset", "cli_rotating", "figures", "__main__")

# Section titles of the API index, in reading order (module prefix -> title).
SECTIONS = [
    ("wavefamily", "The top-level package"),
    ("wavefamily.pendulum", "Closed forms: planar branches"),
    ("wavefamily.helix", "Closed forms: helices"),
    ("wavefamily.symbolic", "Symbolic checks"),
    ("wavefamily.units", "Units"),
    ("wavefamily.bvp", "Travelling waves by BVP"),
    ("wavefamily.continuation", "Continuation"),
    ("wavefamily.filament", "The finite filament"),
    ("wavefamily.selection", "Scale selection"),
    ("wavefamily.scene", "Scenes"),
    ("wavefamily.chain", "The bead chain"),
    ("wavefamily.orbits", "Periodic orbits of the chain"),
    ("wavefamily.store", "The result store"),
    ("wavefamily.errors", "Errors and validation"),
    ("wavefamily._validate", "Errors and validation"),
]


def public_modules() -> list[str]:
    """Dotted names of the public modules, sorted (``wavefamily`` first)."""
    import wavefamily

    names = ["wavefamily"]
    for info in pkgutil.walk_packages(wavefamily.__path__, "wavefamily."):
        parts = info.name.split(".")[1:]
        if any(p.startswith("_") for p in parts) or any(p in SKIP_PARTS for p in parts):
            continue
        names.append(info.name)
    return sorted(set(names) | set(EXTRA), key=lambda n: (n != "wavefamily", n))


def exported(modname: str) -> list[str]:
    """The public names of one module (see the module docstring)."""
    mod = importlib.import_module(modname)
    if hasattr(mod, "__all__"):
        return [n for n in mod.__all__ if n != "__version__" or modname == "wavefamily"]
    out = []
    for name, obj in vars(mod).items():
        if name.startswith("_") or inspect.ismodule(obj):
            continue
        home = getattr(obj, "__module__", None)
        if home == modname or (home or "").startswith(modname + "."):
            out.append(name)
    return out


def _object(modname: str, name: str):
    return getattr(importlib.import_module(modname), name)


def api() -> dict[str, dict[str, str]]:
    """``{module: {name: home module}}`` for every public module and name."""
    mods = public_modules()
    table = {m: {n: "" for n in exported(m)} for m in mods}
    first: dict[int, str] = {}
    for m in mods:  # constants: the deepest public module that lists the same object
        for n in table[m]:
            obj = _object(m, n)
            key = id(obj)
            if key not in first or first[key].count(".") < m.count("."):
                first[key] = m
    for m in mods:
        for n in table[m]:
            obj = _object(m, n)
            if inspect.ismodule(obj):
                table[m][n] = obj.__name__
                continue
            home = getattr(obj, "__module__", None) if (inspect.isclass(obj) or callable(obj)) else None
            if home not in table or n not in table[home]:
                home = first[id(obj)]
            table[m][n] = home
    return table


def own_doc(obj) -> str:
    """The object's own docstring ('' for none, an inherited one or a dataclass's generated one)."""
    doc = obj.__dict__.get("__doc__") if inspect.isclass(obj) else getattr(obj, "__doc__", None)
    doc = inspect.cleandoc(doc) if isinstance(doc, str) else ""
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc.startswith(obj.__name__ + "("):
        return ""  # what @dataclass writes when there is no docstring
    if inspect.isclass(obj) and issubclass(obj, enum.Enum) and doc in ("An enumeration.", ""):
        return ""
    return doc


def undocumented() -> list[str]:
    """Public functions and classes (at their home) and public modules without a docstring."""
    bad = []
    for m, names in api().items():
        if not own_doc(importlib.import_module(m)):
            bad.append(m)
        for n, home in names.items():
            obj = _object(m, n)
            if home == m and (inspect.isclass(obj) or inspect.isfunction(obj)) and not own_doc(obj):
                bad.append(f"{m}.{n}")
    return bad


def _kind(obj) -> str:
    if inspect.isclass(obj):
        return "exception" if issubclass(obj, BaseException) else "class"
    if inspect.isfunction(obj) or inspect.isbuiltin(obj) or callable(obj):
        return "function"
    return "data"


def _role(obj) -> str:
    return {"class": "class", "exception": "exc", "function": "func", "data": "data"}[_kind(obj)]


def page(modname: str, names: dict[str, str]) -> str:
    """The reST source of one module's page."""
    title = f"``{modname}``"
    lines = [f".. This page is written by docs/api/public_api.py on every build: edit that, not this.", "",
             title, "=" * len(title), "", f".. automodule:: {modname}", "   :no-members:", ""]
    here = [n for n, h in names.items() if h == modname]
    elsewhere = [(n, h) for n, h in names.items() if h != modname]
    if elsewhere:
        lines += ["Also exported here (documented where they are defined):", "",
                  ".. list-table::", "   :widths: 30 70", ""]
        for n, h in elsewhere:
            obj = _object(modname, n)
            target = h if inspect.ismodule(obj) else f"{h}.{n}"
            role = "mod" if inspect.ismodule(obj) else _role(obj)
            lines += [f"   * - ``{n}``", f"     - :{role}:`{target}`"]
        lines.append("")
    for n in here:
        obj = _object(modname, n)
        kind = _kind(obj)
        directive = {"class": "autoclass", "exception": "autoexception", "function": "autofunction",
                     "data": "autodata"}[kind]
        lines.append(f".. {directive}:: {modname}.{n}")
        if kind in ("class", "exception"):
            lines += ["   :members:", "   :show-inheritance:"]
            if issubclass(obj, enum.Enum):
                lines += ["   :undoc-members:"]
        if kind == "data" and len(repr(obj)) > 70:
            lines.append("   :no-value:")
        lines.append("")
    return "\n".join(lines)


def write_pages(folder: Path) -> list[str]:
    """Write ``folder/<module>.rst`` for every public module and ``folder/index.rst``; return the
    module names.  A page is rewritten only when its text changes (Sphinx then rebuilds only it)."""
    folder = Path(folder)
    table = api()
    wanted = {}
    for m, names in table.items():
        wanted[f"{m}.rst"] = page(m, names)
    sections: dict[str, list[str]] = {}
    for m in table:
        prefix = max((p for p, _ in SECTIONS if m == p or m.startswith(p + ".")), key=len, default="wavefamily")
        title = dict(SECTIONS)[prefix]
        sections.setdefault(title, []).append(m)
    idx = [".. This page is written by docs/api/public_api.py on every build.", "", "API reference",
           "=============", "",
           "Every public name of the package, from its docstring.  Shapes of arrays are stated in each",
           "docstring (points are ``(3, n)``, components first); the paper's equation labels",
           "(e.g. ``Eq. sphericalmotion``) are explained in the chapters (:doc:`equations`).", ""]
    for title in dict.fromkeys(t for _, t in SECTIONS):
        if title not in sections:
            continue
        idx += [title, "-" * len(title), "", ".. toctree::", "   :maxdepth: 1", ""]
        idx += [f"   {m}" for m in sections[title]]
        idx.append("")
    idx += [".. toctree::", "   :hidden:", "", "   equations", ""]
    wanted["index.rst"] = "\n".join(idx)
    wanted["equations.rst"] = equation_page(folder.parent)
    for fname, text in wanted.items():
        path = folder / fname
        if not path.exists() or path.read_text() != text:
            path.write_text(text)
    for stale in folder.glob("wavefamily*.rst"):
        if stale.name not in wanted:
            stale.unlink()
    return list(table)


def equation_page(docs: Path) -> str:
    """reST of the equation-label index: every ``\\label{eq:...}`` of the paper, the chapters of
    ``docs/`` that cite it (``Eq. NAME`` / ``Eqs. NAME``) and the public modules whose docstrings
    do.  Found by search, so a label that no chapter derives shows up as such."""
    import re

    docs = Path(docs)
    paper = docs.parent.parent / "shared" / "paper" / "deutsch-brunner-saxton.tex"
    if not paper.exists():  # the checkout's sibling, or the CI clone's copy beside it
        paper = Path("/work/shared/paper/deutsch-brunner-saxton.tex")
    labels = sorted(set(re.findall(r"\\label\{eq:([^}]*)\}", paper.read_text()))) if paper.exists() else []
    chapters = {p.stem: p.read_text() for p in sorted(docs.glob("*.md"))}

    def cites(text: str, label: str) -> bool:
        return re.search(r"Eqs?\.\s+(?:[A-Za-z_=]+,\s+)*" + re.escape(label) + r"(?![A-Za-z_=])", text) is not None

    lines = [".. This page is written by docs/api/public_api.py on every build.", "", "Equation labels",
             "===============", "",
             "The docstrings and chapters name the paper's equations by their LaTeX labels",
             "(``Eq. sphericalmotion`` is ``\\label{eq:sphericalmotion}`` of the paper).  This table is made",
             "by searching the chapters and the public modules' docstrings for each label.", "",
             ".. list-table::", "   :header-rows: 1", "   :widths: 25 35 40", "",
             "   * - label", "     - chapters", "     - modules"]
    table = api()
    for label in labels:
        where = [f":doc:`/{c}`" for c, text in chapters.items() if cites(text, label)]
        mods = [f":mod:`{m}`" for m in table if cites(inspect.getsource(importlib.import_module(m)), label)]
        lines += [f"   * - ``{label}``", f"     - {', '.join(where) or '(none)'}",
                  f"     - {', '.join(mods) or '(none)'}"]
    if not labels:
        lines += ["   * - (the paper's source was not found)", "     -", "     -"]
    return "\n".join(lines) + "\n"
