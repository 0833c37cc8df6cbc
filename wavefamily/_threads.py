"""BLAS threads: one per process where the package's work gains nothing from more.

Why: the bead chain's step calls no BLAS-3 routine (banded Cholesky solves, tridiagonal solves,
row dot products on (N, 3) arrays: wavefamily.chain.integrators), and ``wavefamily reproduce``
already runs one worker process per core; a BLAS thread pool per process then only competes
for the same cores (its threads spin while waiting, which shows as CPU time above wall time).

What :func:`limit_blas_threads` does, in this order, and only if the user has not chosen a
thread count (any of ``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``, ``MKL_NUM_THREADS`` set
in the environment wins, and nothing is changed):

1. if ``threadpoolctl`` is installed (optional, not a dependency): ``threadpool_limits(n, "blas")``;
2. else, for every OpenBLAS library already loaded in the process (found in /proc/self/maps:
   numpy's and scipy's bundled ``libscipy_openblas*``, a system ``libopenblas``), its own
   ``*openblas_set_num_threads*`` entry point through ctypes;
3. and it sets ``OPENBLAS_NUM_THREADS`` / ``OMP_NUM_THREADS`` / ``MKL_NUM_THREADS`` to ``n`` in
   ``os.environ``, so that libraries loaded later and child processes started with "spawn"
   read it at their load.

It returns what it did (a short string), for the run's log.  Called by
``wavefamily reproduce`` (parent and worker processes).  Library calls never change the
process's threads by themselves.
"""

from __future__ import annotations

import ctypes
import os

__all__ = ["limit_blas_threads", "THREAD_ENV"]

THREAD_ENV = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")

_SETTERS = ("scipy_openblas_set_num_threads64_", "scipy_openblas_set_num_threads",
            "openblas_set_num_threads64_", "openblas_set_num_threads")


def _loaded_openblas() -> list[str]:
    try:
        with open("/proc/self/maps") as fh:
            paths = {line.split()[-1] for line in fh if "openblas" in line.lower() and "/" in line}
    except OSError:  # not Linux
        return []
    return sorted(p for p in paths if ".so" in p)


def limit_blas_threads(n: int = 1) -> str:
    """Limit the BLAS thread pools of this process (and of its later children) to ``n`` threads,
    unless the environment already names a thread count; returns what was done."""
    chosen = [k for k in THREAD_ENV if os.environ.get(k)]
    if chosen:
        return f"kept the user's {', '.join(f'{k}={os.environ[k]}' for k in chosen)}"
    for k in THREAD_ENV:
        os.environ[k] = str(n)
    try:
        from threadpoolctl import threadpool_limits  # optional

        threadpool_limits(n, user_api="blas")
        return f"threadpoolctl: BLAS limited to {n} thread(s)"
    except ImportError:
        pass
    done = []
    for path in _loaded_openblas():
        try:
            lib = ctypes.CDLL(path)
        except OSError:
            continue
        for name in _SETTERS:
            fn = getattr(lib, name, None)
            if fn is not None:
                fn.argtypes = [ctypes.c_int]
                fn(int(n))
                done.append(os.path.basename(path))
                break
    where = ", ".join(done) if done else "no OpenBLAS loaded yet"
    return f"BLAS limited to {n} thread(s) ({where}; {'/'.join(THREAD_ENV)}={n} for later loads)"
