"""One validation layer and one budget for every entry point of the package.

Every public function, option dataclass and scene field checks its inputs through these helpers,
so that a bad value is refused the same way everywhere: a :class:`ValidationError` (a
``ValueError``; a ``TypeError`` subclass is not used so that callers catch one type) whose message
names the parameter, the value given and what is valid, e.g.::

    links must be an integer in [2, 200000], got 100000000 (a chain of that size needs 71 PiB)

Long computations carry a :class:`Budget`: a cap on iterations (or steps, or nodes) and an
optional wall-time limit, with a progress callback that fires at most every ``progress_every``
seconds.  A solver calls :meth:`Budget.tick` once per unit of work; when the budget is spent the
solver stops and returns (or raises) with a status that says which limit was reached.  Nothing
in the package loops without one.
"""

from __future__ import annotations

import math
import numbers
import sys
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Iterable

__all__ = [
    "ValidationError",
    "BudgetExceeded",
    "Budget",
    "real",
    "integer",
    "boolean",
    "choice",
    "array_real",
    "path_writable",
    "argtype",
]


class ValidationError(ValueError):
    """A parameter is of the wrong type, not finite, out of range or too large.

    Attributes
    ----------
    name : str
        The parameter (``"links"``, ``"scene.chain.links"``, ``"WaveOptions.tol"``).
    value : object
        The value given.
    valid : str
        What would have been accepted.
    """

    def __init__(self, name: str, value: Any, valid: str, reason: str = ""):
        self.name, self.value, self.valid = name, value, valid
        msg = f"{name} must be {valid}, got {value!r}"
        if reason:
            msg += f" ({reason})"
        super().__init__(msg)


def _interval(lo, hi, lo_open, hi_open) -> str:
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f" {'<' if hi_open else '<='} {hi:g}"
    return f" in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"


def real(name: str, value: Any, lo: float | None = None, hi: float | None = None, *,
         lo_open: bool = False, hi_open: bool = False, finite: bool = True) -> float:
    """A real number (bool refused), finite unless ``finite=False``, inside the stated interval.

    Returns the value as a Python float.
    """
    valid = ("a finite real number" if finite else "a real number") + _interval(lo, hi, lo_open, hi_open)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValidationError(name, value, valid)
    v = float(value)
    if math.isnan(v) or (finite and math.isinf(v)):
        raise ValidationError(name, value, valid)
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValidationError(name, value, valid)
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValidationError(name, value, valid)
    return v


def integer(name: str, value: Any, lo: int | None = None, hi: int | None = None, *,
            reason_hi: str = "") -> int:
    """An integer (bool and integral floats such as ``3.0`` refused: an integer field is an integer)."""
    valid = "an integer" + _interval(lo, hi, False, False)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValidationError(name, value, valid)
    v = int(value)
    if lo is not None and v < lo:
        raise ValidationError(name, value, valid)
    if hi is not None and v > hi:
        raise ValidationError(name, value, valid, reason_hi)
    return v


def boolean(name: str, value: Any) -> bool:
    """A ``bool`` (0, 1 and strings are refused); returns it."""
    if not isinstance(value, bool):
        raise ValidationError(name, value, "true or false")
    return value


def choice(name: str, value: Any, choices: Iterable[Any]) -> Any:
    """One of ``choices`` (compared with ``in``); returns it, else a :class:`ValidationError`
    listing the choices."""
    choices = tuple(choices)
    if value not in choices:
        raise ValidationError(name, value, "one of " + ", ".join(repr(c) for c in choices))
    return value


def array_real(name: str, value: Any, *, shape: tuple | None = None, finite: bool = True):
    """A float ndarray (copied), optionally of a given shape (``-1`` matches any length)."""
    import numpy as np

    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValidationError(name, value, "an array of real numbers") from None
    if shape is not None:
        ok = a.ndim == len(shape) and all(s == -1 or s == n for s, n in zip(shape, a.shape))
        if not ok:
            raise ValidationError(name, f"<array of shape {a.shape}>", f"an array of shape {shape}")
    if finite and not np.all(np.isfinite(a)):
        raise ValidationError(name, "<array with non-finite entries>", "an array of finite numbers")
    return a


def path_writable(name: str, path, *, create: bool = True):
    """A directory that exists (created if ``create``) and can be written; checked before computing.

    Returns the :class:`pathlib.Path`.  Raises :class:`ValidationError` naming the folder and why.
    """
    import os
    from pathlib import Path

    p = Path(path)
    try:
        if create:
            p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ValidationError(name, str(path), "a folder that can be created and written",
                              exc.strerror or str(exc)) from None
    if not p.is_dir():
        raise ValidationError(name, str(path), "a folder", "it exists and is not a folder")
    probe = p / f".wavefamily-write-probe-{os.getpid()}"
    try:
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ValidationError(name, str(path), "a folder that can be written", exc.strerror or str(exc)) from None
    return p


