"""The figure framework: compute -> cached data -> plot, with resumable per-point memos.

A figure is a module with

``NAME`` : str
    File stem and CLI name, e.g. ``"alpha_vs_e"``.
``PAPER_LABEL`` : str or None
    The paper's label (``"fig:AlphaVsE"``) or None for a figure the package adds.
``TITLE`` : str
    One line for the report.
``params(level) -> dict``
    The JSON-able inputs at ``level`` ("quick" or "full").  The cache key is these inputs and
    the source fingerprint of the module and of every package module it imports
    (:func:`wavefamily.store.fingerprint`): no hand-maintained version number.
``compute(params, ctx) -> FigureData``
    The computation.  Long sweeps call ``ctx.memo(key, fn)`` for each point so that an
    interrupted run resumes without loss, and ``ctx.progress(...)`` to report.
``plot(data, stem) -> None``
    Writes ``stem.with_suffix(".png")`` and ``".pdf"`` from the data alone (no computing).

Data flows one way: params -> compute -> FigureData (cached as CSV + JSON) -> plot.
Storage (keys, checksums, atomic writes) is :mod:`wavefamily.store`'s; this module only adds
the figure-shaped types.
"""

from __future__ import annotations

import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from wavefamily import store
from wavefamily.store import jsonable as _jsonable
from wavefamily.store import key_of  # noqa: F401 - re-exported (the figures' historical import)

LEVELS = ("quick", "full")


@dataclass(frozen=True)
class Comparison:
    """One quantitative statement of the paper beside the package's value.

    Attributes
    ----------
    statement : str
        What the paper says, with its equation or figure label.
    paper : str
        The paper's value as printed (text, e.g. ``"0.05 +- 0.0005"``).
    ours : float or str
        Our value.
    uncertainty : float or None
        Our error estimate (same units as ``ours``), None where it does not apply.
    method : str
        How ours was obtained (solver, resolution, tolerance).
    agrees : bool or None
        Whether ours agrees with the paper within the combined uncertainty (None: no verdict).
        Always computed from numbers of the same run (see :func:`within`), never a literal.
    """

    statement: str
    paper: str
    ours: Any
    uncertainty: float | None
    method: str
    agrees: bool | None = None


@dataclass(frozen=True)
class FigureData:
    """What a figure's computation produced.

    Attributes
    ----------
    tables : dict[str, dict[str, numpy.ndarray]]
        Table name -> column name -> 1-D array; the columns of one table have equal length.
        Each table is written as ``data/NAME__TABLE.csv``.
    meta : dict
        JSON-able record: method, tolerances, run lengths, derived numbers for the report.
    comparisons : tuple[Comparison, ...]
        Paper statements checked by this figure.
    """

    tables: dict
    meta: dict = field(default_factory=dict)
    comparisons: tuple = ()

    def __post_init__(self):
        for tname, cols in self.tables.items():
            lengths = {k: np.asarray(v).shape for k, v in cols.items()}
            n = {s[0] if len(s) == 1 else None for s in lengths.values()}
            if None in n or len(n) > 1:
                raise ValueError(f"table {tname!r}: columns must be 1-D of equal length, got {lengths}")


def within(value, target, tol, *, rel: bool = False) -> bool:
    """The verdict of a Comparison: ``|value - target| <= tol`` (``rel``: ``<= tol |target|``).

    A non-finite ``value`` never agrees.
    """
    value, target, tol = float(value), float(target), float(tol)
    if not np.isfinite(value):
        return False
    bound = tol * abs(target) if rel else tol
    return bool(abs(value - target) <= bound)


