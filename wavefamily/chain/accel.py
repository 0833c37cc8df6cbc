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

Four entry points, each the numpy path's loop in one call (issue 14): ``sbdf2_step`` (one fixed
step, :class:`CStep`), ``sbdf2_run`` (simulate's per-sample loop of fixed steps with the sampled
rows, :meth:`CStep.run`: the same steps, so the same trajectory to the bit) and
``vsbdf2_advance`` (the error-controlled step of AdaptiveSBDF2 -- variable-step SBDF2, Milne
estimate, controller, rejections -- and its sampling loop with the dense output,
:class:`CAdaptive`; the same accepted/rejected sequence as the numpy reference, agreeing to
rounding) and ``rk4_run`` (the paper's classical RK4, ``ChainModel.velocity`` four times a step,
and simulate's per-sample loop, :class:`CRK4`; it shares no code with the SBDF2 step, so the RK4
run, the reference of the implicit steps in the work-precision figure, stays independent of
them).  The Python work per step or per sample (~10-40 numpy calls and dict handling) was
what made the compiled step's cost rise with dt and the error-controlled run cost 2-3x the
fixed one.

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

__all__ = ["available", "load", "load_adaptive", "load_rk4", "load_obstacle", "KERNEL_ENV", "KERNELS", "CStep", "CAdaptive", "CRK4"]

KERNEL_ENV = "WAVEFAMILY_CHAIN_KERNEL"
KERNELS = ("numpy", "c")
_SRC = Path(__file__).with_name("_sbdf2_kernel.c")
#: SHA-256 of ``_sbdf2_kernel.c``.  The figures' cache keys (wavefamily.store.fingerprint) hash the
#: Python sources of the modules a figure imports, not this C file; holding its hash here makes
#: every change of the kernel a change of this module, hence of every key whose results it
#: computes.  A kernel whose hash differs is not loaded (the numpy step runs) and
#: tests/test_chain_accel.py fails until this line is updated with the new source.
SOURCE_SHA256 = "97273f61ed5e440f4aca65e9ba9b2340f09209927ce67a6de4c354cb7aa88bf8"
#: the obstacle step (``_obstacle_kernel.c``, :func:`load_obstacle`), recorded alike
_OBST_SRC = Path(__file__).with_name("_obstacle_kernel.c")
OBSTACLE_SOURCE_SHA256 = "32e977a1522501da53d028cc703c7800a8e23fef6ef0327be9288a5067a22eb2"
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


def _compile(src_path: Path, expected: str, stem: str, also=()) -> ctypes.CDLL:
    """The one builder: ``src_path`` (whose SHA-256 must be ``expected``) compiled once into the cache
    as ``<stem>_<tag>.so``, the tag hashing it and the sources it includes (``also``), and loaded."""
    src = src_path.read_bytes()
    digest = hashlib.sha256(src).hexdigest()
    if digest != expected:
        raise OSError(f"{src_path.name} has SHA-256 {digest}, not the {expected} that "
                      "wavefamily.chain.accel records (update it with the kernel: cached "
                      "results are keyed by the Python sources)")
    h = hashlib.sha256(src)
    for extra in also:
        h.update(extra.read_bytes())
    tag = h.hexdigest()[:16]
    out = _cache_dir() / f"{stem}_{tag}.so"
    if not out.exists():
        cc = _compiler()
        if cc is None:
            raise OSError("no C compiler found (sysconfig CC, cc, gcc, clang)")
        out.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(suffix=".so", dir=out.parent)
        os.close(fd)
        # -O2 without -ffast-math: IEEE arithmetic in the written order (agreement to rounding)
        cmd = cc + ["-O2", "-std=c99", "-fPIC", "-shared", "-o", tmp, str(src_path), "-lm"]
        proc = subprocess.run(cmd, capture_output=True, text=True)
        if proc.returncode != 0:
            os.unlink(tmp)
            raise OSError(f"building the chain kernel failed ({' '.join(cmd)}): {proc.stderr.strip()[:500]}")
        os.replace(tmp, out)  # atomic: concurrent workers never load a half-written library
    return ctypes.CDLL(str(out))


