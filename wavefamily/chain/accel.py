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
import math
import os
import shutil
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["available", "load", "load_adaptive", "KERNEL_ENV", "KERNELS", "CStep", "CAdaptive"]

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
    fv = lib.vsbdf2_advance
    fv.restype = I
    fv.argtypes = ([I, I] + [P] * 11 + [Dbl, Dbl, I, Dbl, Dbl, Dbl, Dbl, I] + [P] * 3 + [Dbl, Dbl, Dbl, I])
    return lib


def load():
    """The kernel's ctypes function, built on first use; raises OSError if it cannot be."""
    if "fn" not in _state:
        if "error" in _state:
            raise OSError(_state["error"])
        try:
            lib = _build()
            _state["fn"], _state["vfn"] = lib.sbdf2_step, lib.vsbdf2_advance
        except OSError as exc:
            _state["error"] = (f"compiled chain step unavailable ({exc}); cache folder {_cache_dir()} "
                               f"(set WAVEFAMILY_CACHE to a writable folder); the numpy step runs")
            raise OSError(_state["error"]) from exc
    return _state["fn"]


def load_adaptive():
    """The error-controlled step's ctypes function (``vsbdf2_advance``), built on first use."""
    load()
    return _state["vfn"]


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


class CAdaptive:
    """The compiled error-controlled step bound to one AdaptiveSBDF2 (its model and settings).

    ``advance`` runs AdaptiveSBDF2.step's loop (variable-step SBDF2, Milne estimate, controller,
    rejections) in one C call for as many accepted steps as asked; the state is copied in and the
    new state copied out (the caller owns what it gets), and the integrator's step size, counters
    and last error are synchronised both ways, so that checkpoints and the numpy path see one
    integrator."""

    _ARR = ("r", "r_old", "r_older", "d", "d_old", "lam", "lam_old", "u_old")

    def __init__(self, integ):
        m = integ.model
        self.fn = load_adaptive()
        self.model = m
        N, D = m.N, m.dimension
        self.w = np.ascontiguousarray(m.w, dtype=float)
        self.inv_w = np.ascontiguousarray(m._inv_w, dtype=float)
        self.kb = np.ascontiguousarray(m.bending.upper_banded(np.zeros(N), 1.0))  # K's band (3, N)
        self.buf = {k: np.zeros((N,) if k.startswith("lam") else (N, D)) for k in self._ARR}
        self.ctl = np.zeros(18)
        self.cnt = np.zeros(8, dtype=np.int64)
        self.work = np.empty(8 * N * D + 15 * N)
        wall = m._wall
        w_on, w_A, w_l = (1, float(wall.strength), float(wall.width)) if wall is not None else (0, 0.0, 1.0)
        ptr = lambda a: a.ctypes.data  # noqa: E731
        self._args = ([N, D] + [ptr(self.buf[k]) for k in self._ARR] + [ptr(self.w), ptr(self.inv_w), ptr(self.kb)]
                      + [float(m._neg_half_fk), float(m._v_s), w_on, w_A, w_l, m.b * m.b, 1e-12 * m.b * m.b, 20]
                      + [ptr(self.ctl), ptr(self.cnt), ptr(self.work)])
        c = self.ctl
        c[4:13] = (integ.rtol, integ.atol, integ.safety, integ.fac_min, integ.fac_max, integ.GROW, integ.dt_max,
                   integ.dt_min, integ.omega0)
        c[16] = integ.GRID

    def advance(self, integ, state: dict, t_until: float, t_stop, slack: float, max_accept: int):
        """(new state, accepted steps, code): code 0, or 2 (wall), 3 / 4 (step below dt_min); the
        state is the last accepted one."""
        b, c, n = self.buf, self.ctl, self.cnt
        for k in self._ARR:
            v = state[k]
            if v is not None:
                np.copyto(b[k], v)
        c[0], c[1] = state["t"], state["h"]
        c[2] = math.nan if state["h_old"] is None else state["h_old"]
        c[3] = integ.dt
        c[14], c[15] = integ.dt_used
        n[0], n[1], n[2:5] = integ.n_steps, integ.n_rejected, 0
        n[5] = state["r_older"] is not None
        code = self.fn(*self._args, float(t_until), math.nan if t_stop is None else float(t_stop), float(slack),
                       int(max_accept))
        integ.dt = float(c[3])
        integ.dt_used = [float(c[14]), float(c[15])]
        integ.n_steps, integ.n_rejected = int(n[0]), int(n[1])
        integ._var["steps"] += int(n[2])
        integ._var["rhs"] += int(n[3])
        integ._var["newton"] += int(n[4])
        acc = int(n[6])
        if acc:
            integ.last_err = None if math.isnan(c[13]) else float(c[13])
            new = {k: b[k].copy() for k in self._ARR}
            new.update(t=float(c[0]), h=float(c[1]), h_old=None if math.isnan(c[2]) else float(c[2]))
        else:
            new = state
        return new, acc, code, float(c[17])
