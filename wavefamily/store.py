"""The one result store of the package: point memos, sweep points and figure data.

Everything the package keeps on disk between runs goes through this module, so that one set
of rules decides when a stored number may be served again:

* **Keys hold a source fingerprint.**  A record is found under a key made of its inputs *and*
  of :func:`fingerprint` -- a SHA-256 over the source text of the modules that compute it and
  of every ``wavefamily`` module they import, transitively, found by static (AST) analysis of
  the package's files, not by importing them.  Editing any of those files changes the key, so
  a changed solver never reuses numbers made by the old one; editing an unrelated module (the
  CLI, the report writer, another figure) changes nothing.  Imports inside functions count;
  the parent packages' ``__init__.py`` files count (they run on import).  The granularity is
  the module: an edit to a figure's ``plot`` also invalidates its data.
* **The environment is recorded, not keyed.**  Python, numpy, scipy, mpmath versions and the
  platform are stored in every record (:func:`environment`) and shown in REPORT.md, but a new
  numpy does not invalidate results (their accuracy is checked by the tests, not by the cache).
* **Every record is sealed.**  A record is a JSON object whose ``checksum`` is the SHA-256 of
  its canonical JSON text without that field; figure records also hold the SHA-256 and row
  count of each CSV table.  On read the checksums are verified: garbage bytes, a wrong JSON
  type, an edited value, a CSV cut short (even at a row boundary) or a file of another format
  is *not served*; a :class:`StoreWarning` names the file and the caller recomputes it.
* **Writes are atomic.**  Each file is written to a temporary name and moved into place with
  ``os.replace``.  The JSON record of a figure is written last and names the checksums of its
  CSV tables, so the unit "CSV tables + record" is committed by that last rename: a kill at any
  moment leaves either the previous record with its own tables (served), or a record whose
  tables do not match it (detected, recomputed), never a mix that is served.
* **force** recomputes everything, point memos included: with ``force=True`` a record is
  served only if it was written by the same run (``run_id``), e.g. a chain point that two
  figures share, computed once by the first.
"""

from __future__ import annotations

import ast
import csv
import hashlib
import io
import json
import math
import os
import platform
import time
import uuid
import warnings
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = [
    "FORMAT", "StoreWarning", "jsonable", "canonical", "key_of", "fingerprint", "module_closure", "all_modules",
    "environment", "seal", "verify", "write_json", "read_json", "Memo", "write_tables", "read_tables",
    "new_run_id",
]

FORMAT = "wavefamily-store/1"
PACKAGE = "wavefamily"
PACKAGE_ROOT = Path(__file__).resolve().parent


class StoreWarning(UserWarning):
    """A stored record was damaged, edited or incomplete and is being recomputed (names the file)."""


# ---------------------------------------------------------------------------------------------
# canonical JSON and keys


def jsonable(obj):
    """The JSON-able twin of ``obj`` (numpy arrays and scalars to lists and Python numbers)."""
    if isinstance(obj, dict):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return jsonable(obj.tolist())
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (np.floating, float)):
        return float(obj)  # json writes NaN/Infinity and reads them back
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


def canonical(obj) -> str:
    """Canonical JSON text of ``obj``: sorted keys, no spaces, floats by repr (round-trips exactly)."""
    return json.dumps(jsonable(obj), sort_keys=True, separators=(",", ":"))


def key_of(obj) -> str:
    """A stable 16-hex-digit hash of a JSON-able object (a file-name key)."""
    return hashlib.sha256(canonical(obj).encode()).hexdigest()[:16]


def new_run_id() -> str:
    """A token naming one run (what ``force`` accepts as fresh)."""
    return uuid.uuid4().hex[:12]


# ---------------------------------------------------------------------------------------------
# source fingerprints by static import analysis

_PARSED: dict[tuple, frozenset] = {}


def _external_file(name: str) -> Path | None:
    """The source file of a module outside the package (e.g. a user's figure module), or None."""
    import importlib.util
    import sys

    mod = sys.modules.get(name)
    origin = getattr(mod, "__file__", None) if mod is not None else None
    if origin is None and mod is None:
        try:
            spec = importlib.util.find_spec(name)
        except (ImportError, ValueError):
            spec = None
        origin = getattr(spec, "origin", None)
    if origin and str(origin).endswith(".py") and Path(origin).is_file():
        return Path(origin)
    return None


def _module_file(name: str, root: Path) -> Path | None:
    """The file of ``name`` (``wavefamily.x.y``) under ``root`` (the package folder), or None."""
    parts = name.split(".")
    if parts[0] != root.name:
        return _external_file(name)
    base = root.joinpath(*parts[1:])
    if base.with_suffix(".py").is_file() and len(parts) > 1:
        return base.with_suffix(".py")
    if (base / "__init__.py").is_file():
        return base / "__init__.py"
    return None


def _statements(tree):
    """Every statement of a module, nested ones (in functions, classes, if/try/with) included."""
    todo = [tree]
    while todo:
        node = todo.pop()
        yield node
        for field in ("body", "orelse", "finalbody", "handlers", "cases"):
            todo.extend(n for n in getattr(node, field, ()) if isinstance(n, ast.AST))