def argtype(check: Callable[..., Any], name: str, *, parse: Callable[[str], Any] = float,
            **bounds: Any) -> Callable[[str], Any]:
    """An argparse ``type=`` made from a validator of this module (:func:`real`, :func:`integer`, ...).

    The option's text is parsed by ``parse`` (``float``, ``int``, or a function of the text) and the
    value checked by ``check(name, value, **bounds)``; either failure becomes
    ``argparse.ArgumentTypeError`` worded as a :class:`ValidationError` words it, without the name,
    which argparse puts first ("argument --tol: must be a finite real number in (0, 1), got 0.0"), so
    that a bad option is a usage error (exit 2, one line) before anything is computed.  One converter for
    every command line of the package and its scripts.

    ``argtype(real, "--tol", lo=0, hi=1, lo_open=True, hi_open=True)``;
    ``argtype(integer, "--jobs", parse=int, lo=1)``.
    """
    import argparse

    kind = "a number" if parse is float else "an integer" if parse is int else "valid"

    def convert(text: str) -> Any:
        try:
            value = parse(text)
        except (TypeError, ValueError):
            raise argparse.ArgumentTypeError(f"must be {kind}, got {text!r}") from None
        try:
            return check(name, value, **bounds)
        except ValidationError as exc:
            raise argparse.ArgumentTypeError(str(exc)[len(name) + 1:]) from None

    convert.__name__ = getattr(parse, "__name__", "value")
    return convert


class BudgetExceeded(RuntimeError):
    """Raised by :meth:`Budget.tick` when a limit is reached; solvers catch it and set their status."""

    def __init__(self, what: str, limit, used):
        self.what, self.limit, self.used = what, limit, used
        super().__init__(f"{what} budget of {limit} used up ({used})")


@dataclass
class Budget:
    """Limits on one computation, and its progress reports.

    Parameters
    ----------
    max_units : int or None
        Iterations, steps or nodes allowed (``None``: no cap on units; then ``max_seconds`` must be set).
    max_seconds : float or None
        Wall-time limit in seconds (``None``: none).
    unit : str
        What one tick counts, for messages ("Newton iterations", "steps", "continuation points").
    progress : callable or None or "stderr"
        Called as ``progress(message)`` at most every ``progress_every`` seconds while the
        computation runs; ``"stderr"`` prints there.  ``None``: silent.
    progress_every : float
        Seconds between progress reports.

    A solver calls ``budget.start()`` once and ``budget.tick(n=1, note="")`` per unit of work;
    ``tick`` raises :class:`BudgetExceeded` when ``max_units`` or ``max_seconds`` is passed.
    """

    max_units: int | None = None
    max_seconds: float | None = None
    unit: str = "iterations"
    progress: Callable[[str], None] | str | None = None
    progress_every: float = 10.0
    used: int = field(default=0, init=False)
    _t0: float | None = field(default=None, init=False, repr=False)
    _last: float = field(default=0.0, init=False, repr=False)

    def __post_init__(self):
        if self.max_units is not None:
            integer("Budget.max_units", self.max_units, 1)
        if self.max_seconds is not None:
            real("Budget.max_seconds", self.max_seconds, 0.0, lo_open=True)
        real("Budget.progress_every", self.progress_every, 0.0, lo_open=True)

    def start(self) -> "Budget":
        self.used = 0
        self._t0 = self._last = time.perf_counter()
        return self

    @property
    def elapsed(self) -> float:
        return 0.0 if self._t0 is None else time.perf_counter() - self._t0

    def report(self, message: str) -> None:
        if self.progress is None:
            return
        if self.progress == "stderr":
            print(message, file=sys.stderr, flush=True)
        else:
            self.progress(message)

    def tick(self, n: int = 1, note: "str | Callable[[], str]" = "") -> None:
        """Count ``n`` units (0: only check the wall clock); ``note`` (a string, or a callable
        returning one, evaluated only when a progress line is due) is appended to the line."""
        if self._t0 is None:
            self.start()
        self.used += n
        now = time.perf_counter()
        if self.progress is not None and now - self._last >= self.progress_every:
            self._last = now
            cap = f"/{self.max_units}" if self.max_units is not None else ""
            note = note() if callable(note) else note
            self.report(f"  {self.used}{cap} {self.unit}, {now - self._t0:.1f} s" + (f": {note}" if note else ""))
        if self.max_units is not None and self.used > self.max_units:
            raise BudgetExceeded(self.unit, self.max_units, self.used)
        if self.max_seconds is not None and now - self._t0 > self.max_seconds:
            raise BudgetExceeded("wall-time", f"{self.max_seconds:g} s", f"{now - self._t0:.1f} s")

    def wrap(self, fun: Callable, n: int = 1, note: "str | Callable[..., str]" = "") -> Callable:
        """``fun`` with this budget checked at every call: ``tick(n, note)`` before ``fun(*args)``.

        The one mechanism by which a budget reaches inside a solver that calls back (e.g. the
        right-hand side of ``scipy.integrate.solve_bvp``): :class:`BudgetExceeded` propagates out
        of the solver to the caller, which sets its status.  ``n = 0`` checks the wall clock only
        (when the budget counts other units, e.g. whole BVP solves).  ``note``: a string, or a
        callable ``note(*args)`` evaluated only when a progress line is due.
        """
        if not callable(fun):
            raise ValidationError("Budget.wrap fun", fun, "a callable")
        integer("Budget.wrap n", n, 0)

        def wrapped(*args, **kwargs):
            self.tick(n, (lambda: note(*args)) if callable(note) else note)
            return fun(*args, **kwargs)

        wrapped.__wrapped__ = fun
        return wrapped