def _build() -> ctypes.CDLL:
    # (the tag of this library is the first 16 hex digits of the source's hash, as before)
    lib = _compile(_SRC, SOURCE_SHA256, "sbdf2_kernel")
    P, I, Dbl = ctypes.c_void_p, ctypes.c_int, ctypes.c_double
    fn = lib.sbdf2_step
    fn.restype = I
    fn.argtypes = ([I, I] + [P] * 9 + [Dbl, Dbl, Dbl, I, Dbl, Dbl] + [P] * 3 + [Dbl, Dbl, I] + [P] * 6)
    fv = lib.vsbdf2_advance
    fv.restype = I
    fv.argtypes = [P] * 4  # pointers, ints, scalars (in/out), counters (in/out): the call converts 4 arguments
    fr = lib.sbdf2_run
    fr.restype = I
    fr.argtypes = [P] * 4
    fk = lib.rk4_run
    fk.restype = I
    fk.argtypes = [P] * 4
    return lib


def load():
    """The kernel's ctypes function, built on first use; raises OSError if it cannot be."""
    if "fn" not in _state:
        if "error" in _state:
            raise OSError(_state["error"])
        try:
            lib = _build()
            _state["fn"], _state["vfn"], _state["rfn"] = lib.sbdf2_step, lib.vsbdf2_advance, lib.sbdf2_run
            _state["kfn"] = lib.rk4_run
        except OSError as exc:
            _state["error"] = (f"compiled chain step unavailable ({exc}); cache folder {_cache_dir()} "
                               f"(set WAVEFAMILY_CACHE to a writable folder); the numpy step runs")
            raise OSError(_state["error"]) from exc
    return _state["fn"]


def load_obstacle():
    """The obstacle step's ctypes function (``obstacle_run`` of ``_obstacle_kernel.c``, which includes
    the fixed step's source for its projection and banded solves), built on first use by the same
    builder into the same cache; raises OSError if it cannot be (then the numpy obstacle step runs)."""
    if "ofn" not in _state:
        if "oerror" in _state:
            raise OSError(_state["oerror"])
        try:
            lib = _compile(_OBST_SRC, OBSTACLE_SOURCE_SHA256, "obstacle_kernel", also=(_SRC,))
            fn = lib.obstacle_run
            fn.restype = ctypes.c_int
            fn.argtypes = [ctypes.c_void_p] * 4
            _state["ofn"] = fn
        except OSError as exc:
            _state["oerror"] = (f"compiled obstacle step unavailable ({exc}); cache folder {_cache_dir()} "
                                f"(set WAVEFAMILY_CACHE to a writable folder); the numpy step runs")
            raise OSError(_state["oerror"]) from exc
    return _state["ofn"]


def load_adaptive():
    """The error-controlled step's ctypes function (``vsbdf2_advance``), built on first use."""
    load()
    return _state["vfn"]


def load_run():
    """The fixed step's sampling loop's ctypes function (``sbdf2_run``), built on first use."""
    load()
    return _state["rfn"]