def _imports(name: str, path: Path, root: Path) -> frozenset:
    """Package modules that the source of ``name`` imports anywhere (functions included)."""
    st = path.stat()
    cache_key = (str(path), st.st_mtime_ns, st.st_size)
    if cache_key in _PARSED:
        return _PARSED[cache_key]
    tree = ast.parse(path.read_bytes(), filename=str(path))
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in _statements(tree):
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            found.add(mod)
            # `from pkg import sub` imports the submodule when there is one
            found.update(f"{mod}.{a.name}" for a in node.names if a.name != "*")
    out = frozenset(m for m in found if m.split(".")[0] == root.name and _module_file(m, root) is not None)
    _PARSED[cache_key] = out
    return out


def module_closure(*modules: str, root: Path | None = None) -> list[str]:
    """Sorted names of ``modules`` and every package module they import, transitively.

    The parent packages of each module are included (their ``__init__`` runs on import).  A
    module outside the package (a user's figure) is included by its source file; of its
    imports, the package's are followed.  Raises ValueError for a module without a source file.
    """
    root = PACKAGE_ROOT if root is None else Path(root)
    todo, seen = list(modules), set()
    while todo:
        m = todo.pop()
        if m in seen:
            continue
        path = _module_file(m, root)
        if path is None:
            raise ValueError(f"{m!r} is not a module of the package in {root}")
        seen.add(m)
        parts = m.split(".")
        if parts[0] == root.name:
            todo.extend(".".join(parts[:i]) for i in range(1, len(parts)))
        todo.extend(_imports(m, path, root))
    return sorted(seen)


def all_modules(root: Path | None = None) -> list[str]:
    """Every module of the package (the widest fingerprint)."""
    root = PACKAGE_ROOT if root is None else Path(root)
    out = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if all(p.isidentifier() for p in parts):
            out.append(".".join(parts))
    return out


def fingerprint(*modules: str, root: Path | None = None) -> str:
    """16 hex digits: SHA-256 over the names and source bytes of :func:`module_closure`."""
    root = PACKAGE_ROOT if root is None else Path(root)
    h = hashlib.sha256()
    for m in module_closure(*modules, root=root):
        h.update(m.encode() + b"\0" + hashlib.sha256(_module_file(m, root).read_bytes()).digest())
    return h.hexdigest()[:16]


def environment() -> dict:
    """Where a record was made (recorded in every record, not part of any key)."""
    import scipy

    try:
        import mpmath

        mp = mpmath.__version__
    except ImportError:  # pragma: no cover - mpmath is a dependency
        mp = None
    return {"python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
            "mpmath": mp, "platform": platform.platform(), "machine": platform.machine(),
            "cpus": os.cpu_count()}


def utc_now() -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())


# ---------------------------------------------------------------------------------------------
# sealed JSON records


def _checksum(record: dict) -> str:
    body = {k: v for k, v in record.items() if k != "checksum"}
    return hashlib.sha256(canonical(body).encode()).hexdigest()


def seal(record: dict) -> dict:
    """``record`` (JSON-able) with ``format`` and its ``checksum`` added."""
    out = jsonable(dict(record))
    out["format"] = FORMAT
    out["checksum"] = _checksum(out)
    return out


def verify(record) -> str | None:
    """None if ``record`` is a sealed record whose checksum matches, else what is wrong."""
    if not isinstance(record, dict):
        return f"not a JSON object but {type(record).__name__}"
    if record.get("format") != FORMAT:
        return f"format {record.get('format')!r} is not {FORMAT!r}"
    if record.get("checksum") != _checksum(record):
        return "checksum mismatch (edited or damaged)"
    return None


def _write_bytes(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:6]}.tmp")
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)  # atomic: the file is the old whole or the new whole
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text_atomic(path, text: str) -> None:
    """Write a text file atomically (temporary file + ``os.replace``)."""
    _write_bytes(Path(path), text.encode())


def write_json(path, record: dict, indent: int | None = None) -> dict:
    """Seal ``record`` and write it atomically; returns the sealed record."""
    sealed = seal(record)
    _write_bytes(Path(path), json.dumps(sealed, indent=indent, sort_keys=True).encode())
    return sealed


def _warn(path, why: str) -> None:
    warnings.warn(StoreWarning(f"{path}: {why}; not used, recomputing"), stacklevel=3)


