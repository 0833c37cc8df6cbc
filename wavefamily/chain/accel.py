"""Optional compiled SBDF2 step (issue 14): the numpy step's arithmetic in one C call.

Why: at N = 64-128 the numpy step (wavefamily.chain.integrators.SBDF2) spends its ~200 us in
the overhead of ~40 small numpy/LAPACK calls, not in arithmetic (~5 N D flops per call); one C
call per step removes that overhead.  The numpy path stays the reference:
tests/test_chain_accel.py runs both from the same state and asserts agreement to rounding.

How: ``_sbdf2_kernel.c`` (next to this file; standard C99, no dependency) is compiled on first
use with the C compiler Python was built with (``sysconfig``'s CC, else ``cc``) into
``$WAVEFAMILY_CACHE`` (default ``~/.cache/wavefamily``) under a name holding the source's
hash, and loaded with ctypes.  No compiler, a failed build or a non-writable cache: the
accelerator is unavailable (:func:`available` says why) and the numpy path runs.

Use: ``SBDF2(model, dt, kernel="c")`` or the environment variable ``WAVEFAMILY_CHAIN_KERNEL=c``
(then every SBDF2 of the process, e.g. in ``simulate`` and the studies, uses it when it can);
the default is the numpy path.  The kernel covers the fast path (motor, flow, wall); a model
with other terms (``add_force`` terms of other modules) uses the numpy path.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["available", "load", "KERNEL_ENV", "KERNELS"]

KERNEL_ENV = "WAVEFAMILY_CHAIN_KERNEL"
KERNELS = ("numpy", "c")
_SRC = Path(__file__).with_name("_sbdf2_kernel.c")
_state: dict = {}


def _cache_dir() -> Path:
    if os.environ.get("WAVEFAMILY_CACHE"):
        return Path(os.environ["WAVEFAMILY_CACHE"])
    try:
        return Path.home() / ".cache" / "wavefamily"
    except RuntimeError:  # no home directory: the system temp dir
        return Path(tempfile.gettempdir()) / "wavefamily-cache"


def _compiler() -> list[str] | None:
    cc = (sysconfig.get_config_var("CC") or "").split()
    if cc and shutil.which(cc[0]):
        return cc
    for name in ("cc", "gcc", "clang"):
        if shutil.which(name):
            return [name]
    return None


def _build() -> ctypes.CDLL:
    src = _SRC.read_bytes()
    tag = hashlib.sha256(src).hexdigest()[:16]
    out = _cache_dir() / f"sbdf2_kernel_{tag}.so"
    if not out.exists():
        cc = _compiler()
        if cc is None:
            raise OSError("no C compiler found (sysconfig CC, cc, gcc, clang)")
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
        os.close(fd)
        # -O2 without -ffast-math: IEEE arithmetic in the written order (agreement to rounding)
        cmd = cc + ["-O2", "-std=c99", "-fPIC", "-shared", "-o", tmp, str(_SRC), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            os.unlink(tmp)
            raise OSError(f"building the chain kernel failed ({' '.join(cmd)}): {proc.stderr.strip()[:500]}")
        os.replace(tmp, out)  # atomic: concurrent workers never load a half-written library
    lib = ctypes.CDLL(str(out))
    P, I, Dbl = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    fn = lib.sbdf2_step
    fn.restype = I
    fn.argtypes = ([I, I] + [P] * 9 + [Dbl, Dbl, Dbl, I, Dbl, Dbl] + [P] * 3 + [Dbl, Dbl, I] + [P] * 6)
    return lib


def load():
    """The kernel's ctypes function, built on first use; raises OSError if it cannot be."""
    if "fn" not in _state:
        if "error" in _state:
            raise OSError(_state["error"])
        try:
            _state["fn"] = _build().sbdf2_step
        except OSError as exc:
            _state["error"] = (f"compiled chain step unavailable ({exc}); cache folder {_cache_dir()} "
                               f"(set WAVEFAMILY_CACHE to a writable folder); the numpy step runs")
            raise OSError(_state["error"]) from exc
    return _state["fn"]


def available() -> tuple[bool, str]:
    """(whether the compiled kernel can be used, why not / where it is)."""
    try:
        load()
        return True, "compiled kernel loaded"
    except OSError as exc:
        return False, str(exc)


def requested(kernel: str | None) -> str:
    """The kernel asked for: ``kernel`` if given, else $WAVEFAMILY_CHAIN_KERNEL, else "numpy"."""
    k = kernel if kernel is not None else (os.environ.get(KERNEL_ENV) or "numpy").strip().lower()
    if k not in KERNELS:
        from wavefamily._validate import ValidationError

        raise ValidationError("kernel" if kernel is not None else KERNEL_ENV, k, f"one of {KERNELS}")
    return k


class CStep:
    """The compiled fast-path step bound to one SBDF2 (its model, dt and factorisation)."""

    def __init__(self, integrator):
        m = integrator.model
        self.fn = load()
        self.N, self.D = m.N, m.dimension
        self.w = np.ascontiguousarray(m.w, dtype=float)
        self.chol = np.ascontiguousarray(integrator._solve._chol, dtype=float)
        self.two_dt = float(integrator._two_dt)
        self.flow_coef = 2.0 * integrator.dt * m._v_s
        self.nhf = float(m._neg_half_fk)
        wall = m._wall
        self.wall = (1, float(wall.strength), float(wall.width)) if wall is not None else (0, 0.0, 1.0)
        neg_diag_w, off_w, c_w = m._scaled_inv_w(integrator._c)
        self.neg_diag_w = np.ascontiguousarray(neg_diag_w)
        self.off_w = np.ascontiguousarray(off_w)
        self.c_w = np.ascontiguousarray(c_w.ravel())
        self.b2 = m.b * m.b
        self.lim = 1e-12 * self.b2  # ChainModel._project's default tol
        self.work = np.empty(5 * m.N * m.dimension + 5 * m.N)
        # fixed buffers, their addresses taken once (an address lookup costs more than a copy):
        # the state is copied in, the results copied out (the caller owns what it gets)
        N, D = m.N, m.dimension
        self._in = {k: np.empty((N,) if k.startswith("lam") else (N, D)) for k in _IN}
        self._out = [np.empty((N, D)), np.empty(N), np.empty((N, D)), np.empty((N, D))]  # r, lam, u, d
        self.iters = ctypes.c_int(0)
        ptr = lambda a: a.ctypes.data  # noqa: E731
        self._args = ([N, D] + [ptr(self._in[k]) for k in _IN] + [ptr(self.w), ptr(self.chol)]
                      + [self.two_dt, self.flow_coef, self.nhf, *self.wall]
                      + [ptr(self.neg_diag_w), ptr(self.off_w), ptr(self.c_w), self.b2, self.lim, 20, ptr(self.work)]
                      + [ptr(a) for a in self._out] + [ctypes.addressof(self.iters)])

    def __call__(self, state: dict):
        """(r_new, lam_new, u, d_new, iterations), or None if the numpy path must redo the step."""
        for k, buf in self._in.items():
            np.copyto(buf, state[k])
        if self.fn(*self._args) != 0:
            return None
        r, lam, u, d = (a.copy() for a in self._out)
        return r, lam, u, d, self.iters.value


_IN = ("r", "r_old", "d", "d_old", "lam", "lam_old", "u_old")