def load_rk4():
    """RK4's sampling loop's ctypes function (``rk4_run``), built on first use."""
    load()
    return _state["kfn"]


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

    _RUN = ("r", "r_old", "d", "d_old", "lam", "lam_old", "u_old")

    def run(self, state: dict, n: int, per_sample: int, rows: np.ndarray, out: np.ndarray):
        """``n`` times: ``per_sample`` steps (this very step, so the trajectory is the one of ``n *
        per_sample`` calls, to the bit), then beads ``rows`` (int64, shape (R,)) of r into ``out[j]``
        (C-contiguous, shape (n, R, D)), in one C call.  (new state, samples written, steps into the
        sample that failed, steps taken, Newton iterations); samples written < n: a step failed (the
        state is the last good one; the numpy path must redo that step)."""
        if not hasattr(self, "_run"):
            N, D = self.N, self.D
            st = {k: np.empty((N,) if k.startswith("lam") else (N, D)) for k in self._RUN}
            scratch = [np.empty((N, D)), np.empty(N), np.empty((N, D)), np.empty((N, D))]
            ptrs = np.array([st[k].ctypes.data for k in self._RUN]
                            + [a.ctypes.data for a in (self.w, self.chol, self.neg_diag_w, self.off_w, self.c_w)]
                            + [0, 0] + [a.ctypes.data for a in scratch] + [self.work.ctypes.data], dtype=np.uintp)
            wall_on, wall_A, wall_l = self.wall
            ip = np.array([N, D, wall_on, 20, 0, 0, 0], dtype=np.intc)
            par = np.array([self.two_dt, self.flow_coef, self.nhf, wall_A, wall_l, self.b2, self.lim])
            cnt = np.zeros(4, dtype=np.int64)
            self._run = (st, scratch, ptrs, ip, par, cnt, tuple(a.ctypes.data for a in (ptrs, ip, par, cnt)),
                         load_run())
        st, _, ptrs, ip, _, cnt, args, fn = self._run
        for k in self._RUN:
            np.copyto(st[k], state[k])
        ip[4], ip[5], ip[6] = rows.size, n, per_sample
        ptrs[12], ptrs[13] = rows.ctypes.data, out.ctypes.data
        fn(*args)
        done, steps, newton, partial = (int(x) for x in cnt)
        new = {k: st[k].copy() for k in self._RUN} if steps else state
        return new, done, partial, steps, newton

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
    rejections) in one C call for as many accepted steps as asked.  The state is copied in and the
    new state copied out: its arrays are views of one fresh block (one copy; the caller owns it),
    and a state passed back as it was returned is copied in as that one block.  The integrator's
    step size, counters and last error are synchronised both ways, so that checkpoints and the
    numpy path see one integrator."""

    _ARR = ("r", "r_old", "r_older", "d", "d_old", "lam", "lam_old", "u_old")

    def __init__(self, integ):
        m = integ.model
        self.fn = load_adaptive()
        N, D = m.N, m.dimension
        ND = N * D
        sizes = [N if k.startswith("lam") else ND for k in self._ARR]
        self.block = np.zeros(sum(sizes))
        o = np.cumsum([0] + sizes).tolist()
        self._slices = [(k, o[i], o[i + 1]) for i, k in enumerate(self._ARR)]
        self.buf = self._views(self.block, N, D)
        self.w = np.ascontiguousarray(m.w, dtype=float)
        self.inv_w = np.ascontiguousarray(m._inv_w, dtype=float)
        self.kb = np.ascontiguousarray(m.bending.upper_banded(np.zeros(N), 1.0))  # K's band (3, N)
        self.work = np.empty(8 * ND + 15 * N)
        self.ctl = np.zeros(32)
        self.cnt = np.zeros(8, dtype=np.int64)
        wall = m._wall
        w_on, w_A, w_l = (1, float(wall.strength), float(wall.width)) if wall is not None else (0, 0.0, 1.0)
        self.ip = np.array([N, D, w_on, 20, 0], dtype=np.intc)  # 20: ChainModel._project's max_iter
        self.ptrs = np.array([self.buf[k].ctypes.data for k in self._ARR]
                             + [a.ctypes.data for a in (self.w, self.inv_w, self.kb, self.work)] + [0, 0],
                             dtype=np.uintp)  # + the sampled rows and their output (per call)
        c = self.ctl
        c[4:13] = (integ.rtol, integ.atol, integ.safety, integ.fac_min, integ.fac_max, integ.GROW, integ.dt_max,
                   integ.dt_min, integ.omega0)
        c[16] = integ.GRID
        c[18:24] = (m._neg_half_fk, m._v_s, w_A, w_l, m.b * m.b, 1e-12 * m.b * m.b)  # _project's default tol
        self._args = tuple(a.ctypes.data for a in (self.ptrs, self.ip, self.ctl, self.cnt))
        self._last = None  # (block, views) of the state last returned
        self._c, self._n = memoryview(self.ctl), memoryview(self.cnt)
        self._shape = (N, D)

    def _views(self, block, N, D):
        return {k: block[a:b].reshape((N,) if k.startswith("lam") else (N, D)) for k, a, b in self._slices}

    def advance(self, integ, state: dict, t_until: float, t_stop, slack: float, max_accept: int):
        """(new state, accepted steps, code, failing dt): code 0, or 2 (wall), 3 / 4 (step below
        dt_min); the state is the last accepted one."""
        c = self._c
        c[24] = t_until
        c[27] = max_accept
        c[28] = 0
        return self._call(integ, state, t_stop, slack)

    def sample(self, integ, state: dict, i0: int, sample_dt: float, n: int, t_stop, slack: float, snap_last: bool,
               rows: np.ndarray, out: np.ndarray):
        """Steps to each sample time (i0 + j) sample_dt, j < n, in turn, writing the dense output of
        ``rows`` (int64, shape (R,)) there into ``out`` (C-contiguous, shape (n, R, D)); ``snap_last``:
        the last sample ends a window (t is set to it).  (new state, accepted steps, code, failing
        dt, samples written)."""
        c = self._c
        c[28] = n
        c[29] = i0
        c[30] = sample_dt
        c[31] = 1.0 if snap_last else 0.0
        self.ip[4] = rows.size
        self.ptrs[12] = rows.ctypes.data
        self.ptrs[13] = out.ctypes.data
        got = self._call(integ, state, t_stop, slack)
        return got + (self._n[7],)

    def _call(self, integ, state, t_stop, slack):
        c, n = self._c, self._n  # memoryviews: element access without numpy scalars
        last = self._last
        if last is not None and all(state[k] is v for k, v in last[1].items()):
            np.copyto(self.block, last[0])  # the state as returned (or changed in place): one copy
        else:
            for k in self._ARR:
                v = state[k]
                if v is not None:
                    np.copyto(self.buf[k], v)
        c[0] = state["t"]
        c[1] = state["h"]
        c[2] = math.nan if state["h_old"] is None else state["h_old"]
        c[3] = integ.dt
        c[14], c[15] = integ.dt_used
        c[25] = math.nan if t_stop is None else t_stop
        c[26] = slack
        n[0] = integ.n_steps
        n[1] = integ.n_rejected
        n[2] = n[3] = n[4] = 0
        n[5] = state["r_older"] is not None
        code = self.fn(*self._args)
        integ.dt = c[3]
        integ.dt_used = [c[14], c[15]]
        integ.n_steps, integ.n_rejected = n[0], n[1]
        v = integ._var
        v["steps"] += n[2]
        v["rhs"] += n[3]
        v["newton"] += n[4]
        acc = n[6]
        if not acc:
            if state["t"] != c[0]:  # (a window end snapped without a step)
                state = dict(state, t=c[0])
            return state, 0, code, c[17]
        integ.last_err = None if math.isnan(c[13]) else c[13]
        out = self.block.copy()
        views = self._views(out, *self._shape)
        self._last = (out, views)
        new = dict(views)
        new.update(t=c[0], h=c[1], h_old=None if math.isnan(c[2]) else c[2])
        return new, acc, code, c[17]


class CRK4:
    """The compiled RK4 steps and sampling loop bound to one RK4 integrator (its model and dt):
    :meth:`run` is ``n`` times ``per_sample`` calls of :meth:`RK4.step` and the sampled rows, in
    one C call (``rk4_run``: ``ChainModel.velocity``'s arithmetic in its order of operations)."""

    def __init__(self, integrator):
        m = integrator.model
        self.fn = load_rk4()
        N, D = m.N, m.dimension
        self.N, self.D = N, D
        # (an empty band, N < 3, gets one unused entry: its pointer must be valid though never read)
        k0, k1, k2 = (np.ascontiguousarray(b if b.size else np.zeros(1), dtype=float) for b in m.bending.bands)
        self._keep = (k0, k1, k2, np.ascontiguousarray(m._inv_w, dtype=float))
        self.r = np.empty((N, D))
        self.work = np.empty(7 * N * D + 4 * N)
        wall = m._wall
        w_on, w_A, w_l = (1, float(wall.strength), float(wall.width)) if wall is not None else (0, 0.0, 1.0)
        self.ptrs = np.array([self.r.ctypes.data] + [a.ctypes.data for a in self._keep] + [0, 0, self.work.ctypes.data],
                             dtype=np.uintp)
        self.ip = np.array([N, D, w_on, 0, 0, 0], dtype=np.intc)
        self.par = np.array([integrator.dt, m._neg_half_fk, w_A, w_l, m._v_s, m.kappa, m.b * m.b])
        self.cnt = np.zeros(3, dtype=np.int64)
        self._args = tuple(a.ctypes.data for a in (self.ptrs, self.ip, self.par, self.cnt))

    def run(self, state: dict, n: int, per_sample: int, rows: np.ndarray, out: np.ndarray):
        """(new state, samples written, steps into the sample that failed, steps taken); rows int64
        (R,), out C-contiguous (n, R, D).  Samples written < n: a velocity failed (non-positive
        tension system, non-finite multiplier, wall singularity); the state is the last good one
        and the numpy path must redo that step (it raises the package's error)."""
        np.copyto(self.r, state["r"])
        self.ip[3], self.ip[4], self.ip[5] = rows.size, n, per_sample
        self.ptrs[5], self.ptrs[6] = rows.ctypes.data, out.ctypes.data
        self.fn(*self._args)
        done, steps, partial = (int(x) for x in self.cnt)
        new = {"r": self.r.copy()} if steps else state
        return new, done, partial, steps