def read_json(path, *, expect: dict | None = None, warn: bool = True) -> dict | None:
    """The sealed record at ``path`` if it exists, verifies and matches ``expect``, else None.

    ``expect`` maps field names to required values (e.g. the key); a mismatch there means the
    record belongs to other inputs (no warning).  A damaged record gives a :class:`StoreWarning`.
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        record = json.loads(path.read_bytes().decode("utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        if warn:
            _warn(path, f"unreadable record ({type(exc).__name__})")
        return None
    why = verify(record)
    if why is not None:
        if warn:
            _warn(path, why)
        return None
    for k, v in (expect or {}).items():
        if record.get(k) != jsonable(v):
            return None
    return record


# ---------------------------------------------------------------------------------------------
# point memos


class Memo:
    """Per-point memos in one folder, keyed by (inputs, source fingerprint).

    Parameters
    ----------
    folder : path
        Where the memo files live (created on demand).
    fingerprint : str
        The :func:`fingerprint` of the code that computes the values.
    force : bool
        Recompute every value not written by this run.
    run_id : str
        This run's token (see :func:`new_run_id`).
    """

    def __init__(self, folder, fingerprint: str, *, force: bool = False, run_id: str | None = None):
        self.folder = Path(folder)
        self.fingerprint = fingerprint
        self.force = force
        self.run_id = run_id or new_run_id()
        self.hits = 0
        self.misses = 0

    def path(self, key: dict) -> Path:
        return self.folder / f"memo-{key_of({'key': key, 'fingerprint': self.fingerprint})}.json"

    def __call__(self, key: dict, fn: Callable[[], dict]) -> dict:
        """``fn()`` (a JSON-able dict), served from disk when a verified record exists."""
        path = self.path(key)
        expect = {"key": key, "fingerprint": self.fingerprint}
        if self.force:
            expect["run"] = self.run_id
        rec = read_json(path, expect=expect)
        if rec is not None and isinstance(rec.get("value"), dict):
            self.hits += 1
            return rec["value"]
        value = fn()
        if not isinstance(value, dict):
            raise TypeError(f"memo function for {key} must return a dict, got {type(value).__name__}")
        rec = write_json(path, {"kind": "memo", "key": key, "fingerprint": self.fingerprint, "run": self.run_id,
                                "created": utc_now(), "environment": environment(), "value": value})
        self.misses += 1
        return rec["value"]  # what a later run will read, so that a hit and a miss look the same


# ---------------------------------------------------------------------------------------------
# figure data: CSV tables + a sealed JSON record written last


def _csv_bytes(cols: dict) -> tuple[bytes, int]:
    names = list(cols)
    arrays = [np.asarray(cols[c]) for c in names]
    buf = io.StringIO(newline="")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    n = 0
    numeric = [np.issubdtype(a.dtype, np.number) or a.dtype == bool for a in arrays]
    for row in zip(*arrays):
        w.writerow([repr(float(x)) if num else str(x) for x, num in zip(row, numeric)])
        n += 1
    return buf.getvalue().encode(), n


def write_tables(folder, name: str, tables: dict, record: dict) -> list[Path]:
    """Write ``tables`` as ``folder/NAME__TABLE.csv`` and then the sealed ``folder/NAME.json``.

    ``record`` gets ``tables`` (table -> file, sha256, rows, columns).  The JSON is written last
    (atomically), so it commits the unit.  Returns the paths written, JSON last.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    files, written = {}, []
    for tname, cols in tables.items():
        data, rows = _csv_bytes(cols)
        path = folder / f"{name}__{tname}.csv"
        _write_bytes(path, data)
        files[tname] = {"file": path.name, "sha256": hashlib.sha256(data).hexdigest(), "rows": rows,
                        "columns": list(cols)}
        written.append(path)
    full = dict(record)
    full["tables"] = files
    path = folder / f"{name}.json"
    _write_bytes(path, json.dumps(seal(full), indent=2, sort_keys=True).encode())
    written.append(path)
    return written


def _parse_csv(data: bytes) -> dict:
    rows = list(csv.reader(io.StringIO(data.decode("utf-8"), newline="")))
    header, body = rows[0], rows[1:]
    table = {}
    for j, c in enumerate(header):
        col = [r[j] for r in body]
        try:
            table[c] = np.array([float(x) for x in col])
        except ValueError:
            table[c] = np.array(col)
    return table


def read_tables(folder, name: str, *, expect: dict | None = None) -> tuple[dict, dict] | None:
    """``(tables, record)`` written by :func:`write_tables`, verified, or None.

    None if the record is missing, belongs to other inputs (``expect``), or is damaged: then a
    :class:`StoreWarning` names the file (the record, or the CSV whose checksum or row count
    does not match it).
    """
    folder = Path(folder)
    record = read_json(folder / f"{name}.json", expect=expect)
    if record is None:
        return None
    try:
        tables = {}
        for tname, info in record["tables"].items():
            path = folder / info["file"]
            try:
                data = path.read_bytes()
            except OSError:
                _warn(path, f"table missing (the record {name}.json names it)")
                return None
            if hashlib.sha256(data).hexdigest() != info["sha256"]:
                _warn(path, f"checksum does not match the record {name}.json (cut short, edited or from another run)")
                return None
            table = _parse_csv(data)
            if list(table) != info["columns"] or any(len(v) != info["rows"] for v in table.values()):
                _warn(path, "columns or row count differ from the record")
                return None
            tables[tname] = table
    except (KeyError, TypeError, AttributeError, IndexError, ValueError, UnicodeDecodeError) as exc:
        _warn(folder / f"{name}.json", f"malformed record ({type(exc).__name__}: {exc})")
        return None
    return tables, record