class Context:
    """What a figure's ``compute`` gets: progress reporting and per-point memos.

    Parameters
    ----------
    name : str
        The figure's NAME.
    cache_dir : pathlib.Path
        Folder for memos of this figure (created on demand).
    stream : file-like or None
        Where progress lines go (stderr by default; None silences them).
    fingerprint : str or None
        Source fingerprint that keys the memos (default: that of the whole package, which is
        safe but invalidates on any edit; ``reproduce`` passes the figure's).
    force : bool
        Recompute every memo not written by this run (``run_id``).
    run_id : str or None
        Token of the run (memos it wrote are fresh under ``force``).
    """

    def __init__(self, name: str, cache_dir: Path, stream=sys.stderr, *, fingerprint: str | None = None,
                 force: bool = False, run_id: str | None = None):
        self.name = name
        self.cache_dir = Path(cache_dir)
        self.stream = stream
        self.t0 = time.perf_counter()
        self.force = force
        self.run_id = run_id or store.new_run_id()
        if fingerprint is None:
            fingerprint = store.fingerprint(*store.all_modules())
        self._memo = store.Memo(self.cache_dir, fingerprint, force=force, run_id=self.run_id)

    @property
    def fingerprint(self) -> str:
        return self._memo.fingerprint

    @property
    def memo_hits(self) -> int:
        return self._memo.hits

    @property
    def memo_misses(self) -> int:
        return self._memo.misses

    def progress(self, message: str, done: int | None = None, total: int | None = None) -> None:
        """Print one progress line: ``[name] done/total message (elapsed)``."""
        if self.stream is None:
            return
        count = f" {done}/{total}" if done is not None and total is not None else ""
        elapsed = time.perf_counter() - self.t0
        print(f"  [{self.name}]{count} {message} ({elapsed:.1f} s)", file=self.stream, flush=True)

    def memo(self, key: dict, fn: Callable[[], dict]) -> dict:
        """Return ``fn()``, cached on disk under ``key`` (a JSON-able dict) and this context's fingerprint.

        The result must be a JSON-able dict (arrays are stored as lists and come back as lists).
        A finished point is not recomputed (an interrupted sweep resumes where it stopped) unless
        its source changed, its record fails its checksum (a :class:`wavefamily.store.StoreWarning`
        names the file) or ``force`` is set.
        """
        return self._memo(key, fn)

    def probe(self, key: dict) -> dict | None:
        """The stored value of ``key`` (as :meth:`memo` would return it), or None: nothing is
        computed or written.  For a figure that computes its missing points elsewhere (in
        parallel) and then stores each through :meth:`memo`."""

        class _Miss(Exception):
            pass

        def miss():
            raise _Miss

        try:
            return self._memo(key, miss)
        except _Miss:
            return None

    def shared(self, name: str, *sources: str) -> "Context":
        """A Context for memos shared between figures: folder ``cache/NAME`` beside this one's,
        keyed by the fingerprint of ``sources`` (the modules that compute them); same stream,
        clock, force and run."""
        ctx = Context(name, self.cache_dir.parent / name, stream=self.stream, fingerprint=store.fingerprint(*sources),
                      force=self.force, run_id=self.run_id)
        ctx.t0 = self.t0
        return ctx


def write_data(data: FigureData, data_dir: Path, name: str, record: dict) -> list[Path]:
    """Write every table as CSV and then the sealed record (meta, comparisons, provenance, the
    CSVs' checksums) as JSON, each atomically, the JSON last (:func:`wavefamily.store.write_tables`)."""
    full = dict(record)
    full["meta"] = _jsonable(data.meta)
    full["comparisons"] = [_jsonable(asdict(c)) for c in data.comparisons]
    return store.write_tables(data_dir, name, data.tables, full)


def read_data(data_dir: Path, name: str, key: str | None = None) -> tuple[FigureData, dict] | None:
    """Read back what :func:`write_data` wrote, verified; None if missing, of another ``key``,
    or damaged (then a :class:`wavefamily.store.StoreWarning` names the file)."""
    got = store.read_tables(data_dir, name, expect=None if key is None else {"key": key})
    if got is None:
        return None
    tables, record = got
    try:
        comps = tuple(Comparison(**c) for c in record.get("comparisons", []))
        return FigureData(tables=tables, meta=record.get("meta", {}), comparisons=comps), record
    except (TypeError, ValueError) as exc:
        store._warn(Path(data_dir) / f"{name}.json", f"malformed record ({exc})")
        return None
